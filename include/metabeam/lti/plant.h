#pragma once
/// @file
/// A plant: an LTI model whose channels have roles in the control loop.

#include <optional>
#include <string>
#include <vector>

#include "metabeam/lti/frequency_evaluation.h"
#include "metabeam/lti/modal_state_space.h"
#include "metabeam/lti/state_space.h"

namespace metabeam::lti {

/// Which channels of the model are which (indices into its inputs and outputs).
///
/// Cell i (0-based) has actuator input `actuators[i]` and collocated sensor output `sensors[i]`;
/// the two lists have the same length n, the number of cells. `disturbances` (e.g. a_base) and
/// `performance` (e.g. w_tip) are optional extra channels that the control loop does not use.
struct ChannelRoles {
  std::vector<int> actuators;
  std::vector<int> sensors;
  std::vector<int> disturbances;
  std::vector<int> performance;
};

/// An LTI model with channel roles (REFERENCE.md §1). The control loop sees the n×n block
/// G(s) from `actuators` to `sensors`, G_ij: actuator j → sensor i.
///
/// A plant holds its state-space model and, when it was built in modal form, the modal model
/// too, so its frequency response is a modal sum.
class Plant {
 public:
  /// @throws std::invalid_argument if a role index is out of range, actuators and sensors
  ///         differ in length or are empty, or an index repeats within a role.
  Plant(StateSpace model, ChannelRoles roles);
  /// A plant in modal form; state_space() is its realization.
  Plant(ModalStateSpace model, ChannelRoles roles);

  const StateSpace& state_space() const { return ss_; }
  const std::optional<ModalStateSpace>& modal() const { return modal_; }
  const ChannelRoles& roles() const { return roles_; }
  /// Number of cells n (actuator–sensor pairs).
  int num_cells() const { return static_cast<int>(roles_.actuators.size()); }

  /// The n×n loop block G from actuators to sensors as a state-space model.
  StateSpace LoopModel() const;

  /// G(jω) of the n×n loop block on `grid` (modal sum for modal plants, otherwise `method`).
  FrequencyResponse LoopResponse(const FrequencyGrid& grid,
                                 EvaluationMethod method = EvaluationMethod::kHessenberg) const;
  /// The response of all channels on `grid`.
  FrequencyResponse FullResponse(const FrequencyGrid& grid,
                                 EvaluationMethod method = EvaluationMethod::kHessenberg) const;

  /// Quasi-static collocated gains G_ii^qs = G_ii(0) of the loop block (REFERENCE.md §3).
  /// For models without a low-frequency electrical high-pass this is the true DC gain.
  /// @throws std::runtime_error if A is singular (a pole at s = 0).
  Eigen::VectorXd QuasiStaticGains() const;
  /// The full n×n static loop gain G(0). @throws std::runtime_error if A is singular.
  Eigen::MatrixXd StaticLoopGain() const;

 private:
  void Validate() const;
  StateSpace ss_;
  std::optional<ModalStateSpace> modal_;
  ChannelRoles roles_;
};

}  // namespace metabeam::lti
