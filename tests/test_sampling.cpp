// Sweep designs (sampling.hpp): each method's defining property, points by index alone.
#include <catch2/catch.hpp>

#include <algorithm>
#include <set>

#include "hmt/design/sampling.hpp"

using namespace hmt::design;

TEST_CASE("Sweep points: grid corners and spacing, Latin-hypercube strata, Sobol' stratification", "[design][sweep]") {
  {
    const SamplePlan g(SampleMethod::grid, 3, 130, 1);
    CHECK(g.grid_points_per_dimension() == 5);
    CHECK(g.size() == 125);
    std::set<std::vector<double>> seen;
    for (std::int64_t i = 0; i < g.size(); ++i) {
      std::vector<double> z(3);
      g.point(i, z.data());
      for (double v : z) CHECK(std::abs(v * 4 - std::round(v * 4)) < 1e-12);
      seen.insert(z);
    }
    CHECK(seen.size() == 125);  // every grid point once, corners included
  }
  for (std::uint64_t seed : {1u, 7u}) {
    const SamplePlan l(SampleMethod::lhs, 4, 100, seed);
    for (int j = 0; j < 4; ++j) {
      std::vector<int> strata;
      for (std::int64_t i = 0; i < 100; ++i) {
        std::vector<double> z(4);
        l.point(i, z.data());
        CHECK(z[std::size_t(j)] >= 0.0);
        CHECK(z[std::size_t(j)] < 1.0);
        strata.push_back(int(z[std::size_t(j)] * 100));
      }
      std::sort(strata.begin(), strata.end());
      for (int k = 0; k < 100; ++k) CHECK(strata[std::size_t(k)] == k);  // each stratum once per dimension
    }
    // By index alone: the same point from a second plan with the same seed.
    const SamplePlan again(SampleMethod::lhs, 4, 100, seed);
    std::vector<double> a(4), b(4);
    l.point(37, a.data());
    again.point(37, b.data());
    CHECK(a == b);
  }
  {
    // The first 2^k − 1 points with the origin are a (0, k)-net in each dimension: one per
    // dyadic interval of length 2^−k.
    const SamplePlan s(SampleMethod::sobol, kMaxSobolDimensions, 1023, 1);
    for (int j = 0; j < kMaxSobolDimensions; ++j) {
      std::vector<int> cells{0};
      for (std::int64_t i = 0; i < 1023; ++i) {
        std::vector<double> z(static_cast<std::size_t>(kMaxSobolDimensions));
        s.point(i, z.data());
        cells.push_back(int(z[std::size_t(j)] * 1024));
      }
      std::sort(cells.begin(), cells.end());
      for (int k = 0; k < 1024; ++k) CHECK(cells[std::size_t(k)] == k);
    }
    // Two-dimensional projections of the first 2^k points are (t, k)-nets with small t: with
    // dimensions 1 and 2, every 1/32 × 1/32 box holds exactly one of the first 1024 points.
    std::set<std::pair<int, int>> boxes{{0, 0}};
    for (std::int64_t i = 0; i < 1023; ++i) {
      std::vector<double> z(static_cast<std::size_t>(kMaxSobolDimensions));
      s.point(i, z.data());
      boxes.insert({int(z[0] * 32), int(z[1] * 32)});
    }
    CHECK(boxes.size() == 1024);
  }
  CHECK_THROWS_AS(SamplePlan(SampleMethod::sobol, kMaxSobolDimensions + 1, 10, 1), std::invalid_argument);
  CHECK_THROWS_AS(SamplePlan(SampleMethod::grid, 0, 10, 1), std::invalid_argument);
  CHECK_THROWS_AS(sample_method("random"), std::invalid_argument);
}
