#pragma once
/// @file
/// The controllers as the FPGA runs them (docs/theory.md §7): one biquad per cell, discretized
/// from the resonant low-pass, in double and in fixed point.

#include <cmath>
#include <complex>
#include <cstdint>
#include <string>

#include "metabeam/control/resonant_low_pass.h"

namespace metabeam::digital {

/// H(z) = (b0 + b1 z⁻¹ + b2 z⁻²) / (1 + a1 z⁻¹ + a2 z⁻²).
struct Biquad {
  double b0 = 0.0, b1 = 0.0, b2 = 0.0, a1 = 0.0, a2 = 0.0;

  /// H(e^{jωT}) at ω rad/s for the sample rate fs_hz.
  std::complex<double> Response(double omega, double fs_hz) const;
  /// The two poles (roots of z² + a1 z + a2).
  std::pair<std::complex<double>, std::complex<double>> Poles() const;
  /// The ℓ1 norm Σ|h[k]| of the impulse response of 1/(1 + a1 z⁻¹ + a2 z⁻²), summed until the
  /// tail is below 1e-15 of the sum (at most `max_terms`). Infinite for an unstable filter.
  double DenominatorL1(int max_terms = 10'000'000) const;
};

/// How a continuous controller becomes a biquad.
enum class Discretization {
  kTustinPrewarp,  ///< s = K (z − 1)/(z + 1), K = ω_c / tan(ω_c T/2): exact at ω_c (default)
  kTustin,         ///< K = 2/T
  kZoh,            ///< exact zero-order hold of the controller's state space
  kMatched,        ///< poles e^{pT}, both zeros at z = −1, DC gain matched
};
/// "tustin_prewarp", "tustin", "zoh", "matched".
const char* ToString(Discretization method);
/// @throws std::invalid_argument naming the accepted values.
Discretization DiscretizationFromString(const std::string& name);

/// The biquad of C(s) = σ g / (s²/ω_c² + 2ζ s/ω_c + 1) at the sample rate fs_hz.
/// @throws std::invalid_argument if the law is invalid, fs_hz <= 0, or ω_c is at or above the
///         Nyquist frequency (Tustin with prewarp has no map there).
Biquad Discretize(const control::ResonantLowPass& law, double fs_hz,
                  Discretization method = Discretization::kTustinPrewarp);

/// A fixed-point format: `word` bits in two's complement, `fraction` of them after the point.
struct FixedFormat {
  int word = 32;
  int fraction = 29;
  double step() const;      ///< 2^−fraction
  double largest() const;   ///< (2^(word−1) − 1) 2^−fraction
  double smallest() const;  ///< −2^(word−1) 2^−fraction
  /// @throws std::invalid_argument unless 2 <= word <= 64 and 0 <= fraction < word.
  void Validate(const char* what) const;

  /// Field-by-field equality.
  bool operator==(const FixedFormat&) const = default;
};

enum class Rounding { kNearest, kTruncate };
/// "nearest", "truncate".
const char* ToString(Rounding rounding);
/// @throws std::invalid_argument naming the accepted values.
Rounding RoundingFromString(const std::string& name);

/// The formats of a fixed-point biquad (defaults: 32-bit words; coefficients Q3.29 hold
/// |a1| < 2; signals ±16 V-equivalent with 27 fraction bits).
struct FixedPointSpec {
  FixedFormat coefficients{32, 29};
  FixedFormat signals{32, 27};  ///< input, output and the two states
  Rounding rounding = Rounding::kNearest;

  /// Field-by-field equality.
  bool operator==(const FixedPointSpec&) const = default;
};

/// What quantizing the coefficients does.
struct QuantizationReport {
  Biquad quantized;                  ///< the coefficients as the integers represent them
  double max_coefficient_error = 0;  ///< max |c − c_q|
  double pole_displacement = 0;      ///< max |p − p_q| over the two poles (z-plane)
  bool stable = true;                ///< both quantized poles inside the unit circle
  /// A bound on |y_fixed − y_double| for inputs with |x| ≤ 1 (in signal units): coefficient
  /// error ‖h − h_q‖₁ plus rounding at the two states and the output, amplified by the ℓ1 gains
  /// of the paths from each rounding point to the output. Infinite if the quantized filter is
  /// unstable.
  double output_error_bound = 0;
};

/// A transposed-direct-form-II biquad in double precision.
class BiquadDouble {
 public:
  explicit BiquadDouble(const Biquad& c) : c_(c) {}
  double Step(double x) {
    const double y = c_.b0 * x + s1_;
    s1_ = c_.b1 * x - c_.a1 * y + s2_;
    s2_ = c_.b2 * x - c_.a2 * y;
    return y;
  }
  void Reset() { s1_ = s2_ = 0.0; }

 private:
  Biquad c_;
  double s1_ = 0.0, s2_ = 0.0;
};

/// A transposed-direct-form-II biquad in fixed point: integer coefficients and states, products
/// accumulated in 128 bits, rounded (or truncated) and saturated to the signal format.
class BiquadFixed {
 public:
  /// @throws std::invalid_argument if a format is invalid or a coefficient does not fit.
  BiquadFixed(const Biquad& c, const FixedPointSpec& spec);
  /// One sample; x and y in signal units. Saturations are counted.
  double Step(double x) {
    const double scaled = std::nearbyint(std::ldexp(x, spec_.signals.fraction));
    int64_t xq;
    if (!(scaled < hi_)) {  // hi_ = 2^(word−1): the first value past the largest
      xq = max_;
      ++saturations_;
    } else if (!(scaled >= lo_)) {
      xq = min_;
      ++saturations_;
    } else {
      xq = static_cast<int64_t>(scaled);
    }
    return std::ldexp(static_cast<double>(StepInteger(xq)), -spec_.signals.fraction);
  }
  /// One sample on integers of the signal format. When every accumulator provably fits 64
  /// bits (narrow(), true for 32-bit words) it runs in int64, else in 128 bits; the results
  /// are identical.
  int64_t StepInteger(int64_t xq) {
    if (!narrow_) return StepWide(xq);
    const int64_t y = Narrow(q_[0] * xq + (s1_ << fc_));
    s1_ = Narrow(q_[1] * xq - q_[3] * y + (s2_ << fc_));
    s2_ = Narrow(q_[2] * xq - q_[4] * y);
    return y;
  }
  /// Whether StepInteger() runs in 64-bit arithmetic.
  bool narrow() const { return narrow_; }
  void Reset() { s1_ = s2_ = 0; }
  int64_t saturations() const { return saturations_; }
  const QuantizationReport& report() const { return report_; }
  /// The integer coefficients (b0 b1 b2 a1 a2) in the coefficient format.
  const int64_t* integer_coefficients() const { return q_; }

 private:
  int64_t StepWide(int64_t xq);
  // Rounds an accumulator by the coefficient fraction (adding half a step first to round to
  // nearest; the shift floors) and saturates it to the signal word.
  int64_t Narrow(int64_t acc) {
    acc = (acc + half_) >> fc_;
    if (acc > max_) {
      ++saturations_;
      return max_;
    }
    if (acc < min_) {
      ++saturations_;
      return min_;
    }
    return acc;
  }
  FixedPointSpec spec_;
  int64_t q_[5] = {0, 0, 0, 0, 0};
  bool narrow_ = false;
  int fc_ = 0;                  // the coefficient fraction
  int64_t half_ = 0;            // 2^(fc − 1) when rounding to nearest, else 0
  int64_t max_ = 0, min_ = 0;   // the signal word's range, as integers
  double hi_ = 0.0, lo_ = 0.0;  // 2^(word−1) and −2^(word−1), exact in double
  int64_t s1_ = 0, s2_ = 0;
  int64_t saturations_ = 0;
  QuantizationReport report_;
};

/// The coefficient quantization of `c` in `spec`, with the error bound (see QuantizationReport).
/// @throws std::invalid_argument if a coefficient does not fit the coefficient format.
QuantizationReport AnalyzeQuantization(const Biquad& c, const FixedPointSpec& spec);

}  // namespace metabeam::digital
