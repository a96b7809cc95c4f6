#pragma once
// The single-threaded SLAM system: frames go in, in order; each one is
// densified, tracked against the map, refined by depth association, and may
// become a keyframe (point creation, local BA, culling). Stages parallelise
// internally; the order of operations is fixed, so a run is deterministic.
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "hdpv/core/binary_io.h"
#include "hdpv/depth/densifier.h"
#include "hdpv/features/feature_extractor.h"
#include "hdpv/io/yuto_dataset.h"
#include "hdpv/loop/loop_closer.h"
#include "hdpv/mapping/map.h"
#include "hdpv/pipeline/frame_snapshot.h"
#include "hdpv/pipeline/gap_bridge.h"
#include "hdpv/pipeline/options.h"
#include "hdpv/tracking/relocaliser.h"
#include "hdpv/tracking/two_view.h"
#include "hdpv/tracking/tracker.h"

namespace hdpv::pipeline {

enum class FrameState { kTracked, kInitialised, kLost, kSkipped };

// Milliseconds of each stage (of one frame, or summed over frames).
struct StageTimes {
  double load = 0, depth = 0, features = 0, tracking = 0, association = 0, mapping = 0, loop = 0;
  StageTimes& operator+=(const StageTimes& o);
};

// What is kept per frame: the pose relative to its reference keyframe, so
// later keyframe corrections (BA, loop closing) carry over to every frame.
struct FrameRecord {
  FrameId id;
  double timestamp_s = 0.0;
  FrameState state = FrameState::kTracked;
  KeyframeId reference;
  geometry::Rigid3d cam_from_reference;  // valid when reference is valid
  geometry::Rigid3d cam_from_world;      // at tracking time (fallback)
  int inliers = 0;
  bool keyframe = false;
  // For the report only; nothing reads these back.
  int features = 0;
  FeatureDepthCounts depth;  // where the features' depth came from (FeatureDepth)
  int association_a = 0, association_b = 0, association_refused = 0;  // Algorithm 1 on this frame
  StageTimes times;
};

// Total milliseconds of each keyframe-mapping sub-stage.
struct MappingTimes {
  double update = 0, depth_points = 0, triangulation = 0, local_ba = 0, culling = 0, up = 0;
};

// Simulated sequences with moving_gt/ (hdpv_sim with traffic): what of the
// moving cars and pedestrians reached tracking and the map. For evaluation
// only; zeros without the masks (real data).
struct MovingObjectStats {
  size_t frames = 0;             // tracked frames with a mask
  size_t features = 0;           // their features on moving pixels
  size_t ranges = 0;             // ... of which with a LiDAR range
  size_t inliers = 0;            // ... of which inliers of the frame's pose
  size_t all_inliers = 0;        // inliers of those frames, on any pixel
  size_t lidar_returns = 0;      // LiDAR returns projected onto moving pixels (frames with a mask)
  size_t landmarks_created = 0;  // new landmarks from keyframe features on moving pixels
  // inliers / all_inliers: the pose's share that came from moving objects (0 without inliers).
  double InlierShare() const { return all_inliers ? static_cast<double>(inliers) / all_inliers : 0.0; }
};

struct SlamStats {
  MappingTimes mapping_ms;
  size_t frames = 0, frames_lost = 0, frames_skipped = 0, segments = 0;
  size_t landmarks_from_depth = 0, landmarks_triangulated = 0;
  tracking::DepthAssociationStats association;
  StageTimes total_ms;
  size_t ba_runs = 0;
  size_t ba_window_keyframes = 0, ba_window_ranged = 0;  // summed over local BA runs
  double MeanBAWindowKeyframes() const { return ba_runs ? static_cast<double>(ba_window_keyframes) / ba_runs : 0.0; }
  // The window keyframes' features on a landmark with a range, per keyframe.
  double RangedPerBAWindowKeyframe() const {
    return ba_window_keyframes ? static_cast<double>(ba_window_ranged) / ba_window_keyframes : 0.0;
  }
  size_t up_measured = 0, up_refused = 0;  // keyframes with / without an up estimate (mapping.up_prior)
  int loops_detected = 0, loops_closed = 0;
  double loop_s = 0;
  double sum_or_fraction = 0;  // sum over frames of the fraction of features with a range
  // What did not move with the static map: matches the pose optimiser
  // refused (moving cars and pedestrians among them, and wrong matches), and
  // new landmarks culled for not being found again where the pose puts them.
  size_t tracking_rejected = 0, landmarks_culled = 0;
  size_t landmarks_below_road = 0;  // landmarks found under the road, moved onto it or erased (mapping.below_road)
  size_t keyframes_culled = 0;  // redundant keyframes erased (mapping.cull_keyframes)
  size_t lidar_on_mask = 0;  // LiDAR returns dropped on masked pixels (depth.drop_on_mask)
  // Lost frames that tracking.relocalisation tried, and those it posed in the
  // map (counted as tracked, not lost).
  size_t relocalisation_attempts = 0, frames_relocalised = 0;
  size_t frames_bootstrapped = 0;  // a segment's second frame accepted by tracking::Bootstrap
  size_t segments_merged = 0;  // map segments a loop joined to the one before (loop::LoopCloser::StartSegment)
  size_t segments_rejoined = 0;  // ... that tracking joined to the map it left (tracking.relocalisation.rejoin_frames)
  // Frames after a gap posed from LiDAR odometry across it (tracking.lidar_bridge), and gaps it refused.
  size_t frames_bridged = 0, bridges_refused = 0;
  MovingObjectStats moving;
};

// The frames whose pose is kept relative to a keyframe that was culled now
// hang from its parent (ORB-SLAM's), with the same pose in the world, so
// that a later loop correction of the parent still moves them.
void RehangFrames(const mapping::Map::CulledKeyframe& culled, std::vector<FrameRecord>* records);

class SlamSystem {
 public:
  SlamSystem(const SlamOptions& options, const geometry::Rigid3d& cam_from_lidar);

  // Pixels where no feature may be taken (255 = usable), e.g. all but the
  // ego vehicle; replaces features.mask_path's image.
  void SetFeatureMask(const cv::Mat& usable) { extractor_.SetMaskImage(usable); }

  // A loaded frame with its features. Extraction depends on the image and
  // the mask only, never on what was tracked, so Prepare may run on another
  // thread while the previous frame is processed (run.cpp prefetches one
  // frame ahead): the result is the same bits either way. Thread-safe
  // against ProcessFrame once the mask is set.
  struct PreparedFrame {
    io::Frame frame;
    features::FrameFeatures features;
    double load_ms = 0, features_ms = 0;
  };
  PreparedFrame Prepare(io::Frame frame, double load_ms) const;

  // Processes one frame (from Prepare), in sequence order.
  void ProcessFrame(PreparedFrame frame);
  // After the last frame: frees what only tracking, mapping and loop closing
  // read (the keyframes' descriptors, the place-recognition database), so
  // that the outputs made afterwards (the LiDAR maps) reuse that memory
  // instead of adding to it (on the 7 km seqB about 0.3 GB). The map keeps
  // its poses, points and observations. A frame afterwards is a contract
  // error.
  void ReleaseTrackingState();
  // A frame that could not be read: recorded as skipped.
  void SkipFrame(size_t index, double timestamp_s);
  // The LiDAR scans from the one nearest from_s to the one nearest to_s, in
  // time order (YutoDataset::ScansBetween), or none when there are more than
  // max_scans; without a reader no gap is bridged (tracking.lidar_bridge).
  // Called from ProcessFrame, on its thread; may throw InputError.
  using ScanReader = std::function<std::vector<io::LidarScan>(double from_s, double to_s, size_t max_scans)>;
  void SetScanReader(ScanReader reader) { scan_reader_ = std::move(reader); }

  const mapping::Map& map() const { return map_; }
  const std::vector<FrameRecord>& records() const { return records_; }
  const SlamStats& stats() const { return stats_; }
  // The road's depth below the camera (m) mapping.below_road uses; 0 while unknown.
  double road_below_camera_m() const { return road_below_camera_m_; }
  // Of the landmarks made from features on moving objects (moving_gt), those
  // still in the map.
  size_t MovingLandmarksInMap() const;
  // Every loop candidate that reached geometric verification, in order.
  struct LoopRecord {
    int query_frame = 0, candidate_frame = 0;  // dataset frame indices (keyframes may be culled later)
    loop::LoopResult result;
  };
  const std::vector<LoopRecord>& loop_records() const { return loop_records_; }

  // Frames (FrameRecord::id) whose FrameSnapshot is kept for the report.
  void SetSnapshotFrames(std::vector<size_t> frames) { snapshot_frames_ = std::move(frames); }
  const std::vector<FrameSnapshot>& snapshots() const { return snapshots_; }

  // Everything carried from one frame to the next (map, loop closer, motion
  // model, records, counters), bit for bit: a system built with the same
  // options and mask that loads this continues as the saved one would
  // (src/pipeline/slam_state.cpp). LoadState throws InputError on a corrupt record.
  void SaveState(core::BinaryWriter* w) const;
  void LoadState(core::BinaryReader* r);

  // world_from_cam of every tracked frame, with the current keyframe poses.
  std::vector<std::pair<double, geometry::Rigid3d>> Trajectory() const;

 private:
  geometry::Rigid3d PredictPose(double t, Eigen::Matrix<double, 6, 1>* velocity) const;
  mapping::Keyframe MakeFrame(const io::Frame& frame, features::FrameFeatures features,
                              const Eigen::Matrix<double, 6, 1>& velocity, StageTimes* times,
                              FrameDepthImages* images);
  // The features' depth sources into the record, and the snapshot when the
  // frame is one of snapshot_frames_; tracked: the frame's landmarks are matches.
  void RecordFeatureDepth(const mapping::Keyframe& frame, const FrameDepthImages& images,
                          const cv::Mat& image, bool tracked, FrameRecord* record);
  bool Initialise(mapping::Keyframe frame, const cv::Mat& image, FrameRecord* record);
  void InsertKeyframe(mapping::Keyframe frame, FrameRecord* record);
  // MovingObjectStats: whether feature i of f lies on the current moving_gt;
  // the landmarks just made in keyframe kf that come from such features.
  bool OnMoving(const mapping::Keyframe& f, int i) const;
  void CountMovingLandmarks(KeyframeId kf, const std::vector<LandmarkId>& created);
  void CountMovingFeatures(const mapping::Keyframe& tracked);
  // Up direction of a keyframe-to-be from its image (mapping.up_prior).
  void MeasureUp(const cv::Mat& image, mapping::Keyframe* kf);
  void CloseLoops(KeyframeId kf, FrameRecord* record, StageTimes* times);
  // Tracking failed on *frame: tries tracking.relocalisation's candidates
  // (the reference keyframe, its covisible ones, place recognition's). On
  // success *frame is tracked and reference_ is the keyframe it matched.
  std::optional<tracking::TrackResult> Relocalise(FrameId id, mapping::Keyframe* frame);
  // The segment is young (rejoin_frames_left_ > 0): *frame is tracked (and
  // relocalised) in the map the segment left from `predicted`. On success
  // *frame and *tr are the old map's tracking and true is returned; when *tr
  // says the frame was tracked in the young segment too, the segment moves
  // onto the old map (else it stays apart).
  bool Rejoin(const geometry::Rigid3d& predicted, FrameId id, mapping::Keyframe* frame, tracking::TrackResult* tr);
  // After tracking.lidar_bridge.min_missing_frames frames without a pose:
  // the frame's pose guess from LiDAR odometry across the gap, else nullopt
  // (the motion model's guess stands).
  std::optional<geometry::Rigid3d> BridgeGap(const io::Frame& frame, const Eigen::Matrix<double, 6, 1>& velocity,
                                             const geometry::Rigid3d& predicted);
  ScanReader scan_reader_;
  bool frame_bridged_ = false;  // the frame being processed was posed by BridgeGap (not carried between frames)
  GapBridgeCache bridge_cache_;  // changes no result (gap_bridge.h): not in SaveState

  SlamOptions options_;
  geometry::Rigid3d cam_from_lidar_;
  std::unique_ptr<depth::Densifier> densifier_;
  std::unique_ptr<loop::LoopCloser> loop_closer_;  // null when loop closing is off
  bool released_ = false;                          // ReleaseTrackingState() was called
  features::FeatureExtractor extractor_;
  tracking::Tracker tracker_;
  mapping::Map map_;
  std::vector<LandmarkId> recent_landmarks_;
  // The current frame's moving_gt (empty: none) and the landmarks made from
  // features on it (MovingObjectStats).
  cv::Mat moving_;
  std::vector<LandmarkId> moving_landmarks_;
  std::vector<FrameRecord> records_;
  std::vector<LoopRecord> loop_records_;
  std::vector<size_t> snapshot_frames_;
  std::vector<FrameSnapshot> snapshots_;
  SlamStats stats_;
  KeyframeId reference_;
  int frames_since_keyframe_ = 0;
  int lost_in_a_row_ = 0;  // consecutive lost frames since the last tracked one
  KeyframeId segment_root_;  // the current segment's first keyframe
  // While a new segment is young: the reference keyframe of the map it left
  // and the frames left to try that map (tracking.relocalisation.rejoin_frames).
  KeyframeId rejoin_reference_;
  int rejoin_frames_left_ = 0;
  // Seeds a frame's RANSAC: the run's seed, the frame and which use.
  std::uint64_t FrameSeed(FrameId id, std::uint64_t use) const;
  Eigen::Vector3d up_sum_ = Eigen::Vector3d::Zero();  // world up measurements so far
  // The road's depth below the camera (mapping.below_road): the median of the
  // first frames' LiDAR estimates; 0 while unknown.
  std::vector<double> road_samples_;
  double road_below_camera_m_ = 0.0;
  void MeasureRoad(const std::vector<depth::ScanInput>& scans);
  int up_count_ = 0;
  bool initialised_ = false;
  // Last two tracked poses (cam_from_world) and their times, for the motion model.
  std::optional<std::pair<double, geometry::Rigid3d>> last_, prev_;
};

}  // namespace hdpv::pipeline
