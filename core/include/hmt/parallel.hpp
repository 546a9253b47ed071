#pragma once
// Static partition of [0, n) over threads: deterministic, no shared state but a stop flag.
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <thread>
#include <vector>

namespace hmt {

// Number of threads "0" means: all hardware threads.
inline int resolve_threads(int threads) {
  if (threads > 0) return threads;
  const unsigned h = std::thread::hardware_concurrency();
  return h == 0 ? 1 : int(h);
}

// Calls f(begin, end) on contiguous chunks of [0, n), chunk boundaries multiples of `grain`;
// each thread takes one contiguous range of chunks (the partition depends on n, grain and
// the thread count only, so results are deterministic).
// An exception thrown by f stops every thread before its next chunk; the first one in
// thread order is rethrown after all threads joined. A set `cancel` flag stops them the same
// way without an exception (Ctrl-C on a long run): then some chunks did not run, and the
// caller must not read their outputs.
// Returns true when every chunk ran (false: cancelled).
template <class F>
bool parallel_for(std::size_t n, int threads, std::size_t grain, F&& f, const std::atomic<bool>* cancel = nullptr) {
  threads = resolve_threads(threads);
  grain = std::max<std::size_t>(grain, 1);
  const std::size_t blocks = (n + grain - 1) / grain;
  const std::size_t t = std::min<std::size_t>(std::size_t(threads), std::max<std::size_t>(blocks, 1));
  std::atomic<bool> failed{false};
  const auto stopped = [&] {
    return failed.load(std::memory_order_relaxed) || (cancel && cancel->load(std::memory_order_relaxed));
  };
  // Chunks [c0, c1) of one thread, each checked against the stop flags before it starts.
  const auto run = [&](std::size_t c0, std::size_t c1) {
    for (std::size_t c = c0; c < c1; ++c) {
      if (stopped()) return;
      try {
        f(c * grain, std::min(n, (c + 1) * grain));
      } catch (...) {
        failed = true;  // at once, before the exception leaves this thread
        throw;
      }
    }
  };
  if (t <= 1) {
    run(0, blocks);
    return !stopped();
  }
  std::vector<std::thread> pool;
  std::vector<std::exception_ptr> errors(t);
  pool.reserve(t);
  for (std::size_t k = 0; k < t; ++k) {
    const std::size_t c0 = blocks * k / t, c1 = blocks * (k + 1) / t;
    pool.emplace_back([&, k, c0, c1] {
      try {
        run(c0, c1);
      } catch (...) {
        errors[k] = std::current_exception();
      }
    });
  }
  for (auto& th : pool) th.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
  return !stopped();
}

}  // namespace hmt
