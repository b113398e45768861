#pragma once
/// @file
/// Exact zero-order-hold discretization of plants (docs/theory.md §7): inputs held between samples.

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "metabeam/lti/modal_state_space.h"
#include "metabeam/lti/state_space.h"

namespace metabeam::digital {

/// x[k+1] = Φ x[k] + Γ u[k],  y[k] = C x[k] + D u[k], at the sample rate fs_hz.
struct DiscreteStateSpace {
  Eigen::MatrixXd Phi, Gamma, C, D;
  double fs_hz = 0.0;
  std::vector<std::string> input_names, output_names;
  int num_states() const { return static_cast<int>(Phi.rows()); }
};

/// ZOH of a general model by the exponential of the augmented matrix [A B; 0 0]·T
/// (scaling and squaring): Φ = e^{AT}, Γ = ∫₀ᵀ e^{Aτ} dτ B.
/// @throws std::invalid_argument if fs_hz <= 0.
DiscreteStateSpace DiscretizeZoh(const lti::StateSpace& model, double fs_hz);

/// ZOH of a modal model, mode by mode in closed form (each 2×2 block of
/// ModalStateSpace::ToStateSpace()), the same states and outputs as that realization.
/// @throws std::invalid_argument if fs_hz <= 0.
DiscreteStateSpace DiscretizeZoh(const lti::ModalStateSpace& model, double fs_hz);

}  // namespace metabeam::digital
