// The bytes one process sends the others through WorkShare::allgather (optimise.hpp): the
// outcomes of its share of starts, tooth pairs or lattice points. Doubles go bit for bit, so
// that every process merges exactly what the others found and the result is that of one
// process. Internal to the design library; sender and receiver are the same build.
#pragma once

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace hmt::design::wire {

class Writer {
 public:
  template <class T> void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    out.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void put(const std::string& v) {
    put(std::uint64_t(v.size()));
    out += v;
  }
  void put(const std::vector<double>& v) {
    put(std::uint64_t(v.size()));
    out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(double));
  }
  std::string out;
};

// what: the caller's name for the messages ("optimise", "layout_search").
class Reader {
 public:
  Reader(const std::string& s, const char* what) : s_(s), what_(what) {}
  bool done() const { return at_ == s_.size(); }
  template <class T> T get() {
    static_assert(std::is_trivially_copyable_v<T>);
    T v;
    take(&v, sizeof v);
    return v;
  }
  std::string get_string() {
    std::string v(length(1), '\0');
    take(v.data(), v.size());
    return v;
  }
  std::vector<double> get_vector() {
    std::vector<double> v(length(sizeof(double)));
    take(v.data(), v.size() * sizeof(double));
    return v;
  }

 private:
  // A length prefix no longer than the bytes left (a corrupt one must not allocate).
  std::size_t length(std::size_t element) {
    const std::uint64_t n = get<std::uint64_t>();
    if (n > (s_.size() - at_) / element) truncated();
    return std::size_t(n);
  }
  void take(void* p, std::size_t n) {
    if (n > s_.size() - at_) truncated();
    std::memcpy(p, s_.data() + at_, n);
    at_ += n;
  }
  [[noreturn]] void truncated() const { throw std::runtime_error(std::string(what_) + ": a process sent a truncated outcome"); }
  const std::string& s_;
  const char* what_;
  std::size_t at_ = 0;
};

}  // namespace hmt::design::wire
