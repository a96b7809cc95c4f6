// hdpv_eval as a user runs it: exit codes, error messages, the JSON file.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "hdpv/core/fs.h"
#include "hdpv/io/trajectory.h"

namespace {
namespace fs = std::filesystem;

const fs::path kTool = fs::path(HDPV_BIN_DIR) / "hdpv_eval";

struct ToolRun {
  int rc;
  std::string out;
};

ToolRun RunTool(const std::string& args, const fs::path& dir) {
  const fs::path log = dir / "log.txt";
  const std::string cmd = kTool.string() + " " + args + " > " + log.string() + " 2>&1";
  const int status = std::system(cmd.c_str());
  return {WEXITSTATUS(status), hdpv::core::ReadTextFile(log)};
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kTool)) GTEST_SKIP() << "tool not built: " << kTool;
    dir_ = fs::temp_directory_path() / ("hdpv_eval_cli_" + std::string(
        ::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    hdpv::io::Trajectory gt, est;
    for (int i = 0; i < 200; ++i) {
      const hdpv::geometry::Rigid3d p(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.5 * i, 0, 0));
      gt.push_back({100.0 + 0.1 * i, p});
      hdpv::geometry::Rigid3d q = p;
      q.translation += Eigen::Vector3d(0, 0.3, 0.4);  // constant 0.5 m offset
      est.push_back({100.0 + 0.1 * i + 0.002, q});
    }
    hdpv::io::WriteTumTrajectory(dir_ / "gt.txt", gt);
    hdpv::io::WriteTumTrajectory(dir_ / "est.txt", est);
    hdpv::io::WriteKittiTrajectory(dir_ / "gt.kitti", gt);
    est.pop_back();
    hdpv::io::WriteKittiTrajectory(dir_ / "short.kitti", est);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path dir_;
};

TEST_F(Cli, HelpAndJson) {
  EXPECT_EQ(RunTool("--help", dir_).rc, 0);
  const fs::path json = dir_ / "r.json";
  const ToolRun r = RunTool("--gt " + (dir_ / "gt.txt").string() + " --est " + (dir_ / "est.txt").string() +
                            " --align none --lengths 10,20 --json " + json.string(),
                        dir_);
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("ATE (none)  rmse 0.5000"), std::string::npos) << r.out;
  const std::string j = hdpv::core::ReadTextFile(json);
  for (const char* key : {"\"ate_rmse_m\": 0.5", "\"n_poses\": 200", "\"align\": \"none\"", "\"rte_percent\": 0",
                          "\"rre_deg_per_m\": 0", "\"lengths_m\": [10, 20]", "\"n_pairs\": "}) {
    EXPECT_NE(j.find(key), std::string::npos) << key << "\n" << j.substr(0, 500);
  }
}

TEST_F(Cli, ErrorsNameTheFileAndWriteNoJson) {
  const fs::path json = dir_ / "r.json";
  ToolRun r = RunTool("--gt " + (dir_ / "nope.txt").string() + " --est " + (dir_ / "est.txt").string() +
                      " --json " + json.string(),
                  dir_);
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.out.find("nope.txt"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(json));

  r = RunTool("--format kitti --gt " + (dir_ / "gt.kitti").string() + " --est " + (dir_ / "short.kitti").string() +
                  " --json " + json.string(),
              dir_);
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.out.find("short.kitti"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("200 poses, estimate 199"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(json));

  r = RunTool("--gt " + (dir_ / "gt.txt").string() + " --est " + (dir_ / "est.txt").string() + " --lengths 10,x",
              dir_);
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.out.find("--lengths"), std::string::npos) << r.out;

  r = RunTool("--gt " + (dir_ / "gt.txt").string() + " --est " + (dir_ / "est.txt").string() + " --align affine",
              dir_);
  EXPECT_NE(r.rc, 0);

  // A time offset larger than --max-dt leaves nothing to associate.
  r = RunTool("--gt " + (dir_ / "gt.txt").string() + " --est " + (dir_ / "est.txt").string() + " --t-offset 50",
              dir_);
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.out.find("matched"), std::string::npos) << r.out;
}

}  // namespace
