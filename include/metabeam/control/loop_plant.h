#pragma once
/// @file
/// The plant a control loop is closed around, known either as a state-space model or only by
/// its measured frequency response on a grid (docs/theory.md §4.7, docs/measured-data.md).
///
/// Every analysis that needs only G(jω) — transmissibility, α/β/D, the bandgap metrics, design,
/// sweeps, cell importance — takes a LoopPlant. Stability and the gain limit follow the plant:
/// the closed-loop eigenvalues for a state-space model, the generalized Nyquist criterion on the
/// measured grid for a measured one.

#include <Eigen/Dense>
#include <memory>
#include <optional>
#include <string>

#include "metabeam/control/controller_bank.h"
#include "metabeam/control/nyquist.h"
#include "metabeam/control/stability.h"
#include "metabeam/lti/frequency_response.h"
#include "metabeam/lti/plant.h"

namespace metabeam::control {

class LoopPlant {
 public:
  /// A state-space plant (implicit: every lti::Plant is a loop plant).
  LoopPlant(lti::Plant plant);  // NOLINT(google-explicit-constructor)

  /// A plant known by its n×n loop response (sensors × actuators, cell order) on the measured
  /// grid, with its quasi-static loop gain G^qs (n×n, read on the measured plateau) and what
  /// the Nyquist route assumes (`options`, e.g. the count of open-loop unstable poles).
  /// `source` names where the data came from, for messages.
  /// @throws std::invalid_argument if the response is not square, holds a value that is not
  ///         finite, its grid has fewer than 2 points or starts at 0 Hz, `qs` is not
  ///         n×n or not finite, or the options are invalid.
  static LoopPlant Measured(lti::FrequencyResponse loop, Eigen::MatrixXd qs,
                            NyquistOptions options = {}, std::string source = "measured FRF");

  /// True for a state-space plant; false for a measured response.
  bool has_state_space() const { return plant_.has_value(); }
  /// The state-space plant.
  /// @throws std::invalid_argument naming the data's source when the plant is measured: the
  ///         caller needs a model (e.g. plant.model = "fit").
  const lti::Plant& model() const;
  /// The measured response, if the plant is measured.
  const std::optional<lti::FrequencyResponse>& measured() const { return measured_; }
  const std::string& source() const { return source_; }
  const NyquistOptions& nyquist_options() const { return nyquist_; }

  int num_cells() const;

  /// G(jω) of the loop block on `grid`. A measured plant has values on its own grid only.
  /// @throws std::invalid_argument for a measured plant if `grid` is not its grid.
  lti::FrequencyResponse LoopResponse(const lti::FrequencyGrid& grid) const;

  /// G_ii^qs and G^qs (lti::Plant's, or the measured plateau's).
  /// @throws std::runtime_error as lti::Plant does (a pole at s = 0).
  Eigen::VectorXd QuasiStaticGains() const;
  Eigen::MatrixXd QuasiStaticLoopGain() const;

  /// The eigenvalues of G(jω_k) C(jω_k) on the measured grid (F×n, unordered) for a bank whose
  /// laws share ζ and ω_c (C = h(jω) diag(σ_i g_i)): h times the eigenvalues of G diag(σ_i g_i),
  /// the latter computed once per gain direction and kept (the last kLociCacheSize directions;
  /// thread-safe). Null for a state-space plant, or a bank whose laws differ in ζ or ω_c, or
  /// whose gains are all 0.
  std::shared_ptr<const Eigen::MatrixXcd> LoopEigenvalues(const ControllerBank& bank) const;
  static constexpr int kLociCacheSize = 32;

 private:
  struct LociCache;
  LoopPlant() = default;
  std::optional<lti::Plant> plant_;
  std::optional<lti::FrequencyResponse> measured_;
  Eigen::MatrixXd qs_;
  NyquistOptions nyquist_;
  std::string source_;
  std::shared_ptr<LociCache> cache_;
};

/// The sign rule σ_i = −sign(G_ii^qs) on the plant's quasi-static gains (DefaultSigns).
Eigen::VectorXd DefaultSigns(const LoopPlant& plant);

/// The verdict on u = d − C y around `plant`: the closed-loop eigenvalues for a state-space
/// plant (AnalyzeStability), the generalized Nyquist criterion on the measured grid otherwise.
/// For a measured plant the report has no poles, `method` is "nyquist", and when the grid
/// cannot decide `decided` is false with the reason in `reason` (and `stable` false).
StabilityReport AnalyzeStability(const LoopPlant& plant, const ControllerBank& bank);

/// The largest stable gain scale: FindGainLimit's search on a state-space plant, the
/// characteristic loci (FindNyquistGainLimit) on a measured one, with `crossing_hz` and the
/// status kInsufficientData when the grid cannot decide.
GainLimit FindGainLimit(const LoopPlant& plant, const ControllerBank& bank,
                        const GainLimitOptions& options = {});

}  // namespace metabeam::control
