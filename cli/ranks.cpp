#include "ranks.hpp"

#include <cstdlib>

#ifdef HMT_WITH_MPI
#include <mpi.h>
#endif

// The MPI calls go through the profiling names (PMPI_…), which only the real MPI library
// defines: Debian's sequential MUMPS (under Ipopt) carries stubs of MPI_Init, MPI_Comm_rank,
// MPI_Finalize and MPI_Wtime that would otherwise bind first (every rank would be rank 0).

namespace hmt::cli {
namespace {

// Set by mpirun/mpiexec (OpenMPI, MPICH/Hydra) and by srun with PMI or PMIx.
bool launched_by_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"})
    if (std::getenv(v)) return true;
  return false;
}

}  // namespace

Ranks& Ranks::world() {
  static Ranks r;
  return r;
}

Ranks::Ranks() {
#ifdef HMT_WITH_MPI
  if (!launched_by_mpi()) return;
  int provided = 0;
  PMPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);  // threads compute; rank 0's main thread talks
  PMPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  PMPI_Comm_size(MPI_COMM_WORLD, &size_);
  mpi_ = true;
#endif
}

Ranks::~Ranks() { finish(); }

void Ranks::finish() {
#ifdef HMT_WITH_MPI
  if (mpi_) {
    PMPI_Finalize();
    mpi_ = false;
  }
#endif
}

void Ranks::broadcast(std::int64_t& value) const {
#ifdef HMT_WITH_MPI
  if (mpi_ && size_ > 1) PMPI_Bcast(&value, 1, MPI_INT64_T, 0, MPI_COMM_WORLD);
#endif
  (void)value;
}

bool Ranks::any(bool flag) const {
#ifdef HMT_WITH_MPI
  if (mpi_ && size_ > 1) {
    int in = flag ? 1 : 0, out = 0;
    PMPI_Allreduce(&in, &out, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    return out != 0;
  }
#endif
  return flag;
}

std::string Ranks::gather(const std::string& mine) const {
#ifdef HMT_WITH_MPI
  if (mpi_ && size_ > 1) {
    const long long n = static_cast<long long>(mine.size());
    std::vector<long long> sizes(root() ? std::size_t(size_) : 0);
    PMPI_Gather(&n, 1, MPI_LONG_LONG, sizes.data(), 1, MPI_LONG_LONG, 0, MPI_COMM_WORLD);
    std::vector<int> counts, offsets;
    std::string all;
    if (root()) {
      long long total = 0;
      for (long long s : sizes) {
        counts.push_back(int(s));
        offsets.push_back(int(total));
        total += s;
      }
      all.resize(std::size_t(total));
    }
    PMPI_Gatherv(mine.data(), int(n), MPI_CHAR, all.data(), counts.data(), offsets.data(), MPI_CHAR, 0, MPI_COMM_WORLD);
    return all;
  }
#endif
  return mine;
}

std::vector<std::string> Ranks::allgather(const std::string& mine) const {
#ifdef HMT_WITH_MPI
  if (mpi_ && size_ > 1) {
    const long long n = static_cast<long long>(mine.size());
    std::vector<long long> sizes(static_cast<std::size_t>(size_));
    PMPI_Allgather(&n, 1, MPI_LONG_LONG, sizes.data(), 1, MPI_LONG_LONG, MPI_COMM_WORLD);
    std::vector<int> counts, offsets;
    long long total = 0;
    for (long long s : sizes) {
      counts.push_back(int(s));
      offsets.push_back(int(total));
      total += s;
    }
    std::string all(std::size_t(total), '\0');
    PMPI_Allgatherv(mine.data(), int(n), MPI_CHAR, all.data(), counts.data(), offsets.data(), MPI_CHAR, MPI_COMM_WORLD);
    std::vector<std::string> out;
    for (std::size_t r = 0; r < sizes.size(); ++r) out.push_back(all.substr(std::size_t(offsets[r]), std::size_t(counts[r])));
    return out;
  }
#endif
  return {mine};
}

std::string mpi_support() {
#ifdef HMT_WITH_MPI
  int major = 0, minor = 0;
  PMPI_Get_version(&major, &minor);
  return "MPI " + std::to_string(major) + "." + std::to_string(minor);
#else
  return "no";
#endif
}

}  // namespace hmt::cli
