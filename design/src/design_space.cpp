#include "hmt/design/design_space.hpp"

namespace hmt::design {

std::vector<std::pair<int, int>> tooth_pairs(const PlanetarySpec& p) {
  std::vector<std::pair<int, int>> out;
  for (int S = p.sun_min; S <= p.sun_max; ++S)
    for (int R = p.ring_min; R <= p.ring_max; ++R) {
      if (R <= S || (R - S) % 2 != 0 || (R - S) / 2 < p.planet_min) continue;
      if ((S + R) % p.planets != 0) continue;
      out.push_back({S, R});
    }
  return out;
}

FreeVariables DesignSpace::free_variables() const {
  FreeVariables f;
  for (int k : free) f.vars.push_back(vars[k]);
  return f;
}

std::vector<double> DesignSpace::start() const { return free_variables().start(); }

std::vector<double> DesignSpace::base_point() const {
  std::vector<double> x;
  for (int k : free) x.push_back(vars[k].base);
  return x;
}

std::vector<double> DesignSpace::to_unit(const std::vector<double>& x) const { return free_variables().to_unit(x); }
std::vector<double> DesignSpace::from_unit(const std::vector<double>& z) const { return free_variables().from_unit(z); }

std::vector<double> FreeVariables::start() const {
  std::vector<double> x;
  for (const Variable& v : vars) x.push_back(v.start);
  return x;
}

std::vector<double> FreeVariables::to_unit(const std::vector<double>& x) const {
  std::vector<double> z(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) z[i] = (x[i] - vars[i].lower) / (vars[i].upper - vars[i].lower);
  return z;
}

std::vector<double> FreeVariables::from_unit(const std::vector<double>& z) const {
  std::vector<double> x(z.size());
  for (std::size_t i = 0; i < z.size(); ++i) x[i] = vars[i].lower + z[i] * (vars[i].upper - vars[i].lower);
  return x;
}

}  // namespace hmt::design
