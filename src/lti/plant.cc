#include "metabeam/lti/plant.h"

#include <fmt/format.h>

#include <set>
#include <stdexcept>

namespace metabeam::lti {
namespace {

void CheckRole(const std::vector<int>& indices, int limit, const char* role, const char* kind) {
  std::set<int> seen;
  for (size_t k = 0; k < indices.size(); ++k) {
    if (indices[k] < 0 || indices[k] >= limit) {
      throw std::invalid_argument(
          fmt::format("Plant(): {}[{}] must be an {} index in [0, {}); got {}.", role, k, kind,
                      limit, indices[k]));
    }
    if (!seen.insert(indices[k]).second) {
      throw std::invalid_argument(
          fmt::format("Plant(): {} must not repeat an index; {} appears twice.", role, indices[k]));
    }
  }
}

}  // namespace

Plant::Plant(StateSpace model, ChannelRoles roles)
    : ss_(std::move(model)), roles_(std::move(roles)) {
  Validate();
}

Plant::Plant(ModalStateSpace model, ChannelRoles roles)
    : ss_(model.ToStateSpace()), modal_(std::move(model)), roles_(std::move(roles)) {
  Validate();
}

void Plant::Validate() const {
  if (roles_.actuators.empty()) {
    throw std::invalid_argument("Plant(): actuators must list at least one input index.");
  }
  if (roles_.actuators.size() != roles_.sensors.size()) {
    throw std::invalid_argument(fmt::format(
        "Plant(): actuators and sensors must pair up (actuator i with sensor i); got {} "
        "actuators and {} sensors.",
        roles_.actuators.size(), roles_.sensors.size()));
  }
  CheckRole(roles_.actuators, ss_.num_inputs(), "actuators", "input");
  CheckRole(roles_.sensors, ss_.num_outputs(), "sensors", "output");
  CheckRole(roles_.disturbances, ss_.num_inputs(), "disturbances", "input");
  CheckRole(roles_.performance, ss_.num_outputs(), "performance", "output");
}

StateSpace Plant::LoopModel() const { return ss_.Select(roles_.sensors, roles_.actuators); }

FrequencyResponse Plant::LoopResponse(const FrequencyGrid& grid, EvaluationMethod method) const {
  if (modal_) {
    // Evaluating only the loop block keeps the modal sum at n×n per frequency.
    const auto& m = *modal_;
    Eigen::MatrixXd b(roles_.actuators.size(), m.num_modes());
    Eigen::MatrixXd c(roles_.sensors.size(), m.num_modes()),
        v(roles_.sensors.size(), m.num_modes());
    Eigen::MatrixXd D(roles_.sensors.size(), roles_.actuators.size());
    std::vector<std::string> in, out;
    for (size_t j = 0; j < roles_.actuators.size(); ++j) {
      b.row(j) = m.b().row(roles_.actuators[j]);
      in.push_back(m.input_names()[roles_.actuators[j]]);
    }
    for (size_t i = 0; i < roles_.sensors.size(); ++i) {
      c.row(i) = m.c().row(roles_.sensors[i]);
      v.row(i) = m.v().row(roles_.sensors[i]);
      out.push_back(m.output_names()[roles_.sensors[i]]);
      for (size_t j = 0; j < roles_.actuators.size(); ++j)
        D(i, j) = m.D()(roles_.sensors[i], roles_.actuators[j]);
    }
    return EvaluateFrequencyResponse(
        ModalStateSpace(m.omega(), m.zeta(), b, c, v, D, std::move(in), std::move(out)), grid);
  }
  return EvaluateFrequencyResponse(LoopModel(), grid, method);
}

FrequencyResponse Plant::FullResponse(const FrequencyGrid& grid, EvaluationMethod method) const {
  if (modal_) return EvaluateFrequencyResponse(*modal_, grid);
  return EvaluateFrequencyResponse(ss_, grid, method);
}

Eigen::MatrixXd Plant::StaticLoopGain() const {
  if (modal_) {
    const Eigen::MatrixXd G0 = modal_->StaticGain();
    Eigen::MatrixXd out(num_cells(), num_cells());
    for (int i = 0; i < num_cells(); ++i)
      for (int j = 0; j < num_cells(); ++j) out(i, j) = G0(roles_.sensors[i], roles_.actuators[j]);
    return out;
  }
  const StateSpace loop = LoopModel();
  if (loop.num_states() == 0) return loop.D();
  Eigen::FullPivLU<Eigen::MatrixXd> lu(loop.A());
  if (!lu.isInvertible()) {
    throw std::runtime_error(
        "Plant::StaticLoopGain(): A is singular (a pole at s = 0); the static gain is infinite.");
  }
  return loop.D() - loop.C() * lu.solve(loop.B());
}

Eigen::VectorXd Plant::QuasiStaticGains() const { return StaticLoopGain().diagonal(); }

}  // namespace metabeam::lti
