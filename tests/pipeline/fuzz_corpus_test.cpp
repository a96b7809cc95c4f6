// fuzz/corpus/config (the YAML file, then optionally a NUL byte and one --set
// assignment per line) replayed through LoadSlamOptions in every build: each
// input is read or refused with a ConfigError, never anything else.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "hdpv/core/error.h"
#include "hdpv/pipeline/options.h"

namespace hdpv::pipeline {
namespace {

namespace fs = std::filesystem;

TEST(FuzzCorpus, ConfigFilesAndSetValues) {
  const fs::path dir = fs::path(HDPV_SOURCE_DIR) / "fuzz" / "corpus" / "config";
  const fs::path yaml = fs::path(::testing::TempDir()) / "hdpv_fuzz_corpus_config.yaml";
  int files = 0, accepted = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    ++files;
    SCOPED_TRACE(entry.path().string());
    std::ifstream in(entry.path(), std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), {});
    const size_t nul = bytes.find('\0');
    std::ofstream(yaml, std::ios::binary) << bytes.substr(0, nul);
    std::vector<std::string> sets;
    if (nul != std::string::npos) {
      std::istringstream lines(bytes.substr(nul + 1));
      for (std::string line; std::getline(lines, line);) sets.push_back(line);
    }
    try {
      const SlamOptions o = LoadSlamOptions(yaml.string(), sets);
      EXPECT_FALSE(core::WriteOptions(o).empty());
      ++accepted;
    } catch (const ConfigError&) {
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not a ConfigError: " << e.what();
    }
  }
  fs::remove(yaml);
  EXPECT_GE(files, 3);
  EXPECT_GE(accepted, 2);
}

}  // namespace
}  // namespace hdpv::pipeline
