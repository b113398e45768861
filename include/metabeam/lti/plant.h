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

/// Per-channel SISO filters in series with a plant's core model (docs/theory.md §3): input
/// filter j acts before core input j, output filter i after core output i. An empty list means
/// no filter on that side; otherwise it has one SISO model per channel.
struct ChannelFilters {
  std::vector<StateSpace> inputs;
  std::vector<StateSpace> outputs;
};

/// An LTI model with channel roles (docs/theory.md §1). The control loop sees the n×n block
/// G(s) from `actuators` to `sensors`, G_ij: actuator j → sensor i.
///
/// A plant holds its state-space model and, when it was built in modal form, the modal model
/// too, so its frequency response is a modal sum. A modal core may carry channel filters (the
/// electrical chain); the plant is then diag(H_out) · core · diag(H_in) and its frequency
/// response the core's modal sum rescaled per channel.
class Plant {
 public:
  /// @throws std::invalid_argument if a role index is out of range, actuators and sensors
  ///         differ in length or are empty, or an index repeats within a role.
  Plant(StateSpace model, ChannelRoles roles);
  /// A plant in modal form; state_space() is its realization.
  Plant(ModalStateSpace model, ChannelRoles roles);
  /// A modal core in series with channel filters; state_space() is the series realization
  /// (states: input filters, core, output filters).
  /// @throws std::invalid_argument as above, or if a filter list has the wrong length or holds
  ///         a model that is not SISO.
  Plant(ModalStateSpace core, ChannelFilters filters, ChannelRoles roles);

  /// This plant with a declared quasi-static loop gain G^qs (n×n). Use it when G(0) is not what
  /// the sign rule and the gain limit need, e.g. with a charge amplifier, whose true G(0) is 0
  /// while G^qs is the mechanical static gain times the mid-band electrical gains
  /// (docs/theory.md §3).
  /// @throws std::invalid_argument if `qs` is not n×n or not finite.
  Plant WithQuasiStaticGain(Eigen::MatrixXd qs) const;
  /// This plant with other channel roles (same model and filters), e.g. the loop widened by a
  /// disturbance input and a performance output. A declared G^qs is kept when the number of
  /// cells is unchanged and dropped otherwise (it belongs to the old loop).
  /// @throws std::invalid_argument as the constructors.
  Plant WithRoles(ChannelRoles roles) const;
  /// The declared G^qs, if any.
  const std::optional<Eigen::MatrixXd>& declared_quasi_static_gain() const { return qs_; }

  const StateSpace& state_space() const { return ss_; }
  /// The modal model, or the modal core when the plant has channel filters.
  const std::optional<ModalStateSpace>& modal() const { return modal_; }
  const std::optional<ChannelFilters>& filters() const { return filters_; }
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

  /// Quasi-static collocated gains G_ii^qs (docs/theory.md §3): the diagonal of the declared
  /// G^qs, or else of G(0). For models without a low-frequency electrical high-pass G(0) is
  /// the quasi-static gain.
  /// @throws std::runtime_error if G(0) is needed and A is singular (a pole at s = 0).
  Eigen::VectorXd QuasiStaticGains() const;
  /// The n×n quasi-static loop gain: the declared G^qs, or else G(0).
  Eigen::MatrixXd QuasiStaticLoopGain() const;
  /// The full n×n static loop gain G(0). @throws std::runtime_error if A is singular.
  Eigen::MatrixXd StaticLoopGain() const;

 private:
  void Validate() const;
  // Multiplies G(f, i, j) by H_out[outputs[i]] · H_in[inputs[j]].
  void ApplyFilters(FrequencyResponse& G, const std::vector<int>& outputs,
                    const std::vector<int>& inputs) const;
  StateSpace ss_;
  std::optional<ModalStateSpace> modal_;
  std::optional<ChannelFilters> filters_;
  std::optional<Eigen::MatrixXd> qs_;
  ChannelRoles roles_;
};

}  // namespace metabeam::lti
