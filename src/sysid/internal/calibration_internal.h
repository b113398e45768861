#pragma once
// What the parts of the calibration share (calibration_parameters.cc: the free parameters;
// calibration_peaks.cc: the measured resonances; calibration.cc: the fit): the groups that
// --free accepts, and a parameter's solver coordinate x (ln(value/start) for factors,
// (value − start)/1 mm for positions).

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "metabeam/sysid/calibration.h"

namespace metabeam::sysid::internal {

inline constexpr double kMm = 1e-3;
inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A group of --free: its key, its meaning, its file unit and how it is parameterized.
struct Group {
  const char* key;
  const char* meaning;
  int exponent;
  const char* unit;
  bool log_scale;
  bool moves_modes;  // changes the natural frequencies (the modal stage fits it)
};

// Every group, in the order of docs/calibration.md.
const std::vector<Group>& Groups();
// The group of `key`. @throws std::invalid_argument naming the key and listing the groups.
const Group& FindGroup(const std::string& key);

// The size of one unit of x in the parameter's SI value: 1 (ln) for factors, 1 mm for positions.
inline double ScaleOf(const CalibrationParameter& p) { return p.log_scale ? 1.0 : kMm; }

// x (the solver's coordinates) ↔ value (SI).
inline double ToValue(const CalibrationParameter& p, double x) {
  return p.log_scale ? p.start * std::exp(x) : p.start + x * kMm;
}
inline double ToX(const CalibrationParameter& p, double value) {
  return p.log_scale ? std::log(value / p.start) : (value - p.start) / kMm;
}

// A SI value in the parameter's file unit, for messages: "2.04 mm".
inline std::string FileValue(const CalibrationParameter& p, double si) {
  return fmt::format("{:.6g}{}{}", si / std::pow(10.0, p.exponent), p.unit.empty() ? "" : " ",
                     p.unit);
}

}  // namespace metabeam::sysid::internal
