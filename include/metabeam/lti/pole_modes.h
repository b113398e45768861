#pragma once
/// @file
/// The poles of a plant read as modes: what `metabeam modes` lists for a plant file and the
/// report's mode table shows when there is no beam model.

#include <Eigen/Dense>
#include <string>
#include <vector>

namespace metabeam::lti {

/// One mode of a pole set: an oscillatory pair (the member with Im p > 0) or a real pole.
///
/// - f_hz: the natural frequency |p|/2π, Hz;
/// - zeta: the damping ratio −Re p/|p| (1 for a stable real pole, −1 for an unstable one, 0 at
///   p = 0);
/// - oscillatory: the pole has a partner p̄ (Im p ≠ 0 beyond round-off, kOscillatoryTolerance).
struct PoleMode {
  double f_hz = 0.0;
  double zeta = 0.0;
  bool oscillatory = false;
  /// "pair" or "real".
  const char* kind() const { return oscillatory ? "pair" : "real"; }
};

/// A pole p counts as oscillatory when |Im p| > kOscillatoryTolerance · max(|p|, 1 rad/s):
/// eigenvalue solvers return real poles with imaginary parts of round-off size (about
/// 1e-15 |p|), while the most heavily damped pair that matters (ζ = 1 − 1e-12) has
/// |Im p| ≈ 1.4e-6 |p|, far above it.
inline constexpr double kOscillatoryTolerance = 1e-9;

/// The poles as modes, by increasing frequency (ties by damping): one entry per oscillatory
/// pair (the member with Im p > 0; a member with Im p < 0 is skipped) and one per real pole.
std::vector<PoleMode> PolesAsModes(const Eigen::VectorXcd& poles);

}  // namespace metabeam::lti
