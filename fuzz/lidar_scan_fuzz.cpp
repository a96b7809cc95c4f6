// LidarData/<GPSTime * 1e9>.bin (float32 x y z intensity records):
// io::ReadLidarScan, io::ReadLidarRecords and the reference projection of the
// records (io::ProjectRecords) into a 64 x 32 panorama with a zero boresight.
#include "fuzz_util.h"
#include "hdpv/io/yuto_dataset.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path =
      hdpv::fuzz::WriteScratch("1528859375123456789.bin", {reinterpret_cast<const char*>(data), size});
  hdpv::fuzz::ExpectInputErrorOnly([&] {
    const hdpv::io::LidarScan scan = hdpv::io::ReadLidarScan(path);
    if (scan.points->size() + scan.dropped_non_finite != size / 16) std::abort();
    const auto records = hdpv::io::ReadLidarRecords(path);
    const hdpv::io::YutoCalibration calibration;
    const auto projected = hdpv::io::ProjectRecords(records, calibration, 64, 32);
    for (const auto& p : projected) {
      if (p.valid && !(p.u >= 0 && p.u <= 64 && p.v >= 0 && p.v <= 32)) std::abort();
    }
  });
  return 0;
}
