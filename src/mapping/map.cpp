#include "hdpv/mapping/map.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "hdpv/core/error.h"
#include "hdpv/optim/bearing_residual.h"

namespace hdpv::mapping {

OrbDescriptor& OrbDescriptor::operator=(const cv::Mat& row) {
  HDPV_CHECK(row.rows == 1 && row.cols == 32 && row.type() == CV_8U,
             "an ORB descriptor is a 1 x 32 CV_8U row");
  std::memcpy(bytes.data(), row.ptr<std::uint8_t>(0), bytes.size());
  valid = true;
  return *this;
}

cv::Mat OrbDescriptor::AsMat() const {
  if (!valid) return cv::Mat();
  cv::Mat m(1, 32, CV_8U);
  std::memcpy(m.data, bytes.data(), bytes.size());
  return m;
}

const char* ToString(LandmarkOrigin o) { return o == LandmarkOrigin::kDepth ? "depth" : "triangulation"; }

const Observation* Landmark::ObservationIn(KeyframeId kf) const {
  for (const Observation& o : observations) {
    if (o.keyframe == kf) return &o;
  }
  return nullptr;
}

int Keyframe::NumLandmarks() const {
  return static_cast<int>(
      std::count_if(landmarks.begin(), landmarks.end(), [](LandmarkId id) { return id.Valid(); }));
}

Eigen::Vector2d Keyframe::Uv(int i) const {
  const Eigen::Vector3d b = Bearing(i);
  Eigen::Vector2d uv;
  // A bearing on the pole has no longitude: any u is the same point.
  if (!camera.Project(b, &uv)) uv = Eigen::Vector2d(0.0, b.z() > 0 ? 0.0 : camera.height());
  return uv;
}

std::vector<Eigen::Vector2d> Keyframe::Uvs() const {
  std::vector<Eigen::Vector2d> out(bearings.size());
  for (int i = 0; i < NumFeatures(); ++i) out[static_cast<size_t>(i)] = Uv(i);
  return out;
}

void Keyframe::CheckSizes() const {
  const size_t n = bearings.size();
  HDPV_CHECK(octaves.size() == n && ranges.size() == n && landmarks.size() == n &&
                 static_cast<size_t>(descriptors.rows) == n,
             "keyframe " << id << ": per-feature arrays differ in length (bearings " << n << ", octaves "
                         << octaves.size() << ", ranges " << ranges.size()
                         << ", landmarks " << landmarks.size() << ", descriptors " << descriptors.rows
                         << ")");
}

void MapOptions::Check() const {
  core::CheckOption(orb_scale_factor >= 1.0, "orb_scale_factor", "must be >= 1");
  core::CheckOption(orb_levels >= 1, "orb_levels", "must be >= 1");
  core::CheckOption(keypoint_sigma_px > 0, "keypoint_sigma_px", "must be > 0");
}

void LandmarkCullingOptions::Check() const {
  core::CheckOption(min_found_ratio >= 0 && min_found_ratio <= 1, "min_found_ratio", "must be in [0, 1]");
  core::CheckOption(min_observations >= 1, "min_observations", "must be >= 1");
  core::CheckOption(grace_keyframes >= 0, "grace_keyframes", "must be >= 0");
  core::CheckOption(recent_keyframes >= grace_keyframes, "recent_keyframes", "must be >= grace_keyframes");
}

void KeyframeCullingOptions::Check() const {
  core::CheckOption(redundancy_ratio > 0 && redundancy_ratio <= 1, "redundancy_ratio", "must be in (0, 1]");
  core::CheckOption(min_other_observers >= 1, "min_other_observers", "must be >= 1");
  core::CheckOption(max_range_m >= 0, "max_range_m", "must be >= 0");
}

Map::Map(const MapOptions& options) : options_(options) { options_.Check(); }

const Keyframe& Map::keyframe(KeyframeId id) const {
  const auto it = keyframes_.find(id);
  HDPV_CHECK(it != keyframes_.end(), "no keyframe " << id);
  return it->second;
}
const Landmark& Map::landmark(LandmarkId id) const {
  const auto it = landmarks_.find(id);
  HDPV_CHECK(it != landmarks_.end(), "no landmark " << id);
  return it->second;
}
Keyframe& Map::MutableKeyframe(KeyframeId id) { return const_cast<Keyframe&>(keyframe(id)); }
Landmark& Map::MutableLandmark(LandmarkId id) { return const_cast<Landmark&>(landmark(id)); }
const Keyframe* Map::FindKeyframe(KeyframeId id) const {
  const auto it = keyframes_.find(id);
  return it == keyframes_.end() ? nullptr : &it->second;
}
const Landmark* Map::FindLandmark(LandmarkId id) const {
  const auto it = landmarks_.find(id);
  return it == landmarks_.end() ? nullptr : &it->second;
}
Landmark* Map::FindMutableLandmark(LandmarkId id) {
  const auto it = landmarks_.find(id);
  return it == landmarks_.end() ? nullptr : &it->second;
}

KeyframeId Map::AddKeyframe(Keyframe kf) {
  kf.CheckSizes();
  const KeyframeId id = keyframe_ids_.Next();
  kf.id = id;
  std::vector<LandmarkId> wanted = std::move(kf.landmarks);
  kf.landmarks.assign(wanted.size(), LandmarkId());
  kf.parent = KeyframeId();
  keyframes_.emplace(id, std::move(kf));
  for (size_t i = 0; i < wanted.size(); ++i) {
    if (!wanted[i].Valid()) continue;
    HDPV_CHECK(HasLandmark(wanted[i]), "keyframe feature " << i << ": no landmark " << wanted[i]);
    AddObservation(wanted[i], id, static_cast<int>(i));  // a duplicate stays unlinked
  }
  const auto best = BestCovisible(id, 1);
  if (!best.empty()) {
    keyframes_.at(id).parent = best.front();
  } else if (keyframes_.size() > 1) {
    keyframes_.at(id).parent = std::prev(keyframes_.find(id))->first;  // the previous keyframe
  }
  return id;
}

LandmarkId Map::AddLandmark(Landmark lm) {
  HDPV_CHECK(lm.observations.empty(), "add observations through AddObservation");
  const LandmarkId id = landmark_ids_.Next();
  lm.id = id;
  landmarks_.emplace(id, std::move(lm));
  return id;
}

bool Map::AddObservation(LandmarkId lm_id, KeyframeId kf_id, int feature) {
  Landmark& lm = MutableLandmark(lm_id);
  Keyframe& kf = MutableKeyframe(kf_id);
  HDPV_CHECK(feature >= 0 && feature < static_cast<int>(kf.landmarks.size()),
             "keyframe " << kf_id << ": feature " << feature << " out of range");
  if (lm.ObservationIn(kf_id)) return false;
  HDPV_CHECK(!kf.landmarks[feature].Valid(), "keyframe " << kf_id << " feature " << feature
                                                         << " already sees landmark "
                                                         << kf.landmarks[feature]);
  kf.landmarks[feature] = lm_id;
  lm.observations.push_back({kf_id, feature});
  return true;
}

void Map::RemoveObservation(LandmarkId lm_id, KeyframeId kf_id) {
  Landmark& lm = MutableLandmark(lm_id);
  auto it = std::find_if(lm.observations.begin(), lm.observations.end(),
                         [kf_id](const Observation& o) { return o.keyframe == kf_id; });
  if (it == lm.observations.end()) return;
  Keyframe& kf = MutableKeyframe(kf_id);
  kf.landmarks[it->feature] = LandmarkId();
  lm.observations.erase(it);
}

void Map::EraseLandmark(LandmarkId lm_id) {
  const Landmark& lm = landmark(lm_id);
  for (const Observation& o : lm.observations) {
    MutableKeyframe(o.keyframe).landmarks[o.feature] = LandmarkId();
  }
  landmarks_.erase(lm_id);
}

void Map::EraseKeyframe(KeyframeId kf_id) {
  const Keyframe& kf = keyframe(kf_id);
  std::vector<LandmarkId> seen;
  for (LandmarkId id : kf.landmarks) {
    if (id.Valid()) seen.push_back(id);
  }
  const KeyframeId parent = kf.parent;
  for (LandmarkId id : seen) {
    RemoveObservation(id, kf_id);
    if (landmark(id).observations.empty()) EraseLandmark(id);
  }
  keyframes_.erase(kf_id);
  // Children re-parent to their best covisible keyframe, else the erased one's parent.
  for (auto& [id, other] : keyframes_) {
    if (other.parent != kf_id) continue;
    const auto best = BestCovisible(id, 1);
    other.parent = !best.empty() ? best.front() : (HasKeyframe(parent) ? parent : KeyframeId());
    if (other.parent == id) other.parent = KeyframeId();
  }
  for (auto& [id, other] : keyframes_) {
    other.loop_edges.erase(std::remove(other.loop_edges.begin(), other.loop_edges.end(), kf_id),
                           other.loop_edges.end());
  }
}

void Map::FuseLandmarks(LandmarkId keep_id, LandmarkId drop_id) {
  if (keep_id == drop_id) return;
  const std::vector<Observation> moved = landmark(drop_id).observations;
  Landmark& drop = MutableLandmark(drop_id);
  const int visible = drop.visible, found = drop.found;
  EraseLandmark(drop_id);
  Landmark& keep = MutableLandmark(keep_id);
  keep.visible += visible;
  keep.found += found;
  for (const Observation& o : moved) AddObservation(keep_id, o.keyframe, o.feature);
  UpdateDescriptor(keep_id);
  UpdateNormalAndDistance(keep_id);
}

std::vector<std::pair<KeyframeId, int>> Map::Covisible(KeyframeId kf_id, int min_shared) const {
  const Keyframe& kf = keyframe(kf_id);
  // One entry per shared observation, sorted and counted in runs: a few
  // thousand entries over a few dozen keyframes, where a std::map of counts
  // cost a node per keyframe and a tree walk per observation.
  std::vector<KeyframeId> seen;
  seen.reserve(kf.landmarks.size() * 4);
  for (LandmarkId id : kf.landmarks) {
    if (!id.Valid()) continue;
    for (const Observation& o : landmark(id).observations) {
      if (o.keyframe != kf_id) seen.push_back(o.keyframe);
    }
  }
  std::sort(seen.begin(), seen.end());
  std::vector<std::pair<KeyframeId, int>> out;
  for (size_t a = 0; a < seen.size();) {
    size_t b = a;
    while (b < seen.size() && seen[b] == seen[a]) ++b;
    if (static_cast<int>(b - a) >= min_shared) out.emplace_back(seen[a], static_cast<int>(b - a));
    a = b;
  }
  std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  return out;
}

std::vector<KeyframeId> Map::BestCovisible(KeyframeId kf, int n, int min_shared) const {
  std::vector<KeyframeId> out;
  for (const auto& [id, w] : Covisible(kf, min_shared)) {
    if (static_cast<int>(out.size()) >= n) break;
    out.push_back(id);
  }
  return out;
}

LocalWindow Map::GetLocalWindow(KeyframeId kf_id, int max_keyframes, int min_shared) const {
  std::vector<KeyframeId> keyframes{kf_id};
  for (const auto& [id, n] : Covisible(kf_id, min_shared)) {
    if (max_keyframes > 0 && static_cast<int>(keyframes.size()) >= max_keyframes) break;
    keyframes.push_back(id);
  }
  return WindowOf(std::move(keyframes));
}

LocalWindow Map::WindowOf(std::vector<KeyframeId> keyframes) const {
  LocalWindow w;
  w.keyframes = std::move(keyframes);
  std::vector<KeyframeId> in_window = w.keyframes;
  std::sort(in_window.begin(), in_window.end());
  for (KeyframeId k : w.keyframes) {
    for (LandmarkId id : keyframe(k).landmarks) {
      if (id.Valid()) w.landmarks.push_back(id);
    }
  }
  std::sort(w.landmarks.begin(), w.landmarks.end());
  w.landmarks.erase(std::unique(w.landmarks.begin(), w.landmarks.end()), w.landmarks.end());
  for (LandmarkId id : w.landmarks) {
    for (const Observation& o : landmark(id).observations) {
      if (!std::binary_search(in_window.begin(), in_window.end(), o.keyframe)) {
        w.fixed_keyframes.push_back(o.keyframe);
      }
    }
  }
  std::sort(w.fixed_keyframes.begin(), w.fixed_keyframes.end());
  w.fixed_keyframes.erase(std::unique(w.fixed_keyframes.begin(), w.fixed_keyframes.end()),
                          w.fixed_keyframes.end());
  return w;
}

double Map::BearingSigma(const Keyframe& kf, int feature) const {
  const int octave = std::max(0, static_cast<int>(kf.octaves[feature]));
  return options_.keypoint_sigma_px *
         optim::BearingSigmaRad(kf.camera.height(), octave, options_.orb_scale_factor);
}

void Map::UpdateDescriptor(LandmarkId lm_id) {
  Landmark& lm = MutableLandmark(lm_id);
  std::vector<cv::Mat> ds;
  for (const Observation& o : lm.observations) {
    const Keyframe& kf = keyframe(o.keyframe);
    if (o.feature < kf.descriptors.rows) ds.push_back(kf.descriptors.row(o.feature));
  }
  if (ds.empty()) return;
  const size_t n = ds.size();
  std::vector<int> dist(n * n, 0);
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) dist[i * n + j] = dist[j * n + i] = HammingDistance(ds[i], ds[j]);
  }
  size_t best = 0;
  int best_median = std::numeric_limits<int>::max();
  for (size_t i = 0; i < n; ++i) {
    std::vector<int> row(dist.begin() + i * n, dist.begin() + (i + 1) * n);
    std::nth_element(row.begin(), row.begin() + (n - 1) / 2, row.end());
    const int median = row[(n - 1) / 2];
    if (median < best_median) {
      best_median = median;
      best = i;
    }
  }
  lm.descriptor = ds[best].clone();
}

void Map::UpdateNormalAndDistance(LandmarkId lm_id) {
  Landmark& lm = MutableLandmark(lm_id);
  if (lm.observations.empty()) return;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  const Observation* ref = &lm.observations.front();
  for (const Observation& o : lm.observations) {
    const Eigen::Vector3d d = lm.p_in_world - keyframe(o.keyframe).CentreInWorld();
    if (d.norm() > 0) normal += d.normalized();
    if (o.keyframe == lm.created_by) ref = &o;
  }
  if (normal.norm() > 0) lm.normal = normal.normalized();
  const Keyframe& kf = keyframe(ref->keyframe);
  const double dist = (lm.p_in_world - kf.CentreInWorld()).norm();
  const int octave = std::max(0, static_cast<int>(kf.octaves[ref->feature]));
  lm.max_distance_m = dist * std::pow(options_.orb_scale_factor, octave);
  lm.min_distance_m = lm.max_distance_m / std::pow(options_.orb_scale_factor, options_.orb_levels - 1);
}

int Map::CullRecentLandmarks(std::vector<LandmarkId>* recent, KeyframeId current,
                             const LandmarkCullingOptions& opt) {
  HDPV_CHECK(recent != nullptr, "null list");
  int erased = 0;
  std::vector<LandmarkId> keep;
  for (LandmarkId id : *recent) {
    const Landmark* lm = FindLandmark(id);
    if (!lm) continue;
    // Keyframe ids are consecutive, so the difference counts keyframes since creation.
    const long age = lm->created_by.Valid()
                         ? static_cast<long>(current.value) - static_cast<long>(lm->created_by.value)
                         : opt.recent_keyframes + 1;
    if (lm->FoundRatio() < opt.min_found_ratio ||
        (age >= opt.grace_keyframes && lm->NumObservations() < opt.min_observations) ||
        lm->observations.empty()) {
      EraseLandmark(id);
      ++erased;
    } else if (age < opt.recent_keyframes) {
      keep.push_back(id);
    }
  }
  *recent = std::move(keep);
  return erased;
}

std::vector<Map::CulledKeyframe> Map::CullKeyframes(KeyframeId current, const KeyframeCullingOptions& opt) {
  std::vector<CulledKeyframe> erased;
  const KeyframeId first = keyframes_.empty() ? KeyframeId() : keyframes_.begin()->first;
  for (const auto& [kf_id, weight] : Covisible(current)) {
    if (kf_id == first || kf_id == current || !HasKeyframe(kf_id)) continue;
    const Keyframe& kf = keyframe(kf_id);
    if (!kf.loop_edges.empty() || !HasKeyframe(kf.parent)) continue;
    int counted = 0, redundant = 0;
    for (int i = 0; i < kf.NumFeatures(); ++i) {
      const LandmarkId id = kf.landmarks[i];
      if (!id.Valid()) continue;
      const Landmark& lm = landmark(id);
      if (opt.max_range_m > 0 && (lm.p_in_world - kf.CentreInWorld()).norm() > opt.max_range_m) continue;
      ++counted;
      if (lm.NumObservations() <= opt.min_other_observers) continue;
      const int octave = kf.octaves[i];
      int others = 0;
      for (const Observation& o : lm.observations) {
        if (o.keyframe == kf_id) continue;
        if (keyframe(o.keyframe).octaves[o.feature] <= octave + 1) ++others;
        if (others >= opt.min_other_observers) break;
      }
      if (others >= opt.min_other_observers) ++redundant;
    }
    if (counted > 0 && redundant >= opt.redundancy_ratio * counted) {
      erased.push_back(
          {kf_id, kf.parent, kf.cam_from_world * keyframe(kf.parent).cam_from_world.Inverse()});
      EraseKeyframe(kf_id);
    }
  }
  return erased;
}

void Map::CheckConsistency() const {
  for (const auto& [id, lm] : landmarks_) {
    HDPV_CHECK(lm.id == id, "landmark key " << id << " holds id " << lm.id);
    for (const Observation& o : lm.observations) {
      const Keyframe* kf = FindKeyframe(o.keyframe);
      HDPV_CHECK(kf, "landmark " << id << " observed by missing keyframe " << o.keyframe);
      HDPV_CHECK(o.feature >= 0 && o.feature < kf->NumFeatures() && kf->landmarks[o.feature] == id,
                 "landmark " << id << ": keyframe " << o.keyframe << " feature " << o.feature
                             << " does not point back");
      int n = 0;
      for (const Observation& p : lm.observations) n += p.keyframe == o.keyframe;
      HDPV_CHECK(n == 1, "landmark " << id << " observed " << n << " times by keyframe " << o.keyframe);
    }
  }
  for (const auto& [id, kf] : keyframes_) {
    HDPV_CHECK(kf.id == id, "keyframe key " << id << " holds id " << kf.id);
    kf.CheckSizes();
    for (int i = 0; i < kf.NumFeatures(); ++i) {
      const LandmarkId lm_id = kf.landmarks[i];
      if (!lm_id.Valid()) continue;
      const Landmark* lm = FindLandmark(lm_id);
      HDPV_CHECK(lm, "keyframe " << id << " feature " << i << ": missing landmark " << lm_id);
      const Observation* o = lm->ObservationIn(id);
      HDPV_CHECK(o && o->feature == i,
                 "keyframe " << id << " feature " << i << ": landmark " << lm_id << " lacks the observation");
    }
    HDPV_CHECK(!kf.parent.Valid() || HasKeyframe(kf.parent),
               "keyframe " << id << ": missing parent " << kf.parent);
  }
}

}  // namespace hdpv::mapping
