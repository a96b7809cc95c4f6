// The fuzz corpus (fuzz/corpus/<target>/: seeds and the inputs kept from
// findings) replayed through the io parsers in every build: each input is
// either read or refused with an InputError, never anything else.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>

#include "hdpv/core/error.h"
#include "hdpv/io/trajectory.h"
#include "hdpv/io/yuto_calibration.h"
#include "hdpv/io/yuto_dataset.h"
#include "io_test_util.h"

namespace hdpv::io {
namespace {

namespace fs = std::filesystem;

std::string ReadBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Calls parse(file) for every file of fuzz/corpus/<target>; returns how many
// were read without an error. Any exception but InputError fails the test.
int Replay(const std::string& target, const std::function<void(const fs::path&)>& parse) {
  const fs::path dir = fs::path(HDPV_SOURCE_DIR) / "fuzz" / "corpus" / target;
  int files = 0, accepted = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    ++files;
    SCOPED_TRACE(entry.path().string());
    try {
      parse(entry.path());
      ++accepted;
    } catch (const InputError&) {
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not an InputError: " << e.what();
    }
  }
  EXPECT_GE(files, 2) << dir;
  return accepted;
}

TEST(FuzzCorpus, CalibrationXml) {
  EXPECT_GE(Replay("lcp", [](const fs::path& p) { ReadLidarCalibration(p); }), 2);
  EXPECT_GE(Replay("ccp", [](const fs::path& p) { ReadCameraCalibration(p); }), 2);
}

TEST(FuzzCorpus, GroundTruth) {
  EXPECT_GE(Replay("ground_truth", [](const fs::path& p) { ReadGroundTruth(p); }), 2);
}

TEST(FuzzCorpus, LidarScans) {
  EXPECT_GE(Replay("lidar_scan",
                   [](const fs::path& p) {
                     const LidarScan s = ReadLidarScan(p);
                     ProjectRecords(ReadLidarRecords(p), YutoCalibration{}, 64, 32);
                     EXPECT_EQ(s.points->size() + s.dropped_non_finite, fs::file_size(p) / 16);
                   }),
            2);
}

TEST(FuzzCorpus, DepthPngs) {
  EXPECT_GE(Replay("depth_png", [](const fs::path& p) { EXPECT_EQ(ReadDepthPng(p).type(), CV_32FC1); }), 1);
}

TEST(FuzzCorpus, Trajectories) {
  EXPECT_GE(Replay("tum", [](const fs::path& p) { ReadTumTrajectory(p); }), 2);
  // kitti inputs: the poses file, then optionally a NUL byte and the times file.
  testing::TempDir tmp("fuzz_kitti");
  EXPECT_GE(Replay("kitti",
                   [&](const fs::path& p) {
                     const std::string bytes = ReadBytes(p);
                     const size_t nul = bytes.find('\0');
                     const fs::path poses = tmp.Write("poses.txt", bytes.substr(0, nul));
                     const fs::path times = nul == std::string::npos
                                                ? fs::path()
                                                : tmp.Write("times.txt", bytes.substr(nul + 1));
                     ReadKittiTrajectory(poses, times);
                   }),
            2);
}

}  // namespace
}  // namespace hdpv::io
