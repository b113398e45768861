#pragma once
/// @file
/// Frequency grids in rad/s, with helpers for grids given in Hz.

#include <Eigen/Dense>
#include <vector>

namespace metabeam::lti {

/// An ordered set of angular frequencies ω_k ≥ 0 (rad/s), strictly increasing.
/// The library API works in rad/s; the `*Hz` helpers convert with ω = 2π f.
class FrequencyGrid {
 public:
  /// An empty grid.
  FrequencyGrid() = default;
  /// @throws std::invalid_argument if a value is negative, not finite, or the values are not
  ///         strictly increasing.
  explicit FrequencyGrid(Eigen::VectorXd omega_rad_s);

  /// `count` points evenly spaced from `start` to `stop` inclusive (rad/s).
  /// @throws std::invalid_argument unless 0 ≤ start < stop and count ≥ 2 (count = 1 with
  ///         start == stop gives one point).
  static FrequencyGrid Linear(double start_rad_s, double stop_rad_s, int count);
  /// `count` points logarithmically spaced from `start` to `stop` inclusive (rad/s).
  /// @throws std::invalid_argument unless 0 < start < stop and count ≥ 2.
  static FrequencyGrid Logarithmic(double start_rad_s, double stop_rad_s, int count);
  /// Linear grid given in Hz.
  static FrequencyGrid LinearHz(double start_hz, double stop_hz, int count);
  /// Logarithmic grid given in Hz.
  static FrequencyGrid LogarithmicHz(double start_hz, double stop_hz, int count);
  /// Grid from frequencies in Hz.
  static FrequencyGrid FromHz(const Eigen::VectorXd& f_hz);

  /// The angular frequencies (rad/s).
  const Eigen::VectorXd& omega() const { return omega_; }
  /// The frequencies in Hz.
  Eigen::VectorXd hz() const;
  int size() const { return static_cast<int>(omega_.size()); }
  double operator[](int k) const { return omega_[k]; }

 private:
  Eigen::VectorXd omega_;
};

/// 2π, for conversions between Hz and rad/s.
inline constexpr double kTwoPi = 6.283185307179586476925286766559;

}  // namespace metabeam::lti
