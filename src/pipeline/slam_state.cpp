// SlamSystem::SaveState / LoadState: everything ProcessFrame carries from one
// frame to the next, so that a run resumed from a checkpoint continues bit
// for bit as the uninterrupted one would (tests/e2e/checkpoint_test.sh).
#include "hdpv/mapping/state_io.h"
#include "hdpv/pipeline/slam_system.h"

namespace hdpv::pipeline {
namespace {

using core::BinaryReader;
using core::BinaryWriter;
using mapping::ReadId;
using mapping::WriteId;

constexpr std::uint32_t kSlamTag = 0x534c414d;  // "SLAM"

void WriteTimes(BinaryWriter* w, const StageTimes& t) {
  for (const double v : {t.load, t.depth, t.features, t.tracking, t.association, t.mapping, t.loop})
    w->Pod(v);
}
StageTimes ReadTimes(BinaryReader* r) {
  StageTimes t;
  for (double* v : {&t.load, &t.depth, &t.features, &t.tracking, &t.association, &t.mapping, &t.loop})
    *v = r->Pod<double>();
  return t;
}

void WriteCounts(BinaryWriter* w, const FeatureDepthCounts& c) {
  w->Pod(c.lidar);
  w->Pod(c.densified);
  w->Pod(c.triangulated);
}
FeatureDepthCounts ReadCounts(BinaryReader* r) {
  FeatureDepthCounts c;
  c.lidar = r->Pod<int>();
  c.densified = r->Pod<int>();
  c.triangulated = r->Pod<int>();
  return c;
}

void WriteRecord(BinaryWriter* w, const FrameRecord& f) {
  WriteId(w, f.id);
  w->Pod(f.timestamp_s);
  w->Pod(static_cast<std::uint8_t>(f.state));
  WriteId(w, f.reference);
  mapping::WriteRigid(w, f.cam_from_reference);
  mapping::WriteRigid(w, f.cam_from_world);
  w->Pod(f.inliers);
  w->Bool(f.keyframe);
  w->Pod(f.features);
  WriteCounts(w, f.depth);
  w->Pod(f.association_a);
  w->Pod(f.association_b);
  w->Pod(f.association_refused);
  WriteTimes(w, f.times);
}
FrameRecord ReadRecord(BinaryReader* r) {
  FrameRecord f;
  f.id = ReadId<FrameId>(r);
  f.timestamp_s = r->Pod<double>();
  f.state = r->Enum(FrameState::kSkipped, "frame record state");
  f.reference = ReadId<KeyframeId>(r);
  f.cam_from_reference = mapping::ReadRigid(r);
  f.cam_from_world = mapping::ReadRigid(r);
  f.inliers = r->Pod<int>();
  f.keyframe = r->Bool();
  f.features = r->Pod<int>();
  f.depth = ReadCounts(r);
  f.association_a = r->Pod<int>();
  f.association_b = r->Pod<int>();
  f.association_refused = r->Pod<int>();
  f.times = ReadTimes(r);
  return f;
}

void WriteLoopResult(BinaryWriter* w, const loop::LoopResult& l) {
  w->Bool(l.detected);
  w->Bool(l.closed);
  WriteId(w, l.query);
  WriteId(w, l.candidate);
  w->Pod(l.bow_score);
  for (const int v :
       {l.candidates, l.matches, l.inliers, l.pose_inliers, l.pose_matches, l.structure_inliers})
    w->Pod(v);
  mapping::WriteSim3(w, l.candidate_from_query);
  w->Pod(l.scale);
  w->Pod(l.rms_m);
  w->Pod(l.fused);
  w->Pod(l.graph_vertices);
  w->Pod(l.graph_fixed);
  w->Pod(l.graph_edges);
  w->Pod(l.graph_iterations);
  w->Bool(l.graph_usable);
  for (const double v : {l.graph_final_cost, l.correction_m, l.correction_deg, l.time_s, l.pose_graph_s, l.ba_s})
    w->Pod(v);
  w->Bool(l.merged);
  w->String(l.reason);
}
loop::LoopResult ReadLoopResult(BinaryReader* r) {
  loop::LoopResult l;
  l.detected = r->Bool();
  l.closed = r->Bool();
  l.query = ReadId<KeyframeId>(r);
  l.candidate = ReadId<KeyframeId>(r);
  l.bow_score = r->Pod<double>();
  for (int* v :
       {&l.candidates, &l.matches, &l.inliers, &l.pose_inliers, &l.pose_matches, &l.structure_inliers})
    *v = r->Pod<int>();
  l.candidate_from_query = mapping::ReadSim3(r);
  l.scale = r->Pod<double>();
  l.rms_m = r->Pod<double>();
  l.fused = r->Pod<int>();
  l.graph_vertices = r->Pod<int>();
  l.graph_fixed = r->Pod<int>();
  l.graph_edges = r->Pod<int>();
  l.graph_iterations = r->Pod<int>();
  l.graph_usable = r->Bool();
  for (double* v : {&l.graph_final_cost, &l.correction_m, &l.correction_deg, &l.time_s, &l.pose_graph_s, &l.ba_s})
    *v = r->Pod<double>();
  l.merged = r->Bool();
  l.reason = r->String();
  return l;
}

void WriteSnapshot(BinaryWriter* w, const FrameSnapshot& s) {
  w->Pod(s.frame);
  w->Pod(s.timestamp_s);
  w->Pod(s.features);
  w->Pod(s.tracked);
  WriteCounts(w, s.counts);
  w->Pod(s.lidar_returns);
  w->Pod(s.or_fraction);
  for (const std::string* p : {&s.panorama, &s.sparse, &s.dense, &s.or_region, &s.mask}) w->String(*p);
}
FrameSnapshot ReadSnapshot(BinaryReader* r) {
  FrameSnapshot s;
  s.frame = r->Pod<int>();
  s.timestamp_s = r->Pod<double>();
  s.features = r->Pod<int>();
  s.tracked = r->Pod<int>();
  s.counts = ReadCounts(r);
  s.lidar_returns = r->Pod<int>();
  s.or_fraction = r->Pod<double>();
  for (std::string* p : {&s.panorama, &s.sparse, &s.dense, &s.or_region, &s.mask}) *p = r->String();
  return s;
}

// SlamStats is counters and times only, each listed here; the size check
// stops a field added to it without a line here.
static_assert(sizeof(SlamStats) == 6 * 8 + 6 * 8 + 7 * 8 + 7 * 8 + 5 * 8 + 2 * 4 + 2 * 8 + 5 * 8 + 7 * 8 + 7 * 8,
              "a field was added to SlamStats: add it to VisitStats");
template <class S, class F>
void VisitStats(S& s, F&& f) {
  MappingTimes& m = s.mapping_ms;
  for (double* v : {&m.update, &m.depth_points, &m.triangulation, &m.local_ba, &m.culling, &m.up}) f(*v);
  for (size_t* v : {&s.frames, &s.frames_lost, &s.frames_skipped, &s.segments, &s.landmarks_from_depth,
                    &s.landmarks_triangulated})
    f(*v);
  tracking::DepthAssociationStats& a = s.association;
  for (size_t* v : {&a.no_point, &a.outside_or, &a.beyond_theta, &a.updated_policy_a, &a.updated_policy_b,
                    &a.kept, &a.missing_landmark})
    f(*v);
  StageTimes& t = s.total_ms;
  for (double* v : {&t.load, &t.depth, &t.features, &t.tracking, &t.association, &t.mapping, &t.loop}) f(*v);
  for (size_t* v : {&s.ba_runs, &s.ba_window_keyframes, &s.ba_window_ranged, &s.up_measured, &s.up_refused}) f(*v);
  for (int* v : {&s.loops_detected, &s.loops_closed}) f(*v);
  for (double* v : {&s.loop_s, &s.sum_or_fraction}) f(*v);
  for (size_t* v : {&s.tracking_rejected, &s.landmarks_culled, &s.landmarks_below_road, &s.lidar_on_mask, &s.keyframes_culled,
                    &s.relocalisation_attempts, &s.frames_relocalised, &s.frames_bootstrapped, &s.segments_merged,
                    &s.segments_rejoined, &s.frames_bridged, &s.bridges_refused})
    f(*v);
  MovingObjectStats& mv = s.moving;
  for (size_t* v : {&mv.frames, &mv.features, &mv.ranges, &mv.inliers, &mv.all_inliers, &mv.lidar_returns,
                    &mv.landmarks_created})
    f(*v);
}

void WriteStamped(BinaryWriter* w, const std::optional<std::pair<double, geometry::Rigid3d>>& p) {
  w->Bool(p.has_value());
  if (!p) return;
  w->Pod(p->first);
  mapping::WriteRigid(w, p->second);
}
std::optional<std::pair<double, geometry::Rigid3d>> ReadStamped(BinaryReader* r) {
  if (!r->Bool()) return std::nullopt;
  const double t = r->Pod<double>();
  return std::make_pair(t, mapping::ReadRigid(r));
}

}  // namespace

void SlamSystem::SaveState(BinaryWriter* w) const {
  w->Pod(kSlamTag);
  map_.Save(w);
  w->Bool(loop_closer_ != nullptr);
  if (loop_closer_) loop_closer_->SaveState(w);
  mapping::WriteIds(w, recent_landmarks_);
  mapping::WriteIds(w, moving_landmarks_);
  w->Size(records_.size());
  for (const FrameRecord& f : records_) WriteRecord(w, f);
  w->Size(loop_records_.size());
  for (const LoopRecord& l : loop_records_) {
    w->Pod(l.query_frame);
    w->Pod(l.candidate_frame);
    WriteLoopResult(w, l.result);
  }
  w->Size(snapshots_.size());
  for (const FrameSnapshot& s : snapshots_) WriteSnapshot(w, s);
  SlamStats stats = stats_;
  VisitStats(stats, [&](auto& v) { w->Pod(v); });
  WriteId(w, reference_);
  w->Pod(frames_since_keyframe_);
  w->Pod(lost_in_a_row_);
  WriteId(w, segment_root_);
  WriteId(w, rejoin_reference_);
  w->Pod(rejoin_frames_left_);
  w->Matrix(up_sum_);
  w->Pod(up_count_);
  w->Size(road_samples_.size());
  for (double d : road_samples_) w->Pod(d);
  w->Pod(road_below_camera_m_);
  w->Bool(initialised_);
  WriteStamped(w, last_);
  WriteStamped(w, prev_);
}

void SlamSystem::LoadState(BinaryReader* r) {
  if (r->Pod<std::uint32_t>() != kSlamTag) r->Fail("corrupt: no SLAM record here");
  map_ = mapping::Map::Load(r, map_.options());
  const bool has_loop = r->Bool();
  if (has_loop != (loop_closer_ != nullptr))
    r->Fail(std::string("written with loop closing ") + (has_loop ? "on" : "off") + ", configured " +
            (loop_closer_ ? "on" : "off"));
  if (loop_closer_) loop_closer_->LoadState(r);
  recent_landmarks_ = mapping::ReadIds<LandmarkId>(r);
  moving_landmarks_ = mapping::ReadIds<LandmarkId>(r);
  records_.resize(r->Size(1));
  for (FrameRecord& f : records_) f = ReadRecord(r);
  loop_records_.resize(r->Size(1));
  for (LoopRecord& l : loop_records_) {
    l.query_frame = r->Pod<int>();
    l.candidate_frame = r->Pod<int>();
    l.result = ReadLoopResult(r);
  }
  snapshots_.resize(r->Size(1));
  for (FrameSnapshot& s : snapshots_) s = ReadSnapshot(r);
  VisitStats(stats_, [&](auto& v) { v = r->Pod<std::decay_t<decltype(v)>>(); });
  reference_ = ReadId<KeyframeId>(r);
  frames_since_keyframe_ = r->Pod<int>();
  lost_in_a_row_ = r->Pod<int>();
  segment_root_ = ReadId<KeyframeId>(r);
  rejoin_reference_ = ReadId<KeyframeId>(r);
  rejoin_frames_left_ = r->Pod<int>();
  up_sum_ = r->Matrix<Eigen::Vector3d>();
  up_count_ = r->Pod<int>();
  road_samples_.resize(r->Size(sizeof(double)));
  for (double& d : road_samples_) d = r->Pod<double>();
  road_below_camera_m_ = r->Pod<double>();
  initialised_ = r->Bool();
  last_ = ReadStamped(r);
  prev_ = ReadStamped(r);
}

}  // namespace hdpv::pipeline
