#pragma once
/// @file
/// Closed-loop transmissibility of the decentralized loop (paper §2.5–2.6; docs/theory.md §5).
///
/// The loop is u = d − C(s) y, y = G(s) u, so with excitation at cell j only (d = d_j e_j)
///
///     T(jω) = (I + G C)⁻¹ G e_j,        x_k/x_j = T_k/T_j.
///
/// The paper writes (I + C G)⁻¹ G; the two agree when every C_i is the same (C = c I), since
/// then (I + cG)⁻¹ G = G (I + cG)⁻¹. With different controllers only (I + G C)⁻¹ G satisfies the
/// loop equations, and that is what metabeam computes.

#include <Eigen/Dense>

#include "metabeam/control/controller_bank.h"
#include "metabeam/lti/frequency_response.h"

namespace metabeam::analysis {

/// How the closed loop is computed; both agree to round-off (tested to 1e-11 relative).
enum class ClosedLoopMethod {
  /// LU solve of (I + G C) T = G e_j per frequency (partial pivoting): the reference.
  kFullSolve,
  /// Block elimination (docs/theory.md §5) with the excited cell first:
  /// η = (I + G22 C2)⁻¹ g21, x_1 = (G11 − g12ᵀ C2 η) u_1, x_2 = η u_1.
  kBlockElimination,
};
/// "full", "block".
const char* ToString(ClosedLoopMethod method);
/// @throws std::invalid_argument on an unknown spelling.
ClosedLoopMethod ClosedLoopMethodFromString(const std::string& name);

/// Transmissibility of one loop on a grid, excitation at cell `excitation` (0-based).
///
/// | member   | shape | meaning                                      | unit |
/// |----------|-------|----------------------------------------------|------|
/// | response | F×n   | T_k(jω) = x_k/d_j, column k = sensor k       | V/V  |
/// | ratio    | F×n   | x_k/x_j = T_k/T_j (column j is exactly 1)    | 1    |
struct Transmissibility {
  lti::FrequencyGrid grid;
  int excitation = 0;
  Eigen::MatrixXcd response;
  Eigen::MatrixXcd ratio;

  int num_cells() const { return static_cast<int>(response.cols()); }
  /// The end-to-end ratio x_n/x_1 (paper eq. end-to-end): the last sensor over the excited one.
  Eigen::VectorXcd EndToEnd() const { return ratio.col(ratio.cols() - 1); }
};

/// Open loop: T = G e_j, x_k/x_j = G_kj/G_jj.
/// @throws std::invalid_argument if G is not square or `excitation` is out of range.
Transmissibility OpenLoopTransmissibility(const lti::FrequencyResponse& G, int excitation = 0);

/// Closed loop with the controllers' frequency response `c` (F×n, column i = C_i(jω) on G's
/// grid). @throws std::invalid_argument if G is not n×n, c is not F×n, or `excitation` is out of
/// range; std::runtime_error if I + G C is singular at a grid point.
Transmissibility ClosedLoopTransmissibility(const lti::FrequencyResponse& G,
                                            const Eigen::MatrixXcd& c, int excitation = 0,
                                            ClosedLoopMethod method = ClosedLoopMethod::kFullSolve);

/// Closed loop with a controller bank evaluated on G's grid.
Transmissibility ClosedLoopTransmissibility(const lti::FrequencyResponse& G,
                                            const control::ControllerBank& bank, int excitation = 0,
                                            ClosedLoopMethod method = ClosedLoopMethod::kFullSolve);

/// The whole closed loop of a loop response G (n×n, sensors × actuators) with a diagonal bank:
/// y = G (d − C y), so y = (I + G C)⁻¹ G d per frequency, with d injected at every actuator
/// (docs/theory.md §4: the loop form for per-cell controllers). Column j of each matrix is the
/// sensors' response to d_j. One LU of I + G C per frequency (partial pivoting), no allocation
/// inside the loop over frequencies.
/// @throws std::invalid_argument if G is not square or the bank does not have one controller
///         per cell; std::runtime_error if I + G C is singular at a frequency (a closed-loop
///         pole on the grid), naming the frequency.
lti::FrequencyResponse ClosedLoopResponse(const lti::FrequencyResponse& G,
                                          const control::ControllerBank& bank);

/// Base excitation (docs/theory.md §5.4, §8.6): the loop widened by one input, the base
/// acceleration a_b, and one output, the tip acceleration a_tip. `W` is (n+1)×(n+1) per frequency,
/// rows the n sensors then the tip, columns the n actuators then the base:
///
///     W = [ G    g_yb ]      y = (I + G C)⁻¹ g_yb,   tip = g_zb − g_zu C y   (u = −C y),
///         [ g_zu g_zb ]
///
/// per unit base acceleration; without control (c = 0) y = g_yb and tip = g_zb.
///
/// | member  | shape | meaning                                           |
/// |---------|-------|---------------------------------------------------|
/// | sensors | F×n   | the sensors' response to a_b                      |
/// | tip     | F     | a_tip/a_b, the tip/base transmissibility          |
struct BaseResponse {
  lti::FrequencyGrid grid;
  Eigen::MatrixXcd sensors;
  Eigen::VectorXcd tip;
};

/// @param c the controllers on W's grid, F×n (zeros for the open loop).
/// @throws std::invalid_argument if W is not square with n >= 1 cells or c is not F×n;
///         std::runtime_error if I + G C is singular at a frequency.
BaseResponse ClosedLoopBaseResponse(const lti::FrequencyResponse& W, const Eigen::MatrixXcd& c);

/// The α/β/D decomposition of docs/theory.md §5 (paper §4), excitation at cell 1:
///
///     x_k/x_1 = 1/D_k,   D_k = α_k − (Cβ)_k,   η = (I + G22 C2)⁻¹ g21,
///     α_k = G11/(e_{k−1}ᵀ η),   (Cβ)_k = g12ᵀ C2 η/(e_{k−1}ᵀ η),
///
/// with C2 = diag(c_2 … c_n) (c_1 cancels from the ratios and may be anything). With identical
/// controllers c on cells 2…n, C2 = c I and (Cβ)_k = c β_k, β_k = g12ᵀ η/(e_{k−1}ᵀ η): the
/// paper's form.
///
/// | member | shape   | meaning                                                     |
/// |--------|---------|-------------------------------------------------------------|
/// | c      | F       | the common controller C(jω) of cells 2…n (identical only)   |
/// | alpha  | F×(n−1) | α_k, column k−2 for sensor k = 2…n                          |
/// | beta   | F×(n−1) | β_k (identical controllers on cells 2…n only, else empty)   |
/// | c_beta | F×(n−1) | (Cβ)_k, the controllers' term                               |
/// | D      | F×(n−1) | D_k = α_k − (Cβ)_k; large |D_k| = attenuation                |
struct Decomposition {
  lti::FrequencyGrid grid;
  Eigen::VectorXcd c;
  Eigen::MatrixXcd alpha, beta, c_beta, D;
  /// Whether β_k exists (cells 2…n have one controller).
  bool has_beta() const { return beta.size() > 0; }
};

/// @throws std::invalid_argument if n < 2, G is not n×n or the bank does not have one controller
///         per cell; std::runtime_error if I + G22 C2 is singular at a frequency.
Decomposition Decompose(const lti::FrequencyResponse& G, const control::ControllerBank& bank);

/// G with the inter-cell coupling among cells 2…n scaled: the off-diagonal entries of G22 (rows
/// and columns 2…n) multiplied by `factor`, everything else kept (the paper's §4 argument on
/// how coupling through G22 shapes β_k; ×0 leaves each cell's own loop). The result is a
/// frequency-domain construction, not a physical plant.
/// @throws std::invalid_argument if G is not square or `factor` is not finite.
lti::FrequencyResponse ScaleCellCoupling(const lti::FrequencyResponse& G, double factor);

}  // namespace metabeam::analysis
