// The bag-of-words vocabulary file (HDPVVOC1): loop::Vocabulary::Load, then
// a few descriptors through the loaded tree (what the loop closer does with it).
#include "fuzz_util.h"
#include "hdpv/loop/vocabulary.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = hdpv::fuzz::WriteScratch("vocabulary.voc", {reinterpret_cast<const char*>(data), size});
  hdpv::fuzz::ExpectInputErrorOnly([&] {
    const hdpv::loop::Vocabulary v = hdpv::loop::Vocabulary::Load(path);
    const std::vector<hdpv::loop::Descriptor> d = {
        {0, 0, 0, 0},
        {~0ull, ~0ull, ~0ull, ~0ull},
        {0x0123456789abcdefull, 0xfedcba9876543210ull, 0x5555ull, 0xaaaaull}};
    hdpv::loop::BowVector bow;
    hdpv::loop::FeatureVector features;
    v.Transform(d, &bow, &features);
    for (const auto& e : bow) {
      if (e.word >= static_cast<hdpv::loop::WordId>(v.NumWords())) std::abort();
    }
    (void)hdpv::loop::ScoreL1(bow, bow);
  });
  return 0;
}
