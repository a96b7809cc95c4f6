#pragma once
// Ground-truth evaluation of loop closing: which true revisits the run closed,
// and whether every closure it applied was right.
//
// A frame revisits when its ground-truth camera centre lies within
// revisit_radius_m of a frame at least min_path_gap_m of path earlier. Runs of
// revisiting frames (gaps up to max_gap_frames) are revisit events, classed by
// the heading difference to the place revisited (same / opposite / crossing);
// a frame is "same" or "opposite" when an earlier pass along its street is
// within the radius, a crossing only when none is (so an intersection crossed
// earlier does not cut the revisit of a street in two);
// events shorter than min_event_m of path are not counted (an intersection
// crossed at a right angle is a few metres). An event is closed when a loop
// closure's query frame falls inside it (or within max_gap_frames of it: a
// closure can come a frame before the ground truth is within the radius).
// A closure is false when its estimated relative pose (candidate_from_query)
// differs from the ground-truth one by more than false_translation_m or
// false_rotation_deg — a right place with a wrong transform ruins a map just
// as a wrong place does.
#include <string>
#include <vector>

#include "hdpv/core/config.h"
#include "hdpv/geometry/rigid3.h"

namespace hdpv::eval {

struct LoopEvalOptions {
  double revisit_radius_m = 5.0;  // covers the opposite lane (2 x 1.2-1.8 m lane offset in hdpv_sim)
  double min_path_gap_m = 50.0;
  int max_gap_frames = 5;
  double min_event_m = 8.0;
  double opposite_min_deg = 135.0;  // heading difference >= this: opposite direction
  double same_max_deg = 45.0;       // <= this: same direction; between: crossing
  double false_translation_m = 1.0;
  double false_rotation_deg = 3.0;

  template <class V>
  void VisitFields(V& v) {
    v.Field("revisit_radius_m", revisit_radius_m, "m, ground-truth distance of a revisit");
    v.Field("min_path_gap_m", min_path_gap_m, "m of path between a place and its revisit");
    v.Field("max_gap_frames", max_gap_frames, "frames a revisit event may be interrupted");
    v.Field("min_event_m", min_event_m, "m, shorter revisit events are not counted");
    v.Field("opposite_min_deg", opposite_min_deg, "deg, heading difference of an opposite revisit");
    v.Field("same_max_deg", same_max_deg, "deg, heading difference of a same-direction revisit");
    v.Field("false_translation_m", false_translation_m, "m, closure translation error that makes it false");
    v.Field("false_rotation_deg", false_rotation_deg, "deg, closure rotation error that makes it false");
  }
  void Check() const;
};

struct LoopAttempt {
  int query_frame = 0;      // dataset frame index of the query keyframe
  int candidate_frame = 0;  // and of the candidate
  bool closed = false;
  geometry::Rigid3d candidate_from_query;  // estimated (camera frames)
};

enum class RevisitKind { kSame, kOpposite, kCrossing };
const char* ToString(RevisitKind k);

struct RevisitEvent {
  int first_frame = 0, last_frame = 0;
  int place_frame = 0;  // the earlier frame nearest to the event's first frame
  double length_m = 0;
  RevisitKind kind = RevisitKind::kSame;
  bool closed = false;
  // Set by the caller from its map (not by EvaluateLoops): the event's
  // keyframes share landmarks with the place's, i.e. tracking re-observed the
  // old map and no closure was needed (or possible: such keyframes are
  // excluded as candidates).
  bool reobserved = false;
};

struct ClosureCheck {
  int query_frame = 0, candidate_frame = 0;
  double gt_distance_m = 0;        // between the two frames' ground-truth centres
  double translation_error_m = 0;  // estimated vs ground-truth relative pose
  double rotation_error_deg = 0;
  bool is_false = false;
};

struct LoopEvalResult {
  std::vector<RevisitEvent> events;
  std::vector<ClosureCheck> closures;
  int Events(RevisitKind k) const;
  int EventsClosed(RevisitKind k) const;
  int EventsReobserved(RevisitKind k) const;  // not closed but reobserved
  int FalseClosures() const;
};

// gt_world_from_cam[i]: frame i's ground-truth pose. Attempts that were not
// closed are ignored. Throws ContractError on a frame index out of range.
LoopEvalResult EvaluateLoops(const std::vector<geometry::Rigid3d>& gt_world_from_cam,
                             const std::vector<LoopAttempt>& attempts, const LoopEvalOptions& options);

// {"revisits_same": n, "revisits_same_closed": n, "revisits_same_reobserved": n, ...
//  "closures": n, "closures_false": n,
//  "events": [...], "closure_checks": [...]}
std::string ToJson(const LoopEvalResult& r);

}  // namespace hdpv::eval
