#include "metabeam/control/resonant_bank.h"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

#include "metabeam/control/stability.h"
#include "metabeam/lti/frequency_grid.h"

namespace metabeam::control {

void ResonantBankSpec::Validate() const {
  if (!std::isfinite(fc_hz) || !(fc_hz > 0.0)) {
    throw std::invalid_argument(fmt::format("controller.fc_hz must be > 0; got {}.", fc_hz));
  }
  if (!std::isfinite(zeta) || !(zeta > 0.0)) {
    throw std::invalid_argument(fmt::format("controller.zeta must be > 0; got {}.", zeta));
  }
  if (!std::isfinite(gain_fraction) || !(gain_fraction > 0.0)) {
    throw std::invalid_argument(
        fmt::format("controller.gain_fraction must be > 0; got {}.", gain_fraction));
  }
  if (gain && (!std::isfinite(*gain) || *gain < 0.0)) {
    throw std::invalid_argument(fmt::format("controller.gain must be >= 0; got {}.", *gain));
  }
  if (sign && *sign != 1.0 && *sign != -1.0) {
    throw std::invalid_argument(fmt::format("controller.sign must be 1 or -1; got {}.", *sign));
  }
  for (size_t k = 0; k < gains.size(); ++k) {
    if (!std::isfinite(gains[k]) || gains[k] < 0.0) {
      throw std::invalid_argument(
          fmt::format("controller.gains[{}] must be >= 0; got {}.", k, gains[k]));
    }
  }
  for (size_t k = 0; k < signs.size(); ++k) {
    if (signs[k] != 1.0 && signs[k] != -1.0) {
      throw std::invalid_argument(
          fmt::format("controller.sign[{}] must be 1 or -1; got {}.", k, signs[k]));
    }
  }
  for (size_t k = 0; k < zetas.size(); ++k) {
    if (!std::isfinite(zetas[k]) || !(zetas[k] > 0.0)) {
      throw std::invalid_argument(
          fmt::format("controller.zeta[{}] must be > 0; got {}.", k, zetas[k]));
    }
  }
  for (size_t k = 0; k < fcs_hz.size(); ++k) {
    if (!std::isfinite(fcs_hz[k]) || !(fcs_hz[k] > 0.0)) {
      throw std::invalid_argument(
          fmt::format("controller.fc_hz[{}] must be > 0; got {}.", k, fcs_hz[k]));
    }
  }
}

double ResonantBankSpec::ReferenceFcHz() const {
  if (fcs_hz.empty()) return fc_hz;
  double log_sum = 0.0;
  for (double f : fcs_hz) log_sum += std::log(f);
  return std::exp(log_sum / static_cast<double>(fcs_hz.size()));
}

double ResonantBankSpec::ReferenceZeta() const {
  if (zetas.empty()) return zeta;
  double sum = 0.0;
  for (double z : zetas) sum += z;
  return sum / static_cast<double>(zetas.size());
}

Eigen::VectorXd ResolveSigns(const LoopPlant& plant, const ResonantBankSpec& spec) {
  const int n = plant.num_cells();
  if (!spec.signs.empty()) {
    if (static_cast<int>(spec.signs.size()) != n) {
      throw std::invalid_argument(fmt::format(
          "controller.sign must have one entry per cell ({}); got {}.", n, spec.signs.size()));
    }
    return Eigen::Map<const Eigen::VectorXd>(spec.signs.data(), n);
  }
  if (spec.sign) return Eigen::VectorXd::Constant(n, *spec.sign);
  return DefaultSigns(plant);
}

ControllerBank MakeResonantBank(const LoopPlant& plant, const ResonantBankSpec& spec) {
  spec.Validate();
  const int n = plant.num_cells();
  auto check_length = [n](const std::vector<double>& v, const char* key) {
    if (!v.empty() && static_cast<int>(v.size()) != n) {
      throw std::invalid_argument(fmt::format(
          "controller.{} must have one entry per cell ({}); got {}.", key, n, v.size()));
    }
  };
  check_length(spec.gains, "gains");
  check_length(spec.signs, "sign");
  check_length(spec.zetas, "zeta");
  check_length(spec.fcs_hz, "fc_hz");
  Eigen::VectorXd qs, signs;
  if (!spec.gain && spec.gains.empty()) {
    try {
      qs = plant.QuasiStaticGains();
    } catch (const std::runtime_error& e) {
      throw std::invalid_argument(fmt::format(
          "MakeResonantBank(): {} A gain fraction needs G_ii^qs; give controller.gain instead.",
          e.what()));
    }
    for (int i = 0; i < n; ++i) {
      if (!(std::abs(qs[i]) > 0.0) || !std::isfinite(qs[i])) {
        throw std::invalid_argument(fmt::format(
            "MakeResonantBank(): G_ii^qs of cell {} is {}, so gain_fraction/|G_ii^qs| has no "
            "value; give controller.gain instead.",
            i + 1, qs[i]));
      }
    }
  }
  signs = ResolveSigns(plant, spec);
  std::vector<ResonantLowPass> laws;
  for (int i = 0; i < n; ++i) {
    const double sigma = signs[i];
    const double zeta = spec.zetas.empty() ? spec.zeta : spec.zetas[i];
    const double g = !spec.gains.empty() ? spec.gains[i]
                     : spec.gain         ? *spec.gain
                                         : spec.gain_fraction / std::abs(qs[i]);
    const double fc = spec.fcs_hz.empty() ? spec.fc_hz : spec.fcs_hz[i];
    laws.push_back({sigma, g, zeta, lti::kTwoPi * fc});
  }
  return ControllerBank::PerCell(std::move(laws));
}

}  // namespace metabeam::control
