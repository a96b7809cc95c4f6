// camera.ccp (boost-serialisation XML through tinyxml2): io::ReadCameraCalibration.
#include "fuzz_util.h"
#include "hdpv/io/yuto_calibration.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = hdpv::fuzz::WriteScratch("camera.ccp", {reinterpret_cast<const char*>(data), size});
  hdpv::fuzz::ExpectInputErrorOnly([&] {
    hdpv::io::YutoCalibration c;
    c.camera = hdpv::io::ReadCameraCalibration(path);
    (void)c.cam_from_lidar();
  });
  return 0;
}
