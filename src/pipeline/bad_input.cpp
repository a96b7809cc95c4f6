#include "hdpv/pipeline/bad_input.h"

#include <cstdio>
#include <sstream>

#include "hdpv/core/error.h"
#include "hdpv/core/logging.h"

namespace hdpv::pipeline {
namespace {

constexpr size_t kOnConsole = 10;  // the rest go to run.log only

}  // namespace

void BadInputLog::Add(const std::string& item, const std::string& reason) {
  if (!skip_) throw InputError(item + ": " + reason + " (dataset.on_bad_frame is fail; skip goes on without it)");
  // A scan paired with several frames (dataset.extra_scans) is met once per frame: named once.
  for (const io::SkippedInput& s : items_)
    if (s.item == item && s.reason == reason) return;
  if (items_.size() < kOnConsole)
    HDPV_LOG_WARN("bad input: {}: {}", item, reason);
  else
    HDPV_LOG_INFO("bad input: {}: {}", item, reason);
  items_.push_back({item, reason});
}

void BadInputLog::AddAll(const std::vector<io::SkippedInput>& items) {
  for (const io::SkippedInput& s : items) Add(s.item, s.reason);
}

void BadInputLog::LogSummary() const {
  if (items_.size() > kOnConsole)
    HDPV_LOG_WARN(
        "{} input items left out in all (dataset.on_bad_frame: skip); each is named in run.log and "
        "metrics.json",
        items_.size());
}

std::string BadInputLog::ToJson() const {
  std::ostringstream j;
  j << "{\"policy\": \"" << (skip_ ? "skip" : "fail") << "\", \"count\": " << items_.size()
    << ", \"items\": [";
  for (size_t i = 0; i < items_.size(); ++i)
    j << (i ? ", " : "") << "{\"item\": " << JsonString(items_[i].item)
      << ", \"reason\": " << JsonString(items_[i].reason) << "}";
  j << "]}";
  return j.str();
}

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

}  // namespace hdpv::pipeline
