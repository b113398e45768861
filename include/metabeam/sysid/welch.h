#pragma once
/// @file
/// Frequency responses from time records (docs/theory.md §8): the H1 estimator with Welch
/// averaging, its coherence, and transmissibilities measured against the injected signal.
///
/// With the reference d (the injected excitation) and the outputs y_j, cut into M segments of
/// L samples that start every `hop` samples, windowed by w and transformed,
///
///     D_m[k] = Σ_{n<L} w[n] d[s_m + n] e^{−j2πkn/L},   Y_{j,m}[k] likewise,
///     S_dd[k]  = c_k / (M f_s Σ w²) Σ_m |D_m[k]|²          (one-sided PSD, V²/Hz)
///     S_dy[k]  = c_k / (M f_s Σ w²) Σ_m conj(D_m[k]) Y_{j,m}[k]
///     S_yy[k]  = c_k / (M f_s Σ w²) Σ_m |Y_{j,m}[k]|²
///     H_j[k]   = S_dy[k] / S_dd[k]                          (H1: unbiased by output noise)
///     γ²_j[k]  = |S_dy[k]|² / (S_dd[k] S_yy[k])             (coherence, in [0, 1])
///
/// at f_k = k f_s / L, k = 0 … ⌊L/2⌋, with c_k = 1 at DC and (L even) Nyquist and 2 elsewhere.
/// The conjugate sits on the reference, so H = Y / D: an output y = g d gives H = g. Nothing is
/// removed from the records (no detrending); a mean shows up at DC.

#include <Eigen/Dense>
#include <span>
#include <string>
#include <vector>

namespace metabeam::sysid {

/// The taper applied to each segment.
enum class Window {
  kHann,         ///< w[n] = ½ (1 − cos(2πn / L)), the periodic Hann window (default)
  kRectangular,  ///< w[n] = 1: exact for signals periodic in L (a multisine of period L)
};
/// "hann", "rectangular".
const char* ToString(Window window);
/// @throws std::invalid_argument naming the accepted values.
Window WindowFromString(const std::string& name);

/// How the records are cut and averaged. Defaults: docs/theory.md §8, 8192-sample segments
/// (0.82 s, 1.22 Hz bins at 10 kHz) with a Hann window and 50 % overlap.
///
/// | field          | meaning                                 | unit | constraint          |
/// |----------------|-----------------------------------------|------|---------------------|
/// | segment_length | L, samples per segment                  | 1    | ≥ 8                 |
/// | overlap        | the fraction of L shared by neighbours  | 1    | [0, 1), hop ≥ 1     |
/// | window         | the taper                               |      |                     |
///
/// The hop between segment starts is L − round(overlap L); the number of segments of an
/// N-sample record is M = 1 + ⌊(N − L) / hop⌋ (the tail beyond the last segment is unused).
struct WelchOptions {
  int segment_length = 8192;
  double overlap = 0.5;
  Window window = Window::kHann;

  /// @throws std::invalid_argument naming the field and its value.
  void Validate() const;
  /// L − round(overlap L). @throws std::invalid_argument as Validate.
  int hop() const;

  /// Field-by-field equality.
  bool operator==(const WelchOptions&) const = default;
};

/// An H1 estimate of several outputs against one reference (see the file comment for the
/// equations).
///
/// | member        | shape            | unit                 |
/// |---------------|------------------|----------------------|
/// | f_hz          | B                | Hz, f_k = k f_s / L  |
/// | H             | B × outputs      | output unit / V      |
/// | coherence     | B × outputs      | 1, in [0, 1]         |
/// | reference_psd | B                | V²/Hz (S_dd)         |
/// | output_psd    | B × outputs      | output unit² / Hz    |
///
/// B = ⌊L/2⌋ + 1 bins. Where S_dd[k] = 0 (the reference has no energy in the bin) H is 0 and the
/// coherence 0; where S_yy[k] = 0 the coherence is 0. Nothing is NaN.
struct FrfEstimate {
  Eigen::VectorXd f_hz;
  Eigen::MatrixXcd H;
  Eigen::MatrixXd coherence;
  Eigen::VectorXd reference_psd;
  Eigen::MatrixXd output_psd;
  int segments = 0;  ///< M, the number of averaged segments
};

/// H1 of every output against `reference` with Welch averaging (docs/theory.md §8), the records
/// sampled at fs_hz. One FFTW plan serves all segments and outputs (planned under
/// digital::FftwPlannerMutex()); the per-segment work allocates nothing.
/// @throws std::invalid_argument if fs_hz <= 0, the options are invalid, the reference is
///         shorter than one segment, an output's length differs from the reference's, or a
///         sample is not finite.
FrfEstimate EstimateH1(std::span<const double> reference,
                       std::span<const std::span<const double>> outputs, double fs_hz,
                       const WelchOptions& options = {});
/// The same, for outputs held in vectors, e.g. `EstimateH1(d, {&y1, &y2}, fs)` (no copies are
/// made). Outputs in a `std::vector<std::vector<double>> ys` go to the span overload as
/// `std::vector<std::span<const double>>(ys.begin(), ys.end())`.
/// @throws std::invalid_argument also if a pointer is null.
FrfEstimate EstimateH1(std::span<const double> reference,
                       const std::vector<const std::vector<double>*>& outputs, double fs_hz,
                       const WelchOptions& options = {});

/// A transmissibility T = x_out / x_ref measured through the injected signal (docs/theory.md §8):
///
///     T[k] = H_out[k] / H_ref[k],   coherence[k] = min(γ²_out[k], γ²_ref[k]),
///
/// on the bins f_hz of the estimate. Where H_ref[k] = 0, T is 0 and the coherence 0.
struct TransmissibilityEstimate {
  Eigen::VectorXd f_hz;
  Eigen::VectorXcd T;
  Eigen::VectorXd coherence;
};

/// T = H(:, output) / H(:, reference_output) of an estimate.
/// @throws std::invalid_argument if an index is not a column of e.H.
TransmissibilityEstimate EstimateTransmissibility(const FrfEstimate& e, int output,
                                                  int reference_output);

}  // namespace metabeam::sysid
