#pragma once
// Size laws from catalogue data: rated speed and mass of pumps and motors against
// displacement, fitted as power laws  y = c·V^b  by least squares in log–log.
//
// Catalogue CSV (the effmap catalogue in shared/data): header with the columns
// `type` (Pump/Motor), `manufacturer`, `displacement` [cm³/rev], `speed` (max)
// [rpm], `mass` [kg], names case-insensitive, other columns ignored. Rows that are
// malformed or not positive are rejected with their line number.
// Geometric similarity predicts b = −1/3 for speed (constant piston speed) and
// b = 1 for mass (size_scaling.hpp); the fit says how far the catalogues follow it.
#include <cstdint>
#include <string>
#include <vector>

#include "hmt/fitting/efficiency_map.hpp"  // MapError, RejectedRow

namespace hmt::fitting {

struct CatalogueEntry {
  int line;
  std::string type;  // "pump" or "motor"
  std::string manufacturer;
  double displacement_cm3, speed_rpm, mass_kg;
};

struct Catalogue {
  std::string path;
  std::vector<CatalogueEntry> entries;
  std::vector<RejectedRow> rejected;
};

// Throws MapError for an unreadable file (or one larger than max_bytes) or header.
Catalogue read_catalogue(const std::string& path, std::uintmax_t max_bytes = 1ull << 30);
Catalogue parse_catalogue(const std::string& text, const std::string& path);

struct PowerLaw {
  double coefficient = 0;        // c, in the units of y at V = 1 cm³/rev
  double exponent = 0;           // b
  double exponent_std_error = 0;
  double r2 = 0;                 // of log y
  double rms_log = 0;            // RMS residual of ln y (≈ relative scatter)
  int n = 0;
  double operator()(double V) const;
};

// Needs at least 3 points with distinct x; throws std::invalid_argument otherwise.
PowerLaw fit_power_law(const std::vector<double>& x, const std::vector<double>& y);

}  // namespace hmt::fitting
