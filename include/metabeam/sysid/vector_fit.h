#pragma once
/// @file
/// Identification of a common-pole rational model from a measured frequency response by vector
/// fitting (docs/theory.md §9): Gustavsen & Semlyen 1999 (pole relocation), Gustavsen 2006 (the
/// relaxed non-triviality constraint) and Deschrijver, Mrozowski, Dhaene & De Zutter 2008 (the
/// fast MIMO form: one QR per entry, only its R22 block enters the common system).
///
/// The model, for a p×m response G(jω_k), k = 0…F−1, is
///
///     G(s) ≈ Σ_{r=1}^{N} R_r / (s − a_r) + D + s E,
///
/// with N poles a_r shared by every entry (real, or complex conjugate pairs with conjugate
/// residues R_r, so that G(−jω) = conj G(jω)), p×m residues R_r, and real p×m D and E (each
/// optional). The fit minimizes, per entry (i, j), the weighted least-squares error
///
///     Σ_k w_ij(ω_k)² |Ĝ_ij(jω_k) − G_ij(jω_k)|².
///
/// The poles are found by relaxed pole relocation: starting from N poles a_r, each iteration
/// solves, for all entries at once, the linear problem
///
///     Σ_r c_ij,r/(s − a_r) + d_ij + s e_ij  ≈  σ(s) G_ij(s),   σ(s) = Σ_r c̃_r/(s − a_r) + d̃,
///
/// with the relaxation Re Σ_k σ(jω_k) = F (Gustavsen 2006) in place of d̃ = 1; the zeros
/// of σ, the eigenvalues of A − b c̃ᵀ/d̃ in the real form below, become the next poles. Per
/// entry, a QR factorization of [Φ_0, −diag(G_ij) Φ_1] (weighted, real and imaginary parts
/// stacked) eliminates the entry's own unknowns (c, d, e); only its (N+1)×(N+1) block R22
/// enters the common σ system (Deschrijver et al. 2008). When every entry has the
/// same weight profile (kUniform) the Φ_0 factor is shared: the QR of Φ_0 is computed once per
/// iteration and each entry only projects its σ columns out of it. Unstable poles are reflected
/// (a → −conj a, i.e. Re a → −Re a) and complex poles stay in conjugate pairs, because σ is
/// realized with real matrices. Last, the residues of the final poles are the linear
/// least-squares solution per entry (for `symmetric`, per pair of entries (i, j), (j, i)).
///
/// All of it is computed in the normalized frequency s/ω_max (ω_max the largest grid
/// frequency), which scales the columns for conditioning; results are in rad/s.

#include <Eigen/Dense>
#include <complex>
#include <string>
#include <vector>

#include "metabeam/lti/frequency_grid.h"
#include "metabeam/lti/frequency_response.h"
#include "metabeam/lti/frf_matrix.h"
#include "metabeam/lti/plant.h"
#include "metabeam/lti/state_space.h"

namespace metabeam::sysid {

/// The weights w_ij(ω_k) of the fit (see the file comment).
enum class FitWeight {
  /// w = 1: the absolute error. Large values (resonances) dominate; the default, and the
  /// fastest: one QR of the basis serves every entry.
  kUniform,
  /// w = 1/|G_ij(jω_k)|, floored at 1e-12 · max_k |G_ij| (w = 1 for an entry that is all zero):
  /// the relative error, for responses of large dynamic range (anti-resonances, weak
  /// cross-couplings) and for noise proportional to |G| (then the residuals are alike and least
  /// squares is maximum likelihood). Loop analyses of a metabeam depend on its small
  /// cross-couplings (x_n/x_1 in a bandgap): use this weight for them. Each entry then has its
  /// own QR per relocation (about 3× the uniform cost).
  kInverseMagnitude,
  /// w = VectorFitOptions::user_weights, e.g. the coherence or 1/σ of the estimate.
  kUser,
};
/// "uniform", "inverse_magnitude", "user".
const char* ToString(FitWeight weight);
/// @throws std::invalid_argument naming the accepted values.
FitWeight FitWeightFromString(const std::string& name);

/// How the fit is run.
///
// clang-format off
/// | field             | meaning                                                       | default  |
/// |-------------------|---------------------------------------------------------------|----------|
/// | order             | N, the number of poles (a pair counts 2); 0 = automatic       | 0        |
/// | max_order         | automatic: the largest N tried                                | 80       |
/// | iterations        | relaxed pole relocations at most (0: the starting poles)      | 30       |
/// | tolerance         | stop when the poles' relative change, or the relative change  |          |
/// |                   | of the weighted RMS error, between two iterations falls below | 1e-4     |
/// | weight            | the weights w_ij(ω_k)                                         | kUniform |
/// | user_weights      | F × (p·m), column i + p·j per entry (i, j); w ≥ 0; kUser only | empty    |
/// | symmetric         | reciprocal plants (p = m): R_r, D, E symmetric                | false    |
/// | fit_d             | fit the constant term D                                       | true     |
/// | fit_e             | fit the proportional term s E (not realizable; see VectorFit) | false    |
/// | order_patience    | automatic: orders in a row without an improvement that end    |          |
/// |                   | the search (see below)                                        | 3        |
/// | order_improvement | automatic: what an improvement is: an error more than this    |          |
/// |                   | fraction below the smallest of the lower orders               | 0.05     |
/// | order_tolerance   | automatic: the order returned is the smallest whose errors    |          |
/// |                   | lie within this fraction of the smallest ones tried           | 0.05     |
/// | stop_at_noise     | automatic: stop once the fit reaches the data's noise level   | true     |
// clang-format on
///
/// Starting poles, as Gustavsen & Semlyen 1999 recommend for resonant responses: ⌊N/2⌋ complex
/// pairs −α ± jβ with β spaced logarithmically over [ω_min, ω_max] of the grid's positive
/// frequencies and α = 0.01 β, and for odd N one real pole at −√(ω_min ω_max). Relocation is free
/// to turn a pair into two real poles (e.g. the charge amplifier's high-pass pole) and to move
/// poles out of the band.
///
/// Convergence: a relocation ends the iteration when the new poles moved by less than
/// `tolerance` relative to the nearest old pole (max over the poles), when the weighted RMS error
/// changed by less than `tolerance` relative since the previous relocation (noisy data, where
/// spurious poles keep moving), or when the weighted relative error is below 1e-10 (a fit to
/// round-off: exact data, whose extra poles are undetermined). The returned poles are the last
/// ones, or the best seen if an earlier set fitted better.
///
/// Automatic order (docs/theory.md §9.6): N = 4, 6, 8, … (complex pairs), each fitted from fresh
/// starting poles, until the first of
///
/// 1. the fit reaches the noise level (stop_at_noise): its weighted_rel_error is at most the
///    data's estimated noise_level, and every entry's rms_rel_error at most 1.5 × that entry's
///    own noise estimate (see VectorFitReport::noise_level);
/// 2. order_patience orders in a row improve on neither error: an order improves when its
///    weighted_rel_error, or its worst_rms_rel_error, is more than order_improvement below the
///    smallest of the lower orders tried. The errors of a resonant response fall in steps (a
///    mode is found or it is not), with plateaus of a pair or two between them, so one order
///    without progress says little; several in a row say the floor is reached;
/// 3. the worst error falls below 1e-10 (the data are fitted to round-off);
/// 4. max_order, or the order whose unknowns fill the 2F real equations.
///
/// Then the smallest order tried whose weighted and worst errors both lie within
/// (1 + order_tolerance) of the smallest ones tried is returned: past the floor, more poles
/// only fit the noise, and each pole costs states in every later analysis. Rule 2 alone is the
/// weaker one: on few entries (a 2×2 response) extra poles can fit the noise by more than
/// order_improvement a pair, so keep stop_at_noise unless the noise estimate is wrong for the
/// data. The cost is that of the fits tried (at most max_order/2 − 1), each about what a fit at
/// that order given costs. On the 7×7×1500 rig measurement of tests/data/identify (a
/// charge-amplified metabeam, 12 modes in the band, 1 % noise) the search stops at the noise
/// level at 30 poles with uniform weights, 0.37 % from the noiseless response, and at 26 with
/// kInverseMagnitude and `symmetric`, 0.07 %, where keeping an order only when it beats the last
/// kept one by 10 % stops at 4 poles (95 %), on the plateau before the first modes are found.
struct VectorFitOptions {
  int order = 0;
  int max_order = 80;
  int iterations = 30;
  double tolerance = 1e-4;
  FitWeight weight = FitWeight::kUniform;
  Eigen::MatrixXd user_weights;
  bool symmetric = false;
  bool fit_d = true;
  bool fit_e = false;
  int order_patience = 3;
  double order_improvement = 0.05;
  double order_tolerance = 0.05;
  bool stop_at_noise = true;
  /// 0 (the default): the plant is the full column realization. > 0: the plant may drop each
  /// residue's smallest singular components (PoleResidueModel::ToStateSpace(double)), with
  /// the largest rank tolerance among 1e-1, 1e-2, …, 1e-12 for which no entry's response
  /// moves (RMS over the grid, relative) by more than realization_growth × the fit's worst
  /// error. Far fewer states make every later analysis faster, but on noisy data even changes
  /// below the fit error shift a closed loop's small cross-couplings: for the seed twin at 1 %
  /// noise, 0.1 keeps 116 of 168 states and moves the closed-loop x7/x1 by up to 0.64 dB
  /// against the full realization's 0.42 dB. Must be finite and ≥ 0.
  double realization_growth = 0.0;
  /// The growth `metabeam identify --reduce` asks for: 5 % of the fit error (assumption: well
  /// below the 0.1 whose effect on a closed loop is quoted above).
  static constexpr double kReducedRealizationGrowth = 0.05;

  /// Checks the options against a response of F ≥ 1 frequencies, p ≥ 1 outputs and m ≥ 1
  /// inputs: order ≥ 0 with no more real unknowns per entry than the 2F real equations
  /// (order + fit_d + fit_e ≤ 2F; the automatic search stops at that order too); max_order ≥ 1;
  /// iterations ≥ 0; 0 < tolerance < 1; order_patience ≥ 1; 0 < order_improvement < 1;
  /// order_tolerance finite and ≥ 0; realization_growth finite and ≥ 0; user_weights F × (p·m),
  /// finite, ≥ 0, every column with a positive entry, and set only with kUser; symmetric only for p
  /// = m.
  /// @throws std::invalid_argument naming the field and its value, e.g.
  ///         "VectorFitOptions::Validate(): tolerance must lie in (0, 1); got 0."
  void Validate(int num_frequencies, int num_outputs, int num_inputs) const;
};

/// How a fit ended.
enum class FitStatus {
  kConverged,      ///< the poles or the weighted error settled, or the fit reached round-off
  kMaxIterations,  ///< `iterations` relocations ran without meeting `tolerance`
  /// A least-squares system was numerically rank deficient (e.g. two poles merged, or a basis
  /// column vanished on the grid), or a relocation gave non-finite poles; the model returned is
  /// the best finite one found.
  kIllConditioned,
};
/// "converged", "max_iterations", "ill_conditioned".
const char* ToString(FitStatus status);
/// @throws std::invalid_argument naming the accepted values.
FitStatus FitStatusFromString(const std::string& name);

/// Why the automatic order search ended (the numbered rules at VectorFitOptions).
enum class OrderStop {
  kFixed,       ///< the order was given: nothing was searched
  kNoiseLevel,  ///< the fit reached the estimated noise level (rule 1)
  kPatience,    ///< order_patience orders in a row brought no improvement (rule 2)
  kRoundOff,    ///< the data were fitted to round-off (rule 3)
  kMaxOrder,    ///< the largest order allowed was tried (rule 4)
};
/// "fixed", "noise_level", "patience", "round_off", "max_order".
const char* ToString(OrderStop stop);
/// @throws std::invalid_argument naming the accepted values.
OrderStop OrderStopFromString(const std::string& name);

/// What a fit found and how well it matches the data.
///
// clang-format off
/// | member                | shape | meaning                                                  | unit  |
/// |-----------------------|-------|----------------------------------------------------------|-------|
/// | poles                 | N     | a_r by increasing |a_r|; pairs as a_r (Im > 0), conj a_r | rad/s |
/// | pole_frequency_hz     | N     | |a_r| / 2π                                               | Hz    |
/// | pole_damping          | N     | −Re a_r / |a_r| (1 for a real pole)                      | 1     |
/// | rms_rel_error         | p×m   | ‖Ĝ_ij − G_ij‖₂ / ‖G_ij‖₂ over the grid, unweighted       | 1     |
/// | tried_orders          | K     | automatic order: the orders fitted, in the order tried   |       |
/// | tried_errors          | K     | their worst_rms_rel_error                                | 1     |
/// | tried_weighted_errors | K     | their weighted_rel_error                                 | 1     |
// clang-format on
///
/// An entry whose data are all zero gets its absolute error ‖Ĝ_ij‖₂ instead.
///
/// The noise level is read from the data alone, for any order (docs/theory.md §9.6). Per
/// entry, at every frequency with two neighbours on each side, the residual
/// r_k = G_k − Σ_j c_j G_{k+j} (j = ±1, ±2) of the cubic through the four neighbours (Lagrange
/// weights c_j at ω_k) is noise alone where the response is smooth on the grid's scale. Two
/// models of complex Gaussian noise are weighed against each other:
///
// clang-format off
/// | noise at ω_k           | normalized residual u_k                         | level      |
/// |------------------------|-------------------------------------------------|------------|
/// | ν_ij |G_k| (relative)  | |r_k|² / (|G_k|² + Σ_j c_j² |G_{k+j}|²)         | ν̂² = m/ln 2 |
/// | σ_ij (one level)       | |r_k|² / (1 + Σ_j c_j²)                         | σ̂² = m/ln 2 |
// clang-format on
///
/// Under the right model u_k is the level times a unit exponential variable, whose median is
/// ln 2; m is the median of u_k. The entry takes the model whose u_k are the more alike (the
/// smaller median absolute deviation of log u_k): noise proportional to the response is what an
/// H1 estimate at a given coherence has, noise of one level what a sensor floor adds. The
/// median passes over the points near resonances and anti-resonances, where the response itself
/// is not a cubic over five points; what remains of them biases the level up, by about 4 % at
/// 4.5 points per half-power bandwidth (the 1500 points of tests/data/identify) and 20 % at
/// 1.5 points. Below about one point per bandwidth the response's own residual takes over (on
/// the noiseless rig model: 5e-4 at 0.9 points, 3e-3 at 0.6, 5e-2 at 0.4), and noise_level is
/// an upper bound of the noise: there, set stop_at_noise = false. noise_level, comparable with
/// weighted_rel_error, weighs the entries as the fit does, with n_ij,k² = ν̂_ij² |G_ij(jω_k)|²
/// or σ̂_ij²:
///
///     noise_level = sqrt(Σ_ij Σ_k w_ij(ω_k)² n_ij,k² / Σ_ij Σ_k w_ij(ω_k)² |G_ij(jω_k)|²),
///
/// and the noise-level stop compares each entry's rms_rel_error with its own
/// sqrt(Σ_k n_ij,k²) / ‖G_ij‖₂. noise_level is 0 when the grid has fewer than 5 frequencies
/// (no estimate) or the data are all zero.
struct VectorFitReport {
  FitStatus status = FitStatus::kMaxIterations;
  bool converged() const { return status == FitStatus::kConverged; }
  int order = 0;       ///< N, the number of poles of the model
  int iterations = 0;  ///< relocations run (for the returned order)
  Eigen::VectorXcd poles;
  Eigen::VectorXd pole_frequency_hz, pole_damping;
  Eigen::MatrixXd rms_rel_error;
  double worst_rms_rel_error = 0.0;  ///< max of rms_rel_error
  /// Relative weighted RMS error sqrt(Σ_ij Σ_k w²|Ĝ − G|² / Σ_ij Σ_k w²|G|²), what the fit
  /// minimizes.
  double weighted_rel_error = 0.0;
  /// Unstable poles reflected into the left half plane in the relocation that gave the
  /// returned poles (an unstable plant's data, or a spurious unstable zero of σ).
  int flipped_poles = 0;
  /// The estimated relative RMS noise of the data, weighted as the fit weighs the entries (see
  /// above): a fit that follows the model and not the noise has weighted_rel_error about this.
  double noise_level = 0.0;
  OrderStop order_stop = OrderStop::kFixed;  ///< why the automatic order search ended
  std::vector<int> tried_orders;
  std::vector<double> tried_errors;
  std::vector<double> tried_weighted_errors;
  /// The realization of the plant: its number of states, the rank tolerance it was built with
  /// (0: the full column realization) and its worst per-entry RMS relative error (E left out
  /// on both sides, so this differs from worst_rms_rel_error only by the truncation, unless
  /// the fit has an E term).
  int realized_states = 0;
  double rank_tolerance = 0.0;
  double realized_worst_rms_rel_error = 0.0;
  std::string message;  ///< one line: status, order, iterations, errors, notes
};

/// The fitted model in pole-residue form, G(s) = Σ_r R_r/(s − a_r) + D + s E.
///
// clang-format off
/// | member   | shape     | meaning                                          | unit      |
/// |----------|-----------|--------------------------------------------------|-----------|
/// | poles    | N         | a_r, ordered as VectorFitReport::poles           | rad/s     |
/// | residues | N × (p×m) | R_r; a conjugate pair's residues are conjugate   | G · rad/s |
/// | D        | p×m       | constant term (zero unless fit_d)                | G         |
/// | E        | p×m       | proportional term (zero unless fit_e)            | G · s     |
// clang-format on
///
/// G stands for the unit of the fitted data (V/V for the twin's loop).
struct PoleResidueModel {
  Eigen::VectorXcd poles;
  std::vector<Eigen::MatrixXcd> residues;
  Eigen::MatrixXd D, E;
  std::vector<std::string> input_names, output_names;

  int order() const { return static_cast<int>(poles.size()); }
  int num_outputs() const { return static_cast<int>(D.rows()); }
  int num_inputs() const { return static_cast<int>(D.cols()); }
  /// G(s) at one complex frequency (p×m), E included.
  Eigen::MatrixXcd Evaluate(std::complex<double> s) const;
  /// G(jω_k) on a grid, E included, channel names carried over.
  lti::FrequencyResponse Evaluate(const lti::FrequencyGrid& grid) const;
  /// The real state-space realization of Σ_r R_r/(s − a_r) + D, E left out (s E is not
  /// proper). With m ≤ p it is the "column" realization: every pole carries one state (a pair
  /// two) per input, so no rank is assumed of the residues, and A is block diagonal:
  ///
  // clang-format off
  /// | pole               | states | A, per input j | B, column j | C, on those states       |
  /// |--------------------|--------|----------------|-------------|--------------------------|
  /// | real a             | m      | a              | 1           | R(:, j)                  |
  /// | pair σ ± jω, ω > 0 | 2m     | [σ ω; −ω σ]    | [2; 0]      | [Re R(:, j), Im R(:, j)] |
  // clang-format on
  ///
  /// with R the residue at σ + jω, since [Re R, Im R] (sI − [σ ω; −ω σ])⁻¹ [2; 0] =
  /// R/(s − a) + conj R/(s − conj a) column by column. With p < m the dual "row" realization
  /// (the transpose of the column realization of Gᵀ) is used. States: N · min(p, m), e.g.
  /// 40 poles of a 7×7 loop give 280 states.
  lti::StateSpace ToStateSpace() const;
  /// A realization of lower order: each residue is factored by its singular value
  /// decomposition R = U Σ Vᴴ, and only the components with σ_l > rank_tolerance · σ_1 are
  /// kept, each with one state (a pair two):
  ///
  // clang-format off
  /// | pole               | per kept component l | A              | B                  | C                       |
  /// |--------------------|----------------------|----------------|--------------------|-------------------------|
  /// | real a             | 1 state              | a              | σ_l v_lᵀ (real)    | u_l                     |
  /// | pair σ ± jω, ω > 0 | 2 states             | [σ −ω; ω σ]    | [Re w; Im w]       | [2 Re u_l, −2 Im u_l]   |
  // clang-format on
  ///
  /// with w = σ_l v_lᴴ, since 2 Re(u_l w/(s − a)) is the pair's contribution. The residues of
  /// a structure's modes have rank one (R_r = c_r b_rᵀ), so a fit of a 7×7 loop needs about
  /// one state per pole instead of seven. rank_tolerance ≤ 0 gives ToStateSpace().
  lti::StateSpace ToStateSpace(double rank_tolerance) const;
};

/// A fit: the plant, its pole-residue form and the report.
///
/// `plant` realizes `model` (PoleResidueModel::ToStateSpace, so without E), with the data's
/// input and output names. Its roles: the first k = min(p, m) inputs are the actuators and the
/// first k outputs the sensors (for the square loop responses metabeam fits, p = m: actuators =
/// inputs, sensors = outputs, so every analysis accepts it); remaining inputs are disturbances,
/// remaining outputs performance channels.
struct VectorFitResult {
  lti::Plant plant;
  PoleResidueModel model;
  VectorFitReport report;
};

/// Fits G(s) ≈ Σ_r R_r/(s − a_r) + D (+ s E) with common poles to the p×m response G
/// (docs/theory.md §9; algorithm in the file comment).
///
/// Numerical outcomes (non-convergence, rank deficiency) are in `report.status`; the model is
/// always finite and stable. Use fit_e only to judge a fit: the plant leaves E out, and the
/// message says so when E ≠ 0.
///
/// The seed twin's charge amplifier (docs/theory.md §3) adds a real pole at 0.40 Hz (high-pass) and
/// one at 20 kHz (low-pass) to every entry. Neither needs special treatment, nor fit_e: the
/// high-pass, whose phase lead is visible at the bottom of a 1 Hz–2 kHz band (22° at 1 Hz), is
/// relocated to a real pole below the band (0.41 Hz from 1 % noisy data), and the low-pass,
/// with the 13 modes above the band, is absorbed by D and by the poles relocation moves above
/// the band. Fit from 1 Hz, or keep a few poles for what lies outside the band. For loop
/// analyses of a fitted metabeam use kInverseMagnitude and `symmetric` (the twin is reciprocal):
/// from 1 % noisy data, 24 poles give the twin's closed-loop x7/x1 within 0.42 dB over
/// 10 Hz–2 kHz, against 6.9 dB with uniform weights (tests/sysid/vector_fit_test.cc).
///
/// Cost per relocation, F frequencies, P = p·m entries, n = N + 1: with uniform weights (one
/// weight profile for every entry) one QR of the 2F × n basis, then per entry two 2F × n × n
/// products and a QR of 2F × n, O(6·2F·n²) flops; with per-entry weights one QR of 2F × 2n per
/// entry, O(8·2F·n²). The entries are split over OpenMP threads. The seed twin, 7×7×2000 with
/// 40 poles: 5 relocations, 0.84 s on one core, 0.45 s on two (bench/identify_bench.cc).
/// @throws std::invalid_argument if the options are invalid for G's shape (Validate), G has
///         fewer than 2 positive frequencies, no entries, or a value that is not finite.
VectorFitResult VectorFit(const lti::FrequencyResponse& G, const VectorFitOptions& options = {});

/// The same for a measured matrix (lti::FrfMatrix, which the file readers return as
/// io::FrfMatrix), whose response and channel names are used.
/// @throws std::invalid_argument also if `measured` is invalid (FrfMatrix::Validate) or its
///         function type is not kFrf or kTransmissibility (spectra and coherences are not
///         transfer functions).
VectorFitResult VectorFit(const lti::FrfMatrix& measured, const VectorFitOptions& options = {});

}  // namespace metabeam::sysid
