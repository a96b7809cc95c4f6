#pragma once
// report.html: one self-contained page (inline SVG, a little inline script,
// images as data: URLs; it opens offline) judging a run the way mapping
// engineers read evo: the top view with the estimate coloured by its error
// over the ground truth, keyframes and loops; the error along the path;
// RTE / RRE per sub-trajectory length; per-frame plots of tracking, depth,
// depth association and stage times; the map by provenance; a few frames'
// panoramas with their depth. Long runs are decimated so the page stays a
// few MB. The page checks itself once loaded (every plot has visible marks,
// every image decoded, no script error) and writes the verdict into
// #report-status, which tests/e2e/report_browser_test.sh reads.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "hdpv/eval/evaluate.h"
#include "hdpv/pipeline/frame_snapshot.h"

namespace hdpv::pipeline {

struct ReportInput {
  std::string title;
  std::vector<std::pair<std::string, std::string>> metrics;  // name, value

  // Every frame's reference position (local frame), in frame order.
  std::vector<Eigen::Vector3d> ground_truth;
  // One entry per estimated pose paired with a reference pose (frame order):
  // the estimate after the ATE alignment, its error and the reference path distance.
  struct PathPoint {
    int frame = 0;
    double distance_m = 0;
    double error_m = 0;
    Eigen::Vector3d estimate = Eigen::Vector3d::Zero();
  };
  std::vector<PathPoint> path;
  std::string alignment;        // se3 | sim3 | none
  eval::EvalResult evaluation;  // ATE stats, KITTI segments per length

  std::vector<int> keyframe_frames;  // the map's keyframes (frame indices)
  struct Loop {
    int query_frame = 0, candidate_frame = 0;
    bool closed = false;
    double bow_score = 0;
    int inliers = 0, pose_inliers = 0, structure_inliers = 0;
    double correction_m = 0;
    std::string reason;
  };
  std::vector<Loop> loops;  // every candidate that reached geometric verification

  // Per processed frame, in order.
  struct Frame {
    int frame = 0;
    char state = 't';  // t tracked, i initialised, l lost, s skipped
    bool keyframe = false;
    int inliers = 0, features = 0;
    FeatureDepthCounts depth;
    int association_a = 0, association_b = 0, association_refused = 0;
    std::vector<double> stage_ms;  // one per stage_names
  };
  std::vector<Frame> frames;
  std::vector<std::string> stage_names;
  double theta_m = 0;  // depth association threshold; <= 0: association off

  // Map points, top view in the ground-truth frame; the page draws at most
  // kMaxMapPoints of them.
  enum class Provenance : std::uint8_t { kDepth, kTriangulated, kMovedByDepth };
  struct MapPoint {
    float x = 0, y = 0;
    Provenance provenance = Provenance::kDepth;
  };
  std::vector<MapPoint> map_points;

  std::vector<FrameSnapshot> snapshots;
  std::vector<std::pair<std::string, double>> stage_ms;  // stage, mean ms per frame
  std::string config_yaml;
  std::string ego_mask_jpeg_base64;  // the ego-vehicle mask over a frame (JPEG); empty: none
  std::string ego_mask_caption;
};

// Decimation limits of the page.
constexpr size_t kMaxPathVertices = 4000;
constexpr size_t kMaxFramePoints = 2000;  // per series of the per-frame plots (means over bins beyond)
constexpr size_t kMaxMapPoints = 20000;

std::string RenderReportHtml(const ReportInput& input);

}  // namespace hdpv::pipeline
