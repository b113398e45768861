#include "metabeam/sysid/quasi_static.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "metabeam/lti/frequency_grid.h"

namespace metabeam::sysid {

QuasiStaticEstimate ReadPlateau(const lti::FrequencyResponse& loop, double f_lo_hz, double f_hi_hz,
                                double span) {
  if (!(span >= 1.0)) {
    throw std::invalid_argument(fmt::format("ReadPlateau(): span must be >= 1; got {}.", span));
  }
  const int n = loop.num_outputs();
  if (n < 1 || loop.num_inputs() != n) {
    throw std::invalid_argument(fmt::format(
        "ReadPlateau(): the loop response must be square; got {}×{}.", n, loop.num_inputs()));
  }
  const Eigen::VectorXd hz = loop.grid().hz();
  auto score_at = [&](int k) {
    double score = 0.0;
    for (int i = 0; i < n; ++i) score += std::abs(loop(k, i, i).imag()) / std::abs(loop(k, i, i));
    return score;
  };
  int best = -1;
  double best_score = std::numeric_limits<double>::infinity();
  for (int k = 0; k < loop.num_frequencies(); ++k) {
    if (hz(k) < f_lo_hz || hz(k) > f_hi_hz) continue;
    const double score = score_at(k);
    if (score < best_score) {
      best_score = score;
      best = k;
    }
  }
  if (best < 0) {
    throw std::invalid_argument(fmt::format(
        "ReadPlateau(): no frequency of the response lies in {:.6g}–{:.6g} Hz.", f_lo_hz, f_hi_hz));
  }
  // Re G averaged over the window's points within a factor `span` of the best one: a measured
  // point's noise averages down, and a plateau is flat over that span.
  QuasiStaticEstimate e;
  e.f_hz = hz(best);
  e.gain = Eigen::MatrixXd::Zero(n, n);
  int count = 0;
  for (int k = 0; k < loop.num_frequencies(); ++k) {
    if (hz(k) < f_lo_hz || hz(k) > f_hi_hz || hz(k) < e.f_hz / span || hz(k) > e.f_hz * span)
      continue;
    e.gain += loop.Matrix(k).real();
    ++count;
  }
  e.gain /= count;
  e.needed = true;
  e.message = fmt::format(
      "G^qs read as Re G on the plateau at {:.4g} Hz{}, where the collocated entries are most "
      "nearly real",
      e.f_hz, count > 1 ? fmt::format(" (mean of {} points)", count) : std::string());
  return e;
}

QuasiStaticEstimate EstimateQuasiStaticGain(const lti::Plant& plant, double f_lo_hz,
                                            double f_hi_hz) {
  if (!(f_lo_hz > 0.0) || !(f_hi_hz > f_lo_hz)) {
    throw std::invalid_argument(fmt::format(
        "EstimateQuasiStaticGain(): need 0 < f_lo_hz < f_hi_hz; got {} and {}.", f_lo_hz, f_hi_hz));
  }
  const int n = plant.num_cells();
  const lti::FrequencyGrid grid = lti::FrequencyGrid::LogarithmicHz(f_lo_hz, f_hi_hz, 400);
  // The grid's ends, through exp(log f), may fall an ulp outside [f_lo, f_hi]: keep them.
  QuasiStaticEstimate e =
      ReadPlateau(plant.LoopResponse(grid), f_lo_hz * (1.0 - 1e-12), f_hi_hz * (1.0 + 1e-12), 1.0);
  // G(0) from the state space; a pole at 0 leaves it undefined, which also calls for G^qs.
  double dc_ratio = std::numeric_limits<double>::infinity();
  try {
    const Eigen::MatrixXd g0 = plant.StaticLoopGain();
    dc_ratio = 0.0;
    for (int i = 0; i < n; ++i)
      dc_ratio = std::max(dc_ratio, std::abs(g0(i, i)) / std::abs(e.gain(i, i)));
  } catch (const std::runtime_error&) {
  }
  e.needed = !(dc_ratio >= 0.1) || !std::isfinite(dc_ratio);
  e.message = e.needed ? fmt::format(
                             "G(0) is {:.3g} of the plateau: G^qs declared as Re G at {:.4g} Hz, "
                             "where the collocated entries are most nearly real",
                             dc_ratio, e.f_hz)
                       : fmt::format(
                             "G(0) is {:.3g} of the plateau at {:.4g} Hz: it is the quasi-static "
                             "gain",
                             dc_ratio, e.f_hz);
  return e;
}

std::optional<QuasiStaticEstimate> EstimatePlateauGain(const lti::Plant& plant,
                                                       const Eigen::VectorXcd& poles,
                                                       double f_lo_hz, double f_hi_hz) {
  double first = f_hi_hz;
  for (const auto& p : poles) {
    const double f = std::abs(p) / lti::kTwoPi;
    const double zeta = -p.real() / std::abs(p);
    if (p.imag() > 0.0 && zeta < kPlateauPoleDamping && f > f_lo_hz) first = std::min(first, f);
  }
  if (!(0.5 * first > f_lo_hz)) return std::nullopt;
  return EstimateQuasiStaticGain(plant, f_lo_hz, 0.5 * first);
}

double FirstResonanceHz(const lti::FrequencyResponse& loop) {
  const int n = std::min(loop.num_outputs(), loop.num_inputs());
  const Eigen::VectorXd hz = loop.grid().hz();
  const int F = loop.num_frequencies();
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(F);
  for (int k = 0; k < F; ++k)
    for (int i = 0; i < n; ++i) sum(k) += std::abs(loop(k, i, i));
  // The first frequency whose neighbourhood (±kPeakSpan in frequency) spans more than
  // kResonanceRise between its smallest and largest Σ|G_ii|: a lightly damped mode changes the
  // sum that fast, a high-pass flank or a plateau's noise does not.
  for (int k = 0; k < F; ++k) {
    double lo = sum(k), hi = sum(k);
    for (int j = k; j >= 0 && hz(j) >= hz(k) / kPeakSpan; --j) {
      lo = std::min(lo, sum(j));
      hi = std::max(hi, sum(j));
    }
    for (int j = k; j < F && hz(j) <= hz(k) * kPeakSpan; ++j) {
      lo = std::min(lo, sum(j));
      hi = std::max(hi, sum(j));
    }
    if (hi > kResonanceRise * lo) return hz(k);
  }
  return hz(F - 1);
}

QuasiStaticEstimate EstimateMeasuredQuasiStaticGain(const lti::FrequencyResponse& loop,
                                                    const std::string& source) {
  const Eigen::VectorXd hz = loop.grid().hz();
  if (loop.num_frequencies() < 2 || loop.num_outputs() != loop.num_inputs()) {
    throw std::invalid_argument(
        fmt::format("{}: G^qs needs a square loop response on at least 2 frequencies.", source));
  }
  const double first = FirstResonanceHz(loop);
  if (!(0.5 * first >= hz(0))) {
    throw std::invalid_argument(fmt::format(
        "{}: the measurement starts at {:.4g} Hz, above half its first resonance ({:.4g} Hz): the "
        "low-frequency plateau that gives G^qs was not measured; measure down to {:.3g} Hz or "
        "below.",
        source, hz(0), first, 0.25 * first));
  }
  QuasiStaticEstimate e = ReadPlateau(loop, hz(0), 0.5 * first, kPlateauSpan);
  e.message += fmt::format(", below the first resonance near {:.4g} Hz", first);
  return e;
}

}  // namespace metabeam::sysid
