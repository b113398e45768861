#pragma once
/// @file
/// Model updating of the beam model against a measured open-loop FRF matrix (docs/theory.md
/// §9.12, docs/calibration.md): the free parameters of a beam::BeamSpec are fitted by nonlinear
/// least squares (Ceres Solver) so that the twin's loop response G(jω) matches the measured one,
/// with the parameters' standard uncertainty and correlation from the Jacobian at the solution.
///
/// The residual of entry (i, j) at a measured frequency is the complex log ratio
/// ln(G_ij/H_ij) = ln|G_ij/H_ij| + j·arg(G_ij/H_ij) (the phase difference wrapped to (−π, π]):
/// each entry counts by its relative error, so the small cross-couplings that carry the
/// bandgap count as much as the collocated entries. A first stage fits only the parameters that
/// move the natural frequencies to the measured peaks (ln f_model/f_peak per paired mode), so
/// that the FRF stage starts with the model's resonances beside the measured ones.

#include <Eigen/Dense>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "metabeam/beam/beam_spec.h"
#include "metabeam/beam/twin.h"
#include "metabeam/lti/frequency_response.h"

namespace metabeam::sysid {

/// One free parameter: a scalar of the beam model, named by its project key.
struct CalibrationParameter {
  /// The project key with its index where the key is a list: "beam.thickness_mm",
  /// "cells.coupling[3]", "cells.centers_mm[0]", "damping.modes[mode=2]".
  std::string key;
  /// The key's group as --free names it: "beam.thickness_mm", "cells.coupling", ...
  std::string group;
  /// The file unit's decimal exponent (−3 for mm, 9 for GPa, −9 for nF, 0 for none) and name.
  int exponent = 0;
  std::string unit;
  /// Positive quantities are fitted as ln(value/start) (scale-free, positive by construction);
  /// positions as (value − start)/1 mm.
  bool log_scale = true;
  double start = 0.0;               ///< SI
  double lower = 0.0, upper = 0.0;  ///< the bounds, SI
  int index = -1;                   ///< the cell (0-based) or the mode (1-based), else −1
};

/// The keys --free accepts, each with what it frees (docs/calibration.md).
const std::vector<std::pair<std::string, std::string>>& CalibrationGroups();
/// The free set a plain rig should start with: the host beam's Young's modulus (an effective
/// bending stiffness: thickness and modulus are nearly collinear in bending data), the
/// layout's offset, the damping of every mode in the measured band and the coupling of every
/// cell (docs/calibration.md says why).
std::vector<std::string> DefaultFreeGroups();

/// A user's bound of a parameter group, in SI units.
struct ParameterBound {
  std::string group;
  double lower = 0.0, upper = 0.0;
};

/// The free parameters of `groups` for `spec` with their default bounds (physical: positive,
/// cells inside the beam and clear of their neighbours, a ceramic inside its laminate), and
/// the user's `bounds` on top. `band_hz` is the measured band: "damping.modes" frees the modes
/// of `twin` whose frequency lies inside it.
/// @throws std::invalid_argument naming the key for an unknown group, a group given twice, a
///         uniform-layout key on a non-uniform layout, a bound that is not inside the physical
///         range, is empty, or does not hold the start value.
std::vector<CalibrationParameter> MakeCalibrationParameters(
    const beam::BeamSpec& spec, const beam::Twin& twin, const std::vector<std::string>& groups,
    const std::vector<ParameterBound>& bounds, std::pair<double, double> band_hz);

/// The beam model with the parameters set to `values` (SI), in the order of `parameters`.
beam::BeamSpec ApplyParameters(beam::BeamSpec spec, const std::vector<CalibrationParameter>& p,
                               const Eigen::VectorXd& values);

/// The uniform layout (first centre, pitch; m) of `centers`, if they are
/// BeamSpec::UniformCenters of them to 1e-12 m.
std::optional<std::pair<double, double>> UniformLayout(const std::vector<double>& centers);

/// A resonance of the measured FRF matrix: a peak of Σ_ij |H_ij|², with the sensor-space mode
/// shape read from it (the dominant eigenvector of the symmetric part of Im H at the peak).
struct MeasuredPeak {
  double f_hz = 0.0;
  Eigen::VectorXd shape;
};
/// The resonances of `measured`: local maxima of Σ_ij |H_ij|² that stand at least
/// kCalibrationPeakProminence above the lowest value within ±kCalibrationPeakSpan of their
/// frequency, each refined by a one-mode rational fit over the bins above half its height (a
/// shared second-order denominator, a complex second-order numerator per entry, reweighted as
/// Sanathanan–Koerner); the shape is the dominant eigenvector of the symmetric part of Im H at
/// the peak.
std::vector<MeasuredPeak> FindMeasuredPeaks(const lti::FrequencyResponse& measured);
inline constexpr double kCalibrationPeakProminence = 1.5;
inline constexpr double kCalibrationPeakSpan = 0.03;

/// The modal assurance criterion of two real vectors: (aᵀb)²/((aᵀa)(bᵀb)), in [0, 1].
double Mac(const Eigen::VectorXd& a, const Eigen::VectorXd& b);

/// A model mode paired with a measured peak.
struct ModePair {
  int mode = 0;   ///< 1-based model mode
  int peak = -1;  ///< index into the peaks
  double model_hz = 0.0;
  double measured_hz = 0.0;
  double mac = 0.0;
};
/// Pairs the model modes inside the measured band with the peaks: each mode with the peak
/// nearest in log frequency within ±kPairSpan whose MAC with the mode's sensor-space shape is at
/// least kPairMac, each peak used once, modes in ascending order.
std::vector<ModePair> PairModes(const beam::Twin& twin, const std::vector<MeasuredPeak>& peaks,
                                std::pair<double, double> band_hz);
inline constexpr double kPairSpan = 0.15;
inline constexpr double kPairMac = 0.5;

/// How Calibrate runs.
struct CalibrationOptions {
  bool modal_stage = true;   ///< fit the frequencies to the peaks first
  int max_iterations = 100;  ///< per stage
  /// Central-difference step: relative for ln-parameters, in mm for positions.
  double step = 1e-5;
  /// |correlation| above which a pair of parameters is reported as not separable.
  double correlation_warning = 0.95;
  int threads = 0;        ///< 0: OpenMP's default
  bool progress = false;  ///< print one line per iteration to stderr
  /// A weight per measured value (CoherenceWeights), frequency outer, then actuator j, then
  /// sensor i; each multiplies that value's two residuals. Empty: every value weighs 1.
  Eigen::ArrayXd weights;
};

/// The coherence above which a bin counts fully: with the random error of an FRF estimate
/// proportional to √(1 − γ²)/|γ| (Bendat & Piersol, Random Data, 4th ed., ch. 9: the random
/// error of frequency response function estimates), a bin of
/// coherence γ² weighs min(1, √(γ²(1 − γ²_full) / ((1 − γ²) γ²_full))): 1 at γ² ≥ 0.99, 0.1 at
/// γ² = 0.5, 0 at γ² = 0. (Assumption: γ²_full = 0.99, the coherence of a clean rig
/// measurement away from antiresonances.)
inline constexpr double kCoherenceFull = 0.99;

/// The weights of CalibrationOptions::weights from the ordinary coherence of every entry (its
/// real parts, in [0, 1]), in that order: F·p·m values for an F-frequency p×m coherence.
/// @throws std::invalid_argument naming the entry, the frequency and the value of a coherence
///         outside [0, 1].
Eigen::ArrayXd CoherenceWeights(const lti::FrequencyResponse& coherence);

/// What Calibrate found.
struct CalibrationResult {
  std::vector<CalibrationParameter> parameters;
  Eigen::VectorXd start, values;         ///< SI
  Eigen::VectorXd standard_uncertainty;  ///< SI; NaN where the data do not determine it
  Eigen::MatrixXd correlation;           ///< NaN rows where undetermined
  beam::BeamSpec calibrated;
  /// Warnings: pairs that cannot be separated (naming the combination that is determined),
  /// parameters at a bound, too few paired modes for the modal stage.
  std::vector<std::string> warnings;
  /// Per entry (sensor i, actuator j), the RMS of |ln(G/H)| over the grid, before and after.
  Eigen::MatrixXd rms_log_error_start, rms_log_error;
  double cost_start = 0.0, cost = 0.0;  ///< ½ Σ r² of the FRF stage
  int residuals = 0;                    ///< real residuals of the FRF stage
  /// sqrt(2 cost / (residuals − parameters)): the RMS misfit, the noise level the covariance
  /// is scaled by.
  double sigma = 0.0;
  std::vector<ModePair> pairs_start, pairs;  ///< the mode pairing before and after
  std::vector<MeasuredPeak> peaks;
  int iterations_modal = 0, iterations = 0;
  long twin_evaluations = 0;
  double seconds = 0.0;
  bool converged = false;
  std::string termination;  ///< Ceres's message for the FRF stage
};

/// Fits the free parameters of `start` to `measured` (the n×n loop, sensors × actuators in
/// cell order, on any grid). The twin keeps the mode count of `start` throughout.
/// @throws std::invalid_argument if `measured` is not n×n for the model's n cells, has a zero
///         or non-finite entry, the weights do not fit it, or the parameters are invalid;
///         beam::SpecError (an std::invalid_argument) if the start model cannot be built.
CalibrationResult Calibrate(const beam::BeamSpec& start,
                            const std::vector<CalibrationParameter>& parameters,
                            const lti::FrequencyResponse& measured,
                            const CalibrationOptions& options = {});

}  // namespace metabeam::sysid
