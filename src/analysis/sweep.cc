#include "metabeam/analysis/sweep.h"

#include <fmt/format.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <stdexcept>

#include "internal/crossing.h"
#include "metabeam/analysis/attenuation.h"
#include "metabeam/analysis/closed_loop.h"
#include "metabeam/control/stability.h"

namespace metabeam::analysis {
namespace {

control::ControllerBank Bank(const Eigen::VectorXd& signs, double gain, double zeta, double fc_hz) {
  const int n = static_cast<int>(signs.size());
  bool same = true;
  for (int i = 1; i < n; ++i) same = same && signs[i] == signs[0];
  const double omega = 2 * M_PI * fc_hz;
  if (same) return control::ControllerBank::Identical(n, {signs[0], gain, zeta, omega});
  std::vector<control::ResonantLowPass> laws;
  for (int i = 0; i < n; ++i) laws.push_back({signs[i], gain, zeta, omega});
  return control::ControllerBank::PerCell(std::move(laws));
}

// The margin g/limit is reported to a few digits: a 1e-5 bracket is plenty.
constexpr double kLimitTolerance = 1e-5;
// A sweep whose stable gains cover [0, g_u] with steps of at most g_u/kScanPoints samples it as
// densely as FindGainLimit's own scan (GainLimitOptions::scan_points).
constexpr int kScanPoints = 16;

// The gain limit of the (ζ, f_c) pair `p`. When the sweep's own verdicts already scan [0, g_u]
// densely (every gain below the first unstable one g_u stable, no step between 0 and g_u larger
// than g_u/kScanPoints), only the bracket is narrowed; otherwise FindGainLimit searches from
// scratch.
double PairLimit(const control::LoopPlant& plant, const SweepSpec& spec,
                 const std::vector<SweepPoint>& points, int p, int G, double zeta, double fc) {
  // A measured plant's limit comes from its loci at once: nothing to narrow.
  if (!plant.has_state_space()) {
    const control::GainLimit limit = control::FindGainLimit(plant, Bank(spec.signs, 1.0, zeta, fc));
    switch (limit.status) {
      case control::GainLimitStatus::kFound:
        return limit.scale_limit;
      case control::GainLimitStatus::kUnbounded:
        return std::numeric_limits<double>::infinity();
      default:
        return 0.0;
    }
  }
  std::vector<std::pair<double, bool>> verdicts;
  for (int k = 0; k < G; ++k) {
    const SweepPoint& pt = points[static_cast<size_t>(p * G + k)];
    verdicts.emplace_back(pt.gain, pt.result.stable);
  }
  std::sort(verdicts.begin(), verdicts.end());
  double stable_below = 0.0, unstable = -1.0, largest_step = 0.0;
  for (const auto& [g, ok] : verdicts) {
    if (g == 0.0) continue;
    largest_step = std::max(largest_step, g - stable_below);
    if (!ok) {
      unstable = g;
      break;
    }
    stable_below = g;
  }
  if (unstable > 0.0 && largest_step <= unstable / kScanPoints) {
    auto instability = [&](double g) {
      return control::AnalyzeStability(plant.model(), Bank(spec.signs, g, zeta, fc)).Instability();
    };
    return internal::RefineCrossing(instability, stable_below, instability(stable_below), unstable,
                                    instability(unstable), kLimitTolerance);
  }
  control::GainLimitOptions options;
  options.relative_tolerance = kLimitTolerance;
  const control::GainLimit limit =
      control::FindGainLimit(plant, Bank(spec.signs, 1.0, zeta, fc), options);
  switch (limit.status) {
    case control::GainLimitStatus::kFound:
      return limit.scale_limit;
    case control::GainLimitStatus::kUnbounded:
      return std::numeric_limits<double>::infinity();
    default:
      return 0.0;
  }
}

}  // namespace

DesignEvaluator::DesignEvaluator(const control::LoopPlant& plant, lti::FrequencyGrid grid,
                                 int excitation)
    : plant_(plant),
      grid_(std::move(grid)),
      excitation_(excitation),
      G_(plant.LoopResponse(grid_)),
      engine_(G_, excitation) {
  const int n = plant.num_cells();
  if (excitation < 0 || excitation >= n - 1) {
    throw std::invalid_argument(fmt::format(
        "DesignEvaluator(): the excited cell must be in 1…{} (not the last one, whose x_n/x_n is "
        "1); got {}.",
        n - 1, excitation + 1));
  }
  const Transmissibility ol = OpenLoopTransmissibility(G_, excitation);
  open_loop_ratio_ = ol.EndToEnd();
  open_loop_ratios_ = ol.ratio;
  open_loop_rms_ = ol.response.cwiseAbs2().rowwise().mean().cwiseSqrt();
  open_loop_response_ = ol.response.col(ol.response.cols() - 1);
  // The tip path needs the disturbance and performance channels of a state-space plant.
  const lti::ChannelRoles no_roles;
  const lti::ChannelRoles& roles = plant.has_state_space() ? plant.model().roles() : no_roles;
  has_tip_ = !roles.disturbances.empty() && !roles.performance.empty();
  if (has_tip_) {
    const lti::FrequencyResponse full = plant.model().FullResponse(grid_);
    const int z = roles.performance[0], w = roles.disturbances[0];
    P_zw_ = full.Channel(z, w);
    P_zu_.resize(grid_.size(), n);
    P_yw_.resize(grid_.size(), n);
    for (int i = 0; i < n; ++i) {
      P_zu_.col(i) = full.Channel(z, roles.actuators[i]);
      P_yw_.col(i) = full.Channel(roles.sensors[i], w);
    }
    tip_lambda_.resize(grid_.size(), n);
    tip_weight_.resize(grid_.size(), n);
    tip_eigen_ok_.assign(static_cast<size_t>(grid_.size()), 0);
    Eigen::ComplexEigenSolver<Eigen::MatrixXcd> es(n);
    for (int k = 0; k < grid_.size(); ++k) {
      es.compute(G_.Matrix(k));
      if (es.info() != Eigen::Success) continue;
      const Eigen::MatrixXcd& V = es.eigenvectors();
      const Eigen::PartialPivLU<Eigen::MatrixXcd> lu(V);
      const Eigen::MatrixXcd Vinv = lu.inverse();
      // The engine's rule for its eigen route, with its default bound.
      if (!(EigenvectorCondition(V, Vinv) <= ClosedLoopEngineOptions{}.max_eigenvector_condition))
        continue;
      const Eigen::RowVectorXcd a = P_zu_.row(k) * V;
      const Eigen::VectorXcd b = Vinv * P_yw_.row(k).transpose();
      tip_lambda_.row(k) = es.eigenvalues().transpose();
      tip_weight_.row(k) = a.cwiseProduct(b.transpose());
      tip_eigen_ok_[static_cast<size_t>(k)] = 1;
    }
  }
}

Eigen::VectorXcd DesignEvaluator::TipClosedLoop(const control::ControllerBank& bank,
                                                const Eigen::MatrixXcd& c) const {
  const int n = plant_.num_cells();
  const bool identical = bank.IsIdentical();
  Eigen::VectorXcd closed(grid_.size());
  Eigen::MatrixXcd M(n, n);
  for (int k = 0; k < grid_.size(); ++k) {
    if (identical && tip_eigen_ok_[static_cast<size_t>(k)]) {
      const std::complex<double> ck = c(k, 0);
      std::complex<double> sum = 0.0;
      for (int r = 0; r < n; ++r) sum += tip_weight_(k, r) / (1.0 + ck * tip_lambda_(k, r));
      closed[k] = P_zw_[k] - ck * sum;
      continue;
    }
    // z/w = P_zw − P_zu C (I + G C)⁻¹ P_yw.
    const auto Gk = G_.Matrix(k);
    for (int j = 0; j < n; ++j) M.col(j) = Gk.col(j) * c(k, j);
    M.diagonal().array() += 1.0;
    const Eigen::VectorXcd y = M.partialPivLu().solve(P_yw_.row(k).transpose());
    std::complex<double> z = P_zw_[k];
    for (int j = 0; j < n; ++j) z -= P_zu_(k, j) * c(k, j) * y[j];
    closed[k] = z;
  }
  return closed;
}

const char* ToString(Metric metric) {
  switch (metric) {
    case Metric::kRatio:
      return "ratio";
    case Metric::kResponse:
      return "response";
    case Metric::kTip:
      return "tip";
    case Metric::kRms:
      return "rms";
  }
  return "?";
}

Metric MetricFromString(const std::string& name) {
  for (int m = 0; m < kMetricCount; ++m)
    if (name == ToString(static_cast<Metric>(m))) return static_cast<Metric>(m);
  throw std::invalid_argument(
      fmt::format("the metric must be ratio, response, tip or rms; got '{}'.", name));
}

const Eigen::VectorXd& DesignEvaluator::Result::AttenuationDb(Metric metric) const {
  switch (metric) {
    case Metric::kRatio:
      return attenuation_db;
    case Metric::kResponse:
      return response_attenuation_db;
    case Metric::kTip:
      return tip_attenuation_db;
    case Metric::kRms:
      return rms_attenuation_db;
  }
  return attenuation_db;
}

DesignEvaluator::Result DesignEvaluator::Evaluate(const control::ControllerBank& bank,
                                                  const BandgapOptions& options,
                                                  bool keep_curve) const {
  Result r;
  const control::StabilityReport report = control::AnalyzeStability(plant_, bank);
  r.stable = report.stable;
  r.unstable_poles.resize(static_cast<Eigen::Index>(report.unstable_poles.size()));
  for (size_t k = 0; k < report.unstable_poles.size(); ++k)
    r.unstable_poles[static_cast<Eigen::Index>(k)] = report.unstable_poles[k];
  if (!r.stable) return r;

  // C = 0 is the open loop itself; every other bank goes through the engine.
  bool all_off = true;
  for (const auto& law : bank.laws()) all_off = all_off && law.gain == 0.0;
  thread_local Transmissibility t;
  Eigen::VectorXcd cl, response;
  Eigen::VectorXd rms;
  if (all_off) {
    cl = open_loop_ratio_;
    rms = open_loop_rms_;
    response = open_loop_response_;
  } else {
    engine_.Evaluate(bank, &t);
    cl = t.EndToEnd();
    rms = t.response.cwiseAbs2().rowwise().mean().cwiseSqrt();
    response = t.response.col(t.response.cols() - 1);
  }
  const Eigen::VectorXd hz = grid_.hz();
  r.attenuation_db = AttenuationDb(open_loop_ratio_, cl);
  r.strain = ComputeBandgapMetrics(hz, r.attenuation_db, options, report.poles);
  r.rms_attenuation_db = (rms.array() / open_loop_rms_.array()).log10() * 20.0;
  r.rms = ComputeBandgapMetrics(hz, r.rms_attenuation_db, options, report.poles);
  r.response_attenuation_db = AttenuationDb(open_loop_response_, response);
  r.response = ComputeBandgapMetrics(hz, r.response_attenuation_db, options, report.poles);
  if (keep_curve) {
    r.closed_loop_ratio = cl;
    r.ratio_attenuation_db.resize(grid_.size(), plant_.num_cells());
    for (int k = 0; k < plant_.num_cells(); ++k) {
      if (k == excitation_) {
        r.ratio_attenuation_db.col(k).setZero();  // x_j/x_j = 1 in both loops
      } else {
        r.ratio_attenuation_db.col(k) =
            all_off ? Eigen::VectorXd::Zero(grid_.size())
                    : Eigen::VectorXd(AttenuationDb(open_loop_ratios_.col(k), t.ratio.col(k)));
      }
    }
  }

  if (has_tip_ && all_off) {
    r.tip_attenuation_db = Eigen::VectorXd::Zero(grid_.size());
    r.tip = ComputeBandgapMetrics(hz, r.tip_attenuation_db, options, report.poles);
  } else if (has_tip_) {
    const Eigen::VectorXcd closed = TipClosedLoop(bank, bank.Evaluate(grid_));
    r.tip_attenuation_db = AttenuationDb(P_zw_, closed);
    r.tip = ComputeBandgapMetrics(hz, r.tip_attenuation_db, options, report.poles);
  }
  return r;
}

Eigen::VectorXcd DesignEvaluator::ClosedLoopTip(const control::ControllerBank& bank) const {
  if (!has_tip_) {
    throw std::invalid_argument(
        "DesignEvaluator::ClosedLoopTip(): the plant has no w_tip and a_base channels.");
  }
  return TipClosedLoop(bank, bank.Evaluate(grid_));
}

void SweepSpec::Validate(int cells) const {
  auto check = [](const std::vector<double>& values, const char* name, bool allow_zero) {
    if (values.empty()) throw std::invalid_argument(fmt::format("SweepSpec: {} is empty.", name));
    for (double v : values) {
      if (!std::isfinite(v) || v < 0.0 || (!allow_zero && v == 0.0)) {
        throw std::invalid_argument(
            fmt::format("SweepSpec: {} must be {} 0; got {}.", name, allow_zero ? ">=" : ">", v));
      }
    }
  };
  check(gains, "gains", true);
  check(zetas, "zetas", false);
  check(fcs_hz, "fcs_hz", false);
  if (signs.size() != cells) {
    throw std::invalid_argument(fmt::format(
        "SweepSpec: signs must have one entry per cell ({}); got {}.", cells, signs.size()));
  }
  for (Eigen::Index i = 0; i < signs.size(); ++i) {
    if (signs[i] != 1.0 && signs[i] != -1.0) {
      throw std::invalid_argument(
          fmt::format("SweepSpec: signs[{}] must be +1 or -1; got {}.", i, signs[i]));
    }
  }
  BandgapOptions b = bandgap;
  b.fc_hz = 1.0;
  b.Validate();
}

std::vector<SweepPoint> RunSweep(const DesignEvaluator& evaluator, const SweepSpec& spec,
                                 int threads, const std::function<void(int, int)>& progress) {
  const int n = evaluator.plant().num_cells();
  spec.Validate(n);
  const int G = static_cast<int>(spec.gains.size()), Z = static_cast<int>(spec.zetas.size()),
            C = static_cast<int>(spec.fcs_hz.size());
  const int pairs = Z * C, total = G * pairs;
  const int use = threads > 0 ? threads : omp_get_max_threads();

  // Every target's window must hold grid points (checked here: an exception must not escape the
  // parallel loops below, so errors there are kept and rethrown after them).
  const Eigen::VectorXd hz = evaluator.grid().hz();
  for (double fc : spec.fcs_hz) {
    const double lo = spec.bandgap.window_lo * fc, hi = spec.bandgap.window_hi * fc;
    if (!((hz.array() >= lo) && (hz.array() <= hi)).any()) {
      throw std::invalid_argument(fmt::format(
          "RunSweep(): for f_c = {:.6g} Hz the search window [{:.6g}, {:.6g}] Hz holds no grid "
          "point (grid {:.6g}–{:.6g} Hz).",
          fc, lo, hi, hz[0], hz[hz.size() - 1]));
    }
  }
  // Plain mutexes rather than `omp critical`: ThreadSanitizer understands them without help,
  // where LLVM 14's Archer tool misreports named critical sections as a mutex locked twice.
  std::mutex progress_mutex, error_mutex;
  std::exception_ptr error;
  std::vector<SweepPoint> points(static_cast<size_t>(total));
  int done = 0;
#pragma omp parallel for schedule(dynamic) num_threads(use)
  for (int k = 0; k < total; ++k) {
    try {
      SweepPoint& pt = points[static_cast<size_t>(k)];
      const int p = k / G;
      pt.gain = spec.gains[static_cast<size_t>(k % G)];
      pt.zeta = spec.zetas[static_cast<size_t>(p % Z)];
      pt.fc_hz = spec.fcs_hz[static_cast<size_t>(p / Z)];
      BandgapOptions options = spec.bandgap;
      options.fc_hz = pt.fc_hz;
      pt.result = evaluator.Evaluate(Bank(spec.signs, pt.gain, pt.zeta, pt.fc_hz), options,
                                     spec.keep_curves);
      if (progress) {
        const std::lock_guard<std::mutex> lock(progress_mutex);
        progress(++done, total);
      }
    } catch (...) {
      const std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);

  // The true gain limit of each (ζ, f_c): the largest g with the loop stable on [0, g).
  std::vector<double> limits(static_cast<size_t>(pairs));
#pragma omp parallel for schedule(dynamic) num_threads(use)
  for (int p = 0; p < pairs; ++p) {
    const double zeta = spec.zetas[static_cast<size_t>(p % Z)];
    const double fc = spec.fcs_hz[static_cast<size_t>(p / Z)];
    try {
      limits[static_cast<size_t>(p)] = PairLimit(evaluator.plant(), spec, points, p, G, zeta, fc);
    } catch (...) {
      const std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
  for (int k = 0; k < total; ++k) {
    SweepPoint& pt = points[static_cast<size_t>(k)];
    pt.gain_limit = limits[static_cast<size_t>(k / G)];
    pt.margin =
        pt.gain_limit > 0.0 ? pt.gain / pt.gain_limit : std::numeric_limits<double>::infinity();
  }
  return points;
}

}  // namespace metabeam::analysis
