#pragma once
// Designs to sweep: points of the unit cube [0, 1]^d by index, so that any subset (a chunk, a
// rank's share, the rest of a resumed sweep) is made without the others and every run gives
// the same points.
//
//   grid   k points per dimension (k = ⌊n^(1/d)⌋, at least 2), both ends included; index i
//          is the mixed-radix number of the grid cell, first dimension fastest
//   lhs    Latin hypercube: each dimension's n strata used once, a random point inside each,
//          the strata paired by seeded permutations (std::mt19937_64; the same seed, the same
//          design)
//   sobol  Sobol' sequence (gray-code order; direction numbers of Joe & Kuo, 2008, for up to
//          12 dimensions); index 0 is the origin, so the sweep starts at index 1
#include <cstdint>
#include <string>
#include <vector>

namespace hmt::design {

enum class SampleMethod { grid, lhs, sobol };
SampleMethod sample_method(const std::string& name);  // "grid", "lhs", "sobol"; std::invalid_argument otherwise

inline constexpr int kMaxSobolDimensions = 12;

class SamplePlan {
 public:
  // n points in d dimensions; throws std::invalid_argument for d < 1, n < 1, sobol beyond
  // kMaxSobolDimensions, a grid of more than 10⁹ points, a Latin hypercube of more than 10⁷.
  SamplePlan(SampleMethod method, int dims, std::int64_t n, std::uint64_t seed);
  std::int64_t size() const { return n_; }  // the grid rounds n down to k^d
  int dims() const { return d_; }
  SampleMethod method() const { return method_; }
  int grid_points_per_dimension() const { return k_; }
  void point(std::int64_t index, double* z) const;  // z[0..d): the index-th point

 private:
  SampleMethod method_;
  int d_;
  std::int64_t n_;
  int k_ = 0;
  std::uint64_t seed_;
  std::vector<std::vector<std::uint32_t>> perm_;  // lhs: per dimension, the stratum of each index
  std::vector<std::vector<std::uint32_t>> v_;     // sobol: direction numbers per dimension
};

}  // namespace hmt::design
