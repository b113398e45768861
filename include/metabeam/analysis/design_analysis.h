#pragma once
/// @file
/// One design analysed end to end: stability, gain limit, transmissibility, attenuation.

#include <Eigen/Dense>

#include "metabeam/analysis/attenuation.h"
#include "metabeam/analysis/bandgap.h"
#include "metabeam/analysis/closed_loop.h"
#include "metabeam/control/controller_bank.h"
#include "metabeam/control/loop_plant.h"
#include "metabeam/control/stability.h"
#include "metabeam/lti/plant.h"

namespace metabeam::analysis {

/// What AnalyzeDesign() evaluates and where (defaults: docs/theory.md §6 and §10).
struct DesignAnalysisOptions {
  lti::FrequencyGrid grid = lti::FrequencyGrid::LogarithmicHz(1.0, 2000.0, 4000);
  int excitation = 0;                         ///< excited cell, 0-based (paper §2.5: actuator 1)
  double fc_hz = 500.0;                       ///< target around which the attenuation is summarized
  double window_lo = BandWindow{}.window_lo;  ///< depth search window, × f_c (BandWindow)
  double window_hi = BandWindow{}.window_hi;
  double band_lo = BandWindow{}.band_lo;  ///< band of the mean attenuation, × f_c (BandWindow)
  double band_hi = BandWindow{}.band_hi;
};

/// The outcome. The transmissibility and attenuation exist only for a stable loop: an
/// unstable design has no steady-state response and is reported by `stability` alone.
struct DesignAnalysis {
  control::StabilityReport stability;
  control::GainLimit limit;
  bool has_response = false;  ///< true iff the loop is stable
  Transmissibility open_loop, closed_loop;
  Eigen::VectorXd attenuation_db;  ///< A(ω) of x_n/x_j on the grid (dB)
  AttenuationSummary summary;      ///< of attenuation_db around f_c
};

/// Stability verdict and gain limit of `bank` on `plant`; if stable, the open- and closed-loop
/// transmissibility on `options.grid` (plant response evaluated once), the attenuation of the
/// end-to-end ratio and its summary near f_c.
/// @throws std::invalid_argument if the excitation is out of range or is the last cell (x_n/x_n
///         is 1), or the window/band hold no grid point; as the functions it calls otherwise.
DesignAnalysis AnalyzeDesign(const control::LoopPlant& plant, const control::ControllerBank& bank,
                             const DesignAnalysisOptions& options);

}  // namespace metabeam::analysis
