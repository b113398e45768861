#include "metabeam/study/design.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "metabeam/control/controller_bank.h"
#include "metabeam/control/resonant_bank.h"
#include "metabeam/control/stability.h"
#include "metabeam/study/json.h"

namespace metabeam::study {

using nlohmann::json;

DesignSetup::DesignSetup(io::Project project_in)
    : project(std::move(project_in)), loaded(LoadProjectPlant(project)) {
  const io::AnalysisConfig& ac = project.analysis;
  const int n = loaded.plant.num_cells();
  if (ac.excitation >= n) {
    throw std::invalid_argument(
        fmt::format("{}: analysis.excitation must be a cell in 1…{} (not the last); got {}.",
                    project.path, n - 1, ac.excitation));
  }
  evaluator = std::make_shared<const analysis::DesignEvaluator>(
      loaded.plant, ProjectGrid(project, loaded.plant, &loaded.notes), ac.excitation - 1);
  try {
    signs = control::ResolveSigns(loaded.plant, project.controller.bank);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("{}: {}", project.path, e.what()));
  }
}

analysis::BandgapOptions DesignSetup::BandgapAt(double fc_hz) const {
  return io::BandgapOptionsFor(project.analysis, fc_hz);
}

// ---- design ---------------------------------------------------------------------------------

namespace {

// `ideal`: the beam with an ideal sensor (WithoutSensorHighPass), for a beam model.
CellOneLimits LimitsOf(const DesignSetup& setup, const analysis::DesignChoice& d,
                       const std::optional<beam::Twin>& ideal) {
  CellOneLimits out;
  try {
    out.quasi_static_limit = 1.0 / std::abs(setup.loaded.plant.QuasiStaticGains()[0]);
  } catch (const std::runtime_error&) {
    // A pole at s = 0 leaves G^qs undefined: the comparison is left out, the design stands.
  }
  out.true_limit = d.gains[0] * d.scale_limit;
  if (ideal) {
    const control::GainLimit without =
        control::FindGainLimit(ideal->plant, control::ControllerBank::PerCell(d.laws));
    if (without.status == control::GainLimitStatus::kFound)
      out.true_limit_without_high_pass = d.gains[0] * without.scale_limit;
  }
  return out;
}

}  // namespace

void DesignOptions::Validate() const {
  for (size_t k = 0; k < targets_hz.size(); ++k) {
    if (!(targets_hz[k] > 0.0) || !std::isfinite(targets_hz[k])) {
      throw std::invalid_argument(
          fmt::format("DesignOptions: targets_hz[{}] must be > 0 Hz; got {}.", k, targets_hz[k]));
    }
  }
  if (band_hz && !(band_hz->first > 0.0 && band_hz->second > band_hz->first)) {
    throw std::invalid_argument(
        fmt::format("DesignOptions: band_hz must satisfy 0 < lo < hi; got [{}, {}] Hz.",
                    band_hz->first, band_hz->second));
  }
  analysis::DesignGoal probe = goal;  // checked as a one-cell goal; signs are set per project
  probe.signs = Eigen::VectorXd::Ones(1);
  probe.Validate(1);
}

std::vector<TargetDesign> DesignTargets(const DesignSetup& setup, const DesignOptions& options) {
  options.Validate();
  const std::vector<double>& targets =
      options.targets_hz.empty() ? setup.project.analysis.targets_hz : options.targets_hz;
  // The same beam with an ideal sensor, built once for every target's limits.
  std::optional<beam::Twin> ideal;
  if (setup.loaded.twin)
    ideal = BuildProjectTwin(setup.project, WithoutSensorHighPass(setup.loaded.twin->spec));
  std::vector<TargetDesign> out;
  for (double fc_hz : targets) {
    TargetDesign t;
    t.fc_hz = fc_hz;
    t.goal = io::DesignGoalFor(setup.project.analysis, options.goal, setup.signs, fc_hz);
    if (options.band_hz) std::tie(t.goal.band_lo_hz, t.goal.band_hi_hz) = *options.band_hz;
    if (options.progress) options.progress(fc_hz);
    t.choice = analysis::DesignController(*setup.evaluator, t.goal);
    if (t.choice.designed()) t.limits = LimitsOf(setup, t.choice, ideal);
    out.push_back(std::move(t));
  }
  return out;
}

json DesignJson(const TargetDesign& t, const Eigen::VectorXd& signs) {
  const analysis::DesignChoice& d = t.choice;
  json j;
  j["status"] = analysis::ToString(d.status);
  j["fc_hz"] = t.fc_hz;
  if (!d.designed()) {
    j["stable"] = false;
    j["message"] = d.message;
    return j;
  }
  j["stable"] = d.result.stable;
  j["zeta"] = d.zeta;
  j["sign"] = VectorJson(signs);
  j["gain"] = t.goal.per_cell ? VectorJson(d.gains) : json(d.gains[0]);
  j["gain_limit"] =
      t.goal.per_cell ? VectorJson(d.gains * d.scale_limit) : json(d.gains[0] * d.scale_limit);
  j["margin"] = d.margin;
  j["band_hz"] = {d.band_lo_hz, d.band_hi_hz};
  j["objective_mean_db"] = d.mean_db;
  j["spillover_db"] = d.spillover_db;
  j["f_spillover_hz"] = d.f_spillover_hz;
  j["spillover_limited"] = d.spillover_limited;
  j["max_spillover_db"] =
      std::isfinite(t.goal.max_spillover_db) ? json(t.goal.max_spillover_db) : json(nullptr);
  j["spillover_range_hz"] = {
      t.goal.spillover_lo * t.fc_hz,
      std::isfinite(t.goal.spillover_hi) ? json(t.goal.spillover_hi * t.fc_hz) : json(nullptr)};
  json limits;
  limits["quasi_static_limit"] =
      t.limits.quasi_static_limit ? json(*t.limits.quasi_static_limit) : json(nullptr);
  limits["true_limit"] = t.limits.true_limit;
  if (t.limits.true_limit_without_high_pass)
    limits["true_limit_without_high_pass"] = *t.limits.true_limit_without_high_pass;
  j["cell1_limits"] = limits;
  j["strain"] = BandgapJson(d.result.strain);
  j["rms"] = BandgapJson(d.result.rms);
  if (d.result.tip) j["tip"] = BandgapJson(*d.result.tip);
  return j;
}

// ---- sweep ----------------------------------------------------------------------------------

SweepResult RunProjectSweep(const DesignSetup& setup, const SweepOptions& options) {
  SweepResult out;
  out.spec.gains = options.gains;
  out.spec.zetas = options.zetas;
  out.spec.fcs_hz = options.fcs_hz.empty() ? setup.project.analysis.targets_hz : options.fcs_hz;
  out.spec.signs = setup.signs;
  out.spec.bandgap = setup.BandgapAt(setup.project.controller.bank.ReferenceFcHz());
  out.spec.keep_curves = options.keep_curves;
  const auto t0 = std::chrono::steady_clock::now();
  out.points = analysis::RunSweep(*setup.evaluator, out.spec, options.threads, options.progress);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (const analysis::SweepPoint& p : out.points) out.stable += p.result.stable ? 1 : 0;
  const auto& th = out.spec.bandgap.thresholds_db;
  out.preferred = th.empty() ? 0 : analysis::PreferredBandIndex(th);
  for (double fc : out.spec.fcs_hz) {
    SweepBest best{fc, -1};
    if (!th.empty()) {
      const size_t pick = static_cast<size_t>(out.preferred);
      auto mean = [&](int k) {
        return out.points[static_cast<size_t>(k)].result.strain.bands[pick].mean_db;
      };
      for (int k = 0; k < static_cast<int>(out.points.size()); ++k) {
        const analysis::SweepPoint& p = out.points[static_cast<size_t>(k)];
        if (p.fc_hz != fc || !p.result.stable || !p.result.strain.bands[pick].valid()) continue;
        if (best.point < 0 || mean(k) < mean(best.point)) best.point = k;
      }
    }
    out.best.push_back(best);
  }
  return out;
}

namespace {

// The band columns of one metric: per threshold, edges, mean, width, spillover, validity.
void BandColumns(std::string& csv, const std::vector<double>& th, const std::string& prefix) {
  for (double x : th) {
    for (const char* k : {"f_lo_hz", "f_hi_hz", "mean_db", "rel_width", "spillover_db", "valid"})
      csv += fmt::format(",{}{}_{:g}", prefix, k, x);
  }
}

std::string BandCells(const analysis::BandgapMetrics* m, size_t count) {
  std::string row;
  for (size_t b = 0; b < count; ++b) {
    if (m && m->bands[b].found) {
      const analysis::Band& x = m->bands[b];
      row += fmt::format(",{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{}", x.f_lo_hz, x.f_hi_hz,
                         x.mean_db, x.rel_width, x.spillover_db, x.valid() ? 1 : 0);
    } else {
      row += ",,,,,,0";
    }
  }
  return row;
}

}  // namespace

std::string SweepTableCsv(const DesignSetup& setup, const SweepResult& sweep) {
  const auto& th = sweep.spec.bandgap.thresholds_db;
  std::string csv = "gain,zeta,fc_hz,stable,gain_limit,margin,depth_db,f_depth_hz";
  BandColumns(csv, th, "");
  const bool tip = setup.evaluator->has_tip();
  if (tip) {
    csv += ",tip_depth_db,tip_f_depth_hz";
    BandColumns(csv, th, "tip_");
  }
  csv += "\n";
  for (const analysis::SweepPoint& p : sweep.points) {
    const bool ok = p.result.stable;
    csv += fmt::format("{:.10g},{:.10g},{:.10g},{},{:.10g},{:.10g}", p.gain, p.zeta, p.fc_hz,
                       ok ? 1 : 0, p.gain_limit, p.margin);
    csv +=
        ok ? fmt::format(",{:.10g},{:.10g}", p.result.strain.depth_db, p.result.strain.f_depth_hz)
           : std::string(",,");
    csv += BandCells(ok ? &p.result.strain : nullptr, th.size());
    if (tip) {
      csv += ok && p.result.tip
                 ? fmt::format(",{:.10g},{:.10g}", p.result.tip->depth_db, p.result.tip->f_depth_hz)
                 : std::string(",,");
      csv += BandCells(ok && p.result.tip ? &*p.result.tip : nullptr, th.size());
    }
    csv += "\n";
  }
  return csv;
}

std::string SweepCurvesCsv(const DesignSetup& setup, const SweepResult& sweep) {
  std::string text = "f_hz,ol_re,ol_im";
  for (size_t k = 0; k < sweep.points.size(); ++k) text += fmt::format(",p{}_re,p{}_im", k, k);
  text += "\n";
  const Eigen::VectorXd hz = setup.evaluator->grid().hz();
  const Eigen::VectorXcd& ol = setup.evaluator->open_loop_ratio();
  for (Eigen::Index f = 0; f < hz.size(); ++f) {
    text += fmt::format("{:.17g},{:.17g},{:.17g}", hz[f], ol[f].real(), ol[f].imag());
    for (const analysis::SweepPoint& p : sweep.points) {
      if (p.result.stable && p.result.closed_loop_ratio.size() == hz.size()) {
        const auto v = p.result.closed_loop_ratio[f];
        text += fmt::format(",{:.17g},{:.17g}", v.real(), v.imag());
      } else {
        text += ",,";
      }
    }
    text += "\n";
  }
  return text;
}

json SweepJson(const DesignSetup& setup, const SweepResult& sweep) {
  json table = json::array();
  for (const analysis::SweepPoint& p : sweep.points) {
    const bool ok = p.result.stable;
    json e;
    e["gain"] = p.gain;
    e["zeta"] = p.zeta;
    e["fc_hz"] = p.fc_hz;
    e["stable"] = ok;
    e["gain_limit"] = std::isfinite(p.gain_limit) ? json(p.gain_limit) : json(nullptr);
    e["margin"] = std::isfinite(p.margin) ? json(p.margin) : json(nullptr);
    if (ok) {
      e["strain"] = BandgapJson(p.result.strain);
      e["rms"] = BandgapJson(p.result.rms);
      if (p.result.tip) e["tip"] = BandgapJson(*p.result.tip);
    } else {
      e["unstable_poles"] = PolesJson(p.result.unstable_poles);
    }
    table.push_back(e);
  }
  json doc;
  doc["project"] = setup.project.path;
  doc["sign"] = VectorJson(setup.signs);
  doc["thresholds_db"] = sweep.spec.bandgap.thresholds_db;
  doc["points"] = table;
  return doc;
}

// ---- graded arrays --------------------------------------------------------------------------

analysis::GradedComparison DesignGradedBand(const DesignSetup& setup, analysis::DesignGoal goal,
                                            double lo, double hi) {
  if (!(lo > 0.0 && hi > lo) || !std::isfinite(hi)) {
    throw std::invalid_argument(
        fmt::format("the graded band must satisfy 0 < LO < HI; got {}:{} Hz.", lo, hi));
  }
  const Eigen::VectorXd hz = setup.evaluator->grid().hz();
  if (lo < hz(0) || hi > hz(hz.size() - 1)) {
    throw std::invalid_argument(
        fmt::format("the graded band {}–{} Hz must lie inside the analysis grid {}–{} Hz.", lo, hi,
                    hz(0), hz(hz.size() - 1)));
  }
  control::ResonantBankSpec spec = setup.project.controller.bank;
  spec.fc_hz = std::sqrt(lo * hi);
  spec.fcs_hz.clear();
  const control::ControllerBank rule = control::MakeResonantBank(setup.loaded.plant, spec);
  Eigen::VectorXd direction(rule.size());
  for (int i = 0; i < rule.size(); ++i) direction(i) = rule[i].gain;
  if (!(direction.array() > 0.0).all()) {
    throw std::invalid_argument(
        "a graded design needs a positive gain in every cell; the project's controller has a "
        "zero gain.");
  }
  goal.signs = setup.signs;
  goal.bandgap = setup.BandgapAt(std::sqrt(lo * hi));
  return analysis::DesignGraded(*setup.evaluator, goal, lo, hi, direction);
}

// ---- cells ----------------------------------------------------------------------------------

CellsResult AnalyzeCells(const DesignSetup& setup, double fc_hz) {
  if (!(fc_hz > 0.0) || !std::isfinite(fc_hz))
    throw std::invalid_argument(
        fmt::format("AnalyzeCells(): fc_hz must be > 0 Hz; got {}.", fc_hz));
  CellsResult out;
  out.fc_hz = fc_hz;
  out.spec = setup.project.controller.bank;
  out.spec.fc_hz = fc_hz;
  out.spec.fcs_hz.clear();
  out.laws = control::MakeResonantBank(setup.loaded.plant, out.spec).laws();
  const io::AnalysisConfig& ac = setup.project.analysis;
  out.band_lo_hz = ac.band_lo * fc_hz;
  out.band_hi_hz = ac.band_hi * fc_hz;
  out.importance =
      analysis::AnalyzeCellImportance(*setup.evaluator, out.laws, out.band_lo_hz, out.band_hi_hz);
  if (setup.loaded.twin)
    out.modes_near = analysis::ModesNear(setup.loaded.twin->frequencies_hz, fc_hz);
  return out;
}

json CellsJson(const DesignSetup& setup, const CellsResult& r, analysis::Metric rank_by) {
  const analysis::CellImportance& imp = r.importance;
  json j;
  j["status"] = analysis::ToString(imp.status);
  j["fc_hz"] = r.fc_hz;
  j["zeta"] = r.spec.zeta;
  std::vector<double> g;
  for (const auto& law : r.laws) g.push_back(law.gain);
  j["gain"] = g;
  j["sign"] = VectorJson(setup.signs);
  j["band_hz"] = {r.band_lo_hz, r.band_hi_hz};
  j["mean_db"] = imp.mean_db;
  if (imp.has_tip) j["tip_mean_db"] = imp.tip_mean_db;
  j["metric"] = analysis::ToString(rank_by);
  j["metric_mean_db"] = json::object();
  for (int m = 0; m < analysis::kMetricCount; ++m) {
    if (imp.has_metric[static_cast<size_t>(m)])
      j["metric_mean_db"][analysis::ToString(static_cast<analysis::Metric>(m))] =
          imp.metric_mean_db[static_cast<size_t>(m)];
  }
  if (imp.status == analysis::CellImportanceStatus::kAnalyzed &&
      imp.has_metric[static_cast<size_t>(rank_by)])
    j["ranking"] = imp.Ranking(rank_by);
  j["cells"] = json::array();
  for (const analysis::CellContribution& c : imp.cells) {
    json e{{"cell", c.cell}, {"stable", c.stable}};
    e["mean_db_off"] = c.stable ? json(c.mean_db) : json(nullptr);
    e["lost_db"] = c.stable ? json(c.lost_db) : json(nullptr);
    if (imp.has_tip) e["tip_lost_db"] = c.stable ? json(c.tip_lost_db) : json(nullptr);
    e["lost_db_by_metric"] = json::object();
    for (int m = 0; m < analysis::kMetricCount; ++m) {
      if (!imp.has_metric[static_cast<size_t>(m)]) continue;
      e["lost_db_by_metric"][analysis::ToString(static_cast<analysis::Metric>(m))] =
          c.stable ? json(c.metric_lost_db[static_cast<size_t>(m)]) : json(nullptr);
    }
    j["cells"].push_back(e);
  }
  if (!r.modes_near.empty()) {
    const beam::Twin& twin = *setup.loaded.twin;
    j["modes_near"] = json::array();
    for (int m : r.modes_near) {
      std::vector<double> slope;
      for (int i = 0; i < twin.spec.num_cells(); ++i) slope.push_back(twin.slope_difference(m, i));
      j["modes_near"].push_back(
          {{"mode", m + 1}, {"frequency_hz", twin.frequencies_hz(m)}, {"slope_difference", slope}});
    }
  }
  return j;
}

}  // namespace metabeam::study
