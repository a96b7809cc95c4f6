// Map::Save / Map::Load and the binary forms of the types it holds.
#include "hdpv/mapping/map.h"
#include "hdpv/mapping/state_io.h"

namespace hdpv::mapping {
namespace {

constexpr std::uint32_t kMapTag = 0x4d415031;  // "MAP1"

void WriteVec3fs(core::BinaryWriter* w, const std::vector<Eigen::Vector3f>& v) {
  w->Size(v.size());
  for (const Eigen::Vector3f& x : v) w->Matrix(x);
}
std::vector<Eigen::Vector3f> ReadVec3fs(core::BinaryReader* r) {
  std::vector<Eigen::Vector3f> v(r->Size(3 * sizeof(float)));
  for (Eigen::Vector3f& x : v) x = r->Matrix<Eigen::Vector3f>();
  return v;
}

void WriteKeyframe(core::BinaryWriter* w, const Keyframe& kf) {
  WriteId(w, kf.id);
  WriteId(w, kf.frame);
  w->Pod(kf.timestamp_s);
  WriteRigid(w, kf.cam_from_world);
  w->Pod(kf.camera.width());
  w->Pod(kf.camera.height());
  w->PodVector(kf.octaves);
  WriteMat(w, kf.descriptors);
  WriteVec3fs(w, kf.bearings);
  w->PodVector(kf.ranges);
  WriteIds(w, kf.landmarks);
  w->Matrix(kf.up_in_cam);
  w->Pod(kf.up_sigma_rad);
  WriteId(w, kf.parent);
  WriteIds(w, kf.loop_edges);
}

Keyframe ReadKeyframe(core::BinaryReader* r) {
  Keyframe kf;
  kf.id = ReadId<KeyframeId>(r);
  kf.frame = ReadId<FrameId>(r);
  kf.timestamp_s = r->Pod<double>();
  kf.cam_from_world = ReadRigid(r);
  const int width = r->Pod<int>(), height = r->Pod<int>();
  if (width <= 0 || height <= 0 || width > (1 << 16) || height > (1 << 16))
    r->Fail("corrupt keyframe: camera " + std::to_string(width) + "x" + std::to_string(height));
  kf.camera = geometry::EquirectCamera(width, height);
  kf.octaves = r->PodVector<std::int8_t>();
  kf.descriptors = ReadMat(r);
  kf.bearings = ReadVec3fs(r);
  kf.ranges = r->PodVector<float>();
  kf.landmarks = ReadIds<LandmarkId>(r);
  kf.up_in_cam = r->Matrix<Eigen::Vector3d>();
  kf.up_sigma_rad = r->Pod<double>();
  kf.parent = ReadId<KeyframeId>(r);
  kf.loop_edges = ReadIds<KeyframeId>(r);
  const size_t n = kf.bearings.size();
  if (kf.octaves.size() != n || kf.ranges.size() != n || kf.landmarks.size() != n ||
      static_cast<size_t>(kf.descriptors.rows) != n)
    r->Fail("corrupt keyframe " + std::to_string(kf.id.value) + ": per-feature arrays differ in length");
  return kf;
}

void WriteLandmark(core::BinaryWriter* w, const Landmark& lm) {
  WriteId(w, lm.id);
  w->Matrix(lm.p_in_world);
  w->Bool(lm.descriptor.valid);
  w->Bytes(lm.descriptor.bytes.data(), lm.descriptor.bytes.size());
  w->Size(lm.observations.size());
  for (const Observation& o : lm.observations) {
    WriteId(w, o.keyframe);
    w->Pod(o.feature);
  }
  w->Pod(static_cast<std::uint8_t>(lm.origin));
  WriteId(w, lm.created_by);
  w->Pod(lm.creation_range_m);
  w->Bool(lm.modified_by_depth);
  WriteId(w, lm.last_depth_frame);
  w->Pod(lm.last_depth_range_m);
  w->Pod(lm.visible);
  w->Pod(lm.found);
  w->Matrix(lm.normal);
  w->Pod(lm.min_distance_m);
  w->Pod(lm.max_distance_m);
}

Landmark ReadLandmark(core::BinaryReader* r) {
  Landmark lm;
  lm.id = ReadId<LandmarkId>(r);
  lm.p_in_world = r->Matrix<Eigen::Vector3d>();
  lm.descriptor.valid = r->Bool();
  r->Bytes(lm.descriptor.bytes.data(), lm.descriptor.bytes.size());
  lm.observations.resize(r->Size(sizeof(KeyframeId::value_type) + sizeof(int)));
  for (Observation& o : lm.observations) {
    o.keyframe = ReadId<KeyframeId>(r);
    o.feature = r->Pod<int>();
  }
  lm.origin = r->Enum(LandmarkOrigin::kTriangulation, "landmark origin");
  lm.created_by = ReadId<KeyframeId>(r);
  lm.creation_range_m = r->Pod<double>();
  lm.modified_by_depth = r->Bool();
  lm.last_depth_frame = ReadId<FrameId>(r);
  lm.last_depth_range_m = r->Pod<double>();
  lm.visible = r->Pod<int>();
  lm.found = r->Pod<int>();
  lm.normal = r->Matrix<Eigen::Vector3d>();
  lm.min_distance_m = r->Pod<double>();
  lm.max_distance_m = r->Pod<double>();
  return lm;
}

// `count`, then that many records, each with an id the map's counter has
// handed out and no other record has.
template <class Id, class T>
void ReadById(core::BinaryReader* r, T (*read_one)(core::BinaryReader*), const IdGenerator<Id>& ids,
              const std::string& what, std::map<Id, T>* out) {
  const size_t count = r->Size(1);
  for (size_t i = 0; i < count; ++i) {
    T item = read_one(r);
    const Id id = item.id;
    if (!id.Valid() || id.value >= ids.Peek() || !out->emplace(id, std::move(item)).second)
      r->Fail("corrupt: " + what + " id " + std::to_string(id.value));
  }
}

}  // namespace

void WriteRigid(core::BinaryWriter* w, const geometry::Rigid3d& t) {
  w->Quaternion(t.rotation);
  w->Matrix(t.translation);
}

geometry::Rigid3d ReadRigid(core::BinaryReader* r) {
  geometry::Rigid3d t;
  t.rotation = r->Quaternion();
  t.translation = r->Matrix<Eigen::Vector3d>();
  return t;
}

void WriteSim3(core::BinaryWriter* w, const geometry::Sim3d& s) {
  w->Pod(s.scale);
  w->Quaternion(s.rotation);
  w->Matrix(s.translation);
}

geometry::Sim3d ReadSim3(core::BinaryReader* r) {
  geometry::Sim3d s;
  s.scale = r->Pod<double>();
  s.rotation = r->Quaternion();
  s.translation = r->Matrix<Eigen::Vector3d>();
  return s;
}

void WriteMat(core::BinaryWriter* w, const cv::Mat& m) {
  const cv::Mat c = m.isContinuous() ? m : m.clone();
  w->Pod(static_cast<std::int32_t>(c.rows));
  w->Pod(static_cast<std::int32_t>(c.cols));
  w->Pod(static_cast<std::int32_t>(c.type()));
  if (!c.empty()) w->Bytes(c.data, c.total() * c.elemSize());
}

cv::Mat ReadMat(core::BinaryReader* r) {
  const std::int32_t rows = r->Pod<std::int32_t>(), cols = r->Pod<std::int32_t>(),
                     type = r->Pod<std::int32_t>();
  if (rows == 0 || cols == 0) return cv::Mat();
  if (rows < 0 || cols < 0 || type < 0 || type > CV_MAKETYPE(CV_DEPTH_MAX - 1, CV_CN_MAX))
    r->Fail("corrupt matrix header " + std::to_string(rows) + "x" + std::to_string(cols));
  const size_t elem = CV_ELEM_SIZE(type);
  if (static_cast<std::uint64_t>(rows) * cols > r->remaining() / std::max<size_t>(elem, 1))
    r->Fail("corrupt matrix: " + std::to_string(rows) + "x" + std::to_string(cols) + " does not fit");
  cv::Mat m(rows, cols, type);
  r->Bytes(m.data, m.total() * m.elemSize());
  return m;
}

void Map::Save(core::BinaryWriter* w) const {
  w->Pod(kMapTag);
  w->Bool(up_in_world_.has_value());
  if (up_in_world_) w->Matrix(*up_in_world_);
  w->Pod(keyframe_ids_.Peek());
  w->Pod(landmark_ids_.Peek());
  w->Size(keyframes_.size());
  for (const auto& [id, kf] : keyframes_) WriteKeyframe(w, kf);
  w->Size(landmarks_.size());
  for (const auto& [id, lm] : landmarks_) WriteLandmark(w, lm);
}

Map Map::Load(core::BinaryReader* r, const MapOptions& options) {
  if (r->Pod<std::uint32_t>() != kMapTag) r->Fail("corrupt: no map record here");
  Map map(options);
  if (r->Bool()) map.up_in_world_ = r->Matrix<Eigen::Vector3d>();
  map.keyframe_ids_ = IdGenerator<KeyframeId>(r->Pod<KeyframeId::value_type>());
  map.landmark_ids_ = IdGenerator<LandmarkId>(r->Pod<LandmarkId::value_type>());
  ReadById(r, ReadKeyframe, map.keyframe_ids_, "keyframe", &map.keyframes_);
  ReadById(r, ReadLandmark, map.landmark_ids_, "landmark", &map.landmarks_);
  try {
    map.CheckConsistency();
  } catch (const ContractError& e) {
    r->Fail(std::string("corrupt map: ") + e.what());
  }
  return map;
}

}  // namespace hdpv::mapping
