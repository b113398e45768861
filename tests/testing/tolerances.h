#pragma once
// Named tolerances shared by the tests. Each says why it is the size it is; a test that needs a
// bound specific to its own computation defines it locally, with its reason, next to the test.

namespace metabeam::testing {

// Relative round-off of a short chain of products and sums of O(1) numbers: a few ulps
// (ε ≈ 2.2e-16) amplified by at most a few dozen operations.
inline constexpr double kRoundOff = 1e-12;

// Values that are the same floating-point operations in a different order (a sum regrouped, a
// product reassociated): a handful of ulps, no amplification.
inline constexpr double kReordered = 1e-14;

// A backward-stable solve of a well-conditioned system (condition ≲ 1e3): ε times the
// condition, with room for the dimension.
inline constexpr double kLinearSolve = 1e-11;

// A frequency response near a lightly damped resonance (ζ ~ 1 %), where (jωI − A) has a
// condition of ~1/ζ² relative to its largest entry: backward-stable evaluations agree to
// ε·cond·n.
inline constexpr double kResonantSolve = 1e-10;

// Eigenvalues of a nonsymmetric real matrix by the QR algorithm: accurate to ~ε‖A‖ absolutely,
// i.e. this much relative to ‖A‖ for simple, well-separated eigenvalues.
inline constexpr double kEigenSolve = 1e-12;

// A bisection stopped at a 1e-10 relative bracket: the result is within the bracket of the true
// crossing, so two independent bisections agree to twice that.
inline constexpr double kBisection = 2e-10;

// The voltage-mode sensor filter's corner (~20 Hz) against its formula 1/(2π R C_p), Hz: the
// round-off of a few operations on a 20 Hz value (a few times 1e-15 Hz), with ample room.
inline constexpr double kVoltageCornerHz = 1e-12;

}  // namespace metabeam::testing
