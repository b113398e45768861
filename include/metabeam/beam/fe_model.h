#pragma once
/// @file
/// Finite-element model of a piezo-laminated cantilever (docs/theory.md §2): Hermite beam elements
/// with layered sections, consistent mass, clamp at x = 0, piezo couplings, and modes.

#include <Eigen/Dense>
#include <Eigen/SparseCore>
#include <memory>
#include <vector>

#include "metabeam/beam/beam_spec.h"
#include "metabeam/beam/mesh.h"
#include "metabeam/beam/section.h"

namespace metabeam::beam {

/// The clamped FE model. DOFs are (w, θ) of nodes 1 … N−1 (node 0 is clamped), displacements
/// relative to the clamp: M q̈ + D q̇ + K q = Θ_a V + f_b a_b.
struct FeModel {
  Mesh mesh;
  Eigen::SparseMatrix<double> K;  ///< stiffness, symmetric positive definite (full storage)
  /// K assembled and kept in extended precision for static solves: with elements a few mm long
  /// on a 0.4 m beam, K's rounding alone moves static tip responses by ~1e-8 relative in double.
  Eigen::SparseMatrix<long double> K_extended;
  Eigen::SparseMatrix<double> M;  ///< consistent mass, symmetric positive definite
  /// ndof × n: column i is Θ_a of cell i, the generalized force per ceramic volt (N·m/V).
  Eigen::MatrixXd actuator_loads;
  /// n × ndof: row i is Θ_sᵀ of cell i, the sensor charge per unit DOF (C/m, C/rad).
  Eigen::MatrixXd sensor_rows;
  /// −M r: the load per unit base acceleration (r = 1 on every w DOF).
  Eigen::VectorXd base_load;
  /// The DOFs of the tip's displacement and slope.
  int tip_w = -1, tip_theta = -1;

  int num_dofs() const { return static_cast<int>(K.rows()); }
  static int WDof(int node) { return 2 * (node - 1); }
  static int ThetaDof(int node) { return 2 * (node - 1) + 1; }
};

/// K, M, the base load and the tip DOFs of `mesh` with one section per region
/// (`sections[int(region)]`); no piezo couplings.
/// @throws std::invalid_argument if the mesh has fewer than one element or a region has no
///         section.
FeModel AssembleStructure(const Mesh& mesh, const std::vector<SectionProperties>& sections);

/// The full model of `spec`: mesh, layered sections, and Θ_a, Θ_s of every cell. A voltage V on
/// a ceramic of width b_p whose mid-plane is z_m above the neutral axis gives the moment pair
/// e31 b_p z_m V (−e_θ(start) + e_θ(end)); Θ_s is built the same way with the sensor's z_m.
/// @throws SpecError if the spec is invalid.
FeModel AssembleFeModel(const BeamSpec& spec);

/// The moment-pair load M (−e_θ(start) + e_θ(end)) in a model with `dofs` DOFs (a θ at the clamp
/// is dropped).
Eigen::VectorXd MomentPair(int dofs, int start_node, int end_node, double moment);

/// Solves K x = f by sparse LDLᵀ in extended precision (one factorization, many right-hand
/// sides): static responses come out to round-off of double (docs/theory.md §2 closed forms).
class StaticSolver {
 public:
  explicit StaticSolver(const Eigen::SparseMatrix<long double>& K);
  explicit StaticSolver(const FeModel& model);
  ~StaticSolver();
  StaticSolver(StaticSolver&&) noexcept;
  Eigen::MatrixXd Solve(const Eigen::MatrixXd& f) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Mass-normalized modes: K φ_r = ω_r² M φ_r, φ_rᵀ M φ_s = δ_rs, ascending ω_r.
struct ModalBasis {
  Eigen::VectorXd omega;   ///< rad/s
  Eigen::MatrixXd shapes;  ///< ndof × count
  /// Per mode, a bound on the relative error of ω_r² from the residual of the eigensolution.
  Eigen::VectorXd relative_error;
};

/// The `count` lowest modes (1 <= count <= ndof). Small models are solved densely; larger ones by
/// shift-invert Lanczos (Spectra) on the sparse LDLᵀ factor of K.
/// @throws std::invalid_argument if count is out of range; std::runtime_error if the iterative
///         solver does not converge.
ModalBasis SolveModes(const FeModel& model, int count);

}  // namespace metabeam::beam
