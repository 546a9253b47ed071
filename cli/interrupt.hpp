#pragma once
// Ctrl-C for long runs: the first SIGINT (or SIGTERM) sets a flag that the library's
// evaluators and solvers check, so the run stops at its next check and the command writes
// complete files of what finished; a second one ends the process at once.
#include <atomic>

namespace hmt::cli {

inline constexpr int kExitInterrupted = 130;  // 128 + SIGINT, as shells report it

// Installs the handler (once) and returns the flag.
const std::atomic<bool>* interrupt_flag();
// After an interrupted phase has stopped (a sweep's evaluation), so that writing what is
// complete goes on; a further Ctrl-C then stops the writing at a complete record.
void clear_interrupt();

}  // namespace hmt::cli
