#include "metabeam/beam/twin.h"

#include <fmt/format.h>

#include <Eigen/SparseCholesky>
#include <cmath>
#include <numbers>

#include "metabeam/beam/fe_model.h"

namespace metabeam::beam {
namespace {

// The number of eigenvalues of K φ = λ M φ below `sigma`: the negative pivots of an LDLᵀ of
// K − σM (Sylvester's law of inertia).
int SturmCount(const FeModel& fe, double sigma) {
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(
      Eigen::SparseMatrix<double>(fe.K - sigma * fe.M));
  if (ldlt.info() != Eigen::Success) {
    const Eigen::MatrixXd K(fe.K), M(fe.M);
    const Eigen::VectorXd lambda =
        Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd>(K, M, Eigen::EigenvaluesOnly)
            .eigenvalues();
    return static_cast<int>((lambda.array() < sigma).count());
  }
  return static_cast<int>((ldlt.vectorD().array() < 0.0).count());
}

// Refuses an eigensolution that rounding has spoiled: elements far shorter than needed make K so
// ill-conditioned (its condition number grows like (L/h)³) that the lowest modes come out wrong
// with no other sign. ModalBasis::relative_error bounds each ω_r² from its residual.
void CheckModeAccuracy(const BeamSpec& spec, const ModalBasis& basis) {
  Eigen::Index worst = 0;
  const double bound = basis.relative_error.maxCoeff(&worst);
  if (bound <= kModeAccuracy) return;
  // The bound grows about like h⁻⁴ (docs/theory.md §2.10): the element length that would meet it.
  const double suggested = spec.mesh.max_element_length * std::pow(bound / kModeAccuracy, 0.25);
  // Where the lowest modes are certain and the count comes from the cutoff, the cutoff asks for
  // modes near the mesh's own limit (e.g. analysis.f_stop_hz = 1e12 keeps every mode): that
  // key is the one to change, or the count.
  Eigen::Index first = 0;
  while (basis.relative_error[first] <= kModeAccuracy) ++first;
  if (!spec.modes.count && first > 0) {
    throw SpecError(
        "analysis.f_stop_hz",
        fmt::format("analysis.f_stop_hz = {:g} keeps the modes below modes.cutoff_factor × "
                    "f_stop_hz = {:.6g} Hz, and mode {} ({:.6g} Hz) is certain only to ±{:.2g} % "
                    "in ω², more than the {:g} % required (modes 1–{}, up to {:.6g} Hz, are "
                    "certain); lower analysis.f_stop_hz or modes.cutoff_factor, set "
                    "modes.count <= {}, or use elements of at least about {:.2g} mm.",
                    spec.modes.frequency_of_interest_hz,
                    spec.modes.cutoff_factor * spec.modes.frequency_of_interest_hz, first + 1,
                    basis.omega(first) / (2.0 * std::numbers::pi),
                    100.0 * basis.relative_error[first], 100.0 * kModeAccuracy, first,
                    basis.omega(first - 1) / (2.0 * std::numbers::pi), first, suggested / 1e-3));
  }
  throw SpecError(
      "mesh.max_element_mm",
      fmt::format("mesh.max_element_mm = {:g} makes the stiffness matrix too ill-conditioned for "
                  "the modes: mode {} ({:.6g} Hz) is certain only to ±{:.2g} % in ω², more than "
                  "the {:g} % required; use elements of at least about {:.2g} mm.",
                  spec.mesh.max_element_length / 1e-3, worst + 1,
                  basis.omega(worst) / (2.0 * std::numbers::pi), 100.0 * bound,
                  100.0 * kModeAccuracy, suggested / 1e-3));
}

int ModeCount(const BeamSpec& spec, const FeModel& fe) {
  const int dofs = fe.num_dofs();
  if (spec.modes.count) {
    if (*spec.modes.count > dofs) {
      throw SpecError("modes.count",
                      fmt::format("modes.count must be <= {}, the number of DOFs of the mesh "
                                  "(refine mesh.max_element_mm for more); got {}.",
                                  dofs, *spec.modes.count));
    }
    return *spec.modes.count;
  }
  const double cutoff =
      2 * std::numbers::pi * spec.modes.cutoff_factor * spec.modes.frequency_of_interest_hz;
  const int below = SturmCount(fe, cutoff * cutoff);
  return std::clamp(std::max(below, spec.modes.min_per_cell * spec.num_cells()), 1, dofs);
}

std::vector<std::string> Names(const char* stem, int n, std::vector<std::string> extra) {
  std::vector<std::string> names;
  for (int i = 1; i <= n; ++i) names.push_back(fmt::format("{}{}", stem, i));
  names.insert(names.end(), extra.begin(), extra.end());
  return names;
}

lti::StateSpace Gain(double k, const std::string& in, const std::string& out) {
  return lti::StateSpace(Eigen::MatrixXd(0, 0), Eigen::MatrixXd(0, 1), Eigen::MatrixXd(1, 0),
                         Eigen::MatrixXd::Constant(1, 1, k), {in}, {out});
}

}  // namespace

int SelectedModeCount(const BeamSpec& spec) { return ModeCount(spec, AssembleFeModel(spec)); }

Twin BuildTwin(const BeamSpec& spec) {
  const FeModel fe = AssembleFeModel(spec);  // validates
  const int n = spec.num_cells(), dofs = fe.num_dofs();
  const int modes = ModeCount(spec, fe);
  const ModalBasis basis = SolveModes(fe, modes);
  CheckModeAccuracy(spec, basis);
  const Eigen::MatrixXd& Phi = basis.shapes;

  Eigen::VectorXd zeta = Eigen::VectorXd::Constant(modes, spec.damping.zeta);
  std::vector<std::string> notes;
  for (const auto& [mode, z] : spec.damping.per_mode) {
    if (mode <= modes) {
      zeta(mode - 1) = z;
    } else {
      notes.push_back(fmt::format(
          "damping.modes: the override for mode {} is not used; the model keeps {} modes.", mode,
          modes));
    }
  }

  // Loads F (ndof × m) and displacement-type outputs O (p_d × ndof).
  const int m = n + 1;
  Eigen::MatrixXd F(dofs, m);
  F << fe.actuator_loads, fe.base_load;
  Eigen::MatrixXd O(n + 1, dofs);
  O.topRows(n) = fe.sensor_rows;
  O.row(n) = Eigen::RowVectorXd::Unit(dofs, fe.tip_w);

  const Eigen::MatrixXd b = (Phi.transpose() * F).transpose();  // m × N
  const Eigen::MatrixXd c_disp = O * Phi;                       // (n+1) × N
  const StaticSolver statics(fe);
  const Eigen::MatrixXd KinvF = statics.Solve(F);
  const Eigen::VectorXd inv_omega2 = basis.omega.array().square().inverse();
  const Eigen::MatrixXd D_disp = O * KinvF - c_disp * inv_omega2.asDiagonal() * b.transpose();

  // Outputs: Q1..Qn, w_tip (displacement type), a_tip (absolute acceleration).
  Eigen::MatrixXd c(n + 2, modes), v = Eigen::MatrixXd::Zero(n + 2, modes), D(n + 2, m);
  c.topRows(n + 1) = c_disp;
  D.topRows(n + 1) = D_disp;
  const Eigen::RowVectorXd phi_tip = Phi.row(fe.tip_w);
  c.row(n + 1) = -(phi_tip.array() * basis.omega.transpose().array().square()).matrix();
  v.row(n + 1) =
      -(2 * phi_tip.array() * zeta.transpose().array() * basis.omega.transpose().array()).matrix();
  D.row(n + 1) = phi_tip * b.transpose();
  D(n + 1, n) += 1.0;

  const double Cp = PatchCapacitance(spec);
  const SensorFilter sensor = SensorFilter::Of(spec.electrical, Cp);
  const double ka = spec.electrical.actuator_amplifier.gain;

  lti::ModalStateSpace mechanical(basis.omega, zeta, b, c, v, D, Names("Vp", n, {"a_base"}),
                                  Names("Q", n, {"w_tip", "a_tip"}));
  const std::vector<std::string> inputs = Names("Va", n, {"a_base"});
  const std::vector<std::string> outputs = Names("Vs", n, {"w_tip", "a_tip"});
  lti::ChannelFilters filters;
  for (int j = 0; j < n; ++j) filters.inputs.push_back(Gain(ka, inputs[j], inputs[j]));
  filters.inputs.push_back(Gain(1.0, "a_base", "a_base"));
  for (int i = 0; i < n; ++i)
    filters.outputs.push_back(sensor.ToStateSpace(outputs[i], outputs[i]));
  filters.outputs.push_back(Gain(1.0, "w_tip", "w_tip"));
  filters.outputs.push_back(Gain(1.0, "a_tip", "a_tip"));

  lti::ChannelRoles roles;
  for (int i = 0; i < n; ++i) {
    roles.actuators.push_back(i);
    roles.sensors.push_back(i);
  }
  roles.disturbances = {n};
  roles.performance = {n, n + 1};

  const Eigen::MatrixXd mech_static = fe.sensor_rows * KinvF.leftCols(n);
  const Eigen::MatrixXd qs = sensor.passband_gain() * ka * mech_static;
  lti::Plant plant =
      lti::Plant(lti::ModalStateSpace(basis.omega, zeta, b, c, v, D, inputs, outputs),
                 std::move(filters), std::move(roles))
          .WithQuasiStaticGain(qs);

  const int nodes = fe.mesh.num_nodes();
  Eigen::VectorXd node_x(nodes);
  Eigen::MatrixXd shapes = Eigen::MatrixXd::Zero(nodes, modes);  // node 0 is clamped
  for (int k = 0; k < nodes; ++k) {
    node_x(k) = fe.mesh.x[static_cast<size_t>(k)];
    if (k > 0) shapes.row(k) = Phi.row(FeModel::WDof(k));
  }

  Eigen::MatrixXd slope(modes, n);
  for (int i = 0; i < n; ++i) {
    const int a = fe.mesh.ceramic_start[i], e = fe.mesh.ceramic_end[i];
    for (int r = 0; r < modes; ++r) {
      const double end = Phi(FeModel::ThetaDof(e), r);
      const double start = a > 0 ? Phi(FeModel::ThetaDof(a), r) : 0.0;
      slope(r, i) = end - start;
    }
  }

  return Twin{spec,
              PatchSectionsOf(spec),
              fe.mesh.num_nodes(),
              dofs,
              std::move(mechanical),
              std::move(plant),
              sensor,
              ka,
              Cp,
              basis.omega / (2 * std::numbers::pi),
              zeta,
              std::move(slope),
              mech_static,
              qs,
              std::move(notes),
              std::move(node_x),
              std::move(shapes)};
}

}  // namespace metabeam::beam
