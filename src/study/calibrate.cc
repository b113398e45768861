#include "metabeam/study/calibrate.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <stdexcept>

#include "metabeam/io/project_text.h"
#include "metabeam/lti/frf_matrix.h"
#include "metabeam/study/identify.h"
#include "metabeam/study/project_plant.h"

namespace metabeam::study {

std::string TodayUtc() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[16];
  std::strftime(buf, sizeof buf, "%Y-%m-%d", &tm);
  return buf;
}

namespace {

using nlohmann::json;

double ParameterInFileUnits(const sysid::CalibrationParameter& p, double si) {
  return si / std::pow(10.0, p.exponent);
}

std::string Shown(const sysid::CalibrationParameter& p, double si) {
  return fmt::format("{:.6g}", ParameterInFileUnits(p, si));
}

// "2.0312 ± 0.0021 (start 2, 1.6 %)" for the comment of a key.
std::string ValueComment(const sysid::CalibrationResult& r, int k) {
  const sysid::CalibrationParameter& p = r.parameters[k];
  const double u = r.standard_uncertainty[k];
  return fmt::format("{} ± {} (start {})", Shown(p, r.values[k]),
                     std::isfinite(u) ? fmt::format("{:.3g}", ParameterInFileUnits(p, u))
                                      : std::string("undetermined"),
                     Shown(p, p.start));
}

// The project key a group's comment goes to: the list key for per-cell or per-mode groups.
std::string CommentKey(const std::string& group) { return group; }

}  // namespace

sysid::ParameterBound ParseBound(const std::string& text) {
  const size_t eq = text.find('='), colon = text.find(':', eq == std::string::npos ? 0 : eq);
  auto fail = [&] {
    throw std::invalid_argument(
        fmt::format("calibrate: --bound '{}' must be KEY=LO:HI in the key's file unit, e.g. "
                    "beam.thickness_mm=1.8:2.2.",
                    text));
  };
  if (eq == std::string::npos || colon == std::string::npos || eq == 0) fail();
  const std::string key = text.substr(0, eq);
  double lo = 0.0, hi = 0.0;
  try {
    size_t used = 0;
    const std::string a = text.substr(eq + 1, colon - eq - 1), b = text.substr(colon + 1);
    lo = std::stod(a, &used);
    if (used != a.size()) fail();
    hi = std::stod(b, &used);
    if (used != b.size()) fail();
  } catch (const std::logic_error&) {
    fail();
  }
  int exponent = 0;
  bool known = false;
  for (const auto& [group, meaning] : sysid::CalibrationGroups()) {
    if (group != key) continue;
    known = true;
    if (key.size() > 3 && key.compare(key.size() - 3, 3, "_mm") == 0) exponent = -3;
    if (key.size() > 4 && key.compare(key.size() - 4, 4, "_gpa") == 0) exponent = 9;
    if (key.size() > 3 && key.compare(key.size() - 3, 3, "_nf") == 0) exponent = -9;
  }
  if (!known) {
    std::string list;
    for (const auto& [group, meaning] : sysid::CalibrationGroups())
      list += (list.empty() ? "" : ", ") + group;
    throw std::invalid_argument(
        fmt::format("calibrate: --bound '{}': unknown parameter '{}'; the free parameters are {}.",
                    text, key, list));
  }
  const double scale = std::pow(10.0, exponent);
  return {key, lo * scale, hi * scale};
}

Calibration CalibrateProject(const io::Project& project, const CalibrateRequest& request) {
  if (!project.beam) {
    throw std::invalid_argument(fmt::format(
        "{}: calibrate needs a beam model ([beam]) to calibrate; the project names {} instead.",
        io::KeyPlace(project, project.measured_plant ? "plant.frf" : "plant.file"),
        project.measured_plant ? "a measured FRF (plant.frf)" : "a plant file (plant.file)"));
  }
  if (!request.date.empty() && !io::IsIsoDate(request.date)) {
    throw std::invalid_argument(fmt::format(
        "calibrate: the date must be YYYY-MM-DD (a calendar day); got \"{}\".", request.date));
  }
  Calibration out;
  out.project = project;
  const beam::BeamSpec& spec = *project.beam;
  const int n = spec.num_cells();

  Measurement m = ReadMeasurement(request.measured, request.sensors, request.actuators);
  for (const std::string& note : m.notes)
    out.notes.push_back(fmt::format("{}: {}", request.measured, note));
  if (m.matrix.function != lti::FunctionType::kFrf) {
    throw std::invalid_argument(
        fmt::format("{}: calibrate needs an open-loop FRF matrix; the file holds {} data.",
                    request.measured, lti::ToString(m.matrix.function)));
  }
  const int p = m.matrix.response.num_outputs(), q = m.matrix.response.num_inputs();
  if (p != n || q != n) {
    auto names = [](const std::vector<lti::ChannelInfo>& channels) {
      std::string list;
      for (const lti::ChannelInfo& c : channels) list += (list.empty() ? "" : ", ") + c.name;
      return list;
    };
    throw std::invalid_argument(fmt::format(
        "{}: the beam model has {} cells, so calibrate needs {} sensors × {} actuators in cell "
        "order; the selection has {} outputs ({}) and {} inputs ({}). Name them with --sensors "
        "and --actuators.",
        request.measured, n, n, n, p, names(m.matrix.outputs), q, names(m.matrix.inputs)));
  }
  out.measured = m.matrix.response;

  out.start_twin = BuildProjectTwin(project, spec);
  const Eigen::VectorXd f = out.measured.grid().hz();
  std::vector<sysid::ParameterBound> bounds;
  for (const std::string& b : request.bounds) bounds.push_back(ParseBound(b));
  const std::vector<std::string> free =
      request.free.empty() ? sysid::DefaultFreeGroups() : request.free;
  const std::vector<sysid::CalibrationParameter> parameters = sysid::MakeCalibrationParameters(
      spec, *out.start_twin, free, bounds, {f.minCoeff(), f.maxCoeff()});

  sysid::CalibrationOptions options = request.options;
  if (m.matrix.coherence && options.weights.size() == 0) {
    options.weights = sysid::CoherenceWeights(*m.matrix.coherence);
    const Eigen::Index full = (options.weights >= 1.0).count();
    out.coherence_weighted = true;
    out.notes.push_back(fmt::format(
        "{}: the bins are weighted by the file's coherence ({:.1f} % at full weight, γ² ≥ {:g}; "
        "{} of {} at weight 0)",
        request.measured,
        100.0 * static_cast<double>(full) / static_cast<double>(options.weights.size()),
        sysid::kCoherenceFull, (options.weights == 0.0).count(), options.weights.size()));
  }
  out.result = sysid::Calibrate(spec, parameters, out.measured, options);
  const sysid::CalibrationResult& r = out.result;

  out.calibrated = project;
  out.calibrated.beam = r.calibrated;
  io::CalibrationSource source;
  source.measured = request.measured;
  source.date = request.date.empty() ? TodayUtc() : request.date;
  source.free = free;
  source.sigma = r.sigma;
  out.calibrated.calibration = source;
  out.calibrated_twin = BuildProjectTwin(out.calibrated, r.calibrated);
  // The fit kept the start's mode count; the written project (modes.count as the project set
  // it, e.g. "auto") may keep another for the calibrated values.
  if (out.calibrated_twin->frequencies_hz.size() != out.start_twin->frequencies_hz.size()) {
    out.result.warnings.push_back(fmt::format(
        "the calibrated model keeps {} modes where the fit used the start's {} (modes.count = "
        "\"auto\" counts them for the calibrated values): its FRF differs slightly from the one "
        "fitted; set [modes] count = {} to keep the fitted one.",
        out.calibrated_twin->frequencies_hz.size(), out.start_twin->frequencies_hz.size(),
        out.start_twin->frequencies_hz.size()));
  }

  io::ProjectTextOptions text;
  const std::string& date = source.date;
  text.header = {
      fmt::format("metabeam project: {}, calibrated against {} on {}.",
                  std::filesystem::path(project.path).filename().string(),
                  std::filesystem::path(request.measured).filename().string(), date),
      "",
      fmt::format("The beam model of {} with its free parameters fitted to the measured",
                  project.path),
      fmt::format("open-loop FRF matrix {} ({} × {}, {} frequencies, {:.6g}–{:.6g} Hz)",
                  request.measured, n, n, f.size(), f.minCoeff(), f.maxCoeff()),
      "by `metabeam calibrate` (docs/calibration.md). Each calibrated key carries",
      "its value ± its standard uncertainty and its start value in a comment.",
  };
  if (!request.command.empty()) {
    text.header.push_back("");
    text.header.push_back("Made with:");
    text.header.push_back("  " + request.command);
  }
  for (const std::string& w : r.warnings) text.header.push_back("warning: " + w);
  // One comment per key: the scalar keys get theirs; list keys (cells.coupling,
  // cells.centers_mm, damping.modes) list every entry's uncertainty.
  std::map<std::string, std::string> lists;
  for (size_t k = 0; k < parameters.size(); ++k) {
    const sysid::CalibrationParameter& par = parameters[k];
    if (par.key == par.group) {
      text.comments[CommentKey(par.group)] = "calibrated: " + ValueComment(r, static_cast<int>(k));
    } else {
      std::string& line = lists[par.group];
      const double u = r.standard_uncertainty[static_cast<Eigen::Index>(k)];
      const std::string entry =
          par.group == "damping.modes"
              ? fmt::format("mode {} ±{:.3g}", par.index, ParameterInFileUnits(par, u))
              : fmt::format("±{:.3g}", ParameterInFileUnits(par, u));
      line += (line.empty() ? "" : ", ") + entry;
    }
  }
  for (const auto& [group, line] : lists) text.comments[group] = "calibrated: " + line;
  if (request.out.empty()) {
    text.base_dir = ".";
  } else {
    const std::filesystem::path dir = std::filesystem::path(request.out).parent_path();
    text.base_dir = dir.empty() ? "." : dir.string();
  }
  // A uniform layout in the file stays one when the centres are exactly uniform.
  if (!project.key_lines.count("cells.centers_mm")) {
    if (const auto layout = sysid::UniformLayout(r.calibrated.cell_centers)) {
      if (beam::BeamSpec::UniformCenters(n, layout->first, layout->second) ==
          r.calibrated.cell_centers)
        text.uniform_cells = layout;
    }
  }
  out.text = io::ProjectText(out.calibrated, text);
  return out;
}

json CalibrationJson(const Calibration& c, const CalibrateRequest& request) {
  const sysid::CalibrationResult& r = c.result;
  const int p = static_cast<int>(r.parameters.size());
  auto number = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  json parameters = json::array();
  for (int k = 0; k < p; ++k) {
    const sysid::CalibrationParameter& par = r.parameters[k];
    parameters.push_back(
        {{"key", par.key},
         {"group", par.group},
         {"unit", par.unit},
         {"start", ParameterInFileUnits(par, par.start)},
         {"value", ParameterInFileUnits(par, r.values[k])},
         {"uncertainty", number(ParameterInFileUnits(par, r.standard_uncertainty[k]))},
         {"lower", ParameterInFileUnits(par, par.lower)},
         {"upper", ParameterInFileUnits(par, par.upper)},
         {"scale", par.log_scale ? "log" : "linear"}});
  }
  json correlation = json::array();
  for (int a = 0; a < p; ++a) {
    json row = json::array();
    for (int b = 0; b < p; ++b) row.push_back(number(r.correlation(a, b)));
    correlation.push_back(row);
  }
  auto pairs = [](const std::vector<sysid::ModePair>& list) {
    json out = json::array();
    for (const sysid::ModePair& m : list) {
      out.push_back({{"mode", m.mode},
                     {"model_hz", m.model_hz},
                     {"measured_hz", m.measured_hz},
                     {"error_percent", 100 * (m.model_hz / m.measured_hz - 1)},
                     {"mac", m.mac}});
    }
    return out;
  };
  auto matrix = [&](const Eigen::MatrixXd& m) {
    json out = json::array();
    for (int i = 0; i < m.rows(); ++i) {
      json row = json::array();
      for (int j = 0; j < m.cols(); ++j) row.push_back(number(m(i, j)));
      out.push_back(row);
    }
    return out;
  };
  json peaks = json::array();
  for (const sysid::MeasuredPeak& pk : r.peaks) peaks.push_back(pk.f_hz);
  json frequencies_start = json::array(), frequencies = json::array();
  for (int k = 0; k < c.start_twin->frequencies_hz.size(); ++k)
    frequencies_start.push_back(c.start_twin->frequencies_hz[k]);
  for (int k = 0; k < c.calibrated_twin->frequencies_hz.size(); ++k)
    frequencies.push_back(c.calibrated_twin->frequencies_hz[k]);
  return {
      {"format", "metabeam.calibration/1"},
      {"project", c.project.path},
      {"measured", request.measured},
      {"out", request.out},
      {"free",
       [&] {
         json list = json::array();
         for (const std::string& g :
              request.free.empty() ? sysid::DefaultFreeGroups() : request.free)
           list.push_back(g);
         return list;
       }()},
      {"parameters", parameters},
      {"correlation", correlation},
      {"warnings", r.warnings},
      {"notes", c.notes},
      {"modes",
       {{"measured_peaks_hz", peaks},
        {"start_hz", frequencies_start},
        {"calibrated_hz", frequencies},
        {"pairs_start", pairs(r.pairs_start)},
        {"pairs", pairs(r.pairs)}}},
      {"rms_log_error_start", matrix(r.rms_log_error_start)},
      {"rms_log_error", matrix(r.rms_log_error)},
      {"cost_start", r.cost_start},
      {"cost", r.cost},
      {"sigma", number(r.sigma)},
      {"residuals", r.residuals},
      {"iterations_modal", r.iterations_modal},
      {"iterations", r.iterations},
      {"twin_evaluations", r.twin_evaluations},
      {"coherence_weighted", c.coherence_weighted},
      {"seconds", r.seconds},
      {"converged", r.converged},
      {"termination", r.termination},
  };
}

}  // namespace metabeam::study
