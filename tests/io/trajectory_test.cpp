#include "hdpv/io/trajectory.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include <unistd.h>

#include "hdpv/core/error.h"
#include "io_test_util.h"

namespace hdpv::io {
namespace {
namespace fs = std::filesystem;

void WriteText(const fs::path& p, const std::string& s) { std::ofstream(p) << s; }

Trajectory RandomTrajectory(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Trajectory t;
  for (int i = 0; i < n; ++i) {
    const Eigen::Quaterniond q = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized();
    t.push_back({1305031102.0 + 0.033 * i, geometry::Rigid3d(q, Eigen::Vector3d(u(rng), u(rng), u(rng)) * 50)});
  }
  return t;
}

void ExpectSame(const Trajectory& a, const Trajectory& b, double tol) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_NEAR(a[i].t, b[i].t, 1e-9) << i;
    EXPECT_LT((a[i].world_from_cam.translation - b[i].world_from_cam.translation).norm(), tol) << i;
    EXPECT_LT(geometry::RotationDistanceDeg(a[i].world_from_cam, b[i].world_from_cam), tol * 57.3) << i;
  }
}

TEST(TrajectoryIo, TumRoundTrip) {
  const testing::TempDir tmp("traj");
  const fs::path& dir = tmp.path;
  const Trajectory t = RandomTrajectory(50, 1);
  WriteTumTrajectory(dir / "t.txt", t);
  ExpectSame(ReadTumTrajectory(dir / "t.txt"), t, 1e-6);
  EXPECT_FALSE(fs::exists(dir / ("t.txt.tmp-" + std::to_string(::getpid()))));
}

// UTM coordinates keep their tenth of a millimetre (9 significant digits
// alone would round a northing of 4.8e6 m to 1 cm).
TEST(TrajectoryIo, TumKeepsUtmCoordinatesToATenthOfAMillimetre) {
  const testing::TempDir tmp("traj");
  const fs::path& dir = tmp.path;
  Trajectory t = RandomTrajectory(5, 2);
  for (StampedPose& p : t) p.world_from_cam.translation += Eigen::Vector3d(631234.56789, 4851234.56789, 182.3456);
  WriteTumTrajectory(dir / "utm.txt", t);
  const Trajectory back = ReadTumTrajectory(dir / "utm.txt");
  ASSERT_EQ(back.size(), t.size());
  for (size_t i = 0; i < t.size(); ++i) {
    EXPECT_LE((back[i].world_from_cam.translation - t[i].world_from_cam.translation).cwiseAbs().maxCoeff(), 5.1e-5)
        << i;
  }
}

TEST(TrajectoryIo, TumSkipsCommentsAndBlankLinesAndNormalisesQuaternion) {
  const testing::TempDir tmp("traj");
  const fs::path& dir = tmp.path;
  WriteText(dir / "t.txt", "# header\n\n  # indented comment\n1.5 1 2 3 0 0 0 2\n2.5 4 5 6 0 0 1 0\n");
  const Trajectory t = ReadTumTrajectory(dir / "t.txt");
  ASSERT_EQ(t.size(), 2u);
  EXPECT_DOUBLE_EQ(t[0].t, 1.5);
  EXPECT_DOUBLE_EQ(t[0].world_from_cam.rotation.w(), 1.0);
  EXPECT_EQ(t[1].world_from_cam.translation, Eigen::Vector3d(4, 5, 6));
  // qz = 1: 180 degrees about z, so x maps to -x.
  EXPECT_NEAR((t[1].world_from_cam.rotation * Eigen::Vector3d::UnitX() + Eigen::Vector3d::UnitX()).norm(), 0, 1e-12);
}

TEST(TrajectoryIo, TumErrorsNameFileAndLine) {
  const testing::TempDir tmp("traj");
  const fs::path& dir = tmp.path;
  WriteText(dir / "bad.txt", "# c\n1 0 0 0 0 0 0 1\n2 0 0 0 0 0 1\n");
  try {
    ReadTumTrajectory(dir / "bad.txt");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.txt:3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("got 7"), std::string::npos) << e.what();
  }
  WriteText(dir / "nan.txt", "1 0 0 x 0 0 0 1\n");
  try {
    ReadTumTrajectory(dir / "nan.txt");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("nan.txt:1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'x'"), std::string::npos) << e.what();
  }
  WriteText(dir / "zeroq.txt", "1 0 0 0 0 0 0 0\n");
  EXPECT_THROW(ReadTumTrajectory(dir / "zeroq.txt"), InputError);
  EXPECT_THROW(ReadTumTrajectory(dir / "missing.txt"), InputError);
}

TEST(TrajectoryIo, KittiRoundTripWithAndWithoutTimes) {
  const testing::TempDir tmp("traj");
  const fs::path& dir = tmp.path;
  const Trajectory t = RandomTrajectory(30, 2);
  WriteKittiTrajectory(dir / "p.txt", t, dir / "times.txt");
  ExpectSame(ReadKittiTrajectory(dir / "p.txt", dir / "times.txt"), t, 1e-6);
  const Trajectory no_times = ReadKittiTrajectory(dir / "p.txt");
  ASSERT_EQ(no_times.size(), t.size());
  EXPECT_DOUBLE_EQ(no_times[7].t, 7.0);
}

TEST(TrajectoryIo, KittiErrors) {
  const testing::TempDir tmp("traj");
  const fs::path& dir = tmp.path;
  WriteText(dir / "p.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n");
  try {
    ReadKittiTrajectory(dir / "p.txt");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("p.txt:2"), std::string::npos) << e.what();
  }
  WriteText(dir / "ok.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 1 0 1 0 0 0 0 1 0\n");
  WriteText(dir / "times.txt", "0.0\n");
  try {
    ReadKittiTrajectory(dir / "ok.txt", dir / "times.txt");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("times.txt"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("1 times for 2 poses"), std::string::npos) << e.what();
  }
  WriteText(dir / "sing.txt", "0 0 0 0 0 0 0 0 0 0 0 0\n");
  EXPECT_THROW(ReadKittiTrajectory(dir / "sing.txt"), InputError);
}

TEST(TrajectoryIo, WriteIntoMissingFolderFailsWithoutPartialFile) {
  const testing::TempDir tmp("traj");
  const fs::path dir = tmp.path / "no_such_dir";
  EXPECT_THROW(WriteTumTrajectory(dir / "t.txt", RandomTrajectory(3, 3)), InputError);
  EXPECT_FALSE(fs::exists(dir));
}

Trajectory Stamps(const std::vector<double>& ts) {
  Trajectory t;
  for (double s : ts) t.push_back({s, geometry::Rigid3d()});
  return t;
}

using Pairs = std::vector<std::pair<std::size_t, std::size_t>>;

TEST(Association, PicksNearestWithinTolerance) {
  const Trajectory a = Stamps({0.0, 0.1, 0.2, 0.3});
  const Trajectory b = Stamps({0.004, 0.098, 0.105, 0.25, 0.299});
  AssociationOptions o;
  o.max_dt = 0.01;
  // 0.2 has nothing within 10 ms (0.25 is 50 ms away); 0.1 takes 0.098 (2 ms) not 0.105 (5 ms).
  EXPECT_EQ(AssociateByTime(a, b, o), (Pairs{{0, 0}, {1, 1}, {3, 4}}));
}

TEST(Association, OneToOneGreedyByTimeDifference) {
  // Both a[0] and a[1] are near b[0]; the closer one (a[1], 1 ms) wins and a[0]
  // falls back to nothing rather than sharing b[0].
  const Trajectory a = Stamps({1.000, 1.004});
  const Trajectory b = Stamps({1.005});
  AssociationOptions o;
  o.max_dt = 0.01;
  EXPECT_EQ(AssociateByTime(a, b, o), (Pairs{{1, 0}}));
  // A dense reference against a sparse estimate keeps one pair per estimate.
  Trajectory dense, sparse;
  for (int i = 0; i < 500; ++i) dense.push_back({0.002 * i, {}});
  for (int i = 0; i < 10; ++i) sparse.push_back({0.01 + 0.1 * i, {}});
  const Pairs p = AssociateByTime(dense, sparse, o);
  ASSERT_EQ(p.size(), 10u);
  for (std::size_t k = 0; k < p.size(); ++k) {
    EXPECT_EQ(p[k].second, k);
    EXPECT_NEAR(dense[p[k].first].t, sparse[k].t, 1e-9);
  }
}

TEST(Association, UnsortedInputOffsetAndNoOverlap) {
  EXPECT_EQ(AssociateByTime(Stamps({0.0}), Stamps({1.0, 0.0, 2.0}), AssociationOptions{}), (Pairs{{0, 1}}));
  Trajectory a, b;
  for (int i = 0; i < 10; ++i) a.push_back({0.1 * i, {}}), b.push_back({2.0 + 0.1 * i, {}});
  AssociationOptions o;
  EXPECT_TRUE(AssociateByTime(a, b, o).empty());
  o.offset_s = -2.0;
  EXPECT_EQ(AssociateByTime(a, b, o).size(), 10u);
  o.max_dt = 0;
  EXPECT_THROW(o.Check(), core::OptionError);
}

TEST(TrajectoryFixtures, ReadsKittiAndTumFixtures) {
  const fs::path dir = fs::path(HDPV_SHARED_DIR) / "fixtures/trajectories";
  if (!fs::is_directory(dir)) GTEST_SKIP() << "no " << dir;
  const Trajectory gt = ReadKittiTrajectory(dir / "KITTI_00_gt.txt", dir / "KITTI_00_gt_times.txt");
  ASSERT_EQ(gt.size(), 4541u);
  EXPECT_NEAR(gt[1].t, 0.1037359, 1e-9);
  const Trajectory tum = ReadTumTrajectory(dir / "freiburg1_xyz-groundtruth.txt");
  EXPECT_EQ(tum.size(), 3000u);  // 3003 lines minus 3 comment lines
  const Trajectory est = ReadTumTrajectory(dir / "freiburg1_xyz-rgbdslam.txt");
  EXPECT_EQ(est.size(), 788u);  // 789 lines minus 1 comment line
}

}  // namespace
}  // namespace hdpv::io
