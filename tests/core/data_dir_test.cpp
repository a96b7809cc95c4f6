#include "hdpv/core/data_dir.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

namespace hdpv::core {
namespace {

namespace fs = std::filesystem;

// HDPV_DATA_DIR wins, and a config's "data/..." default resolves below it
// from any working directory.
TEST(DataDir, EnvironmentAndResolution) {
  const fs::path root = fs::path(::testing::TempDir()) / "hdpv_data_dir_test";
  fs::create_directories(root / "models");
  std::ofstream(root / "models" / "w.bin") << "x";
  ::setenv("HDPV_DATA_DIR", root.c_str(), 1);
  EXPECT_EQ(DataDir(), root);
  EXPECT_EQ(ResolveDataPath("data/models/w.bin"), root / "models" / "w.bin");
  EXPECT_EQ(ResolveDataPath("models/w.bin"), root / "models" / "w.bin");
  // Absolute, missing everywhere, or present from the working directory: unchanged.
  EXPECT_EQ(ResolveDataPath("/nonexistent/w.bin"), fs::path("/nonexistent/w.bin"));
  EXPECT_EQ(ResolveDataPath("data/models/missing.bin"), fs::path("data/models/missing.bin"));
  const fs::path cwd = fs::current_path();
  fs::current_path(root);
  EXPECT_EQ(ResolveDataPath("models/w.bin"), fs::path("models/w.bin"));
  fs::current_path(cwd);
  ::unsetenv("HDPV_DATA_DIR");
  // A build tree (no share/hdpv beside the test binary): the source tree's data/.
  EXPECT_TRUE(fs::exists(DataDir() / "vocab")) << DataDir();
  fs::remove_all(root);
}

}  // namespace
}  // namespace hdpv::core
