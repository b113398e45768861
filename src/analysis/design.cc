#include "metabeam/analysis/design.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <tuple>

#include "metabeam/control/stability.h"

namespace metabeam::analysis {
namespace {

std::vector<control::ResonantLowPass> Laws(const Eigen::VectorXd& signs, const Eigen::VectorXd& g,
                                           double zeta, double fc_hz) {
  std::vector<control::ResonantLowPass> laws;
  for (Eigen::Index i = 0; i < signs.size(); ++i)
    laws.push_back({signs[i], g[i], zeta, 2 * M_PI * fc_hz});
  return laws;
}

// The true limit along `g`: its status and the largest stable multiplier.
control::GainLimit ScaleLimit(const control::LoopPlant& plant,
                              const std::vector<control::ResonantLowPass>& laws) {
  const control::GainLimit limit =
      control::FindGainLimit(plant, control::ControllerBank::PerCell(laws));
  if (limit.status == control::GainLimitStatus::kZeroGains)
    throw std::invalid_argument("DesignController(): the gain direction is zero.");
  return limit;
}

Eigen::VectorXd GainsOf(const std::vector<control::ResonantLowPass>& laws) {
  Eigen::VectorXd g(static_cast<Eigen::Index>(laws.size()));
  for (size_t i = 0; i < laws.size(); ++i) g(static_cast<Eigen::Index>(i)) = laws[i].gain;
  return g;
}

}  // namespace

const char* ToString(DesignStatus status) {
  switch (status) {
    case DesignStatus::kDesigned:
      return "designed";
    case DesignStatus::kUnstableAtZero:
      return "unstable_at_zero";
    case DesignStatus::kUnboundedLimit:
      return "unbounded_limit";
    case DesignStatus::kNoStableDesign:
      return "no_stable_design";
    case DesignStatus::kInsufficientData:
      return "insufficient_data";
  }
  return "unknown";
}

const char* ToString(CellImportanceStatus status) {
  switch (status) {
    case CellImportanceStatus::kAnalyzed:
      return "analyzed";
    case CellImportanceStatus::kUnstableDesign:
      return "unstable_design";
  }
  return "unknown";
}

double MeanAttenuationDb(const lti::FrequencyGrid& grid, const Eigen::VectorXd& a, double lo,
                         double hi) {
  const Eigen::VectorXd f = grid.hz();
  double integral = 0.0, width = 0.0;
  int previous = -1, inside = 0;
  double single = 0.0;
  for (int k = 0; k < grid.size(); ++k) {
    if (f[k] < lo || f[k] > hi) continue;
    ++inside;
    if (previous >= 0) {
      integral += 0.5 * (a[k] + a[previous]) * (f[k] - f[previous]);
      width += f[k] - f[previous];
    } else {
      single = a[k];
    }
    previous = k;
  }
  if (inside == 0) {
    throw std::invalid_argument(
        fmt::format("the band [{:.6g}, {:.6g}] Hz holds no grid point.", lo, hi));
  }
  return width > 0.0 ? integral / width : single;
}

void DesignGoal::Validate(int cells) const {
  if (!(fc_hz > 0.0))
    throw std::invalid_argument(fmt::format("DesignGoal: fc_hz must be > 0; got {}.", fc_hz));
  if (!(margin > 0.0 && margin < 1.0)) {
    throw std::invalid_argument(
        fmt::format("DesignGoal: margin must be in (0, 1) of the gain limit; got {}.", margin));
  }
  if (!(zeta_min > 0.0 && zeta_max >= zeta_min)) {
    throw std::invalid_argument(fmt::format(
        "DesignGoal: need 0 < zeta_min <= zeta_max; got [{}, {}].", zeta_min, zeta_max));
  }
  if (zeta_points < 1)
    throw std::invalid_argument(
        fmt::format("DesignGoal: zeta_points must be >= 1; got {}.", zeta_points));
  if (std::isnan(max_spillover_db)) {
    throw std::invalid_argument(
        fmt::format("DesignGoal: max_spillover_db must be a number; got {}.", max_spillover_db));
  }
  if (!(spillover_lo >= 0.0 && spillover_hi > spillover_lo)) {
    throw std::invalid_argument(
        fmt::format("DesignGoal: the spillover range must satisfy 0 <= lo < hi (× f_c); got "
                    "[{}, {}].",
                    spillover_lo, spillover_hi));
  }
  if (signs.size() != cells) {
    throw std::invalid_argument(fmt::format(
        "DesignGoal: signs must have one entry per cell ({}); got {}.", cells, signs.size()));
  }
  if (band_lo_hz != 0.0 || band_hi_hz != 0.0) {
    if (!(band_lo_hz > 0.0 && band_hi_hz > band_lo_hz)) {
      throw std::invalid_argument(
          fmt::format("DesignGoal: the band must satisfy 0 < lo < hi; got [{}, {}] Hz.", band_lo_hz,
                      band_hi_hz));
    }
  }
}

std::pair<double, double> SpilloverDb(const lti::FrequencyGrid& grid, const Eigen::VectorXd& a_db,
                                      double band_lo_hz, double band_hi_hz, double range_lo_hz,
                                      double range_hi_hz) {
  double worst = -std::numeric_limits<double>::infinity(), where = 0.0;
  for (int k = 0; k < grid.size(); ++k) {
    const double f = grid[k] / (2 * M_PI);
    if (f < range_lo_hz || f > range_hi_hz || (f >= band_lo_hz && f <= band_hi_hz)) continue;
    if (a_db(k) > worst) {
      worst = a_db(k);
      where = f;
    }
  }
  return std::isfinite(worst) ? std::pair{worst, where} : std::pair{0.0, 0.0};
}

MarginCandidate DesignAtMargin(const DesignEvaluator& evaluator,
                               const std::vector<control::ResonantLowPass>& direction,
                               const DesignGoal& goal, double band_lo_hz, double band_hi_hz) {
  MarginCandidate c;
  const control::GainLimit limit = ScaleLimit(evaluator.plant(), direction);
  if (limit.status == control::GainLimitStatus::kUnstableAtZero) {
    c.status = DesignStatus::kUnstableAtZero;
    return c;
  }
  if (limit.status == control::GainLimitStatus::kUnbounded) {
    c.status = DesignStatus::kUnboundedLimit;
    return c;
  }
  if (limit.status == control::GainLimitStatus::kInsufficientData) {
    c.status = DesignStatus::kInsufficientData;
    c.reason = limit.reason;
    return c;
  }
  BandgapOptions options = goal.bandgap;
  options.fc_hz = goal.fc_hz;
  const double kappa = limit.scale_limit;
  int evaluations = 0;
  // The candidate at a fraction of the limit: its metrics, the objective (valid bands only),
  // and its spillover.
  auto at_fraction = [&](double fraction) {
    MarginCandidate f;
    f.laws = direction;
    for (auto& law : f.laws) law.gain *= fraction * kappa;
    f.scale_limit = 1.0 / fraction;
    f.result = evaluator.Evaluate(control::ControllerBank::PerCell(f.laws), options);
    ++evaluations;
    bool valid = f.result.stable;
    for (const Band& b : f.result.strain.bands) valid = valid && (!b.found || b.valid());
    f.mean_db =
        valid ? MeanAttenuationDb(evaluator.grid(), f.result.attenuation_db, band_lo_hz, band_hi_hz)
              : std::numeric_limits<double>::infinity();
    if (f.result.stable) {
      std::tie(f.spillover_db, f.f_spillover_hz) =
          SpilloverDb(evaluator.grid(), f.result.attenuation_db, band_lo_hz, band_hi_hz,
                      goal.spillover_lo * goal.fc_hz, goal.spillover_hi * goal.fc_hz);
    }
    return f;
  };
  c = at_fraction(goal.margin);
  if (c.result.stable && c.spillover_db > goal.max_spillover_db) {
    // Lower the gains to the largest fraction whose spillover meets the limit: 8 bisection
    // steps leave the fraction within 0.4 % of the margin (assumption: spillover grows with
    // the gain, as the closed loop's resonances sharpen).
    double ok = 0.0, bad = goal.margin;
    MarginCandidate best_ok;
    for (int step = 0; step < 8; ++step) {
      const double mid = 0.5 * (ok + bad);
      MarginCandidate f = at_fraction(mid);
      if (f.result.stable && f.spillover_db <= goal.max_spillover_db) {
        ok = mid;
        best_ok = std::move(f);
      } else {
        bad = mid;
      }
    }
    if (ok == 0.0) {
      c.mean_db = std::numeric_limits<double>::infinity();  // no gain meets the limit
    } else {
      c = std::move(best_ok);
      c.spillover_limited = true;
    }
  }
  c.evaluations = evaluations;
  return c;
}

DesignChoice DesignController(const DesignEvaluator& evaluator, const DesignGoal& goal) {
  const control::LoopPlant& plant = evaluator.plant();
  const int n = plant.num_cells();
  goal.Validate(n);
  const double lo = goal.band_lo_hz > 0.0 ? goal.band_lo_hz : BandWindow{}.band_lo * goal.fc_hz;
  const double hi = goal.band_hi_hz > 0.0 ? goal.band_hi_hz : BandWindow{}.band_hi * goal.fc_hz;
  int evaluations = 0;

  // The design with gains along `direction`, scaled to the margin, at damping ζ.
  auto at_margin = [&](const Eigen::VectorXd& direction, double zeta) {
    MarginCandidate c =
        DesignAtMargin(evaluator, Laws(goal.signs, direction, zeta, goal.fc_hz), goal, lo, hi);
    evaluations += c.evaluations;
    return c;
  };

  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(n);
  double best_zeta = goal.zeta_min;
  MarginCandidate best;
  best.status = DesignStatus::kNoStableDesign;
  best.mean_db = std::numeric_limits<double>::infinity();
  std::string undecided;  // why a measured grid could not decide a limit, if it could not
  const double l0 = std::log(goal.zeta_min), l1 = std::log(goal.zeta_max);
  const int points = goal.zeta_max > goal.zeta_min ? goal.zeta_points : 1;
  for (int k = 0; k < points; ++k) {
    const double zeta = points == 1 ? goal.zeta_min : std::exp(l0 + (l1 - l0) * k / (points - 1));
    MarginCandidate c = at_margin(ones, zeta);
    // The open loop's stability does not depend on ζ: an unstable open loop ends the search.
    if (c.status == DesignStatus::kUnstableAtZero) {
      DesignChoice out;
      out.status = c.status;
      out.message = "the open loop is unstable; no gain gives a stable design";
      out.evaluations = evaluations;
      return out;
    }
    if (c.status == DesignStatus::kUnboundedLimit) {
      DesignChoice out;
      out.status = c.status;
      out.message = fmt::format(
          "the gain limit at zeta = {:.4g} is unbounded; a margin of the limit has no meaning",
          zeta);
      out.evaluations = evaluations;
      return out;
    }
    if (c.status == DesignStatus::kInsufficientData) undecided = c.reason;
    if (c.mean_db < best.mean_db) {
      best = std::move(c);
      best_zeta = zeta;
    }
  }
  // Golden section on log ζ around the best grid point.
  if (points > 2) {
    const double step = (l1 - l0) / (points - 1);
    double a = std::max(l0, std::log(best_zeta) - step),
           b = std::min(l1, std::log(best_zeta) + step);
    const double r = (std::sqrt(5.0) - 1) / 2;
    for (int it = 0; it < 8; ++it) {
      const double x1 = b - r * (b - a), x2 = a + r * (b - a);
      MarginCandidate c1 = at_margin(ones, std::exp(x1)), c2 = at_margin(ones, std::exp(x2));
      if (c1.mean_db < c2.mean_db) {
        b = x2;
        if (c1.mean_db < best.mean_db) {
          best = std::move(c1);
          best_zeta = std::exp(x1);
        }
      } else {
        a = x1;
        if (c2.mean_db < best.mean_db) {
          best = std::move(c2);
          best_zeta = std::exp(x2);
        }
      }
    }
  }
  // Per cell only from a design that exists (its gains are the start).
  if (goal.per_cell && std::isfinite(best.mean_db) && static_cast<int>(best.laws.size()) == n) {
    for (int pass = 0; pass < 2; ++pass) {
      bool improved = false;
      for (int i = 0; i < n; ++i) {
        for (double factor : {1.25, 0.8}) {
          Eigen::VectorXd direction = GainsOf(best.laws);
          direction[i] *= factor;
          MarginCandidate c = at_margin(direction, best_zeta);
          if (c.mean_db < best.mean_db - 1e-9) {
            best = std::move(c);
            improved = true;
            break;
          }
        }
      }
      if (!improved) break;
    }
  }
  DesignChoice out;
  out.evaluations = evaluations;
  out.band_lo_hz = lo;
  out.band_hi_hz = hi;
  out.margin = goal.margin;
  if ((!best.result.stable || !std::isfinite(best.mean_db)) && !undecided.empty()) {
    out.status = DesignStatus::kInsufficientData;
    out.message = fmt::format("the measured grid cannot decide the gain limit: {}", undecided);
    return out;
  }
  if (!best.result.stable || !std::isfinite(best.mean_db)) {
    out.status = DesignStatus::kNoStableDesign;
    out.message = "no stable design with valid bands at the margin; lower the margin";
    return out;
  }
  out.status = DesignStatus::kDesigned;
  out.zeta = best_zeta;
  out.gains = GainsOf(best.laws);
  out.laws = best.laws;
  out.scale_limit = best.scale_limit;
  out.margin = 1.0 / best.scale_limit;
  out.mean_db = best.mean_db;
  out.spillover_db = best.spillover_db;
  out.f_spillover_hz = best.f_spillover_hz;
  out.spillover_limited = best.spillover_limited;
  out.result = std::move(best.result);
  return out;
}

CellImportance AnalyzeCellImportance(const DesignEvaluator& evaluator,
                                     const std::vector<control::ResonantLowPass>& laws, double lo,
                                     double hi) {
  if (laws.empty()) throw std::invalid_argument("AnalyzeCellImportance(): no controllers.");
  BandgapOptions options;
  options.fc_hz = laws.front().omega_c / (2 * M_PI);
  options.window_lo = lo / options.fc_hz;
  options.window_hi = hi / options.fc_hz;
  const DesignEvaluator::Result all =
      evaluator.Evaluate(control::ControllerBank::PerCell(laws), options);
  CellImportance out;
  out.band_lo_hz = lo;
  out.band_hi_hz = hi;
  if (!all.stable) {
    out.status = CellImportanceStatus::kUnstableDesign;
    return out;
  }
  out.status = CellImportanceStatus::kAnalyzed;
  out.mean_db = MeanAttenuationDb(evaluator.grid(), all.attenuation_db, lo, hi);
  out.has_tip = all.tip.has_value();
  if (out.has_tip)
    out.tip_mean_db = MeanAttenuationDb(evaluator.grid(), all.tip_attenuation_db, lo, hi);
  for (int m = 0; m < kMetricCount; ++m) {
    const Eigen::VectorXd& a = all.AttenuationDb(static_cast<Metric>(m));
    out.has_metric[static_cast<size_t>(m)] = a.size() > 0;
    if (a.size() > 0)
      out.metric_mean_db[static_cast<size_t>(m)] = MeanAttenuationDb(evaluator.grid(), a, lo, hi);
  }
  for (size_t i = 0; i < laws.size(); ++i) {
    std::vector<control::ResonantLowPass> off = laws;
    off[i].gain = 0.0;
    const DesignEvaluator::Result r =
        evaluator.Evaluate(control::ControllerBank::PerCell(off), options);
    CellContribution c;
    c.cell = static_cast<int>(i) + 1;
    c.stable = r.stable;
    if (r.stable) {
      c.mean_db = MeanAttenuationDb(evaluator.grid(), r.attenuation_db, lo, hi);
      c.lost_db = c.mean_db - out.mean_db;
      if (out.has_tip) {
        c.tip_mean_db = MeanAttenuationDb(evaluator.grid(), r.tip_attenuation_db, lo, hi);
        c.tip_lost_db = c.tip_mean_db - out.tip_mean_db;
      }
      for (int m = 0; m < kMetricCount; ++m) {
        const size_t at = static_cast<size_t>(m);
        if (!out.has_metric[at]) continue;
        c.metric_mean_db[at] =
            MeanAttenuationDb(evaluator.grid(), r.AttenuationDb(static_cast<Metric>(m)), lo, hi);
        c.metric_lost_db[at] = c.metric_mean_db[at] - out.metric_mean_db[at];
      }
    }
    out.cells.push_back(c);
  }
  return out;
}

std::vector<int> CellImportance::Ranking(Metric metric) const {
  const size_t at = static_cast<size_t>(metric);
  if (!has_metric[at]) {
    throw std::invalid_argument(fmt::format(
        "CellImportance: the plant has no {} metric (the tip needs a beam model's base input and "
        "tip output).",
        ToString(metric)));
  }
  std::vector<const CellContribution*> stable;
  for (const CellContribution& c : cells)
    if (c.stable) stable.push_back(&c);
  std::stable_sort(stable.begin(), stable.end(), [at](const auto* a, const auto* b) {
    return a->metric_lost_db[at] > b->metric_lost_db[at];
  });
  std::vector<int> out;
  for (const auto* c : stable) out.push_back(c->cell);
  return out;
}

std::vector<int> ModesNear(const Eigen::VectorXd& f, double fc) {
  int above = -1;
  for (Eigen::Index r = 0; r < f.size(); ++r) {
    if (f[r] >= fc) {
      above = static_cast<int>(r);
      break;
    }
  }
  if (above < 0)
    return f.size() > 0 ? std::vector<int>{static_cast<int>(f.size()) - 1} : std::vector<int>{};
  if (above == 0) return {0};
  return {above - 1, above};
}

}  // namespace metabeam::analysis
