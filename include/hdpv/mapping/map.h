#pragma once
// The map: keyframes and landmarks owned by value, keyed by typed ids. The
// feature -> landmark association (Keyframe::landmarks) and the landmark ->
// observations list are two views of one relation; Map keeps them consistent,
// so change them only through AddObservation / RemoveObservation /
// EraseLandmark / EraseKeyframe / FuseLandmarks. Everything else on a
// keyframe or landmark (pose, position, provenance, counters) may be edited
// through MutableKeyframe / MutableLandmark.
//
// Iteration order is by id (std::map), so every pass over the map is
// deterministic.
#include <cstdint>
#include <map>
#include <optional>
#include <utility>
#include <vector>

#include "hdpv/core/binary_io.h"
#include "hdpv/core/config.h"
#include "hdpv/features/matcher.h"
#include "hdpv/mapping/keyframe.h"
#include "hdpv/mapping/landmark.h"

namespace hdpv::mapping {

struct MapOptions {
  double orb_scale_factor = 1.2;   // ORB pyramid scale factor (bearing sigma, view distances)
  int orb_levels = 8;              // ORB pyramid levels
  double keypoint_sigma_px = 0.5;  // keypoint position sigma at octave 0 (px; features.keypoint_sigma_px)

  template <class V>
  void VisitFields(V& v) {
    v.Field("orb_scale_factor", orb_scale_factor, "ORB pyramid scale factor");
    v.Field("orb_levels", orb_levels, "ORB pyramid levels");
    v.Field("keypoint_sigma_px", keypoint_sigma_px, "keypoint position sigma at octave 0 (px)");
  }
  void Check() const;
};

struct LandmarkCullingOptions {
  double min_found_ratio = 0.25;  // found / visible below this: culled
  int min_observations = 2;       // fewer observations once past the grace period: culled
  int grace_keyframes = 2;        // keyframes after creation before the observation test
  int recent_keyframes = 3;       // after this many keyframes a landmark leaves the recent list

  template <class V>
  void VisitFields(V& v) {
    v.Field("min_found_ratio", min_found_ratio, "cull when found/visible is below this");
    v.Field("min_observations", min_observations, "cull when fewer observations after the grace period");
    v.Field("grace_keyframes", grace_keyframes, "keyframes after creation before the observation test");
    v.Field("recent_keyframes", recent_keyframes, "keyframes a new landmark stays on probation");
  }
  void Check() const;
};

struct KeyframeCullingOptions {
  double redundancy_ratio = 0.9;  // cull when this fraction of its landmarks is seen elsewhere
  int min_other_observers = 3;  // "seen elsewhere": by this many other keyframes at a similar or finer octave
  double max_range_m = 0.0;     // > 0: count only landmarks closer than this (ORB-SLAM's close points)

  template <class V>
  void VisitFields(V& v) {
    v.Field("redundancy_ratio", redundancy_ratio, "fraction of redundant landmarks to cull a keyframe");
    v.Field("min_other_observers", min_other_observers,
            "other keyframes needed for a landmark to be redundant");
    v.Field("max_range_m", max_range_m, "only landmarks closer than this count (0: all)");
  }
  void Check() const;
};

// Keyframes around one keyframe and what they see (for local BA and tracking).
struct LocalWindow {
  std::vector<KeyframeId> keyframes;        // the keyframe first, then covisible by weight
  std::vector<LandmarkId> landmarks;        // seen by any window keyframe (sorted)
  std::vector<KeyframeId> fixed_keyframes;  // outside the window but seeing its landmarks
};

class Map {
 public:
  explicit Map(const MapOptions& options = MapOptions());

  // Assigns a new id (ignoring kf.id), registers the observations of every
  // valid kf.landmarks entry (those landmarks must exist) and sets the
  // spanning-tree parent. Throws ContractError on inconsistent sizes.
  KeyframeId AddKeyframe(Keyframe kf);
  // Assigns a new id; lm.observations must be empty (add them afterwards).
  LandmarkId AddLandmark(Landmark lm);

  // Links feature `feature` of kf to lm. Returns false (no change) when lm is
  // already observed by kf. The feature slot must be free: ContractError.
  bool AddObservation(LandmarkId lm, KeyframeId kf, int feature);
  // Unlinks; the landmark stays even with no observations left (cull it).
  void RemoveObservation(LandmarkId lm, KeyframeId kf);
  void EraseLandmark(LandmarkId lm);
  // Removes kf and its observations; landmarks left without observations are
  // erased; children in the spanning tree are re-parented.
  void EraseKeyframe(KeyframeId kf);
  // Moves drop's observations to keep (where keep is not already in that
  // keyframe), adds the counters and erases drop.
  void FuseLandmarks(LandmarkId keep, LandmarkId drop);

  bool HasKeyframe(KeyframeId id) const { return keyframes_.count(id) > 0; }
  bool HasLandmark(LandmarkId id) const { return landmarks_.count(id) > 0; }
  const Keyframe& keyframe(KeyframeId id) const;  // ContractError when missing
  const Landmark& landmark(LandmarkId id) const;
  Keyframe& MutableKeyframe(KeyframeId id);
  Landmark& MutableLandmark(LandmarkId id);
  const Keyframe* FindKeyframe(KeyframeId id) const;  // nullptr when missing
  const Landmark* FindLandmark(LandmarkId id) const;
  Landmark* FindMutableLandmark(LandmarkId id);
  const std::map<KeyframeId, Keyframe>& keyframes() const { return keyframes_; }
  const std::map<LandmarkId, Landmark>& landmarks() const { return landmarks_; }
  size_t NumKeyframes() const { return keyframes_.size(); }
  size_t NumLandmarks() const { return landmarks_.size(); }
  const MapOptions& options() const { return options_; }

  // The world's up direction (unit) for the keyframes' up priors; unset
  // until the pipeline measures it.
  const std::optional<Eigen::Vector3d>& UpInWorld() const { return up_in_world_; }
  void SetUpInWorld(const Eigen::Vector3d& up) { up_in_world_ = up.normalized(); }

  // Keyframes sharing >= min_shared landmarks with kf, by weight (shared
  // count) descending, ties by id. Computed from the observations.
  std::vector<std::pair<KeyframeId, int>> Covisible(KeyframeId kf, int min_shared = 1) const;
  std::vector<KeyframeId> BestCovisible(KeyframeId kf, int n, int min_shared = 1) const;
  // kf plus up to max_keyframes - 1 covisible keyframes (0: all).
  LocalWindow GetLocalWindow(KeyframeId kf, int max_keyframes, int min_shared = 1) const;
  // The window of these keyframes (the first is the centre): their landmarks
  // and the keyframes outside that see them.
  LocalWindow WindowOf(std::vector<KeyframeId> keyframes) const;

  // Angular sigma (rad) of feature i of kf.
  double BearingSigma(const Keyframe& kf, int feature) const;

  // The observation descriptor with the least median Hamming distance to the others.
  void UpdateDescriptor(LandmarkId lm);
  // Mean viewing direction, and ORB-SLAM's distance range from the observation
  // of created_by (or the first one).
  void UpdateNormalAndDistance(LandmarkId lm);

  // ORB-SLAM's recent-landmark culling over *recent (created by recent
  // keyframes): erased ones and those past their probation leave the list.
  // Returns how many were erased.
  int CullRecentLandmarks(std::vector<LandmarkId>* recent, KeyframeId current,
                          const LandmarkCullingOptions& options);
  // A keyframe CullKeyframes erased, and where whatever was expressed
  // relative to it (a frame's pose) can hang instead: its spanning-tree
  // parent when erased, and its pose relative to that parent.
  struct CulledKeyframe {
    KeyframeId id;
    KeyframeId parent;
    geometry::Rigid3d culled_from_parent;  // culled.cam_from_world * parent.cam_from_world^-1
  };
  // Culls covisible keyframes of `current` whose landmarks are >= ratio
  // redundant. Never culls `current`, the first keyframe, a keyframe without
  // a parent (a segment's first), or keyframes with loop edges. Returns the
  // erased keyframes in the order they were erased (a later one may be an
  // earlier one's parent).
  std::vector<CulledKeyframe> CullKeyframes(KeyframeId current, const KeyframeCullingOptions& options);

  // Throws ContractError describing the first inconsistency (for tests/debug).
  void CheckConsistency() const;

  // The whole map, ids and id counters included, bit for bit (checkpoints;
  // src/mapping/map_io.cpp). Load throws InputError on a corrupt record.
  void Save(core::BinaryWriter* w) const;
  static Map Load(core::BinaryReader* r, const MapOptions& options);

 private:
  MapOptions options_;
  std::optional<Eigen::Vector3d> up_in_world_;
  IdGenerator<KeyframeId> keyframe_ids_;
  IdGenerator<LandmarkId> landmark_ids_;
  std::map<KeyframeId, Keyframe> keyframes_;
  std::map<LandmarkId, Landmark> landmarks_;
};

// Hamming distance between two ORB descriptor rows (1 x 32, CV_8U): a
// forwarder to features::HammingDistance, kept for the cv::Mat-row callers.
inline int HammingDistance(const cv::Mat& a, const cv::Mat& b) {
  HDPV_CHECK(a.cols == 32 && b.cols == 32 && a.type() == CV_8U && b.type() == CV_8U,
             "descriptors must be 1 x 32 CV_8U rows");
  return features::HammingDistance(a.ptr<std::uint8_t>(0), b.ptr<std::uint8_t>(0));
}
// A landmark's descriptor against a 1 x 32 descriptor row.
inline int HammingDistance(const OrbDescriptor& a, const cv::Mat& b) {
  HDPV_CHECK(a.valid && b.cols == 32 && b.type() == CV_8U,
             "HammingDistance: descriptor missing or not 1 x 32 CV_8U");
  return features::HammingDistance(a.data(), b.ptr<std::uint8_t>(0));
}

}  // namespace hdpv::mapping
