#pragma once
// The whole hdpv_slam configuration: one section per module, read strictly
// (unknown keys, wrong types, out-of-range values name the file and key).
#include <string>

#include "hdpv/core/config.h"
#include "hdpv/depth/densifier_factory.h"
#include "hdpv/depth/projection.h"
#include "hdpv/depth/road.h"
#include "hdpv/eval/evaluate.h"
#include "hdpv/features/feature_extractor.h"
#include "hdpv/features/vertical.h"
#include "hdpv/io/yuto_dataset.h"
#include "hdpv/mapping/below_road.h"
#include "hdpv/mapping/local_ba.h"
#include "hdpv/mapping/map.h"
#include "hdpv/mapping/point_creation.h"
#include "hdpv/tracking/depth_association.h"
#include "hdpv/tracking/tracker.h"
#include "hdpv/loop/loop_closer.h"
#include "hdpv/pipeline/lidar_map.h"

namespace hdpv::pipeline {

// Section "depth".
struct DepthStageOptions {
  depth::ProjectionOptions projection;
  depth::DensifierOptions densifier;
  depth::RoadOptions road;  // the road's depth below the camera (mapping.below_road)
  // Scans are taken at their own times; move their points into the camera
  // frame at the image time with the constant-velocity motion estimate.
  bool motion_compensation = true;
  // Diagnostic for simulated sequences: D̂ inside OR_t taken from the
  // dataset's depth_gt (depth::OverwriteWithGroundTruth). Separates the error
  // that depth causes from what tracking and mapping cause.
  bool ground_truth_depth = false;
  // LiDAR returns that project onto pixels without features (the ego
  // vehicle, features.mask_path) are dropped before densification.
  bool drop_on_mask = true;

  template <class V>
  void VisitFields(V& v) {
    v.Section("projection", projection);
    v.Section("densifier", densifier);
    v.Section("road", road);
    v.Field("motion_compensation", motion_compensation,
            "move scan points to the image time with the motion estimate");
    v.Field("drop_on_mask", drop_on_mask,
            "drop LiDAR returns that project onto masked pixels (the ego vehicle) before densifying");
    v.Field("ground_truth_depth", ground_truth_depth,
            "diagnostic: depth inside OR_t from the dataset's depth_gt (simulated sequences only)");
  }
  void Check() const;
};

// Section "mapping.up_prior": each keyframe's up direction measured from the
// vertical edges in its panorama (features/vertical.h) becomes a roll/pitch
// prior in local BA. Not in the paper: it bounds the tilt drift that
// frame-to-frame tracking accumulates (measured at commit 88c5b54). The
// world's up is the mean of the first world_up_keyframes measurements taken
// to the world with their keyframes' poses, then frozen.
struct UpPriorOptions {
  bool enabled = true;
  double sigma_deg = 0.5;       // prior sigma per keyframe (the estimator's error: ~0.3 deg mean)
  int world_up_keyframes = 50;  // measurements averaged into the world's up
  double first_gate_deg = 10.0; // vertical.gate_deg for the first measurement (predicted: the camera's z)
  features::VerticalOptions vertical;

  template <class V>
  void VisitFields(V& v) {
    v.Field("enabled", enabled, "roll/pitch priors from vertical edges in each keyframe");
    v.Field("sigma_deg", sigma_deg, "prior sigma per keyframe (deg)");
    v.Field("world_up_keyframes", world_up_keyframes, "first keyframe measurements averaged into the world's up");
    v.Field("first_gate_deg", first_gate_deg, "vertical gate of the first measurement, predicted from the camera's z (deg)");
    v.Section("vertical", vertical);
  }
  void Check() const;
};

// Section "mapping".
struct MappingStageOptions {
  mapping::PointCreationOptions points;
  mapping::LocalBAOptions local_ba;
  mapping::LandmarkCullingOptions landmark_culling;
  mapping::KeyframeCullingOptions keyframe_culling;
  UpPriorOptions up_prior;
  mapping::BelowRoadOptions below_road;
  bool cull_keyframes = false;      // ORB-SLAM-style redundant keyframe culling
  // A map (segment) starts only with this many depth points. 50 fix the
  // first keyframe's scale; with the ego vehicle over the near road and the
  // LiDAR on one side a first frame can have ~100 (the CI sequence's frame 0:
  // 99, so 100 left it without a pose).
  int min_initial_landmarks = 50;

  template <class V>
  void VisitFields(V& v) {
    v.Section("points", points);
    v.Section("local_ba", local_ba);
    v.Section("landmark_culling", landmark_culling);
    v.Section("keyframe_culling", keyframe_culling);
    v.Section("up_prior", up_prior);
    v.Section("below_road", below_road);
    v.Field("cull_keyframes", cull_keyframes, "erase redundant keyframes");
    v.Field("min_initial_landmarks", min_initial_landmarks,
            "depth landmarks needed to start a map from one frame");
  }
  void Check() const;
};

// Section "output".
struct OutputOptions {
  bool write_map = true;     // map.ply
  bool write_report = true;  // report.html (when ground truth exists)
  bool write_kitti = true;   // trajectory_kitti.txt + trajectory_kitti_times.txt
  bool progress = true;      // progress line on stderr
  // Frame of the written trajectories and maps: "local" (the SLAM's world:
  // the first tracked frame's camera) or "utm" (the dataset's
  // East/North/Height, anchored at the first tracked frame's reference pose
  // alone, no fit to the rest, the way an MMS user overlays a survey).
  std::string frame = "local";

  template <class V>
  void VisitFields(V& v) {
    v.Field("write_map", write_map, "write map.ply (map points, coloured)");
    v.Field("write_report", write_report, "write report.html when ground truth exists");
    v.Field("write_kitti", write_kitti, "also write the trajectory in KITTI format (+ its times file)");
    v.Field("progress", progress, "progress line on stderr");
    v.Field("frame", frame, "local | utm: frame of the written trajectories and maps");
  }
  void Check() const {
    core::CheckOption(frame == "local" || frame == "utm", "frame", "must be local or utm");
  }
};

struct SlamOptions {
  int seed = 1;  // seeds every RNG (RANSAC, PSO)
  // Threads of the run (OpenCV's pool, and the prefetch of the next frame's
  // decoding and features beside the tracking of this one): 0 = every core,
  // 1 = all on the calling thread. The trajectory is the same for any value.
  int threads = 0;
  io::DatasetOptions dataset;
  DepthStageOptions depth;
  features::FeatureExtractorOptions features;
  tracking::TrackerOptions tracking;
  MappingStageOptions mapping;
  tracking::DepthAssociationOptions depth_association;
  loop::LoopClosingOptions loop_closing;
  eval::EvalOptions evaluation;
  OutputOptions output;
  LidarMapOptions lidar_map;
  std::string log_level = "info";          // run.log
  std::string console_log_level = "warn";  // stderr (a stricter one of the two applies)

  template <class V>
  void VisitFields(V& v) {
    v.Field("seed", seed, "seed of every random number generator");
    v.Field("threads", threads,
            "threads: 0 = every core, 1 = none beside the caller (the trajectory is the same for any value)");
    v.Field("log_level", log_level, "run.log: trace, debug, info, warn, error");
    v.Field("console_log_level", console_log_level,
            "stderr, besides the progress line: trace, debug, info, warn, error (hdpv_slam --verbose: trace)");
    v.Section("dataset", dataset);
    v.Section("depth", depth);
    v.Section("features", features);
    v.Section("tracking", tracking);
    v.Section("mapping", mapping);
    v.Section("depth_association", depth_association);
    v.Section("loop_closing", loop_closing);
    v.Section("evaluation", evaluation);
    v.Section("output", output);
    v.Section("lidar_map", lidar_map);
  }
  void Check() const;
};

// Reads a config file with --set overrides applied on top; relative dataset
// paths are taken from the config file's folder. Throws ConfigError.
SlamOptions LoadSlamOptions(const std::string& path, const std::vector<std::string>& overrides);
// The same from YAML text (source names it in errors); paths are kept as
// written (a checkpoint's configuration holds absolute ones).
SlamOptions ParseSlamOptions(const std::string& yaml, const std::string& source,
                             const std::vector<std::string>& overrides);

}  // namespace hdpv::pipeline
