#pragma once
// Efficiency maps of one hydrostatic unit: reading and validating the CSV.
//
// Header (any order, names exact): `speed_rpm, dp_bar, eps` and either
// `Q_lpm, M_Nm` (effective flow through the unit and effective shaft torque
// into it, signs as measured; Δp·speed > 0 is pumping) or `eta_v, eta_hm`
// (ISO 4409 efficiencies; their signs of Q and M follow from the mode). Lines
// starting with `#` are comments; other columns are not allowed.
// Every row is checked; bad rows are kept out and listed with their line number: cells
// that are not finite numbers, |eps| > 1, and cells outside the physical ranges below
// (far beyond any hydrostatic unit, so a row there is a unit or typing error).
// A file larger than `max_bytes` is refused before it is read.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace hmt::fitting {

class MapError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class UnitMode { pump, motor, automatic };  // `--unit pump|motor|auto`

inline constexpr double kMaxMapSpeedRpm = 60000;    // |speed_rpm|
inline constexpr double kMaxMapDpBar = 3000;        // |dp_bar|
inline constexpr double kMaxMapFlowLpm = 20000;     // |Q_lpm|
inline constexpr double kMaxMapTorqueNm = 200000;   // |M_Nm|

struct MapRow {
  int line;       // in the file, for messages
  double omega;   // [rad/s], signed
  double dp;      // [Pa], signed
  double eps;     // displacement setting
  double Q;       // effective flow through the unit [m³/s], as measured
  double M;       // effective shaft torque into the unit [N·m], as measured
  bool pumping;   // Δp·ω·ε > 0 (or as --unit says)
};

struct RejectedRow {
  int line;
  std::string reason;
};

struct EfficiencyMap {
  std::string path;
  std::vector<MapRow> rows;
  std::vector<RejectedRow> rejected;
};

// Reads a map for a unit of displacement D [m³/rad] (needed to turn efficiencies into
// flows and torques). Throws MapError for a file that cannot be read or whose header
// is wrong; bad rows are rejected, not fatal.
EfficiencyMap read_efficiency_map(const std::string& path, double D, UnitMode mode, std::uintmax_t max_bytes = 1ull << 30);
EfficiencyMap parse_efficiency_map(const std::string& text, const std::string& path, double D, UnitMode mode);

}  // namespace hmt::fitting
