// report.html on synthetic runs: every plot there, the decimation limits hold
// on a long run, and the plot primitives' ticks and scale bars.
#include "hdpv/pipeline/report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <opencv2/core.hpp>
#include <regex>
#include <string>

#include "hdpv/pipeline/frame_snapshot.h"
#include "hdpv/pipeline/report_svg.h"

namespace hdpv::pipeline {
namespace {

size_t Count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + what.size())) ++n;
  return n;
}

// A loop around a block: n frames on a 1 km circle, errors growing then
// dropping at a loop closure, a map of map_points points.
ReportInput SyntheticRun(int n, size_t map_points) {
  ReportInput in;
  in.title = "run <test> & co";
  in.alignment = "se3";
  in.theta_m = 2;
  const double radius = 1000 / (2 * M_PI);
  std::vector<double> errors;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    const Eigen::Vector3d p(radius * std::cos(a), radius * std::sin(a), 0);
    in.ground_truth.push_back(p);
    ReportInput::PathPoint q;
    q.frame = i;
    q.distance_m = 1000.0 * i / n;
    q.error_m = 0.01 * (i % (n / 2)) / n * 100;
    q.estimate = p + Eigen::Vector3d(q.error_m, 0, 0);
    in.path.push_back(q);
    errors.push_back(q.error_m);
    ReportInput::Frame f;
    f.frame = i;
    f.keyframe = i % 5 == 0;
    f.features = 2000;
    f.inliers = 600 + i % 50;
    f.depth = {40, 500, 100};
    f.association_a = i % 7;
    f.association_b = i % 3;
    f.stage_ms = {5, 60, 30, 20, 1, f.keyframe ? 200.0 : 0.0, 0};
    in.frames.push_back(f);
    if (f.keyframe) in.keyframe_frames.push_back(i);
  }
  in.stage_names = {"load", "depth", "features", "tracking", "association", "mapping", "loop"};
  in.evaluation.ate.errors = errors;
  in.evaluation.ate.stats = eval::ComputeStats(errors);
  in.evaluation.kitti.lengths = {100, 200, 300};
  for (int first = 0; first < n; first += 10) {
    for (double len : in.evaluation.kitti.lengths) {
      in.evaluation.kitti.segments.push_back(
          {static_cast<size_t>(first), 0, len, 0.01 + 0.001 * (first % 13), 1e-4 * (1 + first % 7)});
    }
  }
  in.loops.push_back({n - 5, 0, true, 0.2, 120, 300, 80, 1.5, ""});
  in.loops.push_back({n / 2, n / 4, false, 0.05, 20, 30, 2, 0, "too few inliers <12>"});
  for (size_t k = 0; k < map_points; ++k) {
    const double a = 2 * M_PI * (k % 10007) / 10007.0, r = radius + 5 + (k % 13);
    in.map_points.push_back({static_cast<float>(r * std::cos(a)), static_cast<float>(r * std::sin(a)),
                             static_cast<ReportInput::Provenance>(k % 3)});
  }
  in.stage_ms = {{"depth", 60}};
  return in;
}

TEST(Report, EveryPlotIsOnThePage) {
  const std::string html = RenderReportHtml(SyntheticRun(600, 5000));
  for (const char* id :
       {"topview", "ape", "rte", "rre", "tracking", "depth", "association", "times", "map"}) {
    EXPECT_NE(html.find("class='plot' id='" + std::string(id) + "'"), std::string::npos) << id;
  }
  EXPECT_NE(html.find("data-expected='9'"), std::string::npos);
  EXPECT_NE(html.find("id='report-status' data-status='pending'"), std::string::npos);
  // Rejected candidates are drawn but hidden until asked for.
  EXPECT_NE(html.find("<g class='t-rej' style='display:none'>"), std::string::npos);
  EXPECT_NE(html.find("too few inliers &lt;12&gt;"), std::string::npos);
  EXPECT_NE(html.find("run &lt;test&gt; &amp; co"), std::string::npos);
  EXPECT_EQ(html.find("http://"), html.find("http://www.w3.org/2000/svg")) << "no external resources";
  EXPECT_EQ(html.find("<script src"), std::string::npos);
}

TEST(Report, LongRunIsDecimated) {
  // 12000 frames (~10 km) and a million map points.
  const std::string html = RenderReportHtml(SyntheticRun(12000, 1000000));
  EXPECT_LT(html.size(), 4u << 20) << "the page should stay a few MB";
  // tests/e2e/report_browser_test.sh opens this page in Chromium too.
  if (const char* dir = std::getenv("HDPV_REPORT_OUT"))
    std::ofstream(std::string(dir) + "/long_run.html") << html;
  // The map view draws at most kMaxMapPoints dots ("h0" ends each).
  const size_t map_at = html.find("id='map'");
  ASSERT_NE(map_at, std::string::npos);
  const std::string map = html.substr(map_at, html.find("</svg>", map_at) - map_at);
  EXPECT_LE(Count(map, "h0"), kMaxMapPoints + 3);
  EXPECT_GT(Count(map, "h0"), kMaxMapPoints / 2);
}

TEST(Report, RunWithoutPathOrMapSaysSo) {
  ReportInput in = SyntheticRun(50, 0);
  in.path.clear();
  in.evaluation.kitti.segments.clear();
  in.theta_m = 0;
  const std::string html = RenderReportHtml(in);
  EXPECT_NE(html.find("data-expected='3'"), std::string::npos);  // tracking, depth, times
  EXPECT_NE(html.find("Depth association is off"), std::string::npos);
  EXPECT_NE(html.find("The map is empty"), std::string::npos);
}

TEST(ReportSvg, NiceTicksAndLengths) {
  const svg::Ticks t = svg::NiceTicks(0, 97, 6);
  EXPECT_DOUBLE_EQ(t.step, 20);
  ASSERT_EQ(t.values.size(), 5u);
  EXPECT_DOUBLE_EQ(t.values.back(), 80);
  const svg::Ticks s = svg::NiceTicks(-0.05, 0.05, 5);
  EXPECT_DOUBLE_EQ(s.step, 0.02);
  EXPECT_EQ(svg::TickLabel(s.values.front(), s.step), "-0.04");
  EXPECT_EQ(svg::TickLabel(1500, 500), "1500");
  EXPECT_DOUBLE_EQ(svg::NiceLength(37), 20);
  EXPECT_DOUBLE_EQ(svg::NiceLength(1234), 1000);
  EXPECT_DOUBLE_EQ(svg::NiceLength(5), 5);
  EXPECT_EQ(svg::Num(2.50), "2.5");
  EXPECT_EQ(svg::Num(-0.01), "0");
  const auto d = svg::Decimate(10001, 4000);
  EXPECT_LE(d.size(), 4001u);
  EXPECT_EQ(d.front(), 0u);
  EXPECT_EQ(d.back(), 10000u);
}

TEST(ReportSvg, EqualAxesKeepOneScale) {
  svg::Plot p("p", 600, 400, 50, 50, 50, 50);  // 500 x 300 plot area
  p.SetRanges(0, 100, 0, 10, true);
  EXPECT_NEAR(p.Px(100) - p.Px(0), 500, 1e-9);
  EXPECT_NEAR(p.Py(0) - p.Py(10), 50, 1e-9);  // same pixels per metre on y
}

TEST(FrameSnapshot, DepthSourcesAndImages) {
  cv::Mat sparse(8, 16, CV_32F, cv::Scalar(0));
  sparse.at<float>(2, 3) = 7.f;
  const std::vector<Eigen::Vector2d> uv = {{3.5, 2.5}, {9.2, 4.1}, {12.0, 6.0}, {1.0, 1.0}};
  const std::vector<float> ranges = {7.f, 11.f, 0.f, 0.f};
  const std::vector<bool> triangulated = {false, false, true, false};
  const auto kinds = ClassifyFeatureDepth(uv, ranges, triangulated, sparse);
  EXPECT_EQ(kinds[0], FeatureDepth::kLidar);
  EXPECT_EQ(kinds[1], FeatureDepth::kDensified);
  EXPECT_EQ(kinds[2], FeatureDepth::kTriangulated);
  EXPECT_EQ(kinds[3], FeatureDepth::kNone);
  const FeatureDepthCounts n = CountFeatureDepth(kinds);
  EXPECT_EQ(n.lidar + n.densified + n.triangulated, 3);

  FrameDepthImages depth;
  depth.sparse_range = sparse;
  depth.dense.range = cv::Mat(8, 16, CV_32F, cv::Scalar(10));
  depth.dense.or_mask = cv::Mat(8, 16, CV_8U, cv::Scalar(255));
  const cv::Mat image(8, 16, CV_8UC3, cv::Scalar(90, 120, 150));
  const FrameSnapshot s = MakeFrameSnapshot(image, depth, cv::Mat(), uv, kinds, {true, false, true, false});
  EXPECT_EQ(s.tracked, 2);
  EXPECT_EQ(s.lidar_returns, 1);
  EXPECT_DOUBLE_EQ(s.or_fraction, 1.0);
  for (const std::string* b64 : {&s.panorama, &s.sparse, &s.dense, &s.or_region, &s.mask}) {
    EXPECT_EQ(b64->rfind("/9j/", 0), 0u) << "a JPEG";
  }
  EXPECT_EQ(SnapshotFrames(130), (std::vector<size_t>{21, 65, 108}));
  EXPECT_EQ(DepthColour(1.0)[0] > DepthColour(1.0)[2], true) << "near is red";
}

}  // namespace
}  // namespace hdpv::pipeline
