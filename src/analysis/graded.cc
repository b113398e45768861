#include "metabeam/analysis/graded.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "internal/parallel.h"

namespace metabeam::analysis {
namespace {

// The design with the spread (f_first, f_last) at ζ.
BandDesign EvaluateSpread(const DesignEvaluator& evaluator, const DesignGoal& goal,
                          const Eigen::VectorXd& direction, double lo, double hi, double f_first,
                          double f_last, double zeta) {
  const int n = static_cast<int>(direction.size());
  const std::vector<double> fc = GradedCorners(n, f_first, f_last);
  std::vector<control::ResonantLowPass> laws;
  for (int i = 0; i < n; ++i)
    laws.push_back({goal.signs[i], direction[i], zeta, 2 * M_PI * fc[static_cast<size_t>(i)]});
  MarginCandidate c = DesignAtMargin(evaluator, laws, goal, lo, hi);
  BandDesign d;
  d.f_first_hz = f_first;
  d.f_last_hz = f_last;
  d.zeta = zeta;
  if (c.status != DesignStatus::kDesigned) {
    d.status = c.status;
    d.message = c.reason.empty() ? ToString(c.status) : c.reason;
    d.mean_db = std::numeric_limits<double>::infinity();
    return d;
  }
  d.mean_db = c.mean_db;
  if (!std::isfinite(c.mean_db)) {
    d.message = "no stable design with valid bands within the spillover limit";
    return d;
  }
  d.status = DesignStatus::kDesigned;
  d.laws = std::move(c.laws);
  d.margin = 1.0 / c.scale_limit;
  d.spillover_db = c.spillover_db;
  d.f_spillover_hz = c.f_spillover_hz;
  d.spillover_limited = c.spillover_limited;
  d.result = std::move(c.result);
  return d;
}

struct SpreadTrial {
  double f_first, f_last, zeta;
};

// The trials in parallel (one thread each; the evaluator is thread-safe), their designs in order.
std::vector<BandDesign> EvaluateSpreads(const DesignEvaluator& evaluator, const DesignGoal& goal,
                                        const Eigen::VectorXd& direction, double lo, double hi,
                                        const std::vector<SpreadTrial>& trials) {
  const int count = static_cast<int>(trials.size());
  std::vector<BandDesign> out(trials.size());
  internal::ParallelFor(count, [&](int t) {
    const SpreadTrial& x = trials[static_cast<size_t>(t)];
    out[static_cast<size_t>(t)] =
        EvaluateSpread(evaluator, goal, direction, lo, hi, x.f_first, x.f_last, x.zeta);
  });
  return out;
}

}  // namespace

std::vector<double> GradedCorners(int n, double f_first_hz, double f_last_hz) {
  std::vector<double> fc(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double t = n == 1 ? 0.0 : static_cast<double>(i) / (n - 1);
    fc[static_cast<size_t>(i)] = f_first_hz * std::pow(f_last_hz / f_first_hz, t);
  }
  return fc;
}

GradedComparison DesignGraded(const DesignEvaluator& evaluator, DesignGoal goal, double lo,
                              double hi, const Eigen::VectorXd& direction) {
  const int n = evaluator.plant().num_cells();
  if (!(lo > 0.0 && hi > lo) || !std::isfinite(hi)) {
    throw std::invalid_argument(
        fmt::format("DesignGraded(): the band must satisfy 0 < lo < hi; got [{}, {}] Hz.", lo, hi));
  }
  if (direction.size() != n || !(direction.array() > 0.0).all()) {
    throw std::invalid_argument(fmt::format(
        "DesignGraded(): the gain direction must have one positive entry per cell ({}).", n));
  }
  goal.fc_hz = std::sqrt(lo * hi);
  goal.band_lo_hz = lo;
  goal.band_hi_hz = hi;
  goal.bandgap.window_lo = lo / goal.fc_hz;
  goal.bandgap.window_hi = hi / goal.fc_hz;
  goal.Validate(n);
  GradedComparison out;
  out.band_lo_hz = lo;
  out.band_hi_hz = hi;

  // The uniform designs: f_c across the band × ζ at the range's quarter points (log).
  const double z0 = std::log(goal.zeta_min), z1 = std::log(goal.zeta_max);
  std::vector<SpreadTrial> trials;
  for (int k = 0; k < 4; ++k) {
    const double fc = lo * std::pow(hi / lo, k / 3.0);
    for (double q : {1.0 / 3.0, 2.0 / 3.0})
      trials.push_back({fc, fc, std::exp(z0 + q * (z1 - z0))});
  }
  std::vector<BandDesign> uniform = EvaluateSpreads(evaluator, goal, direction, lo, hi, trials);
  out.evaluations += static_cast<int>(trials.size());
  auto best_of = [](std::vector<BandDesign>& designs) {
    return std::min_element(
        designs.begin(), designs.end(),
        [](const BandDesign& a, const BandDesign& b) { return a.mean_db < b.mean_db; });
  };
  out.uniform = std::move(*best_of(uniform));
  if (!out.uniform.designed()) {
    out.graded = out.uniform;
    return out;
  }

  // The graded design: spread, shift and ζ moves from the uniform one, improvements only.
  BandDesign best = out.uniform;
  double r = std::pow(hi / lo, 0.25), s = 1.5;
  for (int round = 0; round < 4; ++round) {
    const SpreadTrial at{best.f_first_hz, best.f_last_hz, best.zeta};
    std::vector<SpreadTrial> moves = {
        {at.f_first / r, at.f_last * r, at.zeta},
        {at.f_first * r, at.f_last / r, at.zeta},
        {at.f_first, at.f_last, std::min(goal.zeta_max, at.zeta * s)},
        {at.f_first, at.f_last, std::max(goal.zeta_min, at.zeta / s)}};
    std::vector<BandDesign> tried = EvaluateSpreads(evaluator, goal, direction, lo, hi, moves);
    out.evaluations += static_cast<int>(moves.size());
    auto it = best_of(tried);
    if (it->mean_db < best.mean_db - 1e-9) {
      best = std::move(*it);
    } else {
      r = std::sqrt(r);
      s = std::sqrt(s);
    }
  }
  out.graded = std::move(best);
  return out;
}

}  // namespace metabeam::analysis
