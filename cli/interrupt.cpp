#include "interrupt.hpp"

#include <csignal>
#include <unistd.h>

namespace hmt::cli {
namespace {

std::atomic<bool> g_interrupted{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the signal handler needs a lock-free flag");

extern "C" void on_signal(int sig) {
  if (g_interrupted.exchange(true)) _exit(128 + sig);  // the second Ctrl-C: now
  const char msg[] = "\nhmt: interrupted: finishing what is running and writing what is complete (Ctrl-C again to quit now)\n";
  (void)!write(2, msg, sizeof msg - 1);
}

}  // namespace

const std::atomic<bool>* interrupt_flag() {
  static const bool installed = [] {
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    return true;
  }();
  (void)installed;
  return &g_interrupted;
}

void clear_interrupt() { g_interrupted = false; }

}  // namespace hmt::cli
