#pragma once
/// @file
/// Stability of the closed loop of a plant and a controller bank (docs/theory.md §4).

#include <Eigen/Dense>
#include <complex>
#include <string>
#include <vector>

#include "metabeam/control/controller_bank.h"
#include "metabeam/lti/plant.h"

namespace metabeam::control {

/// The closed-loop state-space model of u_a = d − C(s) y_s around the plant.
///
/// States are the plant's then the controllers' (2 per cell). Inputs are all plant inputs,
/// with the actuator inputs reinterpreted as the injected signals d; outputs are all plant
/// outputs. The algebraic loop through the plant's D and the controllers' D is solved:
/// y = (I + D E_a D_c E_sᵀ)⁻¹ (…), with E_a, E_s the actuator and sensor selectors.
/// @throws std::invalid_argument if the bank does not have one controller per cell.
/// @throws std::runtime_error if the loop is ill-posed (I + D E_a D_c E_sᵀ singular). With
///         strictly proper controllers (D_c = 0, as every law so far) the loop is always
///         well-posed; the check guards laws with feedthrough.
lti::StateSpace CloseLoop(const lti::Plant& plant, const ControllerBank& bank);

/// The sign rule of docs/theory.md §4: σ_i = −sign(G_ii^qs), per cell.
/// @throws std::invalid_argument if a quasi-static gain is zero or not finite, or G(0) does not
///         exist (a pole at s = 0): the sign must then be given.
Eigen::VectorXd DefaultSigns(const lti::Plant& plant);
/// The sign rule on given quasi-static collocated gains G_ii^qs. @throws as DefaultSigns.
Eigen::VectorXd SignRule(const Eigen::VectorXd& qs);

/// The verdict on one closed loop.
struct StabilityReport {
  bool stable = false;
  /// All closed-loop poles, sorted by real part, largest (nearest instability) first.
  Eigen::VectorXcd poles;
  /// The poles with Re ≥ −margin: unstable, or marginal within round-off.
  std::vector<std::complex<double>> unstable_poles;
  /// 1e-13·‖A_cl‖₁ (balanced): real parts closer to zero than this are not trusted to be
  /// negative, since eigenvalues carry an error of about ε‖A‖. An undamped pole is not stable.
  double margin = 0.0;
  /// One-line verdict, e.g. "stable; slowest pole decays at -0.61 1/s".
  std::string message;
  /// How the verdict was reached: "eigenvalues" (the poles above) or "nyquist" (the generalized
  /// Nyquist criterion on a measured response: no poles, see LoopPlant).
  std::string method = "eigenvalues";
  /// False when a measured response cannot decide (`reason` says why; `stable` is then false).
  bool decided = true;
  std::string reason;
  /// The verdict as a number continuous in the loop's parameters: the largest real part of the
  /// poles plus the margin, negative exactly when `stable` (−∞ for a loop without poles). The
  /// gain-limit searches narrow their brackets on it.
  double Instability() const;
};

/// Eigenvalues of the closed-loop A (balanced first) and the verdict: stable iff every pole has
/// Re < −margin (see StabilityReport::margin). Throws as CloseLoop does.
StabilityReport AnalyzeStability(const lti::Plant& plant, const ControllerBank& bank);

/// Outcome of the search for the largest stable gain scale.
enum class GainLimitStatus {
  kFound,             ///< the loop is stable for scales in [0, scale_limit)
  kUnbounded,         ///< still stable at the largest scale tried (options.max_scale)
  kUnstableAtZero,    ///< the open loop (scale 0) is already unstable
  kZeroGains,         ///< every gain is 0: no direction to search (an open-loop baseline)
  kInsufficientData,  ///< a measured response cannot decide (GainLimit::reason says why)
};
/// "found", "unbounded", "unstable_at_zero", "zero_gains", "insufficient_data".
const char* ToString(GainLimitStatus status);

/// Options of FindGainLimit().
struct GainLimitOptions {
  /// Largest gain scale tried before the limit is called unbounded (assumption: 1e6 covers any
  /// practical controller).
  double max_scale = 1e6;
  /// Relative width of the final bracket of the crossing (its stable end is returned).
  double relative_tolerance = 1e-10;
  /// Samples between 0 and the first unstable scale found by doubling, so a stability window
  /// below it is not missed.
  int scan_points = 16;
  /// @throws std::invalid_argument naming the field.
  void Validate() const;
};

/// The largest stable multiplier κ of all gains: the loop with gains κ g_i is stable for every
/// κ in [0, scale_limit). Bracketed by doubling from 1, refined by a scan and then by Brent's
/// method on the largest real part of the closed-loop poles (plus AnalyzeStability's margin, so
/// that the sign is that report's verdict).
struct GainLimit {
  GainLimitStatus status = GainLimitStatus::kFound;
  double scale_limit = 0.0;      ///< κ* (multiplier on the given gains)
  double gain_limit = 0.0;       ///< κ* g for identical gains; NaN-free: 0 when gains differ
  bool identical_gains = false;  ///< whether gain_limit is meaningful
  Eigen::VectorXd qs_gain;       ///< G_ii^qs, V/V
  Eigen::VectorXd qs_limit;      ///< 1/|G_ii^qs|, the quasi-static gain limit per cell
  std::string message;
  /// "eigenvalues" (the closed-loop poles) or "nyquist" (the characteristic loci of a measured
  /// response).
  std::string method = "eigenvalues";
  /// With kFound, the frequency at which the loop goes unstable at the limit (Hz): the
  /// crossing pole's |Im p|/2π, or the loci's crossing; 0 for a real pole through s = 0.
  double crossing_hz = 0.0;
  std::string reason;  ///< why the data cannot decide (kInsufficientData)
};

/// Finds the gain limit of `bank` on `plant`. The bank's gains set the direction of the search
/// (their ratios are kept); with every gain 0 the status is kZeroGains and nothing is searched.
/// @throws std::invalid_argument if the options are invalid.
GainLimit FindGainLimit(const lti::Plant& plant, const ControllerBank& bank,
                        const GainLimitOptions& options = {});

}  // namespace metabeam::control
