#pragma once
// A clean stop on SIGINT / SIGTERM: the handler only records the signal; the
// run checks it between frames and unwinds (staging folder removed, exit
// 128 + signal). A second signal of the same kind ends the process at once.
#include <stdexcept>
#include <string>

namespace hdpv::core {

void InstallInterruptHandlers();
// The signal received since InstallInterruptHandlers (SIGINT, SIGTERM), or 0.
int InterruptSignal();
// Throws Interrupted when a signal was received; `where` says how far the work got.
void ThrowIfInterrupted(const std::string& where);

class Interrupted : public std::runtime_error {
 public:
  Interrupted(int signal, const std::string& what) : std::runtime_error(what), signal_(signal) {}
  int signal() const { return signal_; }
  int exit_code() const { return 128 + signal_; }  // the shell's convention: 130 SIGINT, 143 SIGTERM

 private:
  int signal_;
};

}  // namespace hdpv::core
