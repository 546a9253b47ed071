#pragma once
// The MPI ranks of a run: `mpirun -n N hmt sweep …` splits the designs over N processes, which
// give the same file as one process, bit for bit (each design is evaluated alone, and rows are
// written in order by rank 0); `mpirun -n N hmt optimise …` splits the starts and the tooth
// pairs (design::WorkShare), and rank 0 writes. Built with OpenMPI when CMake finds it (HMT_MPI); without it,
// or when hmt was not started by mpirun/srun, there is one rank and every call is trivial.
#include <cstdint>
#include <string>
#include <vector>

namespace hmt::cli {

class Ranks {
 public:
  // MPI is initialised only when a launcher started this process (its environment says so).
  static Ranks& world();
  int rank() const { return rank_; }
  int size() const { return size_; }
  bool root() const { return rank_ == 0; }
  // Collectives over every rank (no-ops with one rank).
  void broadcast(std::int64_t& value) const;
  bool any(bool flag) const;  // true on every rank when it is true on one
  // Rank 0 gets every rank's text, in rank order; the others get "".
  std::string gather(const std::string& mine) const;
  // Every rank gets every rank's bytes, in rank order.
  std::vector<std::string> allgather(const std::string& mine) const;
  void finish();  // MPI_Finalize, once, before exit
  ~Ranks();

 private:
  Ranks();
  int rank_ = 0, size_ = 1;
  bool mpi_ = false;
};

// Whether this hmt was built with MPI ("OpenMPI 4.1" or "no").
std::string mpi_support();

}  // namespace hmt::cli
