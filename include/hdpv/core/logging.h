#pragma once
// Logging through spdlog. One process-wide logger configured once by the app;
// library code calls HDPV_LOG_INFO(...) etc. with fmt-style arguments.
#include <spdlog/spdlog.h>

#include <string>

namespace hdpv::core {

struct LoggingOptions {
  std::string level = "info";  // trace|debug|info|warn|error|off
  std::string file;            // also log to this file when not empty
  bool console = true;         // log to stderr
  // Stricter level for stderr than for the file (empty: `level`): a long run
  // keeps its per-frame and per-loop lines in the file and the console
  // readable.
  std::string console_level;
  bool file_append = false;  // keep what `file` holds (a resumed run's run.log)
};

// Installs the default logger. Throws InputError on an unknown level or an
// unwritable file.
void SetupLogging(const LoggingOptions& options);

// Flushes and drops a file sink (before the log file is renamed).
void FlushLogging();
// Flushes the sinks and keeps them (a checkpoint copies run.log so far).
void FlushLogSinks();

}  // namespace hdpv::core

#define HDPV_LOG_TRACE(...) SPDLOG_TRACE(__VA_ARGS__)
#define HDPV_LOG_DEBUG(...) ::spdlog::debug(__VA_ARGS__)
#define HDPV_LOG_INFO(...) ::spdlog::info(__VA_ARGS__)
#define HDPV_LOG_WARN(...) ::spdlog::warn(__VA_ARGS__)
#define HDPV_LOG_ERROR(...) ::spdlog::error(__VA_ARGS__)
