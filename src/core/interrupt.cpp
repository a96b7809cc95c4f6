#include "hdpv/core/interrupt.h"

#include <signal.h>

#include <atomic>
#include <cstring>

namespace hdpv::core {
namespace {

std::atomic<int> g_signal{0};
static_assert(std::atomic<int>::is_always_lock_free, "the handler stores into it");

extern "C" void OnSignal(int sig) {
  if (g_signal.exchange(sig) == sig) {  // the second one: stop now
    ::signal(sig, SIG_DFL);
    ::raise(sig);
  }
}

}  // namespace

void InstallInterruptHandlers() {
  struct sigaction sa;
  std::memset(&sa, 0, sizeof(sa));
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
}

int InterruptSignal() { return g_signal.load(); }

void ThrowIfInterrupted(const std::string& where) {
  if (const int sig = g_signal.load()) {
    throw Interrupted(sig, std::string("stopped by ") +
                               (sig == SIGINT    ? "SIGINT"
                                : sig == SIGTERM ? "SIGTERM"
                                                 : "a signal") +
                               " " + where);
  }
}

}  // namespace hdpv::core
