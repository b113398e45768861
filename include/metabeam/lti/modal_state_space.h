#pragma once
/// @file
/// Lightly damped structural models in modal (second-order) form.

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "metabeam/lti/state_space.h"

namespace metabeam::lti {

/// A modal model with N second-order modes (docs/theory.md §2, "Result"):
///
///     G(s) = Σ_r (c_r + s v_r) b_rᵀ / (s² + 2 ζ_r ω_r s + ω_r²) + D
///
/// | member     | shape | meaning                                              | unit     |
/// |------------|-------|------------------------------------------------------|----------|
/// | omega      | N     | natural frequencies ω_r > 0                          | rad/s    |
/// | zeta       | N     | modal damping ratios ζ_r ≥ 0                         | 1        |
/// | b          | m×N   | input residue vectors b_r (column r)                 | per input|
/// | c          | p×N   | displacement output residue vectors c_r (column r)   | per output|
/// | v          | p×N   | velocity output residue vectors v_r (zero if unused) | per output|
/// | D          | p×m   | feedthrough (e.g. the static correction)             |          |
///
/// The state-space realization uses, per mode, the states (q_r, q̇_r) with
/// A_r = [0 1; −ω_r² −2ζ_rω_r], B_r = [0; b_rᵀ], C_r = [c_r v_r].
class ModalStateSpace {
 public:
  /// @throws std::invalid_argument if shapes disagree, ω_r ≤ 0, ζ_r < 0 or an entry is not
  ///         finite, or a name list has the wrong length.
  ModalStateSpace(Eigen::VectorXd omega, Eigen::VectorXd zeta, Eigen::MatrixXd b, Eigen::MatrixXd c,
                  Eigen::MatrixXd v, Eigen::MatrixXd D, std::vector<std::string> input_names = {},
                  std::vector<std::string> output_names = {});

  /// Displacement outputs only (v = 0).
  ModalStateSpace(Eigen::VectorXd omega, Eigen::VectorXd zeta, Eigen::MatrixXd b, Eigen::MatrixXd c,
                  Eigen::MatrixXd D, std::vector<std::string> input_names = {},
                  std::vector<std::string> output_names = {});

  const Eigen::VectorXd& omega() const { return omega_; }
  const Eigen::VectorXd& zeta() const { return zeta_; }
  const Eigen::MatrixXd& b() const { return b_; }
  const Eigen::MatrixXd& c() const { return c_; }
  const Eigen::MatrixXd& v() const { return v_; }
  const Eigen::MatrixXd& D() const { return D_; }
  const std::vector<std::string>& input_names() const { return input_names_; }
  const std::vector<std::string>& output_names() const { return output_names_; }
  int num_modes() const { return static_cast<int>(omega_.size()); }
  int num_inputs() const { return static_cast<int>(b_.rows()); }
  int num_outputs() const { return static_cast<int>(c_.rows()); }

  /// Static gain G(0) = Σ_r c_r b_rᵀ/ω_r² + D (p×m).
  Eigen::MatrixXd StaticGain() const;

  /// The realization described above (2N states).
  StateSpace ToStateSpace() const;

  /// Recovers the modal form of a state-space model whose poles are all complex pairs
  /// (0 ≤ ζ < 1) and whose modes are classically damped: the input residues of every mode are
  /// in phase (a complex multiple of one real vector), as for structures with proportional
  /// damping and force inputs. The input residue b_r is scaled to the magnitude of the complex
  /// residue, so the split between b_r and (c_r, v_r) is a convention; G(s) is what is kept.
  /// @param phase_tolerance largest allowed ‖Im b_r‖/‖b_r‖ after rotation (default 1e-8).
  /// @throws std::invalid_argument if A has a real pole, a defective (repeated) mode, or a mode
  ///         with out-of-phase input residues; the message names the mode.
  static ModalStateSpace FromStateSpace(const StateSpace& ss, double phase_tolerance = 1e-8);

 private:
  Eigen::VectorXd omega_, zeta_;
  Eigen::MatrixXd b_, c_, v_, D_;
  std::vector<std::string> input_names_, output_names_;
};

}  // namespace metabeam::lti
