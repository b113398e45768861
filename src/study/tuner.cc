#include "metabeam/study/tuner.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

#include "metabeam/analysis/bandgap.h"
#include "metabeam/analysis/closed_loop.h"
#include "metabeam/control/loop_plant.h"
#include "metabeam/control/stability.h"
#include "metabeam/digital/export.h"
#include "metabeam/study/json.h"
#include "metabeam/study/simulate.h"

namespace metabeam::study {
namespace {

// 20 log10 |z| of every entry, as JSON numbers (−∞ where z = 0 becomes null).
nlohmann::json DbJson(const Eigen::VectorXcd& z) {
  nlohmann::json out = nlohmann::json::array();
  for (Eigen::Index k = 0; k < z.size(); ++k) {
    const double db = 20.0 * std::log10(std::abs(z(k)));
    out.push_back(std::isfinite(db) ? nlohmann::json(db) : nlohmann::json(nullptr));
  }
  return out;
}

nlohmann::json RealJson(const Eigen::VectorXd& v) {
  nlohmann::json out = nlohmann::json::array();
  for (Eigen::Index k = 0; k < v.size(); ++k)
    out.push_back(std::isfinite(v(k)) ? nlohmann::json(v(k)) : nlohmann::json(nullptr));
  return out;
}

// The JSON value at `key` as a finite number, or throws naming the field and what it holds.
std::string Shown(const nlohmann::json& v);

double Number(const nlohmann::json& v, const std::string& field) {
  if (!v.is_number())
    throw std::invalid_argument(fmt::format("{} must be a number; got {}.", field, Shown(v)));
  const double x = v.get<double>();
  if (!std::isfinite(x))
    throw std::invalid_argument(fmt::format("{} must be finite; got {}.", field, x));
  return x;
}

}  // namespace

std::string JsonText(const nlohmann::json& j) {
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

namespace {

// A value as an error message shows it: a scalar as JSON (cut to 80 characters), a list or an
// object by its size only, so that a deeply nested value is never written out recursively.
std::string Shown(const nlohmann::json& v) {
  if (v.is_array()) return fmt::format("a list of {}", v.size());
  if (v.is_object()) return fmt::format("an object of {} fields", v.size());
  std::string s = v.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  if (s.size() > 80) s = s.substr(0, 77) + "...";
  return s;
}

// A number or one per cell, into n values.
Eigen::VectorXd PerCell(const nlohmann::json& v, const std::string& field, int n) {
  Eigen::VectorXd out(n);
  if (v.is_array()) {
    if (static_cast<int>(v.size()) != n) {
      throw std::invalid_argument(
          fmt::format("{} must be a number or a list of one per cell ({}); got a list of {}.",
                      field, n, v.size()));
    }
    for (int i = 0; i < n; ++i)
      out(i) = Number(v[static_cast<size_t>(i)], fmt::format("{}[{}]", field, i));
    return out;
  }
  if (!v.is_number()) {
    throw std::invalid_argument(fmt::format(
        "{} must be a number or a list of one per cell ({}); got {}.", field, n, Shown(v)));
  }
  out.setConstant(Number(v, field));
  return out;
}

}  // namespace

Tuner::GridData Tuner::MakeGridData(
    std::shared_ptr<const analysis::DesignEvaluator> evaluator) const {
  GridData d;
  const lti::FrequencyGrid& grid = evaluator->grid();
  d.G = setup_.loaded.plant.LoopResponse(grid);
  d.open = analysis::OpenLoopTransmissibility(d.G, evaluator->excitation()).EndToEnd();
  d.collocated_db.resize(grid.size(), n_);
  for (int k = 0; k < grid.size(); ++k)
    for (int i = 0; i < n_; ++i) d.collocated_db(k, i) = 20.0 * std::log10(std::abs(d.G(k, i, i)));
  // What every answer on this grid holds, as JSON and as its text.
  d.constant["f_hz"] = RealJson(grid.hz());
  d.constant["open_db"] = DbJson(d.open);
  d.constant["tip_open_db"] =
      evaluator->has_tip() ? DbJson(evaluator->open_loop_tip()) : nlohmann::json(nullptr);
  nlohmann::json collocated = nlohmann::json::array();
  for (int i = 0; i < n_; ++i) collocated.push_back(RealJson(d.collocated_db.col(i)));
  d.constant["collocated_db"] = std::move(collocated);
  d.constant_text = JsonText(d.constant);
  d.constant_text = d.constant_text.substr(1, d.constant_text.size() - 2);  // without { }
  d.evaluator = std::move(evaluator);
  return d;
}

Tuner::Tuner(io::Project project) : setup_(std::move(project)) {
  const control::LoopPlant& plant = setup_.loaded.plant;
  n_ = plant.num_cells();
  const lti::FrequencyGrid& grid = setup_.evaluator->grid();
  project_grid_ = std::make_shared<const GridData>(MakeGridData(setup_.evaluator));

  const control::ControllerBank bank = MakeProjectBank(setup_.project, plant);
  const control::GainLimit limit = control::FindGainLimit(plant, bank);
  const Eigen::VectorXd hz = grid.hz();
  nlohmann::json j;
  j["project"] = setup_.project.path;
  j["plant"] = {{"description", setup_.loaded.description},
                {"cells", n_},
                {"has_state_space", plant.has_state_space()},
                {"states", plant.has_state_space() ? plant.model().state_space().num_states() : 0},
                {"qs_gain", VectorJson(plant.QuasiStaticGains())},
                {"notes", setup_.loaded.notes},
                {"has_tip", setup_.evaluator->has_tip()}};
  j["grid"] = {{"f_start_hz", hz(0)},
               {"f_stop_hz", hz(hz.size() - 1)},
               {"points", grid.size()},
               {"measured", !plant.has_state_space()}};
  j["excitation"] = setup_.evaluator->excitation() + 1;
  const auto& laws = bank.laws();
  Eigen::VectorXd gains(n_), signs(n_);
  for (int i = 0; i < n_; ++i) {
    gains(i) = laws[static_cast<size_t>(i)].gain;
    signs(i) = laws[static_cast<size_t>(i)].sign;
  }
  const control::ResonantBankSpec& spec = setup_.project.controller.bank;
  j["controller"] = {
      {"fc_hz", spec.ReferenceFcHz()},      {"zeta", spec.ReferenceZeta()},
      {"gains", VectorJson(gains)},         {"signs", VectorJson(signs)},
      {"gain_limit", GainScaleJson(limit)}, {"gain_limit_status", control::ToString(limit.status)}};
  j["targets_hz"] = setup_.project.analysis.targets_hz;
  j["max_points"] = kTunerMaxPoints;
  project_json_ = std::move(j);
}

TunerSetting Tuner::Parse(const nlohmann::json& body) const {
  if (!body.is_object()) {
    throw std::invalid_argument(
        fmt::format("the request must be a JSON object; got {}.", Shown(body)));
  }
  static const std::vector<std::string> kFields = {"fc_hz", "zeta",     "gain",
                                                   "sign",  "cells_on", "f_hz"};
  for (const auto& [key, value] : body.items()) {
    if (std::find(kFields.begin(), kFields.end(), key) == kFields.end()) {
      throw std::invalid_argument(fmt::format(
          "unknown field '{}' (expected fc_hz, zeta, gain, sign, cells_on, f_hz).", key));
    }
  }
  for (const char* required : {"fc_hz", "zeta", "gain"}) {
    if (!body.contains(required))
      throw std::invalid_argument(fmt::format("{} is missing.", required));
  }
  TunerSetting s;
  // A value per cell in [lo, hi] (or 0 where zero_ok), named with its index when given as a
  // list.
  const auto per_cell = [&](const char* field, double lo, double hi, bool zero_ok,
                            const char* unit) {
    Eigen::VectorXd v = PerCell(body[field], field, n_);
    for (int i = 0; i < n_; ++i) {
      if ((v(i) >= lo && v(i) <= hi) || (zero_ok && v(i) == 0.0)) continue;
      const std::string name =
          body[field].is_array() ? fmt::format("{}[{}]", field, i) : std::string(field);
      throw std::invalid_argument(fmt::format("{} must be {}in [{:g}, {:g}]{}; got {}.", name,
                                              zero_ok ? "0 or " : "", lo, hi, unit, v(i)));
    }
    return v;
  };
  s.fc_hz = per_cell("fc_hz", kTunerFcRangeHz[0], kTunerFcRangeHz[1], false, " Hz");
  s.zeta = per_cell("zeta", kTunerZetaRange[0], kTunerZetaRange[1], false, "");
  s.gains = per_cell("gain", kTunerGainRange[0], kTunerGainRange[1], true, " V/V");
  const nlohmann::json sign = body.contains("sign") ? body["sign"] : nlohmann::json("auto");
  if (sign.is_string() && sign.get<std::string>() == "auto") {
    s.signs = setup_.signs;
  } else {
    s.signs = PerCell(sign, "sign", n_);
    for (int i = 0; i < n_; ++i) {
      if (s.signs(i) != 1.0 && s.signs(i) != -1.0) {
        throw std::invalid_argument(fmt::format(
            "sign must be 1, -1 or \"auto\" (a list: one per cell); got {}.", Shown(sign)));
      }
    }
  }
  s.on.assign(static_cast<size_t>(n_), 1);
  if (body.contains("cells_on")) {
    const nlohmann::json& on = body["cells_on"];
    if (!on.is_array() || static_cast<int>(on.size()) != n_) {
      throw std::invalid_argument(fmt::format(
          "cells_on must be a list of one true or false per cell ({}); got {}.", n_, Shown(on)));
    }
    for (int i = 0; i < n_; ++i) {
      if (!on[static_cast<size_t>(i)].is_boolean()) {
        throw std::invalid_argument(fmt::format("cells_on[{}] must be true or false; got {}.", i,
                                                Shown(on[static_cast<size_t>(i)])));
      }
      s.on[static_cast<size_t>(i)] = on[static_cast<size_t>(i)].get<bool>() ? 1 : 0;
    }
  }
  if (body.contains("f_hz")) {
    const nlohmann::json& f = body["f_hz"];
    if (!f.is_array() || f.size() != 3) {
      throw std::invalid_argument(
          fmt::format("f_hz must be [start, stop, count]; got {}.", Shown(f)));
    }
    if (!setup_.loaded.plant.has_state_space()) {
      throw std::invalid_argument(
          "f_hz: the plant is a measured response, known on its own grid only.");
    }
    const double lo = Number(f[0], "f_hz[0]"), hi = Number(f[1], "f_hz[1]");
    const double count = Number(f[2], "f_hz[2]");
    // Distinct log-spaced points need stop a little above start.
    if (!(lo >= kTunerFcRangeHz[0] && hi <= kTunerFcRangeHz[1] && hi >= lo * (1.0 + 1e-6))) {
      throw std::invalid_argument(fmt::format(
          "f_hz must satisfy {:g} <= start < stop <= {:g} Hz, stop at least start × (1 + 1e-6); "
          "got [{}, {}].",
          kTunerFcRangeHz[0], kTunerFcRangeHz[1], lo, hi));
    }
    if (count != std::floor(count) || count < 2 || count > kTunerMaxPoints) {
      throw std::invalid_argument(
          fmt::format("f_hz[2], the number of points, must be an integer in 2…{}; got {}.",
                      kTunerMaxPoints, count));
    }
    try {
      s.grid = lti::FrequencyGrid::LogarithmicHz(lo, hi, static_cast<int>(count));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(
          fmt::format("f_hz [{}, {}, {}] does not make a grid of distinct points: {}", lo, hi,
                      count, e.what()));
    }
  }
  return s;
}

double TunerSetting::ReferenceFcHz() const {
  double log_sum = 0.0;
  int count = 0;
  for (Eigen::Index i = 0; i < fc_hz.size(); ++i) {
    if (!on.empty() && !on[static_cast<size_t>(i)]) continue;
    log_sum += std::log(fc_hz(i));
    ++count;
  }
  if (count == 0) return std::exp(fc_hz.array().log().mean());
  return std::exp(log_sum / count);
}

control::ControllerBank Tuner::Bank(const TunerSetting& s) const {
  std::vector<control::ResonantLowPass> laws;
  for (int i = 0; i < n_; ++i) {
    control::ResonantLowPass law{s.signs(i), s.on[static_cast<size_t>(i)] ? s.gains(i) : 0.0,
                                 s.zeta(i), lti::kTwoPi * s.fc_hz(i)};
    law.Validate();
    laws.push_back(law);
  }
  return control::ControllerBank::PerCell(std::move(laws));
}

std::shared_ptr<const Tuner::GridData> Tuner::DataFor(
    const std::optional<lti::FrequencyGrid>& grid) const {
  if (!grid || grid->omega() == setup_.evaluator->grid().omega()) return project_grid_;
  {
    std::lock_guard<std::mutex> lock(custom_mutex_);
    if (custom_ && custom_->evaluator->grid().omega() == grid->omega()) return custom_;
  }
  // One custom grid is prepared at a time, outside the cache's lock, so that requests on the
  // project's grid (and on the cached custom one) never wait for it; another grid asked for
  // meanwhile is refused as busy rather than queued.
  std::unique_lock<std::mutex> building(build_mutex_, std::try_to_lock);
  if (!building.owns_lock()) {
    throw TunerBusy(
        "another frequency grid is being prepared; ask again when it is done (a custom grid "
        "takes up to about a second)");
  }
  auto data = std::make_shared<const GridData>(
      MakeGridData(std::make_shared<const analysis::DesignEvaluator>(
          setup_.loaded.plant, *grid, setup_.evaluator->excitation())));
  std::lock_guard<std::mutex> lock(custom_mutex_);
  custom_ = data;
  return data;
}

control::GainLimit Tuner::LimitOf(const control::ControllerBank& bank) const {
  constexpr size_t kKnownLimits = 8;
  KnownLimit key;
  key.direction = bank.GainDirection(&key.largest);
  key.zeta.resize(n_);
  key.omega_c.resize(n_);
  for (int i = 0; i < n_; ++i) {
    key.zeta(i) = bank[i].zeta;
    key.omega_c(i) = bank[i].omega_c;
  }
  if (!(key.largest > 0.0)) return control::FindGainLimit(setup_.loaded.plant, bank);
  {
    std::lock_guard<std::mutex> lock(limits_mutex_);
    for (size_t k = 0; k < limits_.size(); ++k) {
      const KnownLimit& known = limits_[k];
      if (known.zeta != key.zeta || known.omega_c != key.omega_c ||
          !control::SameGainDirection(known.direction, key.direction))
        continue;
      control::GainLimit limit = known.limit;
      limit.scale_limit = known.limit.scale_limit * (known.largest / key.largest);
      limit.identical_gains = bank.IsIdentical();
      limit.gain_limit = limit.identical_gains ? limit.scale_limit * bank[0].gain : 0.0;
      limit.message = fmt::format("stable for gain scales below {:.9g}", limit.scale_limit);
      std::rotate(limits_.begin(), limits_.begin() + static_cast<std::ptrdiff_t>(k),
                  limits_.begin() + static_cast<std::ptrdiff_t>(k) + 1);
      return limit;
    }
  }
  key.limit = control::FindGainLimit(setup_.loaded.plant, bank);
  if (key.limit.status == control::GainLimitStatus::kFound) {
    std::lock_guard<std::mutex> lock(limits_mutex_);
    limits_.insert(limits_.begin(), key);
    if (limits_.size() > kKnownLimits) limits_.pop_back();
  }
  return key.limit;
}

nlohmann::json Tuner::Evaluate(const TunerSetting& s) const {
  const std::shared_ptr<const GridData> data = DataFor(s.grid);
  nlohmann::json j = VariablePart(s, *data);
  for (const auto& [key, value] : data->constant.items()) j[key] = value;
  return j;
}

std::string Tuner::EvaluateText(const TunerSetting& s) const {
  const std::shared_ptr<const GridData> data = DataFor(s.grid);
  const std::string variable = JsonText(VariablePart(s, *data));
  return "{" + data->constant_text + "," + variable.substr(1);
}

nlohmann::json Tuner::VariablePart(const TunerSetting& s, const GridData& data) const {
  const control::LoopPlant& plant = setup_.loaded.plant;
  const control::ControllerBank bank = Bank(s);
  const analysis::DesignEvaluator& evaluator = *data.evaluator;
  const lti::FrequencyGrid& grid = evaluator.grid();
  const control::StabilityReport report = control::AnalyzeStability(plant, bank);
  const control::GainLimit limit = LimitOf(bank);

  nlohmann::json j;
  j["stable"] = report.stable;
  j["message"] = report.message;
  j["gain_limit"] = GainScaleJson(limit);
  j["gain_limit_status"] = control::ToString(limit.status);
  j["closed_db"] = nullptr;
  j["metrics"] = nullptr;
  j["tip_db"] = nullptr;
  if (report.stable) {
    // The command's own route (metabeam transmissibility): the full solve on the same G.
    const Eigen::VectorXcd closed =
        analysis::ClosedLoopTransmissibility(data.G, bank, evaluator.excitation(),
                                             analysis::ClosedLoopMethod::kFullSolve)
            .EndToEnd();
    Eigen::VectorXd attenuation(closed.size());
    for (Eigen::Index k = 0; k < closed.size(); ++k)
      attenuation(k) = 20.0 * std::log10(std::abs(closed(k)) / std::abs(data.open(k)));
    j["closed_db"] = DbJson(closed);
    // An f_c whose search window holds no point of the grid (far off it) has no band to
    // measure: the answer says so instead of failing.
    const analysis::BandgapOptions band = setup_.BandgapAt(s.ReferenceFcHz());
    const Eigen::VectorXd hz = grid.hz();
    const double lo = band.window_lo * band.fc_hz, hi = band.window_hi * band.fc_hz;
    if ((hz.array() >= lo && hz.array() <= hi).any()) {
      j["metrics"] =
          BandgapJson(analysis::ComputeBandgapMetrics(hz, attenuation, band, report.poles));
    } else {
      j["metrics_note"] = fmt::format(
          "no band: its search window [{:.6g}, {:.6g}] Hz holds no point of the grid", lo, hi);
    }
    if (evaluator.has_tip()) j["tip_db"] = DbJson(evaluator.ClosedLoopTip(bank));
  }
  j["poles"] = PolesJson(report.poles);
  Eigen::VectorXcd unstable(static_cast<Eigen::Index>(report.unstable_poles.size()));
  for (size_t i = 0; i < report.unstable_poles.size(); ++i)
    unstable(static_cast<Eigen::Index>(i)) = report.unstable_poles[i];
  j["unstable_poles"] = PolesJson(unstable);
  return j;
}

std::string Tuner::Export(const TunerSetting& s, const std::string& format) const {
  if (format != "json" && format != "c-header") {
    throw std::invalid_argument(
        fmt::format("format must be \"json\" or \"c-header\"; got \"{}\".", format));
  }
  const digital::ControllerExport e = ExportBank(setup_.project, Bank(s));
  return format == "json" ? digital::ControllerExportJson(e) : digital::ControllerExportCHeader(e);
}

}  // namespace metabeam::study
