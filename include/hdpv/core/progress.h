#pragma once
// A progress line for long runs with the time left: rewritten in place on a
// terminal; otherwise (a log file, CI) one line per tenth of the total, or
// per minute when a tenth takes longer, so a log stays a dozen lines long
// whatever the run's length.
#include <chrono>
#include <cstdio>
#include <string>

namespace hdpv::core {

class Progress {
 public:
  // total = 0 when unknown. Writes to stderr. Silent when enabled is false.
  Progress(std::string label, size_t total, bool enabled = true);
  ~Progress();
  // Report that `done` items are finished; extra is appended (e.g. "fps 12.3").
  void Update(size_t done, const std::string& extra = "");
  void Finish(const std::string& extra = "");

 private:
  std::string label_;
  size_t total_;
  bool enabled_;
  bool tty_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_, last_;
  long last_tenth_ = -1;  // non-terminal: the tenth of the total last printed
};

// Wall-clock stopwatch in milliseconds.
class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  double ElapsedMs() const {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
  }
  void Reset() { start_ = std::chrono::steady_clock::now(); }

 private:
  std::chrono::steady_clock::time_point start_;
};

}  // namespace hdpv::core
