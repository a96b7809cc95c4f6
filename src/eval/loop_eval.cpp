#include "hdpv/eval/loop_eval.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "hdpv/core/error.h"

namespace hdpv::eval {

void LoopEvalOptions::Check() const {
  using core::CheckOption;
  CheckOption(revisit_radius_m > 0, "revisit_radius_m", "must be > 0");
  CheckOption(min_path_gap_m >= 0, "min_path_gap_m", "must be >= 0");
  CheckOption(max_gap_frames >= 0, "max_gap_frames", "must be >= 0");
  CheckOption(min_event_m >= 0, "min_event_m", "must be >= 0");
  CheckOption(same_max_deg >= 0 && same_max_deg <= opposite_min_deg && opposite_min_deg <= 180, "same_max_deg",
              "must satisfy 0 <= same_max_deg <= opposite_min_deg <= 180");
  CheckOption(false_translation_m > 0, "false_translation_m", "must be > 0");
  CheckOption(false_rotation_deg > 0, "false_rotation_deg", "must be > 0");
}

const char* ToString(RevisitKind k) {
  switch (k) {
    case RevisitKind::kSame: return "same";
    case RevisitKind::kOpposite: return "opposite";
    case RevisitKind::kCrossing: return "crossing";
  }
  return "?";
}

int LoopEvalResult::Events(RevisitKind k) const {
  return static_cast<int>(std::count_if(events.begin(), events.end(), [&](const auto& e) { return e.kind == k; }));
}
int LoopEvalResult::EventsClosed(RevisitKind k) const {
  return static_cast<int>(
      std::count_if(events.begin(), events.end(), [&](const auto& e) { return e.kind == k && e.closed; }));
}
int LoopEvalResult::EventsReobserved(RevisitKind k) const {
  return static_cast<int>(std::count_if(events.begin(), events.end(),
                                        [&](const auto& e) { return e.kind == k && !e.closed && e.reobserved; }));
}
int LoopEvalResult::FalseClosures() const {
  return static_cast<int>(std::count_if(closures.begin(), closures.end(), [](const auto& c) { return c.is_false; }));
}

namespace {

// Heading difference (deg, 0..180) of the two cameras' forward (x) axes on the ground plane.
double HeadingDifferenceDeg(const geometry::Rigid3d& a, const geometry::Rigid3d& b) {
  const Eigen::Vector3d fa = a.rotation * Eigen::Vector3d::UnitX();
  const Eigen::Vector3d fb = b.rotation * Eigen::Vector3d::UnitX();
  const double ha = std::atan2(fa.y(), fa.x()), hb = std::atan2(fb.y(), fb.x());
  double d = std::abs(ha - hb) * 180.0 / M_PI;
  if (d > 180) d = 360 - d;
  return d;
}

}  // namespace

LoopEvalResult EvaluateLoops(const std::vector<geometry::Rigid3d>& gt, const std::vector<LoopAttempt>& attempts,
                             const LoopEvalOptions& options) {
  options.Check();
  const int n = static_cast<int>(gt.size());
  std::vector<double> path(n, 0.0);
  for (int i = 1; i < n; ++i) path[i] = path[i - 1] + (gt[i].translation - gt[i - 1].translation).norm();

  auto kind_between = [&](int f, int p) {
    const double dh = HeadingDifferenceDeg(gt[f], gt[p]);
    return dh <= options.same_max_deg ? RevisitKind::kSame
           : dh >= options.opposite_min_deg ? RevisitKind::kOpposite
                                            : RevisitKind::kCrossing;
  };
  // place_of[k][i]: the nearest earlier frame of kind k (path gap respected)
  // within the radius, or -1.
  std::array<std::vector<int>, 3> place_of;
  for (auto& v : place_of) v.assign(n, -1);
  const double r2 = options.revisit_radius_m * options.revisit_radius_m;
  for (int i = 0; i < n; ++i) {
    std::array<double, 3> best_of;
    best_of.fill(std::numeric_limits<double>::max());
    for (int j = 0; j < i && path[i] - path[j] >= options.min_path_gap_m; ++j) {
      const double d2 = (gt[i].translation - gt[j].translation).squaredNorm();
      if (d2 > r2) continue;
      const int k = static_cast<int>(kind_between(i, j));
      if (d2 < best_of[k]) best_of[k] = d2, place_of[k][i] = j;
    }
  }

  // A frame's kind: along a street driven before (same, else opposite
  // direction) when such a pass is within the radius, a crossing only where
  // none is. An intersection crossed earlier does not cut a revisit of the
  // street in two, though the crossing pass is the nearer there.
  auto revisits = [&](int f) {
    return place_of[0][f] >= 0 || place_of[1][f] >= 0 || place_of[2][f] >= 0;
  };
  auto kind_of = [&](int f) {
    for (RevisitKind k : {RevisitKind::kSame, RevisitKind::kOpposite})
      if (place_of[static_cast<int>(k)][f] >= 0) return k;
    return RevisitKind::kCrossing;
  };
  LoopEvalResult result;
  for (int i = 0; i < n;) {
    if (!revisits(i)) {
      ++i;
      continue;
    }
    // An event: revisiting frames of one kind, interrupted by at most
    // max_gap_frames (a change of kind, e.g. turning back, starts a new one).
    RevisitEvent e;
    e.first_frame = e.last_frame = i;
    e.kind = kind_of(i);
    e.place_frame = place_of[static_cast<int>(e.kind)][i];
    for (int k = i + 1; k < n && k - e.last_frame <= options.max_gap_frames + 1; ++k) {
      if (!revisits(k)) continue;
      if (kind_of(k) != e.kind) break;
      e.last_frame = k;
    }
    e.length_m = path[e.last_frame] - path[e.first_frame];
    if (e.length_m >= options.min_event_m) result.events.push_back(e);
    i = e.last_frame + 1;
  }

  for (const LoopAttempt& a : attempts) {
    if (!a.closed) continue;
    HDPV_CHECK(a.query_frame >= 0 && a.query_frame < n && a.candidate_frame >= 0 && a.candidate_frame < n,
               "EvaluateLoops: frame index out of range (" << a.query_frame << ", " << a.candidate_frame << ")");
    ClosureCheck c;
    c.query_frame = a.query_frame;
    c.candidate_frame = a.candidate_frame;
    const geometry::Rigid3d& q = gt[a.query_frame];
    const geometry::Rigid3d& p = gt[a.candidate_frame];
    c.gt_distance_m = (q.translation - p.translation).norm();
    const geometry::Rigid3d gt_rel = p.Inverse() * q;  // candidate_from_query
    const geometry::Rigid3d err = a.candidate_from_query.Inverse() * gt_rel;
    c.translation_error_m = err.translation.norm();
    c.rotation_error_deg = geometry::RotationDistanceDeg(a.candidate_from_query, gt_rel);
    c.is_false = c.translation_error_m > options.false_translation_m || c.rotation_error_deg > options.false_rotation_deg;
    result.closures.push_back(c);
    for (RevisitEvent& e : result.events) {
      if (a.query_frame >= e.first_frame - options.max_gap_frames &&
          a.query_frame <= e.last_frame + options.max_gap_frames && !c.is_false) {
        e.closed = true;
      }
    }
  }
  return result;
}

std::string ToJson(const LoopEvalResult& r) {
  std::ostringstream s;
  s << std::setprecision(6) << "{";
  for (RevisitKind k : {RevisitKind::kSame, RevisitKind::kOpposite, RevisitKind::kCrossing}) {
    s << "\"revisits_" << ToString(k) << "\": " << r.Events(k) << ", \"revisits_" << ToString(k)
      << "_closed\": " << r.EventsClosed(k) << ", \"revisits_" << ToString(k)
      << "_reobserved\": " << r.EventsReobserved(k) << ", ";
  }
  s << "\"closures\": " << r.closures.size() << ", \"closures_false\": " << r.FalseClosures() << ", \"events\": [";
  for (size_t i = 0; i < r.events.size(); ++i) {
    const RevisitEvent& e = r.events[i];
    s << (i ? ", " : "") << "{\"first_frame\": " << e.first_frame << ", \"last_frame\": " << e.last_frame
      << ", \"place_frame\": " << e.place_frame << ", \"length_m\": " << e.length_m << ", \"kind\": \""
      << ToString(e.kind) << "\", \"closed\": " << (e.closed ? "true" : "false")
      << ", \"reobserved\": " << (e.reobserved ? "true" : "false") << "}";
  }
  s << "], \"closure_checks\": [";
  for (size_t i = 0; i < r.closures.size(); ++i) {
    const ClosureCheck& c = r.closures[i];
    s << (i ? ", " : "") << "{\"query_frame\": " << c.query_frame << ", \"candidate_frame\": " << c.candidate_frame
      << ", \"gt_distance_m\": " << c.gt_distance_m << ", \"translation_error_m\": " << c.translation_error_m
      << ", \"rotation_error_deg\": " << c.rotation_error_deg << ", \"false\": " << (c.is_false ? "true" : "false")
      << "}";
  }
  s << "]}";
  return s.str();
}

}  // namespace hdpv::eval
