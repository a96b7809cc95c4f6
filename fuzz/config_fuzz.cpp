// The hdpv_slam configuration: the YAML file (core::LoadYamlFile, the strict
// ConfigReader) and --set values (core::ApplyOverride), through
// pipeline::LoadSlamOptions as hdpv_slam calls it. Input: the YAML text, then
// optionally a NUL byte and one --set assignment per line.
#include "fuzz_util.h"
#include "hdpv/pipeline/options.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  hdpv::fuzz::QuietLogs();
  const auto parts = hdpv::fuzz::SplitAtNul(data, size);
  const auto path = hdpv::fuzz::WriteScratch("config.yaml", parts.first);
  const std::vector<std::string> sets = hdpv::fuzz::Lines(parts.second);
  hdpv::fuzz::ExpectInputErrorOnly([&] {
    const hdpv::pipeline::SlamOptions o = hdpv::pipeline::LoadSlamOptions(path, sets);
    // What was read is written back as the run's effective configuration.
    (void)hdpv::core::WriteOptions(o);
  });
  return 0;
}
