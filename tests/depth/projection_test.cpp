#include "hdpv/depth/projection.h"

#include <gtest/gtest.h>

#include <cmath>

namespace hdpv::depth {
namespace {

using geometry::EquirectCamera;
using geometry::Rigid3d;
using Cloud = pcl::PointCloud<pcl::PointXYZI>;

Rigid3d SomeCamFromLidar() {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -1.0, 0.5).normalized()));
  return Rigid3d(q, Eigen::Vector3d(0.4, -0.2, 1.1));
}

// A point at sub-pixel position (u, v) (continuous, centres at +0.5) and range.
pcl::PointXYZI PointAtUv(const EquirectCamera& cam, const Rigid3d& cam_from_lidar, double u, double v,
                         double range) {
  const Eigen::Vector3d p = cam_from_lidar.Inverse() * (range * cam.Unproject(Eigen::Vector2d(u, v)));
  pcl::PointXYZI pt;
  pt.x = static_cast<float>(p.x());
  pt.y = static_cast<float>(p.y());
  pt.z = static_cast<float>(p.z());
  pt.intensity = 1.f;
  return pt;
}

// A point in the LiDAR frame that lands at pixel (col, row) centre at `range`.
pcl::PointXYZI PointAt(const EquirectCamera& cam, const Rigid3d& cam_from_lidar, int col, int row,
                       double range) {
  return PointAtUv(cam, cam_from_lidar, col + 0.5, row + 0.5, range);
}

TEST(ProjectScans, PointsLandAtKnownPixelsWithKnownRanges) {
  const EquirectCamera cam(64, 32);
  const Rigid3d cfl = SomeCamFromLidar();
  auto cloud = std::make_shared<Cloud>();
  struct Want { int col, row; double range; };
  const Want wants[] = {{3, 5, 4.0}, {32, 16, 10.0}, {10, 20, 25.5}, {63, 12, 7.0}, {0, 30, 3.0}};
  for (const auto& w : wants) cloud->push_back(PointAt(cam, cfl, w.col, w.row, w.range));
  ProjectionOptions opt;
  opt.min_range_m = 0.5;
  const SparseDepth sd = ProjectScans({{cloud, cfl}}, cam, opt);
  ASSERT_EQ(sd.samples.size(), 5u);
  EXPECT_EQ(cv::countNonZero(sd.range), 5);
  for (const auto& w : wants) {
    EXPECT_NEAR(sd.range.at<float>(w.row, w.col), w.range, 1e-5 * w.range) << w.col << "," << w.row;
  }
  // Samples are row-major and carry the exact projection (the pixel centre here).
  for (size_t i = 1; i < sd.samples.size(); ++i)
    EXPECT_LT(sd.samples[i - 1].row * 64 + sd.samples[i - 1].col, sd.samples[i].row * 64 + sd.samples[i].col);
  for (const auto& s : sd.samples) {
    EXPECT_NEAR(s.uv.x(), s.col + 0.5f, 1e-3);
    EXPECT_NEAR(s.uv.y(), s.row + 0.5f, 1e-3);
  }
}

TEST(ProjectScans, ZBufferKeepsNearestWhateverTheOrder) {
  const EquirectCamera cam(128, 64);
  const Rigid3d cfl = SomeCamFromLidar();
  for (int order = 0; order < 2; ++order) {
    auto cloud = std::make_shared<Cloud>();
    std::vector<double> ranges = {9.0, 3.0, 6.0};
    if (order) std::reverse(ranges.begin(), ranges.end());
    for (double r : ranges) cloud->push_back(PointAt(cam, cfl, 40, 30, r));
    const SparseDepth sd = ProjectScans({{cloud, cfl}}, cam, ProjectionOptions());
    ASSERT_EQ(sd.samples.size(), 1u);
    EXPECT_NEAR(sd.samples[0].range_m, 3.0, 1e-5);
    EXPECT_EQ(sd.stats.occluded, 2u);
  }
}

// Returns of one surface in one pixel are averaged (range and position);
// one farther than the tolerance is occluded; 0 keeps the nearest alone.
TEST(ProjectScans, SameSurfaceReturnsInAPixelAreAveraged) {
  const EquirectCamera cam(128, 64);
  const Rigid3d cfl = SomeCamFromLidar();
  auto cloud = std::make_shared<Cloud>();
  cloud->push_back(PointAtUv(cam, cfl, 40.2, 30.3, 10.0));
  cloud->push_back(PointAtUv(cam, cfl, 40.8, 30.7, 10.4));  // +4 %: the same surface
  cloud->push_back(PointAtUv(cam, cfl, 40.5, 30.5, 13.0));  // +30 %: behind
  ProjectionOptions opt;
  opt.min_range_m = 0.5;
  opt.surface_tolerance = 0.05;
  const SparseDepth avg = ProjectScans({{cloud, cfl}}, cam, opt);
  ASSERT_EQ(avg.samples.size(), 1u);
  EXPECT_NEAR(avg.samples[0].range_m, 10.2, 1e-4);
  EXPECT_NEAR(avg.range.at<float>(30, 40), 10.2, 1e-4);
  EXPECT_NEAR(avg.samples[0].uv.x(), 40.5, 1e-3);
  EXPECT_NEAR(avg.samples[0].uv.y(), 30.5, 1e-3);
  EXPECT_EQ(avg.stats.averaged, 1u);
  EXPECT_EQ(avg.stats.occluded, 1u);

  opt.surface_tolerance = 0.0;
  const SparseDepth nearest = ProjectScans({{cloud, cfl}}, cam, opt);
  ASSERT_EQ(nearest.samples.size(), 1u);
  EXPECT_NEAR(nearest.samples[0].range_m, 10.0, 1e-4);
  EXPECT_NEAR(nearest.samples[0].uv.x(), 40.2, 1e-3);
  EXPECT_EQ(nearest.stats.averaged, 0u);
  EXPECT_EQ(nearest.stats.occluded, 2u);

  // The next frame reuses the thread's scratch: a pixel alone is untouched.
  auto one = std::make_shared<Cloud>();
  one->push_back(PointAtUv(cam, cfl, 40.5, 30.5, 7.0));
  opt.surface_tolerance = 0.05;
  const SparseDepth again = ProjectScans({{one, cfl}}, cam, opt);
  ASSERT_EQ(again.samples.size(), 1u);
  EXPECT_NEAR(again.samples[0].range_m, 7.0, 1e-4);
}

// A slanted surface (range growing across the pixel): the nearest of many
// returns sits at the pixel's near edge, their mean at its centre.
TEST(ProjectScans, AveragingRemovesTheNearEdgeBiasOnASlantedSurface) {
  const EquirectCamera cam(128, 64);
  const Rigid3d cfl = SomeCamFromLidar();
  auto cloud = std::make_shared<Cloud>();
  for (int i = 0; i < 10; ++i) {
    const double v = 40.05 + 0.1 * i;                 // across row 40
    cloud->push_back(PointAtUv(cam, cfl, 20.5, v, 10.0 * (1.0 - 0.02 * (v - 40.5))));  // 2 % per pixel
  }
  ProjectionOptions opt;
  opt.min_range_m = 0.5;
  opt.surface_tolerance = 0.0;
  EXPECT_NEAR(ProjectScans({{cloud, cfl}}, cam, opt).samples.at(0).range_m, 9.91, 1e-3);  // 0.9 % short
  opt.surface_tolerance = 0.05;
  EXPECT_NEAR(ProjectScans({{cloud, cfl}}, cam, opt).samples.at(0).range_m, 10.0, 1e-3);  // the centre's
}

TEST(ProjectScans, SeamColumnsAndWrap) {
  const EquirectCamera cam(100, 50);
  const Rigid3d identity;
  auto cloud = std::make_shared<Cloud>();
  // Straight behind (lon = +-pi) with a tiny y offset on either side of the seam.
  auto add = [&](double x, double y, double z) {
    pcl::PointXYZI p;
    p.x = x; p.y = y; p.z = z; p.intensity = 0;
    cloud->push_back(p);
  };
  add(-10.0, 1e-3, 0.0);   // lon just below +pi  -> u just above 0 -> col 0
  add(-10.0, -1e-3, 1.0);  // lon just above -pi -> u just below W -> col W-1
  const SparseDepth sd = ProjectScans({{cloud, identity}}, cam, ProjectionOptions());
  ASSERT_EQ(sd.samples.size(), 2u);
  EXPECT_GT(sd.range.at<float>(25, 0), 0.f);
  EXPECT_GT(sd.range.at<float>(cam.Row(cam.height() * std::atan2(10.0, 1.0) / M_PI), 99), 0.f);
  for (const auto& s : sd.samples) {
    EXPECT_GE(s.col, 0);
    EXPECT_LT(s.col, 100);
  }
}

TEST(ProjectScans, RangeLimitsSelfBoxAndInvalidPointsDropped) {
  const EquirectCamera cam(64, 32);
  const Rigid3d identity;
  auto cloud = std::make_shared<Cloud>();
  auto add = [&](float x, float y, float z) {
    pcl::PointXYZI p;
    p.x = x; p.y = y; p.z = z; p.intensity = 0;
    cloud->push_back(p);
  };
  add(0.5f, 0.f, 0.f);     // closer than min_range
  add(200.f, 0.f, 1.f);    // further than max_range
  add(0.f, 2.f, -1.5f);    // inside the body box
  add(NAN, 1.f, 1.f);      // non-finite
  add(0.f, 0.f, 5.f);      // on the pole axis
  add(0.f, 5.f, 0.f);      // kept
  ProjectionOptions opt;
  opt.min_range_m = 1.0;
  opt.max_range_m = 100.0;
  opt.self_box_min = {-1.0, -3.0, -2.0};
  opt.self_box_max = {1.0, 3.0, -1.0};
  const SparseDepth sd = ProjectScans({{cloud, identity}}, cam, opt);
  ASSERT_EQ(sd.samples.size(), 1u);
  EXPECT_NEAR(sd.samples[0].range_m, 5.0f, 1e-6);
  EXPECT_EQ(sd.stats.points_in, 6u);
  EXPECT_EQ(sd.stats.dropped_range, 2u);
  EXPECT_EQ(sd.stats.dropped_self, 1u);
  EXPECT_EQ(sd.stats.dropped_invalid, 2u);
}

TEST(ProjectScans, EachScanUsesItsOwnTransform) {
  const EquirectCamera cam(64, 32);
  const Rigid3d a = SomeCamFromLidar();
  const Rigid3d b = Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(-1.2, Eigen::Vector3d::UnitZ())),
                            Eigen::Vector3d(2.0, 0.5, -0.3));
  auto ca = std::make_shared<Cloud>(), cb = std::make_shared<Cloud>();
  ca->push_back(PointAt(cam, a, 10, 10, 8.0));
  cb->push_back(PointAt(cam, b, 50, 20, 12.0));
  const SparseDepth sd = ProjectScans({{ca, a}, {cb, b}}, cam, ProjectionOptions());
  ASSERT_EQ(sd.samples.size(), 2u);
  EXPECT_NEAR(sd.range.at<float>(10, 10), 8.0, 1e-4);
  EXPECT_NEAR(sd.range.at<float>(20, 50), 12.0, 1e-4);
}

TEST(ProjectScans, ParallelEqualsSerial) {
  const EquirectCamera cam(256, 128);
  cv::RNG rng(7);
  auto cloud = std::make_shared<Cloud>();
  for (int i = 0; i < 50000; ++i) {
    pcl::PointXYZI p;
    p.x = rng.uniform(-30.f, 30.f);
    p.y = rng.uniform(-30.f, 30.f);
    p.z = rng.uniform(-5.f, 5.f);
    cloud->push_back(p);
  }
  ProjectionOptions serial, par;
  serial.parallel = false;
  const auto cfl = SomeCamFromLidar();
  const SparseDepth s1 = ProjectScans({{cloud, cfl}}, cam, serial);
  const SparseDepth s2 = ProjectScans({{cloud, cfl}}, cam, par);
  ASSERT_EQ(s1.samples.size(), s2.samples.size());
  EXPECT_EQ(cv::norm(s1.range, s2.range, cv::NORM_INF), 0.0);
  for (size_t i = 0; i < s1.samples.size(); ++i) EXPECT_EQ(s1.samples[i].uv, s2.samples[i].uv);
}

TEST(ProjectionOptions, CheckRejectsBadValues) {
  ProjectionOptions o;
  EXPECT_NO_THROW(o.Check());
  o.max_range_m = 0.5;
  EXPECT_THROW(o.Check(), core::OptionError);
  o = ProjectionOptions();
  o.self_box_min = {0, 0, 0};
  EXPECT_THROW(o.Check(), core::OptionError);
  o.self_box_max = {1, 1, 0};
  EXPECT_THROW(o.Check(), core::OptionError);
  o.self_box_max = {1, 1, 1};
  EXPECT_NO_THROW(o.Check());
}

}  // namespace
}  // namespace hdpv::depth

namespace hdpv::depth {
namespace {

TEST(DropMaskedSamples, RemovesExactlyTheSamplesOnMaskedPixels) {
  const geometry::EquirectCamera cam(64, 32);
  cv::Mat range = cv::Mat::zeros(32, 64, CV_32F);
  range.at<float>(5, 5) = 3.0f;
  range.at<float>(25, 10) = 4.0f;
  range.at<float>(26, 40) = 5.0f;
  SparseDepth s = SparseFromImage(range, cam);
  cv::Mat usable(32, 64, CV_8U, cv::Scalar(255));
  usable.rowRange(24, 32).setTo(0);  // the "vehicle"
  EXPECT_EQ(DropMaskedSamples(usable, &s), 2u);
  ASSERT_EQ(s.samples.size(), 1u);
  EXPECT_EQ(s.samples[0].row, 5);
  EXPECT_EQ(cv::countNonZero(s.range), 1);
  EXPECT_FLOAT_EQ(s.range.at<float>(5, 5), 3.0f);
}

}  // namespace
}  // namespace hdpv::depth
