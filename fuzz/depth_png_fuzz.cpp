// depth_gt/<stem>.png (16-bit single channel, millimetres): io::ReadDepthPng.
#include "fuzz_util.h"
#include "hdpv/io/yuto_dataset.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  hdpv::fuzz::QuietLogs();
  const auto path = hdpv::fuzz::WriteScratch("depth.png", {reinterpret_cast<const char*>(data), size});
  hdpv::fuzz::ExpectInputErrorOnly([&] {
    const cv::Mat m = hdpv::io::ReadDepthPng(path);
    if (m.type() != CV_32FC1 || m.empty()) std::abort();
  });
  return 0;
}
