#pragma once
/// @file
/// The plant's n×n loop block at the sample rate, in the form a sampled-data simulation steps
/// fastest: exact zero-order hold in decoupled blocks (docs/theory.md §7).

#include <Eigen/Dense>
#include <complex>
#include <string>
#include <vector>

#include "metabeam/digital/discrete_plant.h"
#include "metabeam/lti/plant.h"

namespace metabeam::digital {

/// x[k+1] = Φ x[k] + Γ u[k],   y[k] = C x[k] + D u[k−1],
///
/// the actuator → sensor block of a plant under a zero-order hold at f_s, with y sampled at
/// t_k just before the new input u[k] is applied (so a feedthrough D acts on the input held
/// over the previous interval). Φ is block diagonal:
///
/// | states             | block                                      | source                   |
/// |--------------------|--------------------------------------------|--------------------------|
/// | 2 per mode         | e^{A_r T}, closed form                     | the plant's modal core   |
/// | n_i per sensor     | e^{A_i T} of output filter i (decoupled)   | the electrical chain     |
/// | all (general)      | one dense block e^{AT}                     | plants without modal form|
///
/// A modal core in series with SISO output filters has a block-triangular A: the filters are
/// driven by the core's outputs. The coupling is removed exactly by the change of variables
/// z̃_i = z_i − X_i x, with X_i the solution of the Sylvester equation A_i X_i − X_i A + B_i C_i
/// = 0 (solved per mode; it exists when no filter pole equals a mode's pole). Input filters must
/// be static gains (the actuator amplifier); other plants take the dense route.
///
/// | member | shape | meaning                                   |
/// |--------|-------|-------------------------------------------|
/// | Gamma  | N×n   | held-input matrix ∫₀ᵀ e^{Aτ}dτ B          |
/// | C      | n×N   | sensor rows                               |
/// | D      | n×n   | feedthrough (acts on u[k−1])              |
class LoopKernel {
 public:
  /// @throws std::invalid_argument if fs_hz <= 0.
  static LoopKernel Build(const lti::Plant& plant, double fs_hz);

  int num_states() const { return static_cast<int>(Gamma_.rows()); }
  int num_cells() const { return static_cast<int>(C_.rows()); }
  double fs_hz() const { return fs_hz_; }
  /// True when Φ is made of decoupled 2×2 / small blocks; false for the dense route.
  bool decoupled() const { return decoupled_; }
  /// Sizes of Φ's diagonal blocks, in state order.
  const std::vector<int>& block_sizes() const { return block_sizes_; }

  /// Φ as a dense matrix (for tests and the closed-loop matrix).
  Eigen::MatrixXd Phi() const;
  const Eigen::MatrixXd& Gamma() const { return Gamma_; }
  const Eigen::MatrixXd& C() const { return C_; }
  const Eigen::MatrixXd& D() const { return D_; }

  /// G_d(e^{jωT}) = C (e^{jωT} I − Φ)⁻¹ Γ + D e^{−jωT}: the n×n response from the held
  /// commands to the sensor samples at ω rad/s (|ω| < π f_s).
  Eigen::MatrixXcd Response(double omega) const;

  /// Allocation-free stepping on raw arrays, for the simulation's inner loop. The state array
  /// x (state_size() values, zero at rest) is in the kernel's own stepping order, padded to
  /// whole SIMD vectors, not the order of Phi(); callers only start it at zero and pass it
  /// back.
  /// Output: y = C x + D u_prev; y holds output_size() values (the n cells, then padding).
  void Output(const double* x, const double* u_prev, double* y) const;
  /// State update in place: x ← Φ x + Γ u. `work` holds scratch_size() doubles.
  void Advance(double* x, const double* u, double* work) const;
  /// Length of the output array of Output() (n rounded up to a multiple of 8).
  int output_size() const { return padded_cells_; }
  /// Length of the stepping state array.
  int state_size() const { return state_size_; }
  /// Scratch doubles Advance() needs (the dense block's size; 0 when decoupled).
  int scratch_size() const { return scratch_size_; }

 private:
  double fs_hz_ = 0.0;
  bool decoupled_ = false;
  std::vector<int> block_sizes_;
  std::vector<int> block_offsets_;
  std::vector<double> phi_;       // the blocks' entries, row-major, block after block
  std::vector<int> phi_offsets_;  // where each block starts in phi_
  int num_pairs_ = 0;             // leading 2×2 blocks stepped by the fast path
  Eigen::MatrixXd Gamma_, C_, D_;
  std::vector<double> p00_, p01_, p10_, p11_;     // the leading pairs' entries, split
  int num_rank_one_ = 0;                          // leading pairs whose Γ is rank one (modes)
  std::vector<double> dir0_, dir1_, weights_cm_;  // their Γ = dir · weightsᵀ
  std::vector<double> gamma_cm_;                  // Γ column-major
  std::vector<double> c_cm_, d_cm_;  // C and D column-major, columns padded to padded_cells_
  int padded_cells_ = 0;
  int m4_ = 0, f4_ = 0;        // padded mode and pair counts
  int rest_offset_ = 0;        // where the remaining blocks start in the stepping layout
  int pair_offset_ = 0;        // where the other pairs start
  int dense_states_ = 0;       // leading states whose outputs go through the dense columns
  std::vector<int> pair_row_;  // the sensor each single-output pair feeds (empty: none)
  std::vector<double> pair_c0_, pair_c1_;
  int state_size_ = 0;  // length of the stepping state array
  bool has_feedthrough_ = false;
  int scratch_size_ = 0;
};

}  // namespace metabeam::digital
