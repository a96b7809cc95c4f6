#include "hdpv/core/progress.h"

#include <unistd.h>

#include <algorithm>

namespace hdpv::core {

Progress::Progress(std::string label, size_t total, bool enabled)
    : label_(std::move(label)),
      total_(total),
      enabled_(enabled),
      tty_(::isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_(start_ - std::chrono::hours(1)) {}

Progress::~Progress() {
  if (enabled_ && tty_ && !finished_) std::fputc('\n', stderr);
}

void Progress::Update(size_t done, const std::string& extra) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (tty_) {
    if (now - last_ < std::chrono::milliseconds(200) && done != total_) return;
  } else {
    const long tenth = total_ > 0 ? static_cast<long>(10 * std::min(done, total_) / total_) : last_tenth_;
    const auto gap = total_ > 0 ? std::chrono::seconds(60) : std::chrono::seconds(30);
    if (tenth == last_tenth_ && now - last_ < gap) return;
    last_tenth_ = tenth;
  }
  last_ = now;
  const double s = std::chrono::duration<double>(now - start_).count();
  if (total_ > 0) {
    char eta[32] = "";
    if (done > 0 && done < total_) std::snprintf(eta, sizeof(eta), " ETA %.0fs", s * (total_ - done) / done);
    std::fprintf(stderr, "%s%s %zu/%zu (%.0f%%) %.1fs%s %s%s", tty_ ? "\r" : "", label_.c_str(), done, total_,
                 100.0 * done / total_, s, eta, extra.c_str(), tty_ ? "\033[K" : "\n");
  } else {
    std::fprintf(stderr, "%s%s %zu %.1fs %s%s", tty_ ? "\r" : "", label_.c_str(), done, s, extra.c_str(),
                 tty_ ? "\033[K" : "\n");
  }
  std::fflush(stderr);
}

void Progress::Finish(const std::string& extra) {
  if (!enabled_ || finished_) return;
  finished_ = true;
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::fprintf(stderr, "%s%s done in %.1fs %s%s\n", tty_ ? "\r" : "", label_.c_str(), s,
               extra.c_str(), tty_ ? "\033[K" : "");
}

}  // namespace hdpv::core
