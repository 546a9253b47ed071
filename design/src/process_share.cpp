#include "process_share.hpp"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <stdexcept>

namespace hmt::design {
namespace {

// Frames: a type byte ('D' data, 'E' a worker's error), a 64-bit length, the bytes.
// io: ::read or ::write, repeated until all n bytes have gone (false at an end or error).
template <class Io, class Ptr> bool all_of_it(Io io, int fd, Ptr p, std::size_t n) {
  while (n > 0) {
    const ssize_t k = io(fd, p, n);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return false;
    p += k;
    n -= std::size_t(k);
  }
  return true;
}
bool write_all(int fd, const void* p, std::size_t n) { return all_of_it(::write, fd, static_cast<const char*>(p), n); }
bool read_all(int fd, void* p, std::size_t n) { return all_of_it(::read, fd, static_cast<char*>(p), n); }
bool send(int fd, char type, const std::string& s) {
  const std::uint64_t n = s.size();
  return write_all(fd, &type, 1) && write_all(fd, &n, sizeof n) && write_all(fd, s.data(), s.size());
}
bool receive(int fd, char& type, std::string& s) {
  std::uint64_t n = 0;
  if (!read_all(fd, &type, 1) || !read_all(fd, &n, sizeof n)) return false;
  s.resize(n);
  return read_all(fd, s.data(), n);
}

}  // namespace

ProcessShare::ProcessShare(int size) : size_(size) {
  if (size < 2) throw std::invalid_argument("ProcessShare: needs 2 or more processes");
  for (int r = 1; r < size; ++r) {
    int up[2], down[2];
    if (::pipe(up) != 0) throw std::runtime_error(std::string("ProcessShare: pipe: ") + std::strerror(errno));
    if (::pipe(down) != 0) {
      ::close(up[0]);
      ::close(up[1]);
      throw std::runtime_error(std::string("ProcessShare: pipe: ") + std::strerror(errno));
    }
    const pid_t pid = ::fork();
    if (pid < 0) {
      for (int fd : {up[0], up[1], down[0], down[1]}) ::close(fd);
      throw std::runtime_error(std::string("ProcessShare: fork: ") + std::strerror(errno));
    }
    if (pid == 0) {
      // The worker keeps its two ends; the others' ends it inherited are closed, so that a
      // rank 0 that ends is seen as the end of its pipe.
      for (int fd : up_) ::close(fd);
      for (int fd : down_) ::close(fd);
      up_.clear();
      down_.clear();
      pids_.clear();
      ::close(up[0]);
      ::close(down[1]);
      rank_ = r;
      to_root_ = up[1];
      from_root_ = down[0];
      return;
    }
    ::close(up[1]);
    ::close(down[0]);
    pids_.push_back(pid);
    up_.push_back(up[0]);
    down_.push_back(down[1]);
  }
}

ProcessShare::~ProcessShare() {
  if (worker()) return;  // (a worker leaves through finish())
  for (int fd : down_) ::close(fd);
  for (int fd : up_) ::close(fd);
  for (pid_t pid : pids_) {
    if (!exchanged_) ::kill(pid, SIGKILL);
    int st = 0;
    while (::waitpid(pid, &st, 0) < 0 && errno == EINTR) {
    }
  }
}

WorkShare ProcessShare::share() {
  WorkShare s;
  s.rank = rank_;
  s.size = size_;
  s.allgather = [this](const std::string& mine) { return allgather(mine); };
  return s;
}

std::vector<std::string> ProcessShare::allgather(const std::string& mine) {
  if (worker()) {
    // A worker whose rank 0 has gone (an error there) ends quietly.
    if (!send(to_root_, 'D', mine)) ::_exit(1);
    std::vector<std::string> all(static_cast<std::size_t>(size_));
    for (auto& s : all) {
      char type = 0;
      if (!receive(from_root_, type, s)) ::_exit(1);
    }
    return all;
  }
  std::vector<std::string> all(static_cast<std::size_t>(size_));
  all[0] = mine;
  for (int r = 1; r < size_; ++r) {
    char type = 0;
    if (!receive(up_[std::size_t(r - 1)], type, all[std::size_t(r)]))
      throw std::runtime_error("worker process " + std::to_string(r) + " ended before sending its outcomes");
    if (type == 'E') throw std::runtime_error(all[std::size_t(r)]);
  }
  for (int fd : down_)
    for (const auto& s : all)
      if (!send(fd, 'D', s)) throw std::runtime_error("a worker process ended before the exchange");
  exchanged_ = true;
  return all;
}

void ProcessShare::finish(const std::string& error) {
  if (!error.empty()) send(to_root_, 'E', error);
  ::_exit(error.empty() ? 0 : 1);
}

}  // namespace hmt::design
