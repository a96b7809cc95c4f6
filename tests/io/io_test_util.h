#pragma once
// Helpers shared by the io tests: the committed calibration sets, a temp
// folder removed at the end of a test, and InputError expectations.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>

#include "hdpv/core/error.h"

namespace hdpv::io::testing {

inline const std::filesystem::path kCalib = std::filesystem::path(HDPV_SOURCE_DIR) / "data" / "calib";

// A fresh folder under the system temp dir, removed (with its content) on destruction.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& name = "tmp") {
    path = std::filesystem::temp_directory_path() /
           ("hdpv_io_" + name + "_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
            std::to_string(std::random_device()()));
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  // Writes bytes to path/rel (parents created) and returns the file's path.
  std::filesystem::path Write(const std::string& rel, const std::string& bytes) const {
    const std::filesystem::path p = path / rel;
    std::filesystem::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }
};

// Runs f, expecting an InputError; returns its message ("" and a failure otherwise).
inline std::string ExpectInputError(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError";
  return "";
}

}  // namespace hdpv::io::testing

#define EXPECT_CONTAINS(haystack, needle)                    \
  do {                                                       \
    const std::string hay_ = (haystack);                     \
    EXPECT_NE(hay_.find(needle), std::string::npos) << hay_; \
  } while (0)
