#pragma once
// Trajectory files: TUM (`t tx ty tz qx qy qz qw`, '#' comments) and KITTI
// (12 values per line: the top 3x4 of world_from_cam, row-major; times, when
// any, in a separate one-column file). Every pose is world_from_cam:
// p_in_world = world_from_cam * p_in_cam.
#include <cstddef>
#include <filesystem>
#include <utility>
#include <vector>

#include "hdpv/core/config.h"
#include "hdpv/geometry/rigid3.h"

namespace hdpv::io {

struct StampedPose {
  double t = 0.0;  // seconds
  geometry::Rigid3d world_from_cam;
};

using Trajectory = std::vector<StampedPose>;

// Reads a TUM file. Blank lines and lines starting with '#' are skipped; a line
// with a field count other than 8, a non-number or a zero quaternion throws
// InputError "<file>:<line>: ...". The quaternion is normalised.
Trajectory ReadTumTrajectory(const std::filesystem::path& path);

// Writes TUM lines (timestamps with 9 decimals, values with 9 significant
// digits; translations of 100 km or more, UTM coordinates, with 4 decimals)
// atomically: the file appears complete or not at all.
void WriteTumTrajectory(const std::filesystem::path& path, const Trajectory& trajectory);

// Reads a KITTI pose file. times_path empty: pose i gets t = i (frame index);
// otherwise the times file must hold exactly one number per pose line. The
// rotation block is projected onto SO(3) (KITTI files carry ~7 digits).
Trajectory ReadKittiTrajectory(const std::filesystem::path& poses_path,
                               const std::filesystem::path& times_path = {});

// Writes a KITTI pose file (and, when times_path is not empty, the times file),
// each atomically.
void WriteKittiTrajectory(const std::filesystem::path& poses_path, const Trajectory& trajectory,
                          const std::filesystem::path& times_path = {});

// Timestamp association as in the TUM benchmark's associate.py (and evo's
// sync): every pair (i, j) with |a[i].t - (b[j].t + offset)| < max_dt is a
// candidate; candidates are taken greedily by increasing time difference, each
// index used at most once. The result is sorted by i (then j is increasing too
// for time-sorted inputs).
struct AssociationOptions {
  double max_dt = 0.01;   // seconds; evo's default t_max_diff
  double offset_s = 0.0;  // added to b's timestamps

  template <class V>
  void VisitFields(V& v) {
    v.Field("max_dt", max_dt, "largest time difference of an associated pair (s)");
    v.Field("offset_s", offset_s, "added to the estimate's timestamps before matching (s)");
  }
  void Check() const { core::CheckOption(max_dt > 0.0, "max_dt", "must be > 0"); }
};

std::vector<std::pair<std::size_t, std::size_t>> AssociateByTime(
    const Trajectory& a, const Trajectory& b, const AssociationOptions& options);

}  // namespace hdpv::io
