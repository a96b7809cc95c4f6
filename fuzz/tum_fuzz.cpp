// TUM trajectories (`t tx ty tz qx qy qz qw`): io::ReadTumTrajectory, then the
// timestamp association hdpv_eval runs on it (against itself).
#include "fuzz_util.h"
#include "hdpv/io/trajectory.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path =
      hdpv::fuzz::WriteScratch("trajectory_tum.txt", {reinterpret_cast<const char*>(data), size});
  hdpv::fuzz::ExpectInputErrorOnly([&] {
    const hdpv::io::Trajectory t = hdpv::io::ReadTumTrajectory(path);
    if (t.size() <= 256) (void)hdpv::io::AssociateByTime(t, t, hdpv::io::AssociationOptions{});
  });
  return 0;
}
