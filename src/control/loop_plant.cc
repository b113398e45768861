#include "metabeam/control/loop_plant.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <list>
#include <mutex>
#include <stdexcept>
#include <utility>

namespace metabeam::control {

// The eigenvalues of G diag(d) for the gain directions d (normalized to max |d_i| = 1) used
// last, newest first.
struct LoopPlant::LociCache {
  std::mutex mutex;
  std::list<std::pair<Eigen::VectorXd, std::shared_ptr<const Eigen::MatrixXcd>>> entries;
};

LoopPlant::LoopPlant(lti::Plant plant) : plant_(std::move(plant)) {}

LoopPlant LoopPlant::Measured(lti::FrequencyResponse loop, Eigen::MatrixXd qs,
                              NyquistOptions options, std::string source) {
  options.Validate();
  const int n = loop.num_outputs();
  if (n < 1 || loop.num_inputs() != n) {
    throw std::invalid_argument(fmt::format(
        "{}: a measured loop needs as many sensors as actuators (one pair per cell); got {} "
        "sensors × {} actuators.",
        source, loop.num_outputs(), loop.num_inputs()));
  }
  const Eigen::VectorXd hz = loop.grid().hz();
  if (hz.size() < 2 || !(hz(0) > 0.0)) {
    throw std::invalid_argument(fmt::format(
        "{}: a measured loop needs at least 2 frequencies from a positive one; got {} starting at "
        "{:g} Hz.",
        source, hz.size(), hz.size() > 0 ? hz(0) : 0.0));
  }
  for (int k = 0; k < loop.num_frequencies(); ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const std::complex<double> v = loop(k, i, j);
        if (!std::isfinite(v.real()) || !std::isfinite(v.imag())) {
          throw std::invalid_argument(fmt::format(
              "{}: {}/{} at {:.9g} Hz is not finite ({}{:+}j).", source, loop.output_names()[i],
              loop.input_names()[j], hz(k), v.real(), v.imag()));
        }
      }
    }
  }
  if (qs.rows() != n || qs.cols() != n || !qs.allFinite()) {
    throw std::invalid_argument(
        fmt::format("{}: the quasi-static gain must be a finite {}×{} matrix; got {}×{}.", source,
                    n, n, qs.rows(), qs.cols()));
  }
  LoopPlant out;
  out.measured_ = std::move(loop);
  out.qs_ = std::move(qs);
  out.nyquist_ = options;
  out.source_ = std::move(source);
  out.cache_ = std::make_shared<LociCache>();
  return out;
}

std::shared_ptr<const Eigen::MatrixXcd> LoopPlant::LoopEigenvalues(
    const ControllerBank& bank) const {
  if (!measured_ || !cache_ || bank.size() != num_cells()) return nullptr;
  const ResonantLowPass& first = bank[0];
  const int n = bank.size();
  Eigen::VectorXd d(n);
  for (int i = 0; i < n; ++i) {
    const ResonantLowPass& law = bank[i];
    if (law.zeta != first.zeta || law.omega_c != first.omega_c) return nullptr;
    d(i) = law.sign * law.gain;
  }
  const double scale = d.cwiseAbs().maxCoeff();
  if (!(scale > 0.0) || !std::isfinite(scale)) return nullptr;
  d /= scale;
  std::shared_ptr<const Eigen::MatrixXcd> base;
  {
    const std::lock_guard<std::mutex> lock(cache_->mutex);
    for (auto it = cache_->entries.begin(); it != cache_->entries.end(); ++it) {
      if (it->first == d) {
        base = it->second;
        cache_->entries.splice(cache_->entries.begin(), cache_->entries, it);
        break;
      }
    }
  }
  if (!base) {
    base = std::make_shared<const Eigen::MatrixXcd>(control::LoopEigenvalues(*measured_, d));
    const std::lock_guard<std::mutex> lock(cache_->mutex);
    cache_->entries.emplace_front(d, base);
    if (static_cast<int>(cache_->entries.size()) > kLociCacheSize) cache_->entries.pop_back();
  }
  // C = h(jω) diag(scale d), h the unit-gain law.
  const ResonantLowPass unit{1.0, 1.0, first.zeta, first.omega_c};
  const Eigen::VectorXd& omega = measured_->grid().omega();
  auto out = std::make_shared<Eigen::MatrixXcd>(base->rows(), base->cols());
  for (Eigen::Index k = 0; k < base->rows(); ++k)
    out->row(k) = base->row(k) * (scale * unit.EvaluateAt(omega(k)));
  return out;
}

const lti::Plant& LoopPlant::model() const {
  if (!plant_) {
    throw std::invalid_argument(
        fmt::format("{} is a measured frequency response without a state-space model; this needs "
                    "a model (set plant.model = \"fit\" to fit one).",
                    source_));
  }
  return *plant_;
}

int LoopPlant::num_cells() const { return plant_ ? plant_->num_cells() : measured_->num_outputs(); }

lti::FrequencyResponse LoopPlant::LoopResponse(const lti::FrequencyGrid& grid) const {
  if (plant_) return plant_->LoopResponse(grid);
  const Eigen::VectorXd& omega = measured_->grid().omega();
  if (grid.size() != omega.size() || grid.omega() != omega) {
    throw std::invalid_argument(fmt::format(
        "{} has values on its measured grid only ({} points, {:.6g}–{:.6g} Hz); asked for {} "
        "points.",
        source_, omega.size(), omega(0) / lti::kTwoPi, omega(omega.size() - 1) / lti::kTwoPi,
        grid.size()));
  }
  return *measured_;
}

Eigen::VectorXd LoopPlant::QuasiStaticGains() const {
  return plant_ ? plant_->QuasiStaticGains() : Eigen::VectorXd(qs_.diagonal());
}

Eigen::MatrixXd LoopPlant::QuasiStaticLoopGain() const {
  return plant_ ? plant_->QuasiStaticLoopGain() : qs_;
}

Eigen::VectorXd DefaultSigns(const LoopPlant& plant) {
  if (plant.has_state_space()) return DefaultSigns(plant.model());
  return SignRule(plant.QuasiStaticGains());
}

StabilityReport AnalyzeStability(const LoopPlant& plant, const ControllerBank& bank) {
  if (plant.has_state_space()) return AnalyzeStability(plant.model(), bank);
  const auto eigenvalues = plant.LoopEigenvalues(bank);
  const NyquistReport n =
      NyquistStability(*plant.measured(), bank, plant.nyquist_options(), eigenvalues.get());
  StabilityReport r;
  r.method = "nyquist";
  r.decided = n.decided;
  r.stable = n.decided && n.stable;
  r.reason = n.reason;
  r.message = n.message;
  return r;
}

GainLimit FindGainLimit(const LoopPlant& plant, const ControllerBank& bank,
                        const GainLimitOptions& options) {
  if (plant.has_state_space()) return FindGainLimit(plant.model(), bank, options);
  options.Validate();
  NyquistOptions nyquist = plant.nyquist_options();
  nyquist.max_scale = options.max_scale;
  const auto eigenvalues = plant.LoopEigenvalues(bank);
  const NyquistGainLimit n =
      FindNyquistGainLimit(*plant.measured(), bank, nyquist, eigenvalues.get());
  GainLimit out;
  out.method = "nyquist";
  out.qs_gain = plant.QuasiStaticGains();
  out.qs_limit = out.qs_gain.cwiseAbs().cwiseInverse();
  out.identical_gains = true;
  for (const auto& law : bank.laws()) out.identical_gains &= law.gain == bank[0].gain;
  out.scale_limit = n.scale_limit;
  out.crossing_hz = n.crossing_hz;
  out.reason = n.reason;
  out.message = n.message;
  switch (n.status) {
    case NyquistLimitStatus::kFound:
      out.status = GainLimitStatus::kFound;
      break;
    case NyquistLimitStatus::kUnbounded:
      out.status = GainLimitStatus::kUnbounded;
      break;
    case NyquistLimitStatus::kUnstableAtZero:
      out.status = GainLimitStatus::kUnstableAtZero;
      break;
    case NyquistLimitStatus::kZeroGains:
      out.status = GainLimitStatus::kZeroGains;
      break;
    case NyquistLimitStatus::kInsufficientData:
      out.status = GainLimitStatus::kInsufficientData;
      break;
  }
  out.gain_limit = out.identical_gains && out.status == GainLimitStatus::kFound
                       ? out.scale_limit * bank[0].gain
                       : 0.0;
  return out;
}

}  // namespace metabeam::control
