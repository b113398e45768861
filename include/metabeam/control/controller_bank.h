#pragma once
/// @file
/// A bank of decentralized controllers, one per unit cell.

#include <Eigen/Dense>
#include <vector>

#include "metabeam/control/resonant_low_pass.h"
#include "metabeam/lti/frequency_grid.h"
#include "metabeam/lti/frequency_response.h"
#include "metabeam/lti/state_space.h"

namespace metabeam::control {

/// C(s) = diag(C_1(s), …, C_n(s)) (paper §2.5): cell i's controller reads sensor i and drives
/// actuator i, with no coupling between cells.
class ControllerBank {
 public:
  /// n copies of one controller (the paper's identical-controller case).
  /// @throws std::invalid_argument if n < 1 or the controller is invalid.
  static ControllerBank Identical(int n, const ResonantLowPass& law);
  /// One controller per cell, in cell order.
  /// @throws std::invalid_argument if the list is empty or an entry is invalid (names the cell).
  static ControllerBank PerCell(std::vector<ResonantLowPass> laws);

  int size() const { return static_cast<int>(laws_.size()); }
  const ResonantLowPass& operator[](int i) const { return laws_[i]; }
  const std::vector<ResonantLowPass>& laws() const { return laws_; }

  /// True when every cell has exactly the same parameters.
  bool IsIdentical() const;
  /// True when cells `first`…n−1 have exactly the same parameters.
  bool IsIdenticalFrom(int first) const;
  /// True when every cell has the same law (exactly the same ζ and ω_c), whatever its gain and
  /// sign: C(s) = h(s)·diag(σ_i g_i) with one h.
  bool HasCommonLaw() const;

  /// C_i(jω_k) as an F×n matrix: column i is cell i over the grid.
  Eigen::MatrixXcd Evaluate(const lti::FrequencyGrid& grid) const;
  /// The same into `out`, which is resized only if its shape differs (no allocation on reuse).
  void Evaluate(const lti::FrequencyGrid& grid, Eigen::MatrixXcd* out) const;
  /// The n×n diagonal response C(jω) as a cube (off-diagonal entries zero).
  lti::FrequencyResponse FrequencyResponse(const lti::FrequencyGrid& grid) const;
  /// Block-diagonal state-space realization (2n states, n inputs y_i, n outputs C_i y_i).
  lti::StateSpace ToStateSpace() const;
  /// A bank with every gain multiplied by `scale`.
  ControllerBank WithGainScaled(double scale) const;
  /// The gain direction d/‖d‖∞ of the signed gains d_i = σ_i g_i, with ‖d‖∞ in *largest (all
  /// entries 0 when every gain is 0): the banks with gains κ·g, κ > 0, share it.
  std::vector<double> GainDirection(double* largest) const;

 private:
  explicit ControllerBank(std::vector<ResonantLowPass> laws) : laws_(std::move(laws)) {}
  std::vector<ResonantLowPass> laws_;
};

/// Whether two gain directions (ControllerBank::GainDirection) are the same up to the rounding
/// of scaling a bank: a bank κ·g normalized by its largest gain differs from g's direction by a
/// few ulps per entry, so entries agree within 4ε of the larger magnitude (which also makes
/// their signs agree). False when the lengths differ.
bool SameGainDirection(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace metabeam::control
