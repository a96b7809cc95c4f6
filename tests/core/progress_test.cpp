#include "hdpv/core/progress.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <thread>

#include "hdpv/core/error.h"
#include "hdpv/core/logging.h"

namespace hdpv::core {
namespace {

// CaptureStderr redirects fd 2 to a file, so Progress sees a non-terminal.
TEST(Progress, NonTtyWithTotal) {
  ::testing::internal::CaptureStderr();
  {
    Progress p("frames", 1000);
    for (size_t i = 0; i <= 1000; ++i) p.Update(i, "fps 1.0");
    p.Finish("ok");
  }
  const std::string out = ::testing::internal::GetCapturedStderr();
  // Non-tty: no carriage returns or escape codes, whole lines only.
  EXPECT_EQ(out.find('\r'), std::string::npos) << out;
  EXPECT_EQ(out.find('\033'), std::string::npos) << out;
  EXPECT_NE(out.find("frames 0/1000 (0%)"), std::string::npos) << out;
  EXPECT_NE(out.find("frames 100/1000 (10%)"), std::string::npos) << out;
  EXPECT_EQ(out.find("frames 101/1000"), std::string::npos) << out;
  EXPECT_NE(out.find("frames 500/1000 (50%)"), std::string::npos) << out;
  EXPECT_NE(out.find(" ETA "), std::string::npos) << out;
  EXPECT_NE(out.find("frames 1000/1000 (100%)"), std::string::npos) << out;
  EXPECT_NE(out.find("frames done in"), std::string::npos) << out;
  EXPECT_NE(out.find("ok"), std::string::npos) << out;
  // One line per tenth (0 %, 10 %, ..., 100 %) and the finish line, not 1001.
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 12) << out;
  EXPECT_EQ(out.back(), '\n');
}

TEST(Progress, UnknownTotalOverrunAndDisabled) {
  ::testing::internal::CaptureStderr();
  {
    Progress p("scans", 0);
    p.Update(5);
    p.Update(6);
    Progress q("over", 3);
    q.Update(7);  // more than the total must not crash
    q.Finish();
    q.Finish();   // idempotent
    Progress silent("hidden", 4, false);
    silent.Update(1);
    silent.Finish();
  }  // destructors without Finish
  const std::string out = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(out.find("scans 5 "), std::string::npos) << out;
  EXPECT_EQ(out.find("scans 6 "), std::string::npos) << out;
  EXPECT_NE(out.find("over 7/3"), std::string::npos) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 3) << out;
  EXPECT_EQ(out.find("hidden"), std::string::npos) << out;
}

TEST(Stopwatch, Measures) {
  Stopwatch sw;
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const double ms = sw.ElapsedMs();
  EXPECT_GE(ms, 19.0);
  EXPECT_LT(ms, 5000.0);
  sw.Reset();
  EXPECT_LT(sw.ElapsedMs(), ms);
}

TEST(Logging, LevelsAndFile) {
  EXPECT_THROW(SetupLogging(LoggingOptions{"verbose", "", false, ""}), InputError);
  const std::string file = ::testing::TempDir() + "hdpv_logging_test.log";
  // A parent that is a regular file cannot be created (spdlog makes missing folders).
  std::ofstream(file) << "";
  EXPECT_THROW(SetupLogging(LoggingOptions{"info", file + "/sub.log", false, ""}), InputError);
  SetupLogging(LoggingOptions{"warn", file, false, ""});
  HDPV_LOG_INFO("below the level {}", 1);
  HDPV_LOG_WARN("visible {}", 42);
  FlushLogging();
  std::ifstream in(file);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("visible 42"), std::string::npos) << text;
  EXPECT_EQ(text.find("below the level"), std::string::npos) << text;
  SetupLogging(LoggingOptions{"off", "", false, ""});
  std::remove(file.c_str());
}

// The file keeps info lines, stderr only warnings and above.
TEST(Logging, ConsoleStricterThanFile) {
  EXPECT_THROW(SetupLogging(LoggingOptions{"info", "", true, "loud"}), InputError);
  const std::string file = ::testing::TempDir() + "hdpv_logging_console_test.log";
  ::testing::internal::CaptureStderr();
  SetupLogging(LoggingOptions{"info", file, true, "warn"});
  HDPV_LOG_INFO("per-loop line {}", 7);
  HDPV_LOG_WARN("tracking lost {}", 8);
  FlushLogging();
  const std::string console = ::testing::internal::GetCapturedStderr();
  SetupLogging(LoggingOptions{"off", "", false, ""});
  std::ifstream in(file);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("per-loop line 7"), std::string::npos) << text;
  EXPECT_NE(text.find("tracking lost 8"), std::string::npos) << text;
  EXPECT_EQ(console.find("per-loop line"), std::string::npos) << console;
  EXPECT_NE(console.find("tracking lost 8"), std::string::npos) << console;
  std::remove(file.c_str());
}

}  // namespace
}  // namespace hdpv::core
