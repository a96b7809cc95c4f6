#include "hdpv/pipeline/slam_system.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <algorithm>
#include <opencv2/imgproc.hpp>

#include "hdpv/core/logging.h"
#include "hdpv/core/progress.h"
#include "hdpv/depth/depth_accuracy.h"
#include "hdpv/depth/projection.h"
#include "hdpv/depth/road.h"
#include "hdpv/mapping/below_road.h"
#include "hdpv/mapping/local_ba.h"
#include "hdpv/mapping/point_creation.h"
#include "hdpv/pipeline/gap_bridge.h"
#include "hdpv/tracking/depth_association.h"

namespace hdpv::pipeline {
namespace {
using Vec6 = Eigen::Matrix<double, 6, 1>;

mapping::MapOptions MapOptionsFrom(const features::FeatureExtractorOptions& f) {
  mapping::MapOptions m;
  m.orb_scale_factor = f.scale_factor;
  m.orb_levels = f.n_levels;
  m.keypoint_sigma_px = f.keypoint_sigma_px;
  return m;
}
}  // namespace

StageTimes& StageTimes::operator+=(const StageTimes& o) {
  load += o.load;
  depth += o.depth;
  features += o.features;
  tracking += o.tracking;
  association += o.association;
  mapping += o.mapping;
  loop += o.loop;
  return *this;
}

SlamSystem::SlamSystem(const SlamOptions& options, const geometry::Rigid3d& cam_from_lidar)
    : options_(options),
      cam_from_lidar_(cam_from_lidar),
      densifier_(depth::MakeDensifier(options.depth.densifier)),
      extractor_(options.features),
      tracker_(options.tracking),
      map_(MapOptionsFrom(options.features)) {
  if (options.loop_closing.enabled) {
    loop_closer_ =
        std::make_unique<loop::LoopCloser>(options.loop_closing, static_cast<std::uint64_t>(options.seed));
  }
}

geometry::Rigid3d SlamSystem::PredictPose(double t, Vec6* velocity) const {
  velocity->setZero();
  if (!last_) return geometry::Rigid3d();
  if (!prev_ || last_->first <= prev_->first) return last_->second;
  // Constant velocity in the camera frame: xi per second from the last two poses.
  const geometry::Rigid3d last_from_prev = last_->second * prev_->second.Inverse();
  *velocity = last_from_prev.Log() / (last_->first - prev_->first);
  return geometry::Rigid3d::Exp(*velocity * (t - last_->first)) * last_->second;
}

SlamSystem::PreparedFrame SlamSystem::Prepare(io::Frame frame, double load_ms) const {
  PreparedFrame p;
  core::Stopwatch sw;
  p.features = extractor_.Extract(frame.image);
  p.features_ms = sw.ElapsedMs();
  p.frame = std::move(frame);
  p.load_ms = load_ms;
  return p;
}

mapping::Keyframe SlamSystem::MakeFrame(const io::Frame& frame, features::FrameFeatures f,
                                        const Vec6& velocity, StageTimes* times, FrameDepthImages* images) {
  core::Stopwatch sw;
  const geometry::EquirectCamera camera(frame.image.cols, frame.image.rows);
  std::vector<depth::ScanInput> scans;
  for (const io::LidarScan& scan : frame.scans) {
    depth::ScanInput in;
    in.cloud = scan.points;
    in.cam_from_lidar = cam_from_lidar_;
    if (options_.depth.motion_compensation) {
      // cam(t_image) <- cam(t_scan): the camera moves with the constant-velocity twist.
      const double dt = frame.timestamp_s - scan.timestamp_ns * 1e-9;
      in.cam_from_lidar = geometry::Rigid3d::Exp(velocity * dt) * cam_from_lidar_;
    }
    scans.push_back(in);
  }
  MeasureRoad(scans);
  depth::SparseDepth sparse = depth::ProjectScans(scans, camera, options_.depth.projection);
  if (options_.depth.drop_on_mask && extractor_.HasMaskImage()) {
    stats_.lidar_on_mask +=
        depth::DropMaskedSamples(extractor_.Mask(camera.width(), camera.height()), &sparse);
  }
  if (!moving_.empty() && moving_.size() == sparse.range.size()) {
    stats_.moving.lidar_returns +=
        static_cast<size_t>(cv::countNonZero((sparse.range > 0) & (moving_ != 0)));
  }
  depth::DenseDepth dense = densifier_->Densify(frame.image, sparse);
  if (options_.depth.ground_truth_depth) {
    if (frame.depth_gt.empty())
      throw InputError("frame " + frame.stem + ": depth.ground_truth_depth is on but it has no depth_gt");
    depth::OverwriteWithGroundTruth(frame.depth_gt, &dense);
  }
  times->depth = sw.ElapsedMs();
  images->sparse_range = sparse.range;
  images->dense = dense;

  sw.Reset();
  mapping::Keyframe kf;
  kf.frame = FrameId(static_cast<FrameId::value_type>(frame.index));
  kf.timestamp_s = frame.timestamp_s;
  kf.camera = camera;
  kf.octaves = features::Octaves(f.keypoints);
  kf.descriptors = f.descriptors;
  const size_t n = f.uv.size();
  kf.bearings.resize(n);
  kf.ranges.resize(n);
  size_t with_range = 0;
  for (size_t i = 0; i < n; ++i) {
    kf.bearings[i] = f.bearings[i].cast<float>();
    kf.ranges[i] = depth::SampleDepth(dense, f.uv[i]);
    with_range += kf.ranges[i] > 0;
  }
  kf.landmarks.assign(n, LandmarkId());
  stats_.sum_or_fraction += n == 0 ? 0.0 : static_cast<double>(with_range) / n;
  times->features += sw.ElapsedMs();
  return kf;
}

void SlamSystem::RecordFeatureDepth(const mapping::Keyframe& frame, const FrameDepthImages& images,
                                    const cv::Mat& image, bool tracked, FrameRecord* record) {
  const size_t n = frame.bearings.size();
  const std::vector<Eigen::Vector2d> uv = frame.Uvs();
  std::vector<bool> matched(n, false), triangulated(n, false);
  for (size_t i = 0; tracked && i < n; ++i) {
    if (!frame.landmarks[i].Valid()) continue;
    matched[i] = true;
    const mapping::Landmark* lm = map_.FindLandmark(frame.landmarks[i]);
    triangulated[i] = lm && lm->origin == mapping::LandmarkOrigin::kTriangulation;
  }
  const std::vector<FeatureDepth> kinds =
      ClassifyFeatureDepth(uv, frame.ranges, triangulated, images.sparse_range);
  record->features = static_cast<int>(n);
  record->depth = CountFeatureDepth(kinds);
  if (std::find(snapshot_frames_.begin(), snapshot_frames_.end(), record->id.value) ==
      snapshot_frames_.end()) {
    return;
  }
  FrameSnapshot snap =
      MakeFrameSnapshot(image, images, extractor_.Mask(image.cols, image.rows), uv, kinds, matched);
  snap.frame = static_cast<int>(record->id.value);
  snap.timestamp_s = record->timestamp_s;
  snapshots_.push_back(std::move(snap));
}

void SlamSystem::MeasureUp(const cv::Mat& image, mapping::Keyframe* kf) {
  const UpPriorOptions& o = options_.mapping.up_prior;
  if (!o.enabled) return;
  core::Stopwatch sw;
  cv::Mat grey;
  if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = image;
  }
  // The features' mask: the vehicle body moves with the camera, so its edges
  // say nothing of the world's up.
  const cv::Mat mask = extractor_.Mask(grey.cols, grey.rows);
  // Predicted up: the world's up in this camera (its z before any measurement).
  const Eigen::Vector3d predicted = map_.UpInWorld()
                                        ? Eigen::Vector3d(kf->cam_from_world.rotation * *map_.UpInWorld())
                                        : Eigen::Vector3d::UnitZ();
  // Before the first measurement the prediction is only the camera's z: a
  // camera mounted tilted, or a start on a slope, needs a wider gate.
  features::VerticalOptions vo = o.vertical;
  if (!map_.UpInWorld()) {
    vo.gate_deg = std::max(vo.gate_deg, o.first_gate_deg);
    vo.max_correction_deg = std::max(vo.max_correction_deg, o.first_gate_deg);
  }
  const features::VerticalEstimate e = features::EstimateVertical(grey, mask, kf->camera, predicted, vo);
  stats_.mapping_ms.up += sw.ElapsedMs();
  if (!e.ok) {
    ++stats_.up_refused;
    return;
  }
  ++stats_.up_measured;
  kf->up_in_cam = e.up_in_cam;
  kf->up_sigma_rad = o.sigma_deg * M_PI / 180.0;
  if (up_count_ < o.world_up_keyframes) {
    up_sum_ += kf->WorldFromCam().rotation * e.up_in_cam;
    ++up_count_;
    map_.SetUpInWorld(up_sum_);
  }
}

void SlamSystem::MeasureRoad(const std::vector<depth::ScanInput>& scans) {
  const mapping::BelowRoadOptions& o = options_.mapping.below_road;
  if (!o.enabled || road_below_camera_m_ > 0) return;
  if (o.camera_height_m > 0) {
    road_below_camera_m_ = o.camera_height_m;
    return;
  }
  const std::optional<double> d = depth::RoadBelowCamera(scans, options_.depth.road);
  if (!d) return;
  road_samples_.push_back(*d);
  if (static_cast<int>(road_samples_.size()) < o.road_frames) return;
  std::vector<double> sorted = road_samples_;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  road_below_camera_m_ = sorted[sorted.size() / 2];
  HDPV_LOG_INFO("road {:.2f} m below the camera (median of {} frames' LiDAR)", road_below_camera_m_,
                road_samples_.size());
}

bool SlamSystem::Initialise(mapping::Keyframe frame, const cv::Mat& image, FrameRecord* record) {
  const size_t with_range =
      std::count_if(frame.ranges.begin(), frame.ranges.end(), [](float r) { return r > 0; });
  auto refuse = [&](size_t n, const char* what) {
    HDPV_LOG_WARN("frame {}: no map started: {} {}, mapping.min_initial_landmarks is {}", record->id.value, n,
                  what, options_.mapping.min_initial_landmarks);
    return false;
  };
  if (static_cast<int>(with_range) < options_.mapping.min_initial_landmarks)
    return refuse(with_range, "features with depth");
  const KeyframeId kf = map_.AddKeyframe(std::move(frame));
  const std::vector<LandmarkId> created =
      mapping::CreateLandmarksFromDepth(map_, kf, options_.mapping.points);
  if (static_cast<int>(created.size()) < options_.mapping.min_initial_landmarks) {
    map_.EraseKeyframe(kf);
    return refuse(created.size(), "landmarks from depth");
  }
  MeasureUp(image, &map_.MutableKeyframe(kf));
  CountMovingLandmarks(kf, created);
  stats_.landmarks_from_depth += created.size();
  recent_landmarks_.insert(recent_landmarks_.end(), created.begin(), created.end());
  const KeyframeId left = reference_;  // the map this segment leaves (when there was one)
  reference_ = kf;
  segment_root_ = kf;
  frames_since_keyframe_ = 0;
  initialised_ = true;
  if (stats_.segments > 0) {
    if (loop_closer_) {
      loop_closer_->StartSegment(kf);
      // Placed by LiDAR odometry across the gap, the segment is joined to the
      // map it leaves by that measurement (tenths of a metre over a turn),
      // not by the motion model's guess: a later loop across the break is an
      // ordinary one, spread over the edge between the two.
      if (frame_bridged_) loop_closer_->MarkSegmentJoined(kf);
    }
    // The map to try again: the one this segment leaves, or, when a young
    // segment is lost before it rejoined, the one that segment left.
    if (rejoin_frames_left_ == 0 || !map_.FindKeyframe(rejoin_reference_)) rejoin_reference_ = left;
    rejoin_frames_left_ = options_.tracking.relocalisation.rejoin_frames;
  }
  ++stats_.segments;
  record->state = FrameState::kInitialised;
  record->keyframe = true;
  record->reference = kf;
  record->cam_from_reference = geometry::Rigid3d();
  HDPV_LOG_INFO("map segment {} started at frame {} with {} depth landmarks", stats_.segments,
                record->id.value, created.size());
  return true;
}

void SlamSystem::InsertKeyframe(mapping::Keyframe frame, FrameRecord* record) {
  core::Stopwatch sw;
  const KeyframeId kf = map_.AddKeyframe(std::move(frame));
  for (const LandmarkId id : map_.keyframe(kf).landmarks) {
    if (!id.Valid()) continue;
    map_.UpdateDescriptor(id);
    map_.UpdateNormalAndDistance(id);
  }
  stats_.landmarks_culled +=
      map_.CullRecentLandmarks(&recent_landmarks_, kf, options_.mapping.landmark_culling);
  stats_.mapping_ms.update += sw.ElapsedMs();
  sw.Reset();
  const auto from_depth = mapping::CreateLandmarksFromDepth(map_, kf, options_.mapping.points);
  stats_.mapping_ms.depth_points += sw.ElapsedMs();
  sw.Reset();
  const auto triangulated = mapping::CreateLandmarksByTriangulation(map_, kf, options_.mapping.points);
  stats_.mapping_ms.triangulation += sw.ElapsedMs();
  sw.Reset();
  CountMovingLandmarks(kf, from_depth);
  CountMovingLandmarks(kf, triangulated);
  stats_.landmarks_from_depth += from_depth.size();
  stats_.landmarks_triangulated += triangulated.size();
  recent_landmarks_.insert(recent_landmarks_.end(), from_depth.begin(), from_depth.end());
  recent_landmarks_.insert(recent_landmarks_.end(), triangulated.begin(), triangulated.end());
  const mapping::LocalBAStats ba = mapping::RunLocalBundleAdjustment(map_, kf, options_.mapping.local_ba);
  ++stats_.ba_runs;
  stats_.ba_window_keyframes += static_cast<size_t>(ba.window_keyframes);
  stats_.ba_window_ranged += static_cast<size_t>(ba.window_ranged_features);
  stats_.mapping_ms.local_ba += sw.ElapsedMs();
  sw.Reset();
  if (options_.mapping.below_road.enabled && road_below_camera_m_ > 0) {
    stats_.landmarks_below_road += static_cast<size_t>(
        mapping::ResolveLandmarksBelowRoad(map_, kf, road_below_camera_m_, options_.mapping.below_road));
  }
  if (options_.mapping.cull_keyframes) {
    for (const mapping::Map::CulledKeyframe& culled : map_.CullKeyframes(kf, options_.mapping.keyframe_culling)) {
      if (loop_closer_) loop_closer_->EraseKeyframe(culled.id);
      RehangFrames(culled, &records_);
      ++stats_.keyframes_culled;
    }
  }
  stats_.mapping_ms.culling += sw.ElapsedMs();
  reference_ = kf;
  frames_since_keyframe_ = 0;
  record->keyframe = true;
  record->reference = kf;
  record->cam_from_reference = geometry::Rigid3d();
  record->cam_from_world = map_.keyframe(kf).cam_from_world;
}

void SlamSystem::CloseLoops(KeyframeId kf, FrameRecord* record, StageTimes* times) {
  if (!loop_closer_) return;
  const geometry::Rigid3d before = map_.keyframe(kf).cam_from_world;
  const loop::LoopResult r = loop_closer_->Process(&map_, kf);
  times->loop = r.time_s * 1000.0;
  stats_.loops_detected = loop_closer_->loops_detected();
  stats_.loops_closed = loop_closer_->loops_closed();
  stats_.loop_s = loop_closer_->total_time_s();
  stats_.segments_merged = static_cast<size_t>(loop_closer_->segments_merged());
  if (r.detected) {
    LoopRecord rec;
    rec.query_frame = static_cast<int>(map_.keyframe(kf).frame.value);
    if (const mapping::Keyframe* c = map_.FindKeyframe(r.candidate)) {
      rec.candidate_frame = static_cast<int>(c->frame.value);
    }
    rec.result = r;
    loop_records_.push_back(rec);
    HDPV_LOG_INFO(
        "frame {}: loop {} keyframe {} -> {} (score {:.3f}, {} 3D inliers, {} pose inliers ({} above the "
        "road), "
        "scale {:.4f}, "
        "moved {:.2f} m, turned {:.2f} deg){}{}{}",
        record->id.value, r.closed ? "closed" : "rejected", r.query.value, r.candidate.value, r.bow_score,
        r.inliers, r.pose_inliers, r.structure_inliers, r.scale, r.correction_m, r.correction_deg,
        r.merged ? ", merging map segments" : "", r.reason.empty() ? "" : ": ", r.reason);
  }
  if (!r.closed) return;
  // The keyframe moved: move the motion model with it, so the next
  // prediction starts from the corrected pose. last_ still holds the frame
  // before this one (ProcessFrame shifts it into prev_ afterwards): it is
  // re-based into the corrected world, or the velocity would carry the
  // whole correction as one frame's motion.
  const geometry::Rigid3d after = map_.keyframe(kf).cam_from_world;
  const geometry::Rigid3d world_old_from_new = before.Inverse() * after;
  record->cam_from_world = after;
  if (last_) last_->second = last_->second * world_old_from_new;
}

std::optional<tracking::TrackResult> SlamSystem::Relocalise(FrameId id, mapping::Keyframe* frame) {
  const tracking::RelocalisationOptions& o = options_.tracking.relocalisation;
  std::vector<KeyframeId> candidates;
  auto add = [&](KeyframeId kf) {
    if (kf.Valid() && std::find(candidates.begin(), candidates.end(), kf) == candidates.end())
      candidates.push_back(kf);
  };
  add(reference_);
  if (map_.FindKeyframe(reference_)) {
    for (const KeyframeId kf : map_.GetLocalWindow(reference_, o.covisible_candidates + 1).keyframes) add(kf);
  }
  if (loop_closer_) {
    for (const KeyframeId kf : loop_closer_->PlaceCandidates(frame->descriptors, o.place_candidates)) add(kf);
  }
  ++stats_.relocalisation_attempts;
  const Eigen::Vector3d guess_centre = frame->CentreInWorld();
  const tracking::RelocalisationResult r =
      tracking::Relocalise(&map_, candidates, tracker_, o, FrameSeed(id, 0), frames_since_keyframe_, frame);
  if (!r.ok) {
    HDPV_LOG_INFO("frame {}: relocalisation failed: {} candidate keyframes, last {} matches ({} RANSAC inliers)",
                  id.value, r.candidates_tried, r.matches, r.ransac_inliers);
    return std::nullopt;
  }
  ++stats_.frames_relocalised;
  const mapping::Keyframe& kf = map_.keyframe(r.keyframe);
  HDPV_LOG_INFO("frame {}: relocalised against keyframe {} (frame {}): {} matches, {} RANSAC inliers, {} tracked "
                "inliers, {:.2f} m from the motion model's guess",
                id.value, r.keyframe.value, kf.frame.value, r.matches, r.ransac_inliers, r.track.inliers,
                (frame->CentreInWorld() - guess_centre).norm());
  reference_ = r.keyframe;
  return r.track;
}

bool SlamSystem::Rejoin(const geometry::Rigid3d& predicted, FrameId id, mapping::Keyframe* frame,
                        tracking::TrackResult* tr) {
  const tracking::RelocalisationOptions& o = options_.tracking.relocalisation;
  if (!map_.FindKeyframe(rejoin_reference_) || !map_.FindKeyframe(segment_root_)) {
    rejoin_frames_left_ = 0;
    return false;
  }
  mapping::Keyframe probe = *frame;
  std::fill(probe.landmarks.begin(), probe.landmarks.end(), LandmarkId());
  probe.cam_from_world = predicted;
  tracking::TrackResult old = tracker_.Track(&map_, rejoin_reference_, frames_since_keyframe_, &probe);
  HDPV_LOG_DEBUG("frame {}: in the map left at keyframe {}: {} matches, {} inliers", id.value, rejoin_reference_.value,
                 old.matches, old.inliers);
  KeyframeId old_reference = rejoin_reference_;
  if (!old.ok || old.inliers < o.min_inliers) {
    if (!o.enabled) return false;
    std::vector<KeyframeId> candidates;
    for (const KeyframeId kf : map_.GetLocalWindow(rejoin_reference_, o.covisible_candidates + 1).keyframes) {
      if (kf < segment_root_) candidates.push_back(kf);
    }
    probe.cam_from_world = predicted;
    const tracking::RelocalisationResult r =
        tracking::Relocalise(&map_, candidates, tracker_, o, FrameSeed(id, 1ull << 31), frames_since_keyframe_,
                             &probe);
    if (!r.ok) return false;
    old = r.track;
    old_reference = r.keyframe;
  }
  if (tr->ok) {
    // The frame's pose in the young segment and in the old map differ by a
    // change of world frame: cam_from_old_world = cam_from_young_world * V.
    const geometry::Rigid3d young_from_old = frame->cam_from_world.Inverse() * probe.cam_from_world;
    const geometry::Rigid3d old_from_young = young_from_old.Inverse();
    const double young_t = map_.keyframe(segment_root_).timestamp_s;
    for (auto it = map_.keyframes().lower_bound(segment_root_); it != map_.keyframes().end(); ++it) {
      mapping::Keyframe& kf = map_.MutableKeyframe(it->first);
      kf.cam_from_world = kf.cam_from_world * young_from_old;
    }
    std::vector<LandmarkId> young_landmarks;
    for (const auto& [lid, lm] : map_.landmarks()) {
      if (lm.created_by.Valid() && !(lm.created_by < segment_root_)) young_landmarks.push_back(lid);
    }
    for (const LandmarkId lid : young_landmarks) {
      mapping::Landmark& lm = map_.MutableLandmark(lid);
      lm.p_in_world = old_from_young * lm.p_in_world;
    }
    for (auto* stamped : {&last_, &prev_}) {
      if (*stamped && (*stamped)->first >= young_t) (*stamped)->second = (*stamped)->second * young_from_old;
    }
    HDPV_LOG_INFO("frame {}: tracked again in the map left at keyframe {} ({} inliers); the segment started at "
                  "frame {} moved onto it by {:.2f} m, {:.1f} deg",
                  id.value, old_reference.value, old.inliers, map_.keyframe(segment_root_).frame.value,
                  young_from_old.Inverse().translation.norm(),
                  geometry::RotationDistanceDeg(young_from_old, geometry::Rigid3d()));
    if (loop_closer_) loop_closer_->MarkSegmentJoined(segment_root_);
    ++stats_.segments_rejoined;
  } else {
    // Lost in the young segment too: nothing ties it to the old map. It is
    // left as it is (a loop may merge it later), and tracking goes on in the
    // old map, as if the new segment had not started.
    HDPV_LOG_INFO("frame {}: tracked again in the map left at keyframe {} ({} inliers); the segment started at "
                  "frame {} stays apart",
                  id.value, old_reference.value, old.inliers, map_.keyframe(segment_root_).frame.value);
  }
  rejoin_frames_left_ = 0;
  reference_ = old_reference;
  *frame = std::move(probe);
  *tr = old;
  return true;
}

std::uint64_t SlamSystem::FrameSeed(FrameId id, std::uint64_t use) const {
  return (static_cast<std::uint64_t>(options_.seed) << 32) ^ id.value ^ use;
}

std::optional<geometry::Rigid3d> SlamSystem::BridgeGap(const io::Frame& frame, const Vec6& velocity,
                                                      const geometry::Rigid3d& predicted) {
  const tracking::LidarBridgeOptions& o = options_.tracking.lidar_bridge;
  if (!o.enabled || !scan_reader_ || !last_) return std::nullopt;
  // The frames since the one last_ holds: read from none of them (skipped),
  // or lost without starting a segment.
  int missing = 0;
  for (auto it = records_.rbegin(); it != records_.rend(); ++it) {
    if (it->state != FrameState::kSkipped && (it->state != FrameState::kLost || it->keyframe)) break;
    ++missing;
  }
  if (missing < o.min_missing_frames) return std::nullopt;
  std::vector<io::LidarScan> scans;
  std::string why;
  try {
    scans = scan_reader_(last_->first, frame.timestamp_s, static_cast<size_t>(o.max_scans));
    if (scans.empty()) why = "no scan near one of the two frames, or more than max_scans between them";
  } catch (const InputError& e) {
    why = e.what();
  }
  GapBridge g;
  if (why.empty()) {
    g = pipeline::BridgeGap(scans, cam_from_lidar_, last_->first, last_->second, velocity, frame.timestamp_s, o,
                            &bridge_cache_);
    why = g.why;
  }
  if (!g.ok) {
    ++stats_.bridges_refused;
    HDPV_LOG_INFO("frame {}: {} frames without a pose before it; not bridged by LiDAR odometry ({}): the motion "
                  "model's guess stands",
                  frame.index, missing, why);
    return std::nullopt;
  }
  ++stats_.frames_bridged;
  const Eigen::Vector3d c_bridged = g.cam_from_world.Inverse().translation;
  const Eigen::Vector3d c_last = last_->second.Inverse().translation;
  const double turn_deg =
      Eigen::AngleAxisd(g.cam_from_world.rotation * last_->second.rotation.conjugate()).angle() * 180 / M_PI;
  HDPV_LOG_INFO("frame {}: {} frames without a pose before it, bridged by LiDAR odometry over {} scans: {:.2f} m "
                "and {:.1f} deg from the last posed frame, {:.2f} m from the motion model's guess (worst step: "
                "{:.0f} % inliers, {:.3f} m RMS)",
                frame.index, missing, g.steps + 1, (c_bridged - c_last).norm(), turn_deg,
                (c_bridged - predicted.Inverse().translation).norm(), 100 * g.worst_inlier_share, g.worst_rmse_m);
  return g.cam_from_world;
}

void SlamSystem::SkipFrame(size_t index, double timestamp_s) {
  FrameRecord r;
  r.id = FrameId(static_cast<FrameId::value_type>(index));
  r.timestamp_s = timestamp_s;
  r.state = FrameState::kSkipped;
  records_.push_back(r);
  ++stats_.frames_skipped;
}

bool SlamSystem::OnMoving(const mapping::Keyframe& f, int i) const {
  const Eigen::Vector2d uv = f.Uv(i);
  return moving_.at<std::uint8_t>(f.camera.Row(uv.y()), f.camera.Col(uv.x())) != 0;
}

void SlamSystem::CountMovingFeatures(const mapping::Keyframe& tracked) {
  if (moving_.empty()) return;
  MovingObjectStats& m = stats_.moving;
  ++m.frames;
  for (int i = 0; i < tracked.NumFeatures(); ++i) {
    const bool inlier = tracked.landmarks[static_cast<size_t>(i)].Valid();
    m.all_inliers += inlier;
    if (!OnMoving(tracked, i)) continue;
    ++m.features;
    m.ranges += tracked.ranges[static_cast<size_t>(i)] > 0;
    m.inliers += inlier;
  }
}

void SlamSystem::CountMovingLandmarks(KeyframeId kf, const std::vector<LandmarkId>& created) {
  if (moving_.empty()) return;
  const mapping::Keyframe& k = map_.keyframe(kf);
  for (const LandmarkId id : created) {
    for (const mapping::Observation& o : map_.landmark(id).observations) {
      if (o.keyframe != kf || !OnMoving(k, o.feature)) continue;
      ++stats_.moving.landmarks_created;
      moving_landmarks_.push_back(id);
      break;
    }
  }
}

size_t SlamSystem::MovingLandmarksInMap() const {
  return static_cast<size_t>(std::count_if(moving_landmarks_.begin(), moving_landmarks_.end(),
                                           [&](LandmarkId id) { return map_.FindLandmark(id) != nullptr; }));
}

void SlamSystem::ReleaseTrackingState() {
  loop_closer_.reset();
  std::vector<KeyframeId> ids;
  ids.reserve(map_.NumKeyframes());
  for (const auto& [id, kf] : map_.keyframes()) ids.push_back(id);
  for (const KeyframeId id : ids) map_.MutableKeyframe(id).descriptors.release();
  released_ = true;
#if defined(__GLIBC__)
  // Most of what was just freed was allocated on the feature thread, in its
  // own malloc arena, which the main thread's later allocations (the LiDAR
  // maps) do not draw from: without handing the free pages back, the maps
  // add to the run's peak instead of reusing them (seqC 8.8 km: +73 MB).
  malloc_trim(0);
#endif
}

void SlamSystem::ProcessFrame(PreparedFrame prepared) {
  HDPV_CHECK(!released_, "SlamSystem::ProcessFrame after ReleaseTrackingState");
  const io::Frame& frame = prepared.frame;
  StageTimes times;
  times.load = prepared.load_ms;
  times.features = prepared.features_ms;
  ++stats_.frames;
  moving_ = frame.moving_gt;
  FrameRecord record;
  record.id = FrameId(static_cast<FrameId::value_type>(frame.index));
  record.timestamp_s = frame.timestamp_s;

  Vec6 velocity;
  geometry::Rigid3d predicted = PredictPose(frame.timestamp_s, &velocity);
  FrameDepthImages images;
  mapping::Keyframe current = MakeFrame(frame, std::move(prepared.features), velocity, &times, &images);
  core::Stopwatch bridge_sw;
  frame_bridged_ = false;
  if (current.NumFeatures() >= options_.tracking.min_inliers) {
    // A frame with too few features (a black panorama) is not tracked: its guess is not needed.
    if (const std::optional<geometry::Rigid3d> bridged = BridgeGap(frame, velocity, predicted)) {
      predicted = *bridged;
      frame_bridged_ = true;
    }
  }
  times.tracking += bridge_sw.ElapsedMs();
  current.cam_from_world = predicted;
  record.cam_from_world = predicted;

  core::Stopwatch sw;
  if (!initialised_) {
    RecordFeatureDepth(current, images, frame.image, false, &record);
    sw.Reset();
    if (!Initialise(std::move(current), frame.image, &record)) {
      record.state = FrameState::kLost;
      ++stats_.frames_lost;
    }
    times.mapping = sw.ElapsedMs();
  } else {
    // Panoramas are triggered by distance (YUTO: every ~0.8 m), so after a
    // stop the constant velocity in time overshoots by the stop's length;
    // the last frame-to-frame motion repeated is the fallback guess.
    std::vector<geometry::Rigid3d> extra;
    if (last_ && prev_) extra.push_back((last_->second * prev_->second.Inverse()) * last_->second);
    tracking::TrackResult tr = tracker_.Track(&map_, reference_, frames_since_keyframe_, &current, extra);
    if (tr.extra_guess > 0) {
      HDPV_LOG_INFO("frame {}: tracked from the per-frame motion guess ({} inliers{})", frame.index,
                    tr.inliers, tr.competing_guess_won ? ", more than the constant-velocity guess" : "");
    }
    const tracking::RelocalisationOptions& reloc = options_.tracking.relocalisation;
    if (!tr.ok && reloc.enabled) {
      if (const std::optional<tracking::TrackResult> relocalised = Relocalise(record.id, &current)) tr = *relocalised;
    }
    if (!tr.ok && reloc.enabled && reloc.bootstrap_min_inliers > 0 && reference_ == segment_root_ &&
        map_.keyframes().rbegin()->first == segment_root_) {
      // The segment has only its first keyframe: too few landmarks, perhaps,
      // for tracking's min_inliers (one-sided LiDAR).
      tracking::TrackResult b =
          tracking::Bootstrap(map_, segment_root_, reloc, FrameSeed(record.id, 1ull << 30), &current);
      const char* how = "P3P RANSAC on its landmarks";
      if (!b.ok) {
        // Too few of its landmarks found again: all the features' matches.
        b = tracking::TwoViewBootstrap(map_, segment_root_, reloc, FrameSeed(record.id, 3ull << 30), &current);
        how = "the essential matrix of all feature matches";
      }
      if (b.ok) {
        HDPV_LOG_INFO("frame {}: posed against the segment's only keyframe by {} ({} of {} matches); made a "
                      "keyframe",
                      frame.index, how, b.inliers, b.matches);
        ++stats_.frames_bootstrapped;
        tr = b;
      }
    }
    if (rejoin_frames_left_ > 0) {
      --rejoin_frames_left_;
      Rejoin(predicted, record.id, &current, &tr);
    }
    times.tracking += sw.ElapsedMs();
    RecordFeatureDepth(current, images, frame.image, tr.ok, &record);
    record.inliers = tr.inliers;
    if (tr.ok) stats_.tracking_rejected += static_cast<size_t>(std::max(0, tr.matches - tr.inliers));
    HDPV_LOG_DEBUG("frame {}: {} matches, {} inliers{}", frame.index, tr.matches, tr.inliers,
                   tr.need_keyframe ? ", keyframe" : "");
    if (tr.recovery_yaw_deg != 0) {
      HDPV_LOG_INFO("frame {}: tracked from a guess yawed by {:.0f} deg ({} inliers)", frame.index,
                    tr.recovery_yaw_deg, tr.inliers);
    }
    if (!tr.ok) {
      ++stats_.frames_lost;
      ++lost_in_a_row_;
      record.state = FrameState::kLost;
      if (reloc.enabled && lost_in_a_row_ <= reloc.max_lost_frames) {
        // Keep the map: the next frames try to track and relocalise in it
        // (a transient, such as dropped or unusable panoramas, costs these
        // frames and not the map's continuity).
        HDPV_LOG_WARN("frame {}: tracking lost ({} matches, {} inliers), not relocalised; {} of {} lost frames "
                      "before a new map segment",
                      frame.index, tr.matches, tr.inliers, lost_in_a_row_, reloc.max_lost_frames);
      } else {
        // Start a new map segment here, continuing from the predicted pose
        // so the trajectory stays in one frame (with the drift of the
        // prediction). The frame itself is reported lost; Initialise marks
        // it as the new segment's keyframe.
        HDPV_LOG_WARN("frame {}: tracking lost ({} matches, {} inliers); starting a new map segment",
                      frame.index, tr.matches, tr.inliers);
        sw.Reset();
        if (!Initialise(std::move(current), frame.image, &record)) initialised_ = false;
        record.state = FrameState::kLost;
        lost_in_a_row_ = 0;
        times.mapping = sw.ElapsedMs();
      }
    } else {
      lost_in_a_row_ = 0;
      record.cam_from_world = current.cam_from_world;
      CountMovingFeatures(current);
      sw.Reset();
      std::vector<tracking::AssociationFeature> assoc(current.NumFeatures());
      for (int i = 0; i < current.NumFeatures(); ++i) {
        assoc[i].landmark = current.landmarks[i];
        assoc[i].bearing = current.Bearing(i);
        assoc[i].range_m = current.Range(i);
      }
      const tracking::DepthAssociationStats association = tracking::AssociateDepth(
          options_.depth_association, record.id, current.cam_from_world.Inverse(), assoc, &map_);
      stats_.association += association;
      record.association_a = static_cast<int>(association.updated_policy_a);
      record.association_b = static_cast<int>(association.updated_policy_b);
      record.association_refused = static_cast<int>(association.beyond_theta);
      times.association = sw.ElapsedMs();
      ++frames_since_keyframe_;
      record.reference = reference_;
      record.cam_from_reference = current.cam_from_world * map_.keyframe(reference_).cam_from_world.Inverse();
      if (tr.need_keyframe) {
        sw.Reset();
        const KeyframeId kf_before = reference_;
        MeasureUp(frame.image, &current);
        InsertKeyframe(std::move(current), &record);
        times.mapping = sw.ElapsedMs();
        if (reference_ != kf_before) CloseLoops(reference_, &record, &times);
      }
    }
  }
  if (record.state != FrameState::kLost || record.keyframe) {
    prev_ = last_;
    last_ = std::make_pair(frame.timestamp_s, record.cam_from_world);
  }
  stats_.total_ms += times;
  record.times = times;
  records_.push_back(record);
}

void RehangFrames(const mapping::Map::CulledKeyframe& culled, std::vector<FrameRecord>* records) {
  for (auto it = records->rbegin(); it != records->rend(); ++it) {
    if (it->reference != culled.id) continue;
    it->cam_from_reference = it->cam_from_reference * culled.culled_from_parent;
    it->reference = culled.parent;
  }
}

std::vector<std::pair<double, geometry::Rigid3d>> SlamSystem::Trajectory() const {
  std::vector<std::pair<double, geometry::Rigid3d>> out;
  for (const FrameRecord& r : records_) {
    if (r.state == FrameState::kSkipped || r.state == FrameState::kLost) continue;
    geometry::Rigid3d cam_from_world = r.cam_from_world;
    if (r.reference.Valid()) {
      if (const mapping::Keyframe* kf = map_.FindKeyframe(r.reference)) {
        cam_from_world = r.cam_from_reference * kf->cam_from_world;
      }
    }
    out.emplace_back(r.timestamp_s, cam_from_world.Inverse());
  }
  return out;
}

}  // namespace hdpv::pipeline
