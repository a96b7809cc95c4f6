// The PanoDARS network weight file (HDPVCNN1 ... HDPVEND!): depth::Cnn::Load,
// then the cheap queries the densifier makes of a loaded network.
#include "fuzz_util.h"
#include "hdpv/depth/cnn.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = hdpv::fuzz::WriteScratch("net.bin", {reinterpret_cast<const char*>(data), size});
  hdpv::fuzz::ExpectInputErrorOnly([&] {
    const hdpv::depth::Cnn net = hdpv::depth::Cnn::Load(path.string());
    (void)net.body_stride();
    (void)net.feature_channels();
  });
  return 0;
}
