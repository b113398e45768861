#include "metabeam/lti/plant.h"

#include <fmt/format.h>

#include <set>
#include <stdexcept>
#include <tuple>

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

// The static gain D − C A⁻¹ B of a SISO filter.
double FilterStaticGain(const StateSpace& f) {
  if (f.num_states() == 0) return f.D()(0, 0);
  // A pole at s = 0 (an integrator) has no static gain; a least-squares "solution" of the
  // singular system would give a finite, wrong one.
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(f.A());
  if (!lu.isInvertible()) {
    throw std::runtime_error(
        "Plant::StaticLoopGain(): a channel filter has a pole at s = 0; the static gain is "
        "infinite.");
  }
  return (f.D() - f.C() * lu.solve(f.B()))(0, 0);
}

// The series realization input filters → core → output filters.
StateSpace SeriesRealization(const StateSpace& core, const ChannelFilters& filters) {
  const int m = core.num_inputs(), p = core.num_outputs(), n = core.num_states();
  auto block = [](const std::vector<StateSpace>& list, int channels) {
    int states = 0;
    for (const StateSpace& f : list) states += f.num_states();
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(states, states),
                    B = Eigen::MatrixXd::Zero(states, channels),
                    C = Eigen::MatrixXd::Zero(channels, states),
                    D = Eigen::MatrixXd::Identity(channels, channels);
    int at = 0;
    for (int k = 0; k < static_cast<int>(list.size()); ++k) {
      const StateSpace& f = list[k];
      const int s = f.num_states();
      A.block(at, at, s, s) = f.A();
      B.block(at, k, s, 1) = f.B();
      C.block(k, at, 1, s) = f.C();
      D(k, k) = f.D()(0, 0);
      at += s;
    }
    return std::tuple{A, B, C, D};
  };
  const auto [Ai, Bi, Ci, Di] = block(filters.inputs, m);
  const auto [Ao, Bo, Co, Do] = block(filters.outputs, p);
  const int ni = static_cast<int>(Ai.rows()), no = static_cast<int>(Ao.rows()), total = ni + n + no;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(total, total), B(total, m), C(p, total);
  A.block(0, 0, ni, ni) = Ai;
  A.block(ni, 0, n, ni) = core.B() * Ci;
  A.block(ni, ni, n, n) = core.A();
  A.block(ni + n, 0, no, ni) = Bo * core.D() * Ci;
  A.block(ni + n, ni, no, n) = Bo * core.C();
  A.block(ni + n, ni + n, no, no) = Ao;
  B << Bi, core.B() * Di, Bo * core.D() * Di;
  C << Do * core.D() * Ci, Do * core.C(), Co;
  return StateSpace(A, B, C, Do * core.D() * Di, core.input_names(), core.output_names());
}

// `filters` after checking that each list is empty or has one SISO model per channel.
const ChannelFilters& CheckedFilters(const ChannelFilters& filters, const ModalStateSpace& core) {
  auto check = [](const std::vector<StateSpace>& list, int channels, const char* side) {
    if (!list.empty() && static_cast<int>(list.size()) != channels) {
      throw std::invalid_argument(
          fmt::format("Plant(): {} filters must be empty or one per channel ({}); got {}.", side,
                      channels, list.size()));
    }
    for (size_t k = 0; k < list.size(); ++k) {
      if (list[k].num_inputs() != 1 || list[k].num_outputs() != 1) {
        throw std::invalid_argument(
            fmt::format("Plant(): {} filter {} must be SISO; got {} inputs and {} outputs.", side,
                        k, list[k].num_inputs(), list[k].num_outputs()));
      }
    }
  };
  check(filters.inputs, core.num_inputs(), "input");
  check(filters.outputs, core.num_outputs(), "output");
  return filters;
}

// Each filter's response on `grid` (F values), or ones if there is no filter list.
std::vector<Eigen::VectorXcd> FilterResponses(const std::vector<StateSpace>& list, int channels,
                                              const FrequencyGrid& grid) {
  std::vector<Eigen::VectorXcd> out;
  for (int k = 0; k < channels; ++k) {
    if (list.empty()) {
      out.push_back(Eigen::VectorXcd::Ones(grid.size()));
    } else {
      out.push_back(EvaluateFrequencyResponse(list[k], grid).Channel(0, 0));
    }
  }
  return out;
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

Plant::Plant(ModalStateSpace core, ChannelFilters filters, ChannelRoles roles)
    : ss_(SeriesRealization(core.ToStateSpace(), CheckedFilters(filters, core))),
      modal_(std::move(core)),
      filters_(std::move(filters)),
      roles_(std::move(roles)) {
  Validate();
}

Plant Plant::WithQuasiStaticGain(Eigen::MatrixXd qs) const {
  if (qs.rows() != num_cells() || qs.cols() != num_cells() || !qs.allFinite()) {
    throw std::invalid_argument(
        fmt::format("Plant::WithQuasiStaticGain(): G^qs must be a finite {}×{} matrix; got {}×{}.",
                    num_cells(), num_cells(), qs.rows(), qs.cols()));
  }
  Plant out = *this;
  out.qs_ = std::move(qs);
  return out;
}

Plant Plant::WithRoles(ChannelRoles roles) const {
  Plant out = *this;
  out.roles_ = std::move(roles);
  out.Validate();
  if (out.qs_ && out.qs_->rows() != out.num_cells()) out.qs_.reset();
  return out;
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
    FrequencyResponse G = EvaluateFrequencyResponse(
        ModalStateSpace(m.omega(), m.zeta(), b, c, v, D, std::move(in), std::move(out)), grid);
    if (filters_) ApplyFilters(G, roles_.sensors, roles_.actuators);
    return G;
  }
  return EvaluateFrequencyResponse(LoopModel(), grid, method);
}

FrequencyResponse Plant::FullResponse(const FrequencyGrid& grid, EvaluationMethod method) const {
  if (modal_) {
    FrequencyResponse G = EvaluateFrequencyResponse(*modal_, grid);
    if (filters_) {
      std::vector<int> outputs(static_cast<size_t>(ss_.num_outputs())),
          inputs(static_cast<size_t>(ss_.num_inputs()));
      for (size_t i = 0; i < outputs.size(); ++i) outputs[i] = static_cast<int>(i);
      for (size_t j = 0; j < inputs.size(); ++j) inputs[j] = static_cast<int>(j);
      ApplyFilters(G, outputs, inputs);
    }
    return G;
  }
  return EvaluateFrequencyResponse(ss_, grid, method);
}

void Plant::ApplyFilters(FrequencyResponse& G, const std::vector<int>& outputs,
                         const std::vector<int>& inputs) const {
  const FrequencyGrid& grid = G.grid();
  const auto all_out = FilterResponses(filters_->outputs, ss_.num_outputs(), grid);
  const auto all_in = FilterResponses(filters_->inputs, ss_.num_inputs(), grid);
  for (int k = 0; k < G.num_frequencies(); ++k) {
    auto Gk = G.Matrix(k);
    for (Eigen::Index j = 0; j < Gk.cols(); ++j) {
      for (Eigen::Index i = 0; i < Gk.rows(); ++i)
        Gk(i, j) *= all_out[outputs[i]](k) * all_in[inputs[j]](k);
    }
  }
}

Eigen::MatrixXd Plant::StaticLoopGain() const {
  if (modal_) {
    const Eigen::MatrixXd G0 = modal_->StaticGain();
    Eigen::MatrixXd out(num_cells(), num_cells());
    for (int i = 0; i < num_cells(); ++i) {
      for (int j = 0; j < num_cells(); ++j) {
        const int r = roles_.sensors[i], c = roles_.actuators[j];
        out(i, j) = G0(r, c);
        if (filters_ && !filters_->outputs.empty())
          out(i, j) *= FilterStaticGain(filters_->outputs[r]);
        if (filters_ && !filters_->inputs.empty())
          out(i, j) *= FilterStaticGain(filters_->inputs[c]);
      }
    }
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

Eigen::MatrixXd Plant::QuasiStaticLoopGain() const { return qs_ ? *qs_ : StaticLoopGain(); }

Eigen::VectorXd Plant::QuasiStaticGains() const { return QuasiStaticLoopGain().diagonal(); }

}  // namespace metabeam::lti
