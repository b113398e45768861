#include "metabeam/study/paper.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <utility>

#include "internal/parallel.h"
#include "metabeam/analysis/bandgap.h"
#include "metabeam/analysis/closed_loop.h"
#include "metabeam/analysis/design.h"
#include "metabeam/control/resonant_bank.h"
#include "metabeam/control/stability.h"
#include "metabeam/study/project_plant.h"

namespace metabeam::study {
namespace {

// The project's gain rule and signs at `fc_hz` for every cell (one f_c), with the project's ζ
// or, if given, one ζ for every cell.
control::ControllerBank RuleBankAt(const io::Project& project, const control::LoopPlant& plant,
                                   double fc_hz, std::optional<double> zeta = std::nullopt) {
  control::ResonantBankSpec spec = project.controller.bank;
  spec.fc_hz = fc_hz;
  spec.fcs_hz.clear();
  if (zeta) {
    spec.zeta = *zeta;
    spec.zetas.clear();
  }
  return control::MakeResonantBank(plant, spec);
}

// The mean of A over the band for each metric the evaluation has.
void FillMetrics(const analysis::DesignEvaluator::Result& r, const lti::FrequencyGrid& grid,
                 double lo, double hi, GainStudyCase* c) {
  for (int m = 0; m < analysis::kMetricCount; ++m) {
    const Eigen::VectorXd& a = r.AttenuationDb(static_cast<analysis::Metric>(m));
    c->attenuation_db[static_cast<size_t>(m)] = a;
    if (a.size() > 0)
      c->mean_db[static_cast<size_t>(m)] = analysis::MeanAttenuationDb(grid, a, lo, hi);
  }
}

GainStudyTarget StudyGains(const PaperStudyInputs& in, double fc_hz) {
  const io::Project& project = *in.project;
  const io::AnalysisConfig& ac = project.analysis;
  GainStudyTarget t;
  t.fc_hz = fc_hz;
  t.band_lo_hz = ac.band_lo * fc_hz;
  t.band_hi_hz = ac.band_hi * fc_hz;
  const control::ControllerBank rule = RuleBankAt(project, *in.plant, fc_hz);
  const control::GainLimit limit = control::FindGainLimit(*in.plant, rule);
  if (limit.status != control::GainLimitStatus::kFound) {
    t.message = fmt::format("no finite gain limit at f_c = {:g} Hz ({})", fc_hz,
                            control::ToString(limit.status));
    return t;
  }
  t.found = true;
  t.scale = in.margin * limit.scale_limit;
  const control::ControllerBank all = rule.WithGainScaled(t.scale);
  t.gains.resize(all.size());
  for (int i = 0; i < all.size(); ++i) t.gains(i) = all[i].gain;
  const int n = all.size(), e = ac.excitation;
  std::vector<int> others;
  for (int i = 1; i <= n; ++i)
    if (i != e) others.push_back(i);
  std::vector<int> every(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) every[static_cast<size_t>(i)] = i + 1;
  const analysis::BandgapOptions options = io::BandgapOptionsFor(ac, fc_hz);
  const std::vector<std::pair<std::string, std::vector<int>>> configurations = {
      {fmt::format("cell {} only", e), {e}},
      {fmt::format("the other cells only"), others},
      {"all cells", every}};
  for (const auto& [label, cells] : configurations) {
    std::vector<control::ResonantLowPass> laws = all.laws();
    for (int i = 0; i < n; ++i)
      if (std::find(cells.begin(), cells.end(), i + 1) == cells.end()) laws[i].gain = 0.0;
    GainStudyCase c;
    c.label = label;
    c.cells = cells;
    const analysis::DesignEvaluator::Result r =
        in.evaluator->Evaluate(control::ControllerBank::PerCell(laws), options);
    c.stable = r.stable;
    if (r.stable) FillMetrics(r, *in.grid, t.band_lo_hz, t.band_hi_hz, &c);
    t.cases.push_back(std::move(c));
  }
  return t;
}

MechanismStudy StudyMechanism(const PaperStudyInputs& in) {
  MechanismStudy m;
  m.fc_hz = in.project->controller.bank.ReferenceFcHz();
  const int n = in.plant->num_cells();
  m.sensor = n;
  const lti::FrequencyResponse G = in.plant->LoopResponse(*in.grid);
  for (double factor : kCouplingFactors) {
    const analysis::Decomposition d =
        analysis::Decompose(analysis::ScaleCellCoupling(G, factor), *in.bank);
    m.cases.push_back({factor, d.alpha.col(n - 2), d.c_beta.col(n - 2), d.D.col(n - 2)});
  }
  return m;
}

HighPassDip StudyDip(const PaperStudyInputs& in, const lti::Plant& ideal, double fc_hz) {
  HighPassDip dip;
  dip.fc_hz = fc_hz;
  const int e = in.project->analysis.excitation - 1;
  const control::ControllerBank bank = RuleBankAt(*in.project, *in.plant, fc_hz);
  const lti::FrequencyResponse G = in.plant->LoopResponse(*in.grid);
  const lti::FrequencyResponse Gi = control::LoopPlant(ideal).LoopResponse(*in.grid);
  const int F = in.grid->size();
  dip.loop.resize(F);
  dip.loop_ideal.resize(F);
  for (int k = 0; k < F; ++k) {
    const std::complex<double> c = bank[e].EvaluateAt((*in.grid)[k]);
    dip.loop(k) = G(k, e, e) * c;
    dip.loop_ideal(k) = Gi(k, e, e) * c;
  }
  dip.high_pass_hz = (*in.twin)->sensor.high_pass_corner_hz();
  return dip;
}

// The trend's designs on one version of the plant: identical laws at the project's ζ along the
// gain rule, scaled to the margin of their true limit.
// `plant` null: the project's own plant and evaluator.
TrendCurve StudyTrend(const PaperStudyInputs& in, const lti::Plant* plant, std::string label,
                      double high_pass_hz, const std::vector<double>& targets, int preferred) {
  TrendCurve curve;
  curve.label = std::move(label);
  curve.high_pass_hz = high_pass_hz;
  const io::AnalysisConfig& ac = in.project->analysis;
  const control::LoopPlant loop = plant ? control::LoopPlant(*plant) : *in.plant;
  std::optional<analysis::DesignEvaluator> own;
  if (plant) own.emplace(loop, *in.grid, ac.excitation - 1);
  const analysis::DesignEvaluator& evaluator = plant ? *own : *in.evaluator;
  const int count = static_cast<int>(targets.size());
  curve.points.resize(targets.size());
  internal::ParallelFor(count, [&](int t) {
    TrendPoint& p = curve.points[static_cast<size_t>(t)];
    p.fc_hz = targets[static_cast<size_t>(t)];
    const control::ControllerBank rule = RuleBankAt(*in.project, loop, p.fc_hz);
    const control::GainLimit limit = control::FindGainLimit(loop, rule);
    if (limit.status != control::GainLimitStatus::kFound) return;
    const analysis::DesignEvaluator::Result r = evaluator.Evaluate(
        rule.WithGainScaled(in.margin * limit.scale_limit), io::BandgapOptionsFor(ac, p.fc_hz));
    p.stable = r.stable;
    if (!r.stable) return;
    p.depth_db = r.strain.depth_db;
    p.mean_db = analysis::MeanAttenuationDb(*in.grid, r.attenuation_db, ac.band_lo * p.fc_hz,
                                            ac.band_hi * p.fc_hz);
    const analysis::Band& b = r.strain.bands[static_cast<size_t>(preferred)];
    p.width_hz = b.found ? b.f_hi_hz - b.f_lo_hz : 0.0;
  });
  return curve;
}

// The trend's targets: log-spaced from 1.3 × the first mode to 1 kHz, kept where their window
// and band lie on the grid.
std::vector<double> TrendTargets(const PaperStudyInputs& in, double first_mode_hz) {
  const io::AnalysisConfig& ac = in.project->analysis;
  const Eigen::VectorXd hz = in.grid->hz();
  const double lo = 1.3 * first_mode_hz, hi = 1000.0;
  std::vector<double> out;
  if (!(hi > lo) || in.trend_points < 2) return out;
  for (int k = 0; k < in.trend_points; ++k) {
    const double fc = lo * std::pow(hi / lo, static_cast<double>(k) / (in.trend_points - 1));
    const double a = std::min(ac.window_lo, ac.band_lo) * fc,
                 b = std::max(ac.window_hi, ac.band_hi) * fc;
    if (a >= hz(0) && b <= hz(hz.size() - 1)) out.push_back(fc);
  }
  return out;
}

// The trade-off at the project's f_c (the grid of ζ and fractions: assumption, the design's
// range of ζ and the gains from a tenth of the limit to the margin and beyond).
TradeOff StudyTradeOff(const PaperStudyInputs& in) {
  const io::Project& project = *in.project;
  const io::AnalysisConfig& ac = project.analysis;
  TradeOff t;
  t.fc_hz = project.controller.bank.ReferenceFcHz();
  t.max_spillover_db = in.goal->max_spillover_db;
  t.spillover_lo_hz = in.goal->spillover_lo * t.fc_hz;
  t.spillover_hi_hz = in.goal->spillover_hi * t.fc_hz;
  t.zetas = {0.02, 0.035, 0.06, 0.1, 0.17, 0.3, 0.5};
  t.fractions = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8};
  const double lo = ac.band_lo * t.fc_hz, hi = ac.band_hi * t.fc_hz;
  const analysis::BandgapOptions options = io::BandgapOptionsFor(ac, t.fc_hz);
  const int Z = static_cast<int>(t.zetas.size()), G = static_cast<int>(t.fractions.size());
  t.points.resize(static_cast<size_t>(Z * G));
  internal::ParallelFor(Z, [&](int z) {
    const double zeta = t.zetas[static_cast<size_t>(z)];
    const control::ControllerBank rule = RuleBankAt(project, *in.plant, t.fc_hz, zeta);
    const control::GainLimit limit = control::FindGainLimit(*in.plant, rule);
    for (int g = 0; g < G; ++g) {
      TradeOffPoint& p = t.points[static_cast<size_t>(z * G + g)];
      p.zeta = zeta;
      p.fraction = t.fractions[static_cast<size_t>(g)];
      if (limit.status != control::GainLimitStatus::kFound) continue;
      const analysis::DesignEvaluator::Result r =
          in.evaluator->Evaluate(rule.WithGainScaled(p.fraction * limit.scale_limit), options);
      p.stable = r.stable;
      if (!r.stable) continue;
      p.mean_db = analysis::MeanAttenuationDb(*in.grid, r.attenuation_db, lo, hi);
      p.spillover_db = analysis::SpilloverDb(*in.grid, r.attenuation_db, lo, hi, t.spillover_lo_hz,
                                             t.spillover_hi_hz)
                           .first;
    }
  });
  return t;
}

// The two-band configuration: cells 1 … split at f_high, the rest (the tip side) at f_low, the
// gain rule at each cell's own f_c; `on` says which cells' controllers are on (empty: all); `scale`
// < 0: the margin of the limit of these gains, else that scale.
TwoBandCase TwoBandsAt(const PaperStudyInputs& in, int split, double f_low, double f_high,
                       const std::vector<bool>& on, double scale) {
  const io::Project& project = *in.project;
  const int n = in.plant->num_cells();
  control::ResonantBankSpec spec = project.controller.bank;
  spec.fcs_hz.assign(static_cast<size_t>(n), f_low);
  for (int i = 0; i < split; ++i) spec.fcs_hz[static_cast<size_t>(i)] = f_high;
  std::vector<control::ResonantLowPass> laws = control::MakeResonantBank(*in.plant, spec).laws();
  TwoBandCase c;
  c.f_low_hz = f_low;
  c.f_high_hz = f_high;
  if (scale < 0.0) {
    const control::GainLimit limit =
        control::FindGainLimit(*in.plant, control::ControllerBank::PerCell(laws));
    if (limit.status != control::GainLimitStatus::kFound) return c;
    scale = in.margin * limit.scale_limit;
  }
  c.scale = scale;
  for (int i = 0; i < n; ++i) {
    laws[static_cast<size_t>(i)].gain *= scale;
    if (!on.empty() && !on[static_cast<size_t>(i)]) laws[static_cast<size_t>(i)].gain = 0.0;
  }
  const io::AnalysisConfig& ac = project.analysis;
  const analysis::DesignEvaluator::Result r = in.evaluator->Evaluate(
      control::ControllerBank::PerCell(laws), io::BandgapOptionsFor(ac, f_high), true);
  c.stable = r.stable;
  if (!r.stable) return c;
  c.attenuation_db = r.attenuation_db;
  const int preferred = analysis::PreferredBandIndex(ac.thresholds_db);
  const Eigen::VectorXd hz = in.grid->hz();
  c.high = r.strain.bands[static_cast<size_t>(preferred)];
  c.low = analysis::ComputeBandgapMetrics(hz, r.attenuation_db, io::BandgapOptionsFor(ac, f_low))
              .bands[static_cast<size_t>(preferred)];
  return c;
}

TwoBandStudy StudyTwoBands(const PaperStudyInputs& in) {
  TwoBandStudy t;
  const int n = in.plant->num_cells();
  t.split = (n + 1) / 2;
  const double f_high = in.project->controller.bank.ReferenceFcHz();
  t.cases.resize(kTwoBandRatios.size());
  internal::ParallelFor(static_cast<int>(kTwoBandRatios.size()), [&](int k) {
    t.cases[static_cast<size_t>(k)] =
        TwoBandsAt(in, t.split, kTwoBandRatios[static_cast<size_t>(k)] * f_high, f_high, {}, -1.0);
  });
  // Each group alone, with the gains of the most separated pair.
  const TwoBandCase& apart = t.cases.front();
  if (apart.scale > 0.0) {
    std::vector<bool> low(static_cast<size_t>(n), true), high(static_cast<size_t>(n), false);
    for (int i = 0; i < t.split; ++i) {
      low[static_cast<size_t>(i)] = false;
      high[static_cast<size_t>(i)] = true;
    }
    t.low_alone = TwoBandsAt(in, t.split, apart.f_low_hz, f_high, low, apart.scale);
    t.high_alone = TwoBandsAt(in, t.split, apart.f_low_hz, f_high, high, apart.scale);
  }
  return t;
}

}  // namespace

Eigen::VectorXd CouplingAttenuationDb(const CouplingCase& c, const Eigen::VectorXcd& open_ratio) {
  // 20 log10 |1/D| − 20 log10 |open| = −20 log10 |D · open|.
  return -20.0 * (c.D.array() * open_ratio.array()).abs().log10();
}

nlohmann::json PaperStudyJson(const PaperStudy& paper, const io::Project& project,
                              const lti::FrequencyGrid& grid, const Eigen::VectorXcd& open_ratio) {
  using nlohmann::json;
  const io::AnalysisConfig& ac = project.analysis;
  auto nullable = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  json j = json::object();
  if (paper.mechanism) {
    const MechanismStudy& m = *paper.mechanism;
    const double lo = ac.band_lo * m.fc_hz, hi = ac.band_hi * m.fc_hz;
    const Eigen::VectorXd hz = grid.hz();
    Eigen::Index at = 0;
    (hz.array() - m.fc_hz).abs().minCoeff(&at);
    json cases = json::array();
    for (const CouplingCase& c : m.cases) {
      const Eigen::VectorXd a = CouplingAttenuationDb(c, open_ratio);
      cases.push_back({{"factor", c.factor},
                       {"mean_db", nullable(analysis::MeanAttenuationDb(grid, a, lo, hi))},
                       {"alpha_db_at_fc", 20.0 * std::log10(std::abs(c.alpha(at)))},
                       {"c_beta_db_at_fc", 20.0 * std::log10(std::abs(c.c_beta(at)))},
                       {"d_db_at_fc", 20.0 * std::log10(std::abs(c.D(at)))}});
    }
    j["mechanism"] = {
        {"fc_hz", m.fc_hz}, {"sensor", m.sensor}, {"band_hz", {lo, hi}}, {"cases", cases}};
  }
  json gains = json::array();
  for (const GainStudyTarget& t : paper.gain_study) {
    json e = {{"fc_hz", t.fc_hz}, {"band_hz", {t.band_lo_hz, t.band_hi_hz}}, {"found", t.found}};
    if (!t.found) {
      e["message"] = t.message;
    } else {
      e["scale"] = t.scale;
      e["gains"] = std::vector<double>(t.gains.data(), t.gains.data() + t.gains.size());
      json cases = json::array();
      for (const GainStudyCase& c : t.cases) {
        json means = json::object();
        for (int m = 0; m < analysis::kMetricCount; ++m) {
          if (c.stable && c.attenuation_db[static_cast<size_t>(m)].size() > 0)
            means[analysis::ToString(static_cast<analysis::Metric>(m))] =
                c.mean_db[static_cast<size_t>(m)];
        }
        cases.push_back(
            {{"label", c.label}, {"cells", c.cells}, {"stable", c.stable}, {"mean_db", means}});
      }
      e["cases"] = cases;
    }
    gains.push_back(e);
  }
  j["gain_study"] = gains;
  json trend = json::array();
  for (const TrendCurve& c : paper.trend) {
    json points = json::array();
    for (const TrendPoint& p : c.points) {
      points.push_back({{"fc_hz", p.fc_hz},
                        {"stable", p.stable},
                        {"depth_db", p.stable ? json(p.depth_db) : json(nullptr)},
                        {"mean_db", p.stable ? json(p.mean_db) : json(nullptr)},
                        {"width_hz", p.stable ? json(p.width_hz) : json(nullptr)}});
    }
    trend.push_back({{"label", c.label}, {"high_pass_hz", c.high_pass_hz}, {"points", points}});
  }
  j["trend"] = trend;
  if (paper.two_bands) {
    auto band = [&](const analysis::Band& b) {
      return b.found ? json{{"f_lo_hz", b.f_lo_hz}, {"f_hi_hz", b.f_hi_hz}, {"mean_db", b.mean_db}}
                     : json(nullptr);
    };
    auto one = [&](const TwoBandCase& c) {
      return json{{"f_low_hz", c.f_low_hz},
                  {"f_high_hz", c.f_high_hz},
                  {"stable", c.stable},
                  {"scale", c.scale},
                  {"low_band", c.stable ? band(c.low) : json(nullptr)},
                  {"high_band", c.stable ? band(c.high) : json(nullptr)}};
    };
    json cases = json::array();
    for (const TwoBandCase& c : paper.two_bands->cases) cases.push_back(one(c));
    j["two_bands"] = {{"split", paper.two_bands->split},
                      {"cases", cases},
                      {"low_alone", one(paper.two_bands->low_alone)},
                      {"high_alone", one(paper.two_bands->high_alone)}};
  }
  if (paper.trade_off) {
    const TradeOff& t = *paper.trade_off;
    json points = json::array();
    for (const TradeOffPoint& p : t.points) {
      points.push_back({{"zeta", p.zeta},
                        {"fraction", p.fraction},
                        {"stable", p.stable},
                        {"mean_db", p.stable ? json(p.mean_db) : json(nullptr)},
                        {"spillover_db", p.stable ? json(p.spillover_db) : json(nullptr)}});
    }
    j["trade_off"] = {{"fc_hz", t.fc_hz},
                      {"max_spillover_db", nullable(t.max_spillover_db)},
                      {"spillover_range_hz", {t.spillover_lo_hz, nullable(t.spillover_hi_hz)}},
                      {"points", points}};
  }
  j["trend_threshold_db"] = paper.threshold_db;
  return j;
}

nlohmann::json GradedJson(const analysis::GradedComparison& g) {
  using nlohmann::json;
  auto design = [](const analysis::BandDesign& d) {
    json j = {{"status", analysis::ToString(d.status)}};
    if (!d.designed()) {
      j["message"] = d.message;
      return j;
    }
    std::vector<double> fc;
    for (const auto& law : d.laws) fc.push_back(law.omega_c / (2 * M_PI));
    std::vector<double> gains;
    for (const auto& law : d.laws) gains.push_back(law.gain);
    j["f_first_hz"] = d.f_first_hz;
    j["f_last_hz"] = d.f_last_hz;
    j["fc_hz"] = fc;
    j["zeta"] = d.zeta;
    j["gains"] = gains;
    j["margin"] = d.margin;
    j["mean_db"] = d.mean_db;
    j["spillover_db"] = d.spillover_db;
    j["f_spillover_hz"] = d.f_spillover_hz;
    j["spillover_limited"] = d.spillover_limited;
    return j;
  };
  return {{"band_hz", {g.band_lo_hz, g.band_hi_hz}},
          {"evaluations", g.evaluations},
          {"uniform", design(g.uniform)},
          {"graded", design(g.graded)}};
}

double LowTarget(const io::Project& project) {
  const double fc = project.controller.bank.ReferenceFcHz();
  double low = 0.0;
  for (double t : project.analysis.targets_hz)
    if (t < fc && (low == 0.0 || t < low)) low = t;
  return low;
}

PaperStudy RunPaperStudy(const PaperStudyInputs& in) {
  PaperStudy out;
  const io::Project& project = *in.project;
  const io::AnalysisConfig& ac = project.analysis;
  const int n = in.plant->num_cells();
  out.threshold_db = ac.thresholds_db[analysis::PreferredBandIndex(ac.thresholds_db)];

  // α/β/D: the decomposition is of x_k/x_1.
  if (ac.excitation != 1) {
    out.notes.push_back(fmt::format(
        "the α/β/D figure is left out: the decomposition is of x_k/x_1, and analysis.excitation "
        "is cell {}",
        ac.excitation));
  } else if (!in.bank_stable) {
    out.notes.push_back(
        "the α/β/D figure is left out: the project's controller is unstable, so x_n/x_1 = 1/D_n "
        "is no steady-state ratio");
  } else if (n >= 2) {
    out.mechanism = StudyMechanism(in);
  }

  // The per-cell gain study at a low target and at the project's.
  std::vector<double> targets;
  if (const double low = LowTarget(project); low > 0.0) targets.push_back(low);
  targets.push_back(project.controller.bank.ReferenceFcHz());
  for (double fc : targets) out.gain_study.push_back(StudyGains(in, fc));
  if (in.goal) out.trade_off = StudyTradeOff(in);
  if (n >= 2) out.two_bands = StudyTwoBands(in);

  // The high-pass dip and the trend need the beam model, to remove or move the high-pass.
  if (!in.twin->has_value()) {
    out.notes.push_back(
        "the high-pass dip and the attenuation-against-target figures need a beam model (the "
        "sensor's high-pass is moved on the model); a plant file or measured plant has none");
    return out;
  }
  const beam::Twin& twin = **in.twin;
  const beam::Twin ideal = BuildProjectTwin(project, WithoutSensorHighPass(twin.spec));
  for (double fc : targets) out.dips.push_back(StudyDip(in, ideal.plant, fc));

  beam::BeamSpec raised_spec = twin.spec;
  raised_spec.electrical.charge_amplifier.feedback_resistance /= kRaisedHighPassFactor;
  raised_spec.electrical.voltage_mode.input_resistance /= kRaisedHighPassFactor;
  const beam::Twin raised = BuildProjectTwin(project, raised_spec);
  const std::vector<double> trend_targets = TrendTargets(in, twin.frequencies_hz(0));
  const int preferred = analysis::PreferredBandIndex(ac.thresholds_db);
  const double hp = twin.sensor.high_pass_corner_hz();
  out.trend.push_back(StudyTrend(in, nullptr, fmt::format("the model (high-pass {:.3g} Hz)", hp),
                                 hp, trend_targets, preferred));
  out.trend.push_back(
      StudyTrend(in, &raised.plant,
                 fmt::format("high-pass raised to {:.3g} Hz", raised.sensor.high_pass_corner_hz()),
                 raised.sensor.high_pass_corner_hz(), trend_targets, preferred));
  out.trend.push_back(
      StudyTrend(in, &ideal.plant, "no high-pass (ideal sensor)", 0.0, trend_targets, preferred));
  return out;
}

}  // namespace metabeam::study
