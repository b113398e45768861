#pragma once
/// @file
/// The resonant low-pass controller of the seed paper (§2.5).

#include <complex>
#include <string>

#include "metabeam/lti/state_space.h"

namespace metabeam::control {

/// C(s) = σ g / (s²/ω_c² + 2 ζ s/ω_c + 1)   (paper §2.5; docs/theory.md §4)
///
/// | field      | meaning                         | unit  | constraint |
/// |------------|---------------------------------|-------|------------|
/// | sign       | σ, the loop sign                | 1     | ±1         |
/// | gain       | g, the DC magnitude             | V/V   | ≥ 0        |
/// | zeta       | ζ, the controller damping       | 1     | > 0        |
/// | omega_c    | ω_c, the targeted frequency     | rad/s | > 0        |
///
/// The loop is u = d − C(s) y (docs/theory.md §4), so σ = −sign(G_ii^qs) gives the
/// positive-position-feedback loop that is stable for g < 1/|G_ii^qs| on collocated plants.
/// Defaults: the seed controller of docs/theory.md §10 (ζ = 0.1) at f_c = 500 Hz, unit gain.
struct ResonantLowPass {
  double sign = -1.0;
  double gain = 1.0;
  double zeta = 0.1;
  double omega_c = 2.0 * 3.14159265358979323846 * 500.0;

  /// @throws std::invalid_argument naming the field when a constraint above fails.
  void Validate() const;
  /// C(s) at one complex frequency.
  std::complex<double> Evaluate(std::complex<double> s) const;
  /// C(jω) on the imaginary axis, ω in rad/s; the same value as Evaluate({0, ω}) by a cheaper
  /// division (the denominator's magnitude is ≥ min(1, 2ζ)² away from overflow and underflow).
  std::complex<double> EvaluateAt(double omega_rad_s) const {
    const double x = omega_rad_s / omega_c;
    const double re = 1.0 - x * x, im = 2.0 * zeta * x;
    const double scale = sign * gain / (re * re + im * im);
    return {re * scale, -im * scale};
  }
  /// C(0) = σ g.
  double DcGain() const { return sign * gain; }
  /// The controllable-canonical realization: states (x, ẋ) of x'' + 2ζω_c x' + ω_c² x = y,
  /// A = [0 1; −ω_c² −2ζω_c], B = [0; 1], C = [σ g ω_c², 0], D = 0.
  lti::StateSpace ToStateSpace() const;
  /// A copy with the gain multiplied by `scale` (≥ 0).
  ResonantLowPass WithGainScaled(double scale) const;
};

}  // namespace metabeam::control
