// The PanoDARS network weight file (HDPVCNN1 ... HDPVEND!): depth::Cnn::Load,
// then the cheap queries the densifier makes of a loaded network.
#include "fuzz_util.h"
#include "hdpv/depth/cnn.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = hdpv::fuzz::WriteScratch("net.bin", {reinterpret_cast<const char*>(data), size});
  hdpv::fuzz::ExpectInputErrorOnly([&] {
    const hdpv::depth::Cnn net = hdpv::depth::Cnn::Load(path.string());
    // PanoDARS: features of a 512 x 1024 panorama, their channels, the head's output size.
    const int stride = net.body_stride();
    (void)net.feature_channels();
    (void)net.HeadOutputSize(512 / stride, 1024 / stride);
  });
  return 0;
}
