#pragma once
/// @file
/// What `metabeam modes` and `model` report about a project's plant: the twin's modes, slope
/// differences and quasi-static gains, or a plant file's poles read as modes.

#include <Eigen/Dense>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "metabeam/beam/twin.h"
#include "metabeam/lti/plant.h"
#include "metabeam/lti/pole_modes.h"

namespace metabeam::study {

/// The n×n quasi-static loop gain summarized: the collocated range and the largest cross-gain.
struct QuasiStaticSummary {
  std::vector<std::vector<double>> gain;              ///< G^qs by rows (sensor i, actuator j)
  double collocated_min = 0.0, collocated_max = 0.0;  ///< min and max of G_ii^qs (V/V)
  double largest_cross = 0.0;                         ///< max |G_ij^qs|, i ≠ j
  double cross_ratio = 0.0;                           ///< largest_cross / max |G_ii^qs|
};
/// The summary of an n×n G^qs (rows = sensors, columns = actuators); all zeros for an empty one.
QuasiStaticSummary SummarizeQuasiStaticGain(const Eigen::MatrixXd& qs);

/// The twin's modes as `modes --json` writes them: cells, centers_mm, num_dofs, frequencies_hz,
/// damping, qs_gain, mechanical_static_gain_c_per_v, slope_difference, patch_capacitance_f,
/// sensor, actuator_gain.
nlohmann::json ModesJson(const beam::Twin& twin);

/// A plant file's poles as modes (lti::PolesAsModes) and its G^qs, as `modes --json` writes
/// them for a project that names a plant file.
nlohmann::json PlantModesJson(const lti::Plant& plant, const std::string& path);

}  // namespace metabeam::study
