#pragma once
// A WorkShare (optimise.hpp) over forked processes of this one, for work that cannot run in
// threads: Ipopt's linear solver (MUMPS) keeps global state, so Ipopt runs go one at a time in
// a process. The processes split the work as MPI ranks do and exchange their outcomes through
// pipes; each computes the whole result, and only this one (rank 0) returns it. Internal to
// the design library.
#include <sys/types.h>

#include <string>
#include <vector>

#include "hmt/design/optimise.hpp"

namespace hmt::design {

class ProcessShare {
 public:
  // Forks size − 1 workers (size ≥ 2); the caller goes on as rank 0, each worker as its rank.
  explicit ProcessShare(int size);
  ProcessShare(const ProcessShare&) = delete;
  ProcessShare& operator=(const ProcessShare&) = delete;
  // Rank 0: waits for the workers (killed first if the exchange did not complete).
  ~ProcessShare();
  bool worker() const { return rank_ > 0; }
  WorkShare share();
  // A worker ends here, without running this process's exit handlers (they are rank 0's):
  // `error` non-empty is sent to rank 0, which throws it from its exchange.
  [[noreturn]] void finish(const std::string& error = "");

 private:
  std::vector<std::string> allgather(const std::string& mine);
  int rank_ = 0, size_ = 1;
  std::vector<pid_t> pids_;          // rank 0: the workers'
  std::vector<int> up_, down_;       // rank 0: read ends from and write ends to each worker
  int to_root_ = -1, from_root_ = -1;  // a worker's ends
  bool exchanged_ = false;
};

}  // namespace hmt::design
