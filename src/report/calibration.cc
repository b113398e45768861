#include "metabeam/report/calibration.h"

#include <fmt/format.h>

#include <cmath>
#include <complex>
#include <string>
#include <vector>

#include "metabeam/io/input.h"

namespace metabeam::report {
namespace {

using nlohmann::json;

constexpr const char* kCalMeasured = "#7f7f7f";    // grey: the measurement
constexpr const char* kCalStart = "#1f77b4";       // blue: the model as the project gave it
constexpr const char* kCalCalibrated = "#d62728";  // red: the calibrated model

double CalRound(double v, double step) { return std::round(v / step) * step; }

json CalDb(const Eigen::VectorXcd& z) {
  json a = json::array();
  for (Eigen::Index k = 0; k < z.size(); ++k) {
    const double v = 20.0 * std::log10(std::abs(z(k)));
    a.push_back(std::isfinite(v) ? json(CalRound(v, 1e-3)) : json(nullptr));
  }
  return a;
}

json CalNumbers(const Eigen::VectorXd& v) {
  json a = json::array();
  for (Eigen::Index k = 0; k < v.size(); ++k)
    a.push_back(std::isfinite(v(k)) ? json(v(k)) : json(nullptr));
  return a;
}

json CalMatrix(const Eigen::MatrixXd& m, double step) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    json row = json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j)
      row.push_back(std::isfinite(m(i, j)) ? json(CalRound(m(i, j), step)) : json(nullptr));
    rows.push_back(row);
  }
  return rows;
}

json CalLine(const std::string& name, json y, const std::string& colour, const std::string& dash,
             bool visible = true, const std::string& group = "") {
  json t = {{"type", "scatter"},
            {"mode", "lines"},
            {"name", name},
            {"x", "@f"},
            {"y", std::move(y)},
            {"line", {{"color", colour}, {"width", 1.4}, {"dash", dash}}},
            {"hovertemplate", "%{x:.5g} Hz<br>%{y:.2f} dB<extra>" + name + "</extra>"}};
  if (!visible) t["visible"] = "legendonly";
  if (!group.empty()) t["legendgroup"] = group;
  return t;
}

json CalFrfLayout(const std::string& y_title) {
  return {{"xaxis", {{"type", "log"}, {"title", {{"text", "frequency (Hz)"}}}}},
          {"yaxis", {{"title", {{"text", y_title}}}}},
          {"legend", {{"orientation", "h"}}},
          {"margin", {{"t", 30}}},
          {"height", 480}};
}

// The measured entry (i, j) against the twin before and after.
void CalAddEntry(Figure& f, const study::Calibration& c, const lti::FrequencyResponse& start,
                 const lti::FrequencyResponse& end, int i, int j, bool visible) {
  const std::string name = fmt::format("G{}{}", i + 1, j + 1);
  f.data.push_back(CalLine(name + " measured", CalDb(c.measured.Channel(i, j)), kCalMeasured,
                           "solid", visible, name));
  f.data.push_back(
      CalLine(name + " before", CalDb(start.Channel(i, j)), kCalStart, "dash", visible, name));
  f.data.push_back(CalLine(name + " calibrated", CalDb(end.Channel(i, j)), kCalCalibrated, "solid",
                           visible, name));
}

std::string CalParameterLabel(const sysid::CalibrationParameter& p) {
  return p.unit.empty() ? p.key : fmt::format("{} ({})", p.key, p.unit);
}

double CalFileUnits(const sysid::CalibrationParameter& p, double si) {
  return si / std::pow(10.0, p.exponent);
}

}  // namespace

MacMatrix CalibrationMac(const study::Calibration& c) {
  MacMatrix out;
  const beam::Twin& twin = *c.calibrated_twin;
  const int n = twin.spec.num_cells();
  const Eigen::VectorXd f = c.measured.grid().hz();
  for (int r = 0; r < twin.frequencies_hz.size(); ++r)
    if (twin.frequencies_hz(r) >= f.minCoeff() && twin.frequencies_hz(r) <= f.maxCoeff())
      out.modes.push_back(r + 1);
  const std::vector<sysid::MeasuredPeak>& peaks = c.result.peaks;
  out.mac.resize(static_cast<Eigen::Index>(out.modes.size()),
                 static_cast<Eigen::Index>(peaks.size()));
  for (size_t a = 0; a < out.modes.size(); ++a) {
    const Eigen::VectorXd shape = twin.mechanical.c().topRows(n).col(out.modes[a] - 1);
    for (size_t b = 0; b < peaks.size(); ++b)
      out.mac(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)) =
          sysid::Mac(shape, peaks[b].shape);
  }
  return out;
}

Figures BuildCalibrationFigures(const study::Calibration& c) {
  Figures out;
  const sysid::CalibrationResult& r = c.result;
  const lti::FrequencyGrid& grid = c.measured.grid();
  const int n = c.measured.num_outputs();
  out.arrays["f"] = CalNumbers(grid.hz());
  const lti::FrequencyResponse start = c.start_twin->plant.LoopResponse(grid);
  const lti::FrequencyResponse end = c.calibrated_twin->plant.LoopResponse(grid);

  {
    Figure f;
    f.key = "collocated";
    f.title = "Collocated FRFs: measured, before and after";
    f.caption =
        "|G_ii| of every cell: the measurement (grey), the twin as the project gave it (blue, "
        "dashed) and the calibrated twin (red). Cell 1 is shown; click a legend entry for the "
        "others.";
    for (int i = 0; i < n; ++i) CalAddEntry(f, c, start, end, i, i, i == 0);
    f.layout = CalFrfLayout("|G_ii| (dB, V/V)");
    out.figures.push_back(std::move(f));
  }
  {
    Figure f;
    f.key = "transfer";
    f.title = "Transfer FRFs: measured, before and after";
    f.caption = fmt::format(
        "|G_i1| for i = 2…{}: the sensors' response to actuator 1, whose small far entries carry "
        "the bandgap. G{}1 (the farthest) is shown; click a legend entry for the others.",
        n, n);
    for (int i = 1; i < n; ++i) CalAddEntry(f, c, start, end, i, 0, i == n - 1);
    f.layout = CalFrfLayout("|G_i1| (dB, V/V)");
    out.figures.push_back(std::move(f));
  }
  {
    Figure f;
    f.key = "modes";
    f.title = "Modal frequencies against the measured resonances";
    f.caption =
        "The error of each model mode paired with a measured resonance (by frequency and MAC), "
        "before (blue) and after (red) calibration, in % of the measured frequency.";
    auto trace = [&](const std::vector<sysid::ModePair>& pairs, const char* name,
                     const char* colour) {
      json x = json::array(), y = json::array(), text = json::array();
      for (const sysid::ModePair& m : pairs) {
        x.push_back(m.mode);
        y.push_back(CalRound(100 * (m.model_hz / m.measured_hz - 1), 1e-4));
        text.push_back(fmt::format("mode {}: model {:.6g} Hz, measured {:.6g} Hz, MAC {:.3f}",
                                   m.mode, m.model_hz, m.measured_hz, m.mac));
      }
      return json{{"type", "scatter"},
                  {"mode", "markers+lines"},
                  {"name", name},
                  {"x", x},
                  {"y", y},
                  {"text", text},
                  {"marker", {{"color", colour}, {"size", 8}}},
                  {"line", {{"color", colour}, {"width", 1}}},
                  {"hovertemplate", "%{text}<br>%{y:.3f} %<extra></extra>"}};
    };
    f.data.push_back(trace(r.pairs_start, "before", kCalStart));
    f.data.push_back(trace(r.pairs, "calibrated", kCalCalibrated));
    f.layout = {{"xaxis", {{"title", {{"text", "mode"}}}, {"dtick", 1}}},
                {"yaxis", {{"title", {{"text", "model − measured (% of measured)"}}}}},
                {"margin", {{"t", 30}}},
                {"height", 400}};
    out.figures.push_back(std::move(f));
  }
  {
    const MacMatrix mac = CalibrationMac(c);
    Figure f;
    f.key = "mac";
    f.title = "MAC of the calibrated modes against the measured resonances";
    f.caption =
        "The modal assurance criterion of each calibrated model mode's sensor-space shape (the "
        "charge each sensor sees per modal coordinate) against the shape read at each measured "
        "resonance (the dominant eigenvector of the symmetric part of Im H at the peak). A "
        "clean diagonal means every mode is where the measurement has it.";
    json x = json::array(), y = json::array();
    for (size_t b = 0; b < r.peaks.size(); ++b)
      x.push_back(fmt::format("{:.4g} Hz", r.peaks[b].f_hz));
    for (int m : mac.modes) y.push_back(fmt::format("mode {}", m));
    f.data.push_back({{"type", "heatmap"},
                      {"x", x},
                      {"y", y},
                      {"z", CalMatrix(mac.mac, 1e-4)},
                      {"zmin", 0},
                      {"zmax", 1},
                      {"colorscale", "Viridis"},
                      {"hovertemplate", "%{y} against %{x}: MAC %{z:.3f}<extra></extra>"}});
    f.layout = {{"xaxis", {{"title", {{"text", "measured resonance"}}}}},
                {"yaxis", {{"autorange", "reversed"}}},
                {"margin", {{"t", 30}}},
                {"height", 460}};
    out.figures.push_back(std::move(f));
  }
  {
    Figure f;
    f.key = "residual";
    f.title = "RMS log error of every entry, before and after";
    f.caption =
        "The RMS over the grid of |ln(G_ij/H_ij)| (magnitude and phase together; 0.01 is about "
        "1 % or 0.6°), sensor i (rows) against actuator j (columns), before (left) and after "
        "(right) calibration, on one logarithmic colour scale (log10 of the error).";
    json labels = json::array();
    for (int i = 0; i < n; ++i) labels.push_back(fmt::format("{}", i + 1));
    // log10 of the error, so that the calibrated map (errors of a few 1e-3) is not one flat
    // colour beside the start's (errors of some 1e-1).
    const Eigen::MatrixXd start_log = r.rms_log_error_start.array().max(1e-12).log10().matrix();
    const Eigen::MatrixXd end_log = r.rms_log_error.array().max(1e-12).log10().matrix();
    const double top = std::max(start_log.maxCoeff(), end_log.maxCoeff());
    const double bottom = std::min(start_log.minCoeff(), end_log.minCoeff());
    auto heat = [&](const Eigen::MatrixXd& m, const Eigen::MatrixXd& value, const char* name,
                    const char* axis, bool scale) {
      json t = {
          {"type", "heatmap"},
          {"name", name},
          {"x", labels},
          {"y", labels},
          {"z", CalMatrix(m, 1e-4)},
          {"customdata", CalMatrix(value, 1e-7)},
          {"zmin", bottom},
          {"zmax", top},
          {"colorbar", {{"title", {{"text", "log10 error"}}}}},
          {"colorscale", "Viridis"},
          {"showscale", scale},
          {"xaxis", std::string("x") + axis},
          {"yaxis", std::string("y") + axis},
          {"hovertemplate", std::string(name) + ": sensor %{y}, actuator %{x}: %{customdata:.4g}"
                                                "<extra></extra>"}};
      return t;
    };
    f.data.push_back(heat(start_log, r.rms_log_error_start, "before", "", false));
    f.data.push_back(heat(end_log, r.rms_log_error, "calibrated", "2", true));
    f.layout = {{"grid", {{"rows", 1}, {"columns", 2}, {"pattern", "independent"}}},
                {"xaxis", {{"title", {{"text", "actuator (before)"}}}}},
                {"xaxis2", {{"title", {{"text", "actuator (calibrated)"}}}}},
                {"yaxis", {{"title", {{"text", "sensor"}}}, {"autorange", "reversed"}}},
                {"yaxis2", {{"autorange", "reversed"}}},
                {"margin", {{"t", 30}}},
                {"height", 420}};
    out.figures.push_back(std::move(f));
  }
  {
    Figure f;
    f.key = "parameters";
    f.title = "The parameters: change from the start, with the standard uncertainty";
    f.caption =
        "Each calibrated value's change from the project's, with ±1 standard uncertainty as the "
        "bar: factors (moduli, thicknesses, couplings, damping) in % of their start value, "
        "positions in mm on the right-hand axis.";
    json x_rel = json::array(), y_rel = json::array(), e_rel = json::array();
    json x_pos = json::array(), y_pos = json::array(), e_pos = json::array();
    for (size_t k = 0; k < r.parameters.size(); ++k) {
      const sysid::CalibrationParameter& p = r.parameters[k];
      const double v = r.values[static_cast<Eigen::Index>(k)];
      const double u = r.standard_uncertainty[static_cast<Eigen::Index>(k)];
      if (p.log_scale) {
        x_rel.push_back(p.key);
        y_rel.push_back(100 * (v / p.start - 1));
        e_rel.push_back(std::isfinite(u) ? json(100 * u / p.start) : json(nullptr));
      } else {
        x_pos.push_back(p.key);
        y_pos.push_back((v - p.start) / 1e-3);
        e_pos.push_back(std::isfinite(u) ? json(u / 1e-3) : json(nullptr));
      }
    }
    auto bars = [](json x, json y, json e, const char* name, const char* axis, const char* unit) {
      return json{{"type", "scatter"},
                  {"mode", "markers"},
                  {"name", name},
                  {"x", std::move(x)},
                  {"y", std::move(y)},
                  {"yaxis", axis},
                  {"error_y", {{"type", "data"}, {"array", std::move(e)}, {"visible", true}}},
                  {"marker", {{"size", 8}}},
                  {"hovertemplate", std::string("%{x}: %{y:.4g} ") + unit + "<extra></extra>"}};
    };
    if (!x_rel.empty()) f.data.push_back(bars(x_rel, y_rel, e_rel, "factors (%)", "y", "%"));
    if (!x_pos.empty()) f.data.push_back(bars(x_pos, y_pos, e_pos, "positions (mm)", "y2", "mm"));
    f.layout = {
        {"yaxis", {{"title", {{"text", "change (% of start)"}}}, {"zeroline", true}}},
        {"yaxis2", {{"title", {{"text", "change (mm)"}}}, {"overlaying", "y"}, {"side", "right"}}},
        {"xaxis", {{"tickangle", -40}, {"automargin", true}}},
        {"legend", {{"orientation", "h"}}},
        {"margin", {{"t", 30}}},
        {"height", 480}};
    out.figures.push_back(std::move(f));
  }
  {
    Figure f;
    f.key = "correlation";
    f.title = "Correlation of the parameters";
    f.caption =
        "The correlation matrix of the parameters' estimates (from the covariance at the "
        "solution). Entries near ±1 mark parameters these data cannot separate; the warnings "
        "name the combination they determine.";
    json labels = json::array();
    for (const sysid::CalibrationParameter& p : r.parameters) labels.push_back(p.key);
    f.data.push_back({{"type", "heatmap"},
                      {"x", labels},
                      {"y", labels},
                      {"z", CalMatrix(r.correlation, 1e-4)},
                      {"zmin", -1},
                      {"zmax", 1},
                      {"colorscale", "RdBu"},
                      {"hovertemplate", "%{y} with %{x}: %{z:.4f}<extra></extra>"}});
    f.layout = {{"xaxis", {{"tickangle", -40}, {"automargin", true}}},
                {"yaxis", {{"autorange", "reversed"}, {"automargin", true}}},
                {"margin", {{"t", 30}}},
                {"height", 560}};
    out.figures.push_back(std::move(f));
  }
  return out;
}

std::vector<Table> BuildCalibrationTables(const study::Calibration& c) {
  const sysid::CalibrationResult& r = c.result;
  std::vector<Table> tables;
  Table p;
  p.key = "parameters";
  p.title = "Parameters";
  p.note =
      "Values in the keys' file units; the uncertainty is one standard uncertainty from the "
      "covariance at the solution, scaled by the misfit (docs/calibration.md).";
  p.columns = {"key", "start", "calibrated", "± std. uncertainty", "lower bound", "upper bound"};
  for (size_t k = 0; k < r.parameters.size(); ++k) {
    const sysid::CalibrationParameter& q = r.parameters[k];
    const double u = r.standard_uncertainty[static_cast<Eigen::Index>(k)];
    p.rows.push_back(
        {CalParameterLabel(q), fmt::format("{:.6g}", CalFileUnits(q, q.start)),
         fmt::format("{:.8g}", CalFileUnits(q, r.values[static_cast<Eigen::Index>(k)])),
         std::isfinite(u) ? fmt::format("{:.3g}", CalFileUnits(q, u)) : "–",
         fmt::format("{:.6g}", CalFileUnits(q, q.lower)),
         fmt::format("{:.6g}", CalFileUnits(q, q.upper))});
  }
  tables.push_back(std::move(p));

  Table m;
  m.key = "modes";
  m.title = "Modes paired with the measured resonances";
  m.columns = {"mode", "measured (Hz)", "before (Hz)", "calibrated (Hz)", "error (%)", "MAC"};
  for (const sysid::ModePair& q : r.pairs) {
    const double before = q.mode - 1 < c.start_twin->frequencies_hz.size()
                              ? c.start_twin->frequencies_hz(q.mode - 1)
                              : std::nan("");
    m.rows.push_back({fmt::format("{}", q.mode), fmt::format("{:.6g}", q.measured_hz),
                      fmt::format("{:.6g}", before), fmt::format("{:.6g}", q.model_hz),
                      fmt::format("{:+.3f}", 100 * (q.model_hz / q.measured_hz - 1)),
                      fmt::format("{:.3f}", q.mac)});
  }
  tables.push_back(std::move(m));

  Table w;
  w.key = "warnings";
  w.title = "Warnings";
  w.columns = {"warning"};
  for (const std::string& text : r.warnings) w.rows.push_back({text});
  if (w.rows.empty()) w.rows.push_back({"none"});
  tables.push_back(std::move(w));

  Table e;
  e.key = "residual";
  e.title = "RMS log error per entry: before → calibrated";
  e.columns = {"sensor \\ actuator"};
  const int n = static_cast<int>(r.rms_log_error.rows());
  for (int j = 0; j < n; ++j) e.columns.push_back(fmt::format("{}", j + 1));
  for (int i = 0; i < n; ++i) {
    std::vector<std::string> row = {fmt::format("{}", i + 1)};
    for (int j = 0; j < n; ++j)
      row.push_back(
          fmt::format("{:.3g} → {:.3g}", r.rms_log_error_start(i, j), r.rms_log_error(i, j)));
    e.rows.push_back(std::move(row));
  }
  tables.push_back(std::move(e));
  return tables;
}

WrittenReport WriteCalibrationReport(const study::Calibration& c,
                                     const study::CalibrateRequest& request, const std::string& dir,
                                     const std::string& plotly_js,
                                     const std::vector<std::string>& inputs) {
  return WriteReportFolder(dir, inputs, [&](ReportFolder& folder) {
    const Figures figures = BuildCalibrationFigures(c);
    const std::vector<Table> tables = BuildCalibrationTables(c);
    const sysid::CalibrationResult& r = c.result;
    Page page;
    page.title = fmt::format("metabeam calibration: {}", c.project.path);
    page.facts = {
        {"measured", fmt::format("{}: {}×{}, {} frequencies, {:.6g}–{:.6g} Hz", request.measured,
                                 c.measured.num_outputs(), c.measured.num_inputs(),
                                 c.measured.num_frequencies(), c.measured.grid().hz().minCoeff(),
                                 c.measured.grid().hz().maxCoeff())},
        {"calibrated project", request.out},
        {"fit",
         fmt::format("{} parameters, {} + {} iterations (modal, FRF), {} twin builds, "
                     "{:.2f} s; {}",
                     r.parameters.size(), r.iterations_modal, r.iterations, r.twin_evaluations,
                     r.seconds, r.converged ? "converged" : r.termination)},
        {"misfit", fmt::format("RMS log error {:.4g} over {} residuals (cost {:.6g} → {:.6g})",
                               r.sigma, r.residuals, r.cost_start, r.cost)},
    };
    for (const std::string& w : r.warnings) page.facts.emplace_back("warning", w);
    for (const std::string& note : c.notes) page.facts.emplace_back("note", note);
    page.footer = "Written by metabeam calibrate.";
    // The figure index, as in summary.json, so that a reader (and the browser check) knows
    // what the page must draw.
    nlohmann::json json = study::CalibrationJson(c, request);
    nlohmann::json index = nlohmann::json::array();
    for (const Figure& f : figures.figures) {
      index.push_back({{"key", f.key}, {"title", f.title}, {"traces", f.traces()}});
    }
    json["report"] = {{"figures", index}};
    folder.Put("calibration.json", json.dump(2) + "\n");
    folder.Put("report.html", RenderPage(page, figures, tables, plotly_js));
  });
}

}  // namespace metabeam::report
