#include "hdpv/core/logging.h"

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>

#include <algorithm>
#include <vector>

#include "hdpv/core/error.h"

namespace hdpv::core {

namespace {

spdlog::level::level_enum ParseLevel(const std::string& name) {
  const auto level = spdlog::level::from_str(name);
  if (level == spdlog::level::off && name != "off") {
    throw InputError("log level '" + name + "' unknown; valid: trace, debug, info, warn, error, off");
  }
  return level;
}

}  // namespace

void SetupLogging(const LoggingOptions& options) {
  const auto level = ParseLevel(options.level);
  const auto console_level = options.console_level.empty() ? level : ParseLevel(options.console_level);
  std::vector<spdlog::sink_ptr> sinks;
  if (options.console) {
    sinks.push_back(std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
    sinks.back()->set_level(std::max(level, console_level));
  }
  if (!options.file.empty()) {
    try {
      sinks.push_back(std::make_shared<spdlog::sinks::basic_file_sink_mt>(options.file, !options.file_append));
    } catch (const spdlog::spdlog_ex& e) {
      throw InputError(options.file + ": cannot open log file: " + e.what());
    }
    sinks.back()->set_level(level);
  }
  auto logger = std::make_shared<spdlog::logger>("hdpv", sinks.begin(), sinks.end());
  logger->set_level(level);
  logger->set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
  logger->flush_on(spdlog::level::warn);
  spdlog::set_default_logger(logger);
}

void FlushLogging() {
  if (auto logger = spdlog::default_logger()) logger->flush();
}

void FlushLogSinks() {
  if (auto logger = spdlog::default_logger()) logger->flush();
}

}  // namespace hdpv::core
