#include "hmt/design/sampling.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <stdexcept>

namespace hmt::design {
namespace {

// Joe & Kuo (2008), new-joe-kuo-6.21201, dimensions 2…12: degree s, coefficients a, initial m.
struct Direction {
  int s, a;
  std::uint32_t m[5];
};
constexpr Direction kJoeKuo[] = {
    {1, 0, {1}},          {2, 1, {1, 3}},          {3, 1, {1, 3, 1}},        {3, 2, {1, 1, 1}},
    {4, 1, {1, 1, 3, 3}}, {4, 4, {1, 3, 5, 13}},   {5, 2, {1, 1, 5, 5, 17}}, {5, 4, {1, 1, 5, 5, 5}},
    {5, 7, {1, 1, 7, 11, 19}}, {5, 11, {1, 1, 5, 1, 1}}, {5, 13, {1, 1, 1, 3, 11}},
};

std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

}  // namespace

SampleMethod sample_method(const std::string& name) {
  if (name == "grid") return SampleMethod::grid;
  if (name == "lhs") return SampleMethod::lhs;
  if (name == "sobol") return SampleMethod::sobol;
  throw std::invalid_argument("method \"" + name + "\": one of grid, lhs, sobol");
}

SamplePlan::SamplePlan(SampleMethod method, int dims, std::int64_t n, std::uint64_t seed)
    : method_(method), d_(dims), n_(n), seed_(seed) {
  if (dims < 1) throw std::invalid_argument("a sweep needs at least one free variable");
  if (n < 1) throw std::invalid_argument("a sweep needs at least one point");
  if (method == SampleMethod::grid) {
    k_ = int(std::floor(std::pow(double(n), 1.0 / dims) + 1e-9));
    k_ = std::max(k_, 2);
    double total = std::pow(double(k_), dims);
    if (total > 1e9) throw std::invalid_argument("the grid has more than 10^9 points");
    n_ = std::int64_t(std::llround(total));
  } else if (method == SampleMethod::lhs) {
    // Its permutations are held in memory: 4 bytes per point and dimension.
    if (n > 10'000'000) throw std::invalid_argument("a Latin hypercube of more than 10^7 points (use sobol for more)");
    perm_.resize(std::size_t(dims));
    for (int j = 0; j < dims; ++j) {
      std::vector<std::uint32_t>& p = perm_[std::size_t(j)];
      p.resize(std::size_t(n));
      std::iota(p.begin(), p.end(), 0u);
      std::mt19937_64 g(splitmix(seed + 0x1000193ULL * std::uint64_t(j + 1)));
      // Fisher–Yates with the generator's own bits (std::shuffle's distribution is not portable).
      for (std::size_t i = p.size(); i > 1; --i) std::swap(p[i - 1], p[std::size_t(g() % i)]);
    }
  } else {
    if (dims > kMaxSobolDimensions)
      throw std::invalid_argument("Sobol' points in more than " + std::to_string(kMaxSobolDimensions) + " dimensions");
    if (n >= (std::int64_t(1) << 32) - 1) throw std::invalid_argument("more than 2^32 Sobol' points");
    v_.resize(std::size_t(dims), std::vector<std::uint32_t>(33, 0));
    for (int k = 1; k <= 32; ++k) v_[0][std::size_t(k)] = std::uint32_t(1) << (32 - k);
    for (int j = 1; j < dims; ++j) {
      const Direction& dn = kJoeKuo[j - 1];
      std::vector<std::uint32_t>& v = v_[std::size_t(j)];
      for (int k = 1; k <= dn.s; ++k) v[std::size_t(k)] = dn.m[k - 1] << (32 - k);
      for (int k = dn.s + 1; k <= 32; ++k) {
        std::uint32_t x = v[std::size_t(k - dn.s)] ^ (v[std::size_t(k - dn.s)] >> dn.s);
        for (int i = 1; i < dn.s; ++i)
          if ((dn.a >> (dn.s - 1 - i)) & 1) x ^= v[std::size_t(k - i)];
        v[std::size_t(k)] = x;
      }
    }
  }
}

void SamplePlan::point(std::int64_t index, double* z) const {
  switch (method_) {
    case SampleMethod::grid: {
      std::int64_t rest = index;
      for (int j = 0; j < d_; ++j) {
        z[j] = double(rest % k_) / double(k_ - 1);
        rest /= k_;
      }
      return;
    }
    case SampleMethod::lhs:
      for (int j = 0; j < d_; ++j) {
        // A point inside the stratum from a hash of (seed, index, dimension): any index alone.
        const std::uint64_t h = splitmix(seed_ ^ splitmix(std::uint64_t(index) * 0x9e3779b97f4a7c15ULL + std::uint64_t(j)));
        const double u = double(h >> 11) * 0x1.0p-53;
        z[j] = (double(perm_[std::size_t(j)][std::size_t(index)]) + u) / double(n_);
      }
      return;
    case SampleMethod::sobol: {
      // Point index + 1 (the origin skipped), gray-code order.
      const std::uint64_t i = std::uint64_t(index) + 1, g = i ^ (i >> 1);
      for (int j = 0; j < d_; ++j) {
        std::uint32_t x = 0;
        for (int b = 0; b < 32; ++b)
          if ((g >> b) & 1u) x ^= v_[std::size_t(j)][std::size_t(b + 1)];
        z[j] = double(x) * 0x1.0p-32;
      }
      return;
    }
  }
}

}  // namespace hmt::design
