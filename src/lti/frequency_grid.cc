#include "metabeam/lti/frequency_grid.h"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

namespace metabeam::lti {

FrequencyGrid::FrequencyGrid(Eigen::VectorXd omega_rad_s) : omega_(std::move(omega_rad_s)) {
  for (Eigen::Index k = 0; k < omega_.size(); ++k) {
    if (!std::isfinite(omega_[k]) || omega_[k] < 0.0) {
      throw std::invalid_argument(fmt::format(
          "FrequencyGrid(): omega[{}] must be finite and >= 0 rad/s; got {}.", k, omega_[k]));
    }
    if (k > 0 && !(omega_[k] > omega_[k - 1])) {
      throw std::invalid_argument(fmt::format(
          "FrequencyGrid(): frequencies must be strictly increasing; omega[{}] = {} follows {}.", k,
          omega_[k], omega_[k - 1]));
    }
  }
}

FrequencyGrid FrequencyGrid::Linear(double start, double stop, int count) {
  if (count == 1 && start == stop && std::isfinite(start) && start >= 0.0) {
    return FrequencyGrid(Eigen::VectorXd::Constant(1, start));
  }
  if (count < 2 || !(start >= 0.0) || !(stop > start) || !std::isfinite(stop)) {
    throw std::invalid_argument(fmt::format(
        "FrequencyGrid::Linear(): need 0 <= start < stop and count >= 2; got start = {}, stop = "
        "{}, count = {}.",
        start, stop, count));
  }
  Eigen::VectorXd w(count);
  for (int k = 0; k < count; ++k) w[k] = start + (stop - start) * k / (count - 1);
  w[count - 1] = stop;
  return FrequencyGrid(std::move(w));
}

FrequencyGrid FrequencyGrid::Logarithmic(double start, double stop, int count) {
  if (count < 2 || !(start > 0.0) || !(stop > start) || !std::isfinite(stop)) {
    throw std::invalid_argument(fmt::format(
        "FrequencyGrid::Logarithmic(): need 0 < start < stop and count >= 2; got start = {}, "
        "stop = {}, count = {}.",
        start, stop, count));
  }
  Eigen::VectorXd w(count);
  const double l0 = std::log(start), l1 = std::log(stop);
  for (int k = 0; k < count; ++k) w[k] = std::exp(l0 + (l1 - l0) * k / (count - 1));
  w[0] = start;
  w[count - 1] = stop;
  return FrequencyGrid(std::move(w));
}

FrequencyGrid FrequencyGrid::LinearHz(double start_hz, double stop_hz, int count) {
  return Linear(kTwoPi * start_hz, kTwoPi * stop_hz, count);
}

FrequencyGrid FrequencyGrid::LogarithmicHz(double start_hz, double stop_hz, int count) {
  return Logarithmic(kTwoPi * start_hz, kTwoPi * stop_hz, count);
}

FrequencyGrid FrequencyGrid::FromHz(const Eigen::VectorXd& f_hz) {
  return FrequencyGrid(kTwoPi * f_hz);
}

Eigen::VectorXd FrequencyGrid::hz() const { return omega_ / kTwoPi; }

}  // namespace metabeam::lti
