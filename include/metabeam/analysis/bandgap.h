#pragma once
/// @file
/// Bandgap metrics of an attenuation curve (REFERENCE.md §6).

#include <Eigen/Dense>
#include <complex>
#include <vector>

namespace metabeam::analysis {

/// Where and how the bandgap metrics are taken.
struct BandgapOptions {
  double fc_hz = 500.0;                      ///< the target f_c
  double window_lo = 0.85, window_hi = 1.3;  ///< depth search window, × f_c (REFERENCE §6)
  std::vector<double> thresholds_db = {3.0, 6.0, 10.0};  ///< X of the bands A ≤ −X (REFERENCE §6)
  /// A closed-loop pole inside a band with damping below this makes the band invalid
  /// (assumption: half the seed's 1 % modal damping).
  double light_damping = 0.005;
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
