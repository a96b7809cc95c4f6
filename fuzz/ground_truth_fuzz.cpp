// GroundTruth_*.txt (16 whitespace-separated columns): io::ReadGroundTruth, and
// the attitude of each row as the dataset turns it into a pose.
#include "fuzz_util.h"
#include "hdpv/io/yuto_calibration.h"
#include "hdpv/io/yuto_dataset.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path =
      hdpv::fuzz::WriteScratch("GroundTruth_fuzz.txt", {reinterpret_cast<const char*>(data), size});
  hdpv::fuzz::ExpectInputErrorOnly([&] {
    for (const hdpv::io::GroundTruthRow& r : hdpv::io::ReadGroundTruth(path)) {
      (void)hdpv::io::OpkToRotation(r.omega_deg, r.phi_deg, r.kappa_deg, hdpv::io::OpkConvention::kRxRyRz);
    }
  });
  return 0;
}
