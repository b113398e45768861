#pragma once
/// @file
/// Bandgap metrics of an attenuation curve (docs/theory.md §6).

#include <Eigen/Dense>
#include <complex>
#include <vector>

namespace metabeam::analysis {

/// Where around a target f_c the attenuation is judged, as fractions of f_c: the window in
/// which the depth (the deepest point) is sought, and the band over which the mean attenuation
/// is the design objective. This is the one home of these defaults; every options struct and
/// the project file start from it.
///
// clang-format off
/// | field     | meaning                               | default | source                         |
/// |-----------|---------------------------------------|---------|--------------------------------|
/// | window_lo | depth search window, lower edge × f_c | 0.85    | docs/theory.md §6 (assumption)  |
/// | window_hi | depth search window, upper edge × f_c | 1.3     | docs/theory.md §6 (assumption)  |
/// | band_lo   | band of the mean, lower edge × f_c    | 0.9     | docs/theory.md §10 (assumption) |
/// | band_hi   | band of the mean, upper edge × f_c    | 1.25    | docs/theory.md §10 (assumption) |
// clang-format on
///
/// The window is wider than the band: the resonant controller's dip lies a little below f_c
/// for light controller damping and a little above it near a mode.
struct BandWindow {
  double window_lo = 0.85, window_hi = 1.3;
  double band_lo = 0.9, band_hi = 1.25;
  /// @throws std::invalid_argument unless 0 < window_lo < window_hi and 0 < band_lo < band_hi
  ///         (all finite), naming the field.
  void Validate() const;
  bool operator==(const BandWindow&) const = default;
};

/// The band thresholds X (dB) of the bands A ≤ −X, and the lightly damped pole that
/// invalidates a band: defaults of BandgapOptions and of the project file.
struct BandThresholds {
  /// docs/theory.md §6: the report quotes 3, 6 and 10 dB bands.
  static std::vector<double> Default() { return {3.0, 6.0, 10.0}; }
  /// The threshold a summary quotes when one must be chosen: 6 dB.
  static constexpr double kPreferredDb = 6.0;
  /// A closed-loop pole inside a band with damping below this makes the band invalid
  /// (assumption: half the seed's 1 % modal damping).
  static constexpr double kLightDamping = 0.005;
};

/// The index in `thresholds_db` of the band a summary quotes: the 6 dB band if it is among
/// them, else the first. @throws std::invalid_argument if the list is empty.
int PreferredBandIndex(const std::vector<double>& thresholds_db);

/// Where and how the bandgap metrics are taken.
struct BandgapOptions {
  double fc_hz = 500.0;                       ///< the target f_c
  double window_lo = BandWindow{}.window_lo;  ///< depth search window, × f_c (BandWindow)
  double window_hi = BandWindow{}.window_hi;
  std::vector<double> thresholds_db = BandThresholds::Default();  ///< X of the bands A ≤ −X
  /// A closed-loop pole inside a band with damping below this makes the band invalid.
  double light_damping = BandThresholds::kLightDamping;
  /// @throws std::invalid_argument naming the field.
  void Validate() const;
};

/// The band for one threshold X: the contiguous interval where A ≤ −X that contains the
/// deepest point of the search window. Its edges are interpolated linearly in frequency between
/// the grid points where A crosses −X; a band that reaches an end of the grid stops there.
struct Band {
  double threshold_db = 0.0;
  bool found = false;  ///< false if the depth does not reach −X
  double f_lo_hz = 0.0, f_hi_hz = 0.0;
  bool open_lo = false, open_hi = false;  ///< the band reaches the grid's first / last point
  double mean_db = 0.0;         ///< mean of A over [f_lo, f_hi] (trapezoidal, edges at −X)
  double rel_width = 0.0;       ///< (f_hi − f_lo)/f_c
  double spillover_db = 0.0;    ///< max A outside the band (> 0: amplification)
  double f_spillover_hz = 0.0;  ///< where it lies
  /// Lightly damped closed-loop poles (ζ < light_damping) with |p|/2π inside the band; a band
  /// with any is not valid.
  std::vector<std::complex<double>> light_poles;
  bool valid() const { return found && light_poles.empty(); }
};

/// The metrics of one attenuation curve.
struct BandgapMetrics {
  double depth_db = 0.0;    ///< min A over the search window
  double f_depth_hz = 0.0;  ///< where (a grid point)
  std::vector<Band> bands;  ///< one per threshold, in the order of the options
};

/// Metrics of A(f) on the grid `f_hz` (increasing). `poles` are the closed-loop poles for the
/// validity check (empty: not checked). The caller decides stability: an unstable loop has no
/// attenuation to measure.
/// @throws std::invalid_argument if the sizes differ, the grid is not increasing, or the window
///         holds no grid point.
BandgapMetrics ComputeBandgapMetrics(const Eigen::VectorXd& f_hz, const Eigen::VectorXd& a_db,
                                     const BandgapOptions& options,
                                     const Eigen::VectorXcd& poles = {});

}  // namespace metabeam::analysis
