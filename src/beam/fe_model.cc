#include "metabeam/beam/fe_model.h"

#include <Spectra/MatOp/SparseSymMatProd.h>
#include <Spectra/SymGEigsShiftSolver.h>
#include <fmt/format.h>

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace metabeam::beam {
namespace {

using SparseMatrix = Eigen::SparseMatrix<double>;
using Triplets = std::vector<Eigen::Triplet<long double>>;

// Element stiffness and consistent mass of a Hermite beam element (docs/theory.md §2), DOFs
// (w1, θ1, w2, θ2).
using Matrix4e = Eigen::Matrix<long double, 4, 4>;

Matrix4e ElementStiffness(long double EI, long double l) {
  Matrix4e k;
  k << 12, 6 * l, -12, 6 * l,               //
      6 * l, 4 * l * l, -6 * l, 2 * l * l,  //
      -12, -6 * l, 12, -6 * l,              //
      6 * l, 2 * l * l, -6 * l, 4 * l * l;
  return EI / (l * l * l) * k;
}

Matrix4e ElementMass(long double rhoA, long double l) {
  Matrix4e m;
  m << 156, 22 * l, 54, -13 * l,              //
      22 * l, 4 * l * l, 13 * l, -3 * l * l,  //
      54, 13 * l, 156, -22 * l,               //
      -13 * l, -3 * l * l, -22 * l, 4 * l * l;
  return rhoA * l / 420 * m;
}

// The global DOF of local DOF `k` (0..3) of the element starting at `node`, or −1 if clamped.
int GlobalDof(int node, int k) {
  const int n = node + k / 2;
  if (n == 0) return -1;
  return k % 2 == 0 ? FeModel::WDof(n) : FeModel::ThetaDof(n);
}

// y = (K − σ M)⁻¹ x for Spectra's shift-invert mode, by sparse LDLᵀ of the extended-precision
// stiffness (see FeModel::K_extended).
class ShiftInvertOp {
 public:
  using Scalar = double;
  explicit ShiftInvertOp(const FeModel& model) : model_(model) {}
  Eigen::Index rows() const { return model_.K.rows(); }
  Eigen::Index cols() const { return model_.K.cols(); }
  void set_shift(double sigma) {
    if (sigma == 0.0) {
      ldlt_.compute(model_.K_extended);
    } else {
      ldlt_.compute(Eigen::SparseMatrix<long double>(
          model_.K_extended - static_cast<long double>(sigma) * model_.M.cast<long double>()));
    }
    if (ldlt_.info() != Eigen::Success) {
      throw std::runtime_error(
          fmt::format("SolveModes(): K − {}·M could not be factorized.", sigma));
    }
  }
  void perform_op(const double* x_in, double* y_out) const {
    const Eigen::Index n = rows();
    Eigen::Map<const Eigen::VectorXd> x(x_in, n);
    Eigen::Map<Eigen::VectorXd> y(y_out, n);
    y = ldlt_.solve(Eigen::Matrix<long double, Eigen::Dynamic, 1>(x.cast<long double>()))
            .cast<double>();
  }

 private:
  const FeModel& model_;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<long double>> ldlt_;
};

// Mass-normalizes the columns of `shapes` and fixes each sign so that the tip moves upward
// (or, if the tip does not move, the largest entry is positive).
void Normalize(const FeModel& model, Eigen::MatrixXd& shapes) {
  for (Eigen::Index r = 0; r < shapes.cols(); ++r) {
    auto phi = shapes.col(r);
    phi /= std::sqrt(phi.dot(model.M * phi));
    Eigen::Index k = model.tip_w;
    if (std::abs(phi(k)) < 1e-8 * phi.cwiseAbs().maxCoeff()) phi.cwiseAbs().maxCoeff(&k);
    if (phi(k) < 0) phi = -phi;
  }
}

// Certifies each mode: one step of inverse iteration in extended precision, ψ = K⁻¹ M φ_r, and
// the residual r = K ψ − ρ M ψ of its Rayleigh quotient ρ. For the symmetric-definite pencil
// (K, M) some eigenvalue lies within ‖r‖_{M⁻¹} / ‖ψ‖_M of ρ (Parlett, The Symmetric Eigenvalue
// Problem, §15). The solve's rounding enters r, so the bound grows with the conditioning of K:
// it is what tells a trustworthy eigensolution from one that a too fine mesh has spoiled.
void RefineAndBound(const FeModel& model, ModalBasis& basis) {
  using Vector = Eigen::Matrix<long double, Eigen::Dynamic, 1>;
  const Eigen::SparseMatrix<long double> M = model.M.cast<long double>();
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<long double>> mass(M), stiffness(model.K_extended);
  basis.relative_error = Eigen::VectorXd::Constant(basis.omega.size(), 0.0);
  for (Eigen::Index r = 0; r < basis.shapes.cols(); ++r) {
    const Vector phi = basis.shapes.col(r).cast<long double>();
    const Vector psi = stiffness.solve(M * phi);
    const Vector Kpsi = model.K_extended * psi, Mpsi = M * psi;
    const long double mm = psi.dot(Mpsi), rho = psi.dot(Kpsi) / mm;
    const Vector res = Kpsi - rho * Mpsi;
    const long double bound = std::sqrt(std::max(0.0L, res.dot(mass.solve(res))) / mm);
    basis.relative_error(r) =
        rho > 0.0L ? static_cast<double>(bound / rho) : std::numeric_limits<double>::infinity();
  }
}

}  // namespace

struct StaticSolver::Impl {
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<long double>> ldlt;
};

StaticSolver::StaticSolver(const Eigen::SparseMatrix<long double>& K)
    : impl_(std::make_unique<Impl>()) {
  impl_->ldlt.compute(K);
  if (impl_->ldlt.info() != Eigen::Success) {
    throw std::runtime_error("StaticSolver(): K could not be factorized (is the beam clamped?).");
  }
}
StaticSolver::StaticSolver(const FeModel& model) : StaticSolver(model.K_extended) {}
StaticSolver::~StaticSolver() = default;
StaticSolver::StaticSolver(StaticSolver&&) noexcept = default;

Eigen::MatrixXd StaticSolver::Solve(const Eigen::MatrixXd& f) const {
  using Extended = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
  const Extended x = impl_->ldlt.solve(Extended(f.cast<long double>()));
  return x.cast<double>();
}

FeModel AssembleStructure(const Mesh& mesh, const std::vector<SectionProperties>& sections) {
  if (mesh.num_elements() < 1 || mesh.num_nodes() != mesh.num_elements() + 1) {
    throw std::invalid_argument(
        fmt::format("AssembleStructure(): the mesh needs at least one element and one more node "
                    "than elements; got {} elements and {} nodes.",
                    mesh.num_elements(), mesh.num_nodes()));
  }
  const int dofs = 2 * (mesh.num_nodes() - 1);
  Triplets k_entries, m_entries;
  k_entries.reserve(16 * static_cast<size_t>(mesh.num_elements()));
  m_entries.reserve(16 * static_cast<size_t>(mesh.num_elements()));
  for (int e = 0; e < mesh.num_elements(); ++e) {
    const auto region = static_cast<size_t>(mesh.region[e]);
    if (region >= sections.size()) {
      throw std::invalid_argument(fmt::format(
          "AssembleStructure(): element {} has region {} but only {} sections were given.", e,
          region, sections.size()));
    }
    const long double l = static_cast<long double>(mesh.x[e + 1]) - mesh.x[e];
    if (!(l > 0.0L)) {
      throw std::invalid_argument(fmt::format(
          "AssembleStructure(): element {} has length {} (nodes must increase).", e, l));
    }
    const Matrix4e ke = ElementStiffness(sections[region].EI, l);
    const Matrix4e me = ElementMass(sections[region].rhoA, l);
    for (int a = 0; a < 4; ++a) {
      const int ga = GlobalDof(e, a);
      if (ga < 0) continue;
      for (int b = 0; b < 4; ++b) {
        const int gb = GlobalDof(e, b);
        if (gb < 0) continue;
        k_entries.emplace_back(ga, gb, ke(a, b));
        m_entries.emplace_back(ga, gb, me(a, b));
      }
    }
  }
  FeModel model;
  model.mesh = mesh;
  model.K_extended.resize(dofs, dofs);
  Eigen::SparseMatrix<long double> M(dofs, dofs);
  model.K_extended.setFromTriplets(k_entries.begin(), k_entries.end());
  M.setFromTriplets(m_entries.begin(), m_entries.end());
  model.K = model.K_extended.cast<double>();
  model.M = M.cast<double>();
  // −M r with r = 1 on every w, the clamp's included (it moves with the base): assembled per
  // element, so that the first element's coupling to the clamp node is kept.
  model.base_load = Eigen::VectorXd::Zero(dofs);
  for (int e = 0; e < mesh.num_elements(); ++e) {
    const Matrix4e me = ElementMass(sections[static_cast<size_t>(mesh.region[e])].rhoA,
                                    static_cast<long double>(mesh.x[e + 1]) - mesh.x[e]);
    for (int a = 0; a < 4; ++a) {
      if (const int g = GlobalDof(e, a); g >= 0)
        model.base_load(g) -= static_cast<double>(me(a, 0) + me(a, 2));
    }
  }
  model.tip_w = FeModel::WDof(mesh.num_nodes() - 1);
  model.tip_theta = FeModel::ThetaDof(mesh.num_nodes() - 1);
  model.actuator_loads.resize(dofs, 0);
  model.sensor_rows.resize(0, dofs);
  return model;
}

Eigen::VectorXd MomentPair(int dofs, int start_node, int end_node, double moment) {
  Eigen::VectorXd f = Eigen::VectorXd::Zero(dofs);
  if (start_node > 0) f(FeModel::ThetaDof(start_node)) -= moment;
  if (end_node > 0) f(FeModel::ThetaDof(end_node)) += moment;
  return f;
}

FeModel AssembleFeModel(const BeamSpec& spec) {
  const Mesh mesh = BuildMesh(spec);  // validates
  const PatchSections s = PatchSectionsOf(spec);
  FeModel model = AssembleStructure(mesh, {s.bare, s.laminate, s.ceramic});
  const int n = spec.num_cells(), dofs = model.num_dofs();
  const double e31b = spec.patch.ceramic.e31() * spec.patch.ceramic.width;
  model.actuator_loads.resize(dofs, n);
  model.sensor_rows.resize(n, dofs);
  for (int i = 0; i < n; ++i) {
    const int a = mesh.ceramic_start[i], b = mesh.ceramic_end[i];
    const double k = spec.coupling(i);
    model.actuator_loads.col(i) = MomentPair(dofs, a, b, k * e31b * s.actuator_z);
    model.sensor_rows.row(i) = MomentPair(dofs, a, b, k * e31b * s.sensor_z).transpose();
  }
  return model;
}

ModalBasis SolveModes(const FeModel& model, int count) {
  const int dofs = model.num_dofs();
  if (count < 1 || count > dofs) {
    throw std::invalid_argument(fmt::format(
        "SolveModes(): count must be in [1, {}] (the number of DOFs); got {}.", dofs, count));
  }
  ModalBasis basis;
  const int ncv = std::min(dofs, std::max(2 * count + 1, count + 20));
  if (dofs <= 80 || ncv >= dofs) {
    // Solve M φ = μ K φ (μ = 1/ω²) so that the lowest modes are the best conditioned: a
    // Cholesky factor of M would leave them with an absolute error of eps·ω_max².
    // Small models, or most of the modes of a model: dense, in extended precision like the
    // static solves.
    using Extended = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
    const Extended K(model.K_extended), M(model.M.cast<long double>());
    Eigen::GeneralizedSelfAdjointEigenSolver<Extended> eig(M, K);
    if (eig.info() != Eigen::Success)
      throw std::runtime_error("SolveModes(): the dense eigensolver failed.");
    basis.omega.resize(count);
    basis.shapes.resize(dofs, count);
    for (int r = 0; r < count; ++r) {
      const Eigen::Index k = dofs - 1 - r;  // μ ascending: the largest μ is the lowest mode
      basis.omega(r) = static_cast<double>(1.0L / std::sqrt(eig.eigenvalues()(k)));
      basis.shapes.col(r) = eig.eigenvectors().col(k).cast<double>();
    }
  } else {
    ShiftInvertOp op(model);
    Spectra::SparseSymMatProd<double> mass(model.M);
    Spectra::SymGEigsShiftSolver<ShiftInvertOp, Spectra::SparseSymMatProd<double>,
                                 Spectra::GEigsMode::ShiftInvert>
        eigs(op, mass, count, ncv, 0.0);
    eigs.init();
    eigs.compute(Spectra::SortRule::LargestMagn, 1000, 1e-13);
    if (eigs.info() != Spectra::CompInfo::Successful) {
      throw std::runtime_error(
          fmt::format("SolveModes(): the Lanczos iteration for {} modes of {} DOFs did not "
                      "converge.",
                      count, dofs));
    }
    const Eigen::VectorXd lambda = eigs.eigenvalues();
    const Eigen::MatrixXd vectors = eigs.eigenvectors();
    std::vector<int> order(static_cast<size_t>(count));
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return lambda(a) < lambda(b); });
    basis.omega.resize(count);
    basis.shapes.resize(dofs, count);
    for (int r = 0; r < count; ++r) {
      basis.omega(r) = std::sqrt(std::max(lambda(order[r]), 0.0));
      basis.shapes.col(r) = vectors.col(order[r]);
    }
  }
  Normalize(model, basis.shapes);
  RefineAndBound(model, basis);
  return basis;
}

}  // namespace metabeam::beam
