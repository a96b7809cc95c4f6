#pragma once
// One policy for input broken in the middle of a sequence
// (dataset.on_bad_frame): under "skip" every item left out is named in
// run.log (the console gets the first few), counted in metrics.json and the
// report; under "fail" the first one is an InputError naming it.
#include <string>
#include <vector>

#include "hdpv/io/yuto_dataset.h"

namespace hdpv::pipeline {

class BadInputLog {
 public:
  explicit BadInputLog(bool skip) : skip_(skip) {}
  // Throws InputError under "fail".
  void Add(const std::string& item, const std::string& reason);
  // What the dataset left out when it was opened.
  void AddAll(const std::vector<io::SkippedInput>& items);
  // Items logged before a checkpoint (already in its run.log): kept, not logged again.
  void Restore(std::vector<io::SkippedInput> items) { items_ = std::move(items); }
  size_t size() const { return items_.size(); }
  const std::vector<io::SkippedInput>& items() const { return items_; }
  // {"policy": ..., "count": N, "items": [{"item": ..., "reason": ...}, ...]}
  std::string ToJson() const;
  // A warning with the count when more were logged to run.log only.
  void LogSummary() const;

 private:
  bool skip_;
  std::vector<io::SkippedInput> items_;
};

// s as a JSON string literal (quotes, backslashes and control characters escaped).
std::string JsonString(const std::string& s);

}  // namespace hdpv::pipeline
