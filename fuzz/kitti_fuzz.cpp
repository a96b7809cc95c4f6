// KITTI trajectories (12 values a line) and their one-column times file:
// io::ReadKittiTrajectory. Input: the poses file, then optionally a NUL byte
// and the times file.
#include "fuzz_util.h"
#include "hdpv/io/trajectory.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto [poses, times] = hdpv::fuzz::SplitAtNul(data, size);
  const bool has_times = poses.size() < size;
  const auto poses_path = hdpv::fuzz::WriteScratch("trajectory_kitti.txt", poses);
  const auto times_path =
      has_times ? hdpv::fuzz::WriteScratch("trajectory_kitti_times.txt", times) : std::filesystem::path();
  hdpv::fuzz::ExpectInputErrorOnly([&] {
    const hdpv::io::Trajectory t = hdpv::io::ReadKittiTrajectory(poses_path, times_path);
    for (const auto& p : t) {
      if (!p.world_from_cam.rotation.coeffs().allFinite()) std::abort();
    }
  });
  return 0;
}
