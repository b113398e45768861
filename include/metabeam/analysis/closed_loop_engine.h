#pragma once
/// @file
/// Fast closed-loop evaluation of many controller settings on one plant response.

#include <Eigen/Dense>
#include <vector>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/control/controller_bank.h"
#include "metabeam/lti/frequency_response.h"

namespace metabeam::analysis {

/// Options of ClosedLoopEngine.
struct ClosedLoopEngineOptions {
  /// Largest condition number ‖V‖₁‖V⁻¹‖₁ of G(jω)'s eigenvector matrix for which the eigen route
  /// is used at that frequency; above it the frequency is solved by LU instead. The eigen
  /// route's error grows like cond(V)·ε relative to the largest entry, so 1e3 keeps it near
  /// 1e-13 of that entry (assumption, checked by the tests against the full solve).
  double max_eigenvector_condition = 1e3;
  /// Smallest ratio |pivot|/|largest entry below it| accepted by the unpivoted elimination of
  /// the general route; a frequency that needs more pivoting than this is redone with partial
  /// pivoting. 0.1 bounds the growth per step to 10.
  double min_pivot_ratio = 0.1;
  /// Use the symmetric route for per-cell controllers when G(jω) is complex symmetric (as
  /// collocated, reciprocal plants are): T = C⁻¹ (C⁻¹ + G)⁻¹ G e_j by an LDLᵀ of about half the
  /// cost. Off: always the general elimination (kept as the reference for the fast route).
  bool use_symmetric_route = true;
  /// @throws std::invalid_argument naming the field.
  void Validate() const;
};

/// The condition number ‖V‖₁‖V⁻¹‖₁ of an eigenvector matrix and its inverse (both n×n): what
/// decides whether a frequency may take an eigen route (ClosedLoopEngineOptions::
/// max_eigenvector_condition). +inf if either holds a non-finite entry.
double EigenvectorCondition(const Eigen::MatrixXcd& V, const Eigen::MatrixXcd& V_inverse);

/// Evaluates T = (I + G C)⁻¹ G e_j and the ratios x_k/x_j (closed_loop.h) for many controller
/// settings on one cached plant response, much faster than ClosedLoopTransmissibility:
///
/// - identical controllers (all cells the same C): G(jω_k) = V_k Λ_k V_k⁻¹ is diagonalized once
///   per frequency at construction, then every setting costs O(n²) per frequency,
///   T = V diag(λ_r/(1 + c λ_r)) V⁻¹ e_j, vectorized across frequencies;
/// - per-cell controllers: an unpivoted Gaussian elimination of (I + G C) vectorized across
///   frequencies (structure of arrays), with a pivot check and an LU fallback per frequency;
///   when G is complex symmetric, the LDLᵀ of C⁻¹ + G instead (half the flops), with the same
///   checks and a fallback also where some C_i(jω) = 0.
///
/// Both routes agree with kFullSolve to 1e-11 relative to the largest entry at each frequency,
/// and entry by entry to 1e-11 (per-cell route) and 1e-10 (eigen route, whose small entries
/// keep an error of the size of the largest); tested. Evaluate() is const and thread-safe;
/// EvaluateMany() runs settings in parallel (OpenMP).
class ClosedLoopEngine {
 public:
  /// Caches G (n×n) and its per-frequency eigendecompositions.
  /// @throws std::invalid_argument if G is not square or `excitation` is out of range.
  explicit ClosedLoopEngine(const lti::FrequencyResponse& G, int excitation = 0,
                            ClosedLoopEngineOptions options = {});

  int num_cells() const { return n_; }
  int num_frequencies() const { return F_; }
  int excitation() const { return excitation_; }
  const lti::FrequencyGrid& grid() const { return grid_; }
  /// Frequencies at which the eigen route falls back to LU (ill-conditioned eigenvectors).
  int num_eigen_fallbacks() const { return num_fallbacks_; }
  /// Whether per-cell settings take the symmetric route (G symmetric at every frequency).
  bool symmetric() const { return symmetric_; }

  /// Closed loop of `bank` (the route is chosen by bank.IsIdentical()). `out` is resized only
  /// when its shape differs, so reusing one output allocates nothing.
  /// @throws std::invalid_argument if the bank size differs from n.
  void Evaluate(const control::ControllerBank& bank, Transmissibility* out) const;
  /// One ratio x_k/x_j (sensor k, 0-based) of `bank`'s closed loop, F values into `ratio`
  /// (resized only when its size differs). Identical controllers read only rows k and j of the
  /// cached eigen-structure: x_k/x_j = Σ_r P_kr μ_r / Σ_r P_jr μ_r, μ_r = λ_r/(1 + c λ_r),
  /// about 2n complex products and n complex divisions per frequency instead of n² + n; per-cell
  /// banks take Evaluate's route. Agrees with Evaluate's column k to round-off (tested).
  /// @throws std::invalid_argument if the bank size differs from n or k is not a cell.
  void EvaluateRatio(const control::ControllerBank& bank, int k, Eigen::VectorXcd* ratio) const;
  /// Identical controllers given by their response c (length F).
  void EvaluateIdentical(const Eigen::VectorXcd& c, Transmissibility* out) const;
  /// Per-cell controllers given by their response (F×n).
  void EvaluatePerCell(const Eigen::MatrixXcd& c, Transmissibility* out) const;

  /// Evaluates every bank, in parallel over blocks of banks with `threads` threads (0: the
  /// OpenMP default). Within a block the frequency chunks are the outer loop, so the cached
  /// plant data is reused across settings while it is in cache. `out` is resized to
  /// banks.size(); reusing it across calls allocates nothing.
  /// @throws std::invalid_argument if a bank's size differs from n (the first error is kept).
  void EvaluateMany(const std::vector<control::ControllerBank>& banks,
                    std::vector<Transmissibility>* out, int threads = 0) const;
  /// As above, returning fresh outputs.
  std::vector<Transmissibility> EvaluateMany(const std::vector<control::ControllerBank>& banks,
                                             int threads = 0) const;

 private:
  // One controller setting of a block: its response, column-major F×1 if identical, else F×n,
  // and its output.
  struct Setting {
    bool identical = false;
    const std::complex<double>* c = nullptr;
    Transmissibility* out = nullptr;
  };
  void EvaluateBlock(const Setting* settings, int count) const;
  // Whether some C_i(jω_k) = 0 for k0 ≤ k < k1 (the symmetric route needs C⁻¹).
  bool HasZero(const std::complex<double>* c, int k0, int k1) const;
  void ControllerResponse(const control::ControllerBank& bank, Eigen::MatrixXcd* c) const;
  void PrepareOutput(Transmissibility* out) const;
  // Solves frequency k by partial-pivoting LU; c as in Setting.
  void SolveByLu(int k, const Setting& setting) const;
  // T = (I + G C)⁻¹ G e_j at frequency k by partial-pivoting LU, with the checks SolveByLu
  // makes; c as in Setting.
  Eigen::VectorXcd SolveAt(int k, const std::complex<double>* c, bool identical) const;

  int n_ = 0, F_ = 0, excitation_ = 0;
  ClosedLoopEngineOptions options_;
  lti::FrequencyGrid grid_;
  lti::FrequencyResponse G_;
  // Structure of arrays over frequencies: entry (i, j) of G at frequency k is at (i*n + j)*F + k.
  std::vector<double> g_re_, g_im_;
  // Eigen route: λ_r at r*F + k; P_ir = V_ir (V⁻¹ e_j)_r at (i*n + r)*F + k.
  std::vector<double> lam_re_, lam_im_, p_re_, p_im_;
  std::vector<int> fallback_;  // frequencies solved by LU on the eigen route
  int num_fallbacks_ = 0;
  bool symmetric_ = false;
};

}  // namespace metabeam::analysis
