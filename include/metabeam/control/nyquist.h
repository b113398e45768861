#pragma once
/// @file
/// Stability and the gain limit of a loop known only by its frequency response: the
/// generalized Nyquist criterion on det(I + G(jω) C(jω)) over a measured grid, and the
/// characteristic loci of G C crossing the negative real axis (docs/theory.md §4.7).

#include <string>

#include "metabeam/control/controller_bank.h"
#include "metabeam/lti/frequency_response.h"

namespace metabeam::control {

/// What the data route assumes and how much it asks of the grid.
///
/// | field                    | meaning                                          | default |
/// |--------------------------|--------------------------------------------------|---------|
/// | open_loop_unstable_poles | poles of G C with Re s > 0 (a rig: none)         | 0       |
/// | tail_loop_gain           | largest loop gain left at the last frequency     | 0.5     |
/// | start_phase_deg          | a plateau's largest angle off the real axis      | 10      |
/// | max_locus_step           | a locus's largest step near −1, of its size      | 0.5     |
/// | max_scale                | largest gain scale searched                      | 1e6     |
///
/// The defaults are assumptions of this implementation (docs/theory.md §4.7), chosen so that a
/// 3000-point logarithmic grid resolves the seed twin's modes.
struct NyquistOptions {
  int open_loop_unstable_poles = 0;
  double tail_loop_gain = 0.5;
  double start_phase_deg = 10.0;
  double max_locus_step = 0.5;
  double max_scale = 1e6;
  /// @throws std::invalid_argument naming the field.
  void Validate() const;
};

/// The verdict on one loop from its frequency response.
struct NyquistReport {
  /// False when the grid cannot decide (`reason` says why); `stable` is then false too.
  bool decided = false;
  bool stable = false;
  /// Closed-loop poles in the right half-plane: P − Δarg/π, with Δarg the change of
  /// arg det(I + G C) from ω = 0 to ∞ (valid when decided).
  int unstable_poles = 0;
  /// Δarg/π before rounding (an integer up to the errors of the grid).
  double winding = 0.0;
  std::string reason;
  std::string message;
};

/// Decides the stability of u = d − C y around the plant whose n×n loop response (sensors ×
/// actuators, cell order) is `loop` on its grid. The grid must start in the quasi-static range
/// (the loop there is taken to extend down to ω = 0), end where the loop has rolled off, and
/// resolve the loci of G C where they pass near −1; otherwise the report is undecided. The phase
/// of det(I + G C) = Π(1 + λ_i) is followed factor by factor along the loci, on the same
/// cubic as FindNyquistGainLimit() where a locus passes near −1, so that the verdict and the
/// limit agree.
/// @throws std::invalid_argument if the shapes do not match the bank, the grid starts at 0 Hz,
///         a value is not finite, or the options are invalid.
/// `loop_eigenvalues`, if given, are the eigenvalues of G(jω_k) C(jω_k) at every frequency (F×n,
/// any order within a row), e.g. h(jω_k) × LoopEigenvalues(loop, d) for a bank whose laws are
/// d_i h(s): then no eigenvalue problem is solved here.
NyquistReport NyquistStability(const lti::FrequencyResponse& loop, const ControllerBank& bank,
                               const NyquistOptions& options = {},
                               const Eigen::MatrixXcd* loop_eigenvalues = nullptr);

/// The eigenvalues of G(jω_k) diag(d) at every frequency of `loop` (F×n, unordered).
/// @throws std::invalid_argument if the loop is not square or d has the wrong length;
///         std::runtime_error if an eigenvalue problem does not converge.
Eigen::MatrixXcd LoopEigenvalues(const lti::FrequencyResponse& loop, const Eigen::VectorXd& d);

/// Outcome of the data route's gain-limit search.
enum class NyquistLimitStatus {
  kFound,             ///< the loop is stable for scales in [0, scale_limit)
  kUnbounded,         ///< no crossing up to options.max_scale
  kUnstableAtZero,    ///< the open loop is declared unstable
  kZeroGains,         ///< every gain is 0
  kInsufficientData,  ///< the grid cannot decide (reason says why)
};
/// "found", "unbounded", "unstable_at_zero", "zero_gains", "insufficient_data".
const char* ToString(NyquistLimitStatus status);

/// The largest stable multiplier κ of all gains, from the characteristic loci: the loop with
/// gains κ g_i goes unstable where an eigenvalue λ(jω) of G C reaches −1/κ, so κ* = −1/λ at the
/// first crossing of the negative real axis by a locus (ω = 0 included: the quasi-static
/// crossing), located between grid points by a cubic through the locus.
struct NyquistGainLimit {
  NyquistLimitStatus status = NyquistLimitStatus::kFound;
  double scale_limit = 0.0;
  /// The frequency at which the loop goes unstable at scale_limit (0 for a real pole through
  /// s = 0, the quasi-static crossing).
  double crossing_hz = 0.0;
  std::string reason;
  std::string message;
};

/// Finds the gain limit of `bank` on the loop response `loop` (see NyquistStability() for the
/// grid's requirements, which must hold at the limit found).
/// @throws std::invalid_argument as NyquistStability() does.
NyquistGainLimit FindNyquistGainLimit(const lti::FrequencyResponse& loop,
                                      const ControllerBank& bank,
                                      const NyquistOptions& options = {},
                                      const Eigen::MatrixXcd* loop_eigenvalues = nullptr);

}  // namespace metabeam::control
