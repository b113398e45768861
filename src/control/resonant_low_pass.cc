#include "metabeam/control/resonant_low_pass.h"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

namespace metabeam::control {

void ResonantLowPass::Validate() const {
  if (sign != 1.0 && sign != -1.0) {
    throw std::invalid_argument(
        fmt::format("ResonantLowPass: sign must be +1 or -1; got {}.", sign));
  }
  if (!std::isfinite(gain) || gain < 0.0) {
    throw std::invalid_argument(
        fmt::format("ResonantLowPass: gain must be finite and >= 0; got {}.", gain));
  }
  if (!std::isfinite(zeta) || !(zeta > 0.0)) {
    throw std::invalid_argument(
        fmt::format("ResonantLowPass: zeta must be finite and > 0; got {}.", zeta));
  }
  if (!std::isfinite(omega_c) || !(omega_c > 0.0)) {
    throw std::invalid_argument(
        fmt::format("ResonantLowPass: omega_c must be finite and > 0 rad/s; got {}.", omega_c));
  }
}

std::complex<double> ResonantLowPass::Evaluate(std::complex<double> s) const {
  const std::complex<double> x = s / omega_c;
  return sign * gain / (x * x + 2.0 * zeta * x + 1.0);
}

lti::StateSpace ResonantLowPass::ToStateSpace() const {
  Eigen::MatrixXd A(2, 2), B(2, 1), C(1, 2), D = Eigen::MatrixXd::Zero(1, 1);
  A << 0.0, 1.0, -omega_c * omega_c, -2.0 * zeta * omega_c;
  B << 0.0, 1.0;
  C << sign * gain * omega_c * omega_c, 0.0;
  return lti::StateSpace(A, B, C, D);
}

ResonantLowPass ResonantLowPass::WithGainScaled(double scale) const {
  ResonantLowPass out = *this;
  out.gain *= scale;
  return out;
}

}  // namespace metabeam::control
