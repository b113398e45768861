#pragma once
/// @file
/// Fast closed-loop evaluation of many controller settings on one plant response.

#include <Eigen/Dense>
#include <memory>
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
  /// Use the eigen route for per-cell gains with a common law (every cell the same ζ and ω_c,
  /// gains > 0, signs free): with C = h(jω) diag(d), d_i = σ_i g_i, the loop is that of
  /// identical controllers h on the plant G·diag(d/‖d‖∞), whose eigen-structure depends on the
  /// gains only through their ratios.
  /// Off: such banks take the per-cell route (kept as the reference for this one).
  bool use_common_law_route = true;
  /// The eigen-structure of a gain-ratio direction is computed on its `common_law_after`-th
  /// evaluation; the earlier ones take the per-cell route. Computing it costs about as much as
  /// 90 per-cell evaluations and saves about 2/3 of each later one (7 cells; measured by
  /// bench/closed_loop_bench, BM_EngineCommonLawBuild against BM_EngineCommonLawByLu), so
  /// waiting for 64 uses keeps the cost of any number of uses within about 2.4 times that of
  /// the best choice made in hindsight. 1: on the first. Must be ≥ 1.
  int common_law_after = 64;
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
/// - per-cell gains with a common law (ClosedLoopEngineOptions::use_common_law_route): the
///   eigen route on the scaled plant of the gains' direction d/‖d‖∞, diagonalized once per
///   direction and cached (the last four directions are counted, the two most recently used
///   kept diagonalized), so a gain scaled by any κ costs what identical controllers cost. A
///   bank whose excited cell has less than 1% of the largest gain takes the per-cell route,
///   whose accuracy does not depend on it.
///
/// The routes agree with kFullSolve to 1e-11 relative to the largest entry at each frequency
/// (the ratios of the eigen routes to 1e-13), and entry by entry to 1e-11 (per-cell route) and
/// 1e-10 (eigen routes on the tested plants; their small entries keep an error of the size of
/// the largest, so a ratio 1e-5 below x_j reaches 3e-10 with graded gains of mixed signs).
/// Evaluate() is const and thread-safe; EvaluateMany() runs settings in parallel (OpenMP).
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
  int num_eigen_fallbacks() const { return static_cast<int>(identical_.fallback.size()); }
  /// Whether per-cell settings take the symmetric route (G symmetric at every frequency).
  bool symmetric() const { return symmetric_; }
  /// How many gain-ratio directions have been diagonalized for the common-law route so far.
  int num_common_law_builds() const;

  /// Closed loop of `bank` (the route is chosen by bank.IsIdentical() and HasCommonLaw()). `out` is
  /// resized only when its shape differs, so reusing one output allocates nothing.
  /// @throws std::invalid_argument if the bank size differs from n.
  void Evaluate(const control::ControllerBank& bank, Transmissibility* out) const;
  /// One ratio x_k/x_j (sensor k, 0-based) of `bank`'s closed loop, F values into `ratio`
  /// (resized only when its size differs). Identical controllers read only rows k and j of the
  /// cached eigen-structure: x_k/x_j = Σ_r P_kr μ_r / Σ_r P_jr μ_r, μ_r = λ_r/(1 + c λ_r),
  /// about 2n complex products and n complex divisions per frequency instead of n² + n; so do
  /// common-law banks whose direction is cached; other banks take Evaluate's route. Agrees with
  /// Evaluate's column k to round-off (tested).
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
  // An eigen route's data: λ_r at r*F + k; P_ir at (i*n + r)*F + k, such that
  // T_i = Σ_r P_ir λ_r/(1 + c λ_r); the frequencies solved by LU instead.
  struct Eigenstructure {
    std::vector<double> lam_re, lam_im, p_re, p_im;
    std::vector<int> fallback;
  };
  // A gain-ratio direction d/‖d‖∞ and its eigen-structure (common-law route).
  struct Direction {
    std::vector<double> d;
    Eigenstructure eigen;
  };
  struct DirectionCache;  // closed_loop_engine.cc
  // One controller setting of a block: its response, column-major F×1 on an eigen route, else
  // F×n, and its output. On an eigen route, `eigen` is its data and `scale` the direction
  // (nullptr: identical controllers), cell i's controller being c·scale_i.
  struct Setting {
    const Eigenstructure* eigen = nullptr;
    const double* scale = nullptr;
    const std::complex<double>* c = nullptr;
    Transmissibility* out = nullptr;
  };
  // The eigen-structure of G·diag(d) at every frequency, as
  // Eigenstructure describes for C = c·diag(d); d == nullptr: G itself.
  Eigenstructure Diagonalize(const double* d) const;
  // For a common-law bank (gains > 0): its cached direction, or nullptr while it is not (yet)
  // cached; *kappa receives ‖d‖∞.
  std::shared_ptr<const Direction> CommonLawDirection(const control::ControllerBank& bank,
                                                      double* kappa) const;
  // The route of `bank`: fills c (F×1 on an eigen route, else F×n) and *setting (its output
  // left unset); `keep` holds the direction alive while the setting is used.
  void Route(const control::ControllerBank& bank, Eigen::MatrixXcd* c, Setting* setting,
             std::shared_ptr<const Direction>* keep) const;
  void EvaluateBlock(const Setting* settings, int count) const;
  // Whether some C_i(jω_k) = 0 for k0 ≤ k < k1 (the symmetric route needs C⁻¹).
  bool HasZero(const std::complex<double>* c, int k0, int k1) const;
  void PrepareOutput(Transmissibility* out) const;
  // Solves frequency k by partial-pivoting LU.
  void SolveByLu(int k, const Setting& setting) const;
  // T = (I + G C)⁻¹ G e_j at frequency k by partial-pivoting LU, with the checks SolveByLu
  // makes; C as `setting` gives it.
  Eigen::VectorXcd SolveAt(int k, const Setting& setting) const;

  int n_ = 0, F_ = 0, excitation_ = 0;
  ClosedLoopEngineOptions options_;
  lti::FrequencyGrid grid_;
  lti::FrequencyResponse G_;
  // Structure of arrays over frequencies: entry (i, j) of G at frequency k is at (i*n + j)*F + k.
  std::vector<double> g_re_, g_im_;
  // Identical controllers: P_ir = V_ir (V⁻¹ e_j)_r for G = V Λ V⁻¹.
  Eigenstructure identical_;
  bool symmetric_ = false;
  // Shared by copies (which have the same G); guarded by its own mutex.
  std::shared_ptr<DirectionCache> directions_;
};

}  // namespace metabeam::analysis
