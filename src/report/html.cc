#include <fmt/format.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "metabeam/io/input.h"
#include "metabeam/report/report.h"

#ifndef METABEAM_PLOTLY_JS_DEFAULT
#define METABEAM_PLOTLY_JS_DEFAULT ""
#endif

namespace metabeam::report {
namespace {

using nlohmann::json;

std::string Escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// JSON inside <script>: "</" would end the element.
std::string ScriptJson(const json& j) {
  std::string text = j.dump(-1, ' ', false, json::error_handler_t::replace);
  std::string out;
  out.reserve(text.size());
  for (size_t k = 0; k < text.size(); ++k) {
    if (text[k] == '<' && k + 1 < text.size() && text[k + 1] == '/') {
      out += "<\\/";
      ++k;
    } else {
      out += text[k];
    }
  }
  return out;
}

std::string Num(double v, int digits = 4) {
  if (!std::isfinite(v)) return "–";
  return fmt::format("{:.{}g}", v, digits);
}

// The keys a project file sets, with their values and trailing comments: the file's own
// statement of its assumptions and their sources. Multi-line values keep their first line.
// A band's cells of a metrics table: edges (with validity when `validity`), mean, relative
// width and spillover, or "none".
void AppendBand(const analysis::Band& b, bool validity, std::vector<std::string>* row) {
  if (!b.found) {
    row->insert(row->end(), {"none", "–", "–", "–"});
    return;
  }
  row->push_back(fmt::format("{:.1f}–{:.1f}{}", b.f_lo_hz, b.f_hi_hz,
                             validity && !b.valid() ? " (not valid)" : ""));
  row->push_back(Num(b.mean_db, 4));
  row->push_back(Num(b.rel_width, 3));
  row->push_back(fmt::format("{:+.2f} at {:.1f} Hz", b.spillover_db, b.f_spillover_hz));
}

// The first rows of an experiment's table: an estimate against the digital and the continuous
// predictions, and the coherent bins.
std::vector<std::vector<std::string>> ComparisonRows(const sysid::FrfComparison& c,
                                                     const sysid::FrfComparison& continuous,
                                                     const Study& s) {
  return {{"estimate vs digital prediction, RMS (dB)", Num(c.rms_db_error, 3)},
          {"estimate vs digital prediction, max (dB)", Num(c.max_db_error, 3)},
          {"estimate vs continuous prediction, RMS (dB)", Num(continuous.rms_db_error, 3)},
          {fmt::format("bins with γ² > {:g}", s.project.experiment.coherence_threshold),
           fmt::format("{} of {} ({:.0f} %)", c.coherent_bins, c.band_bins,
                       100.0 * c.coherent_fraction())}};
}

std::vector<std::vector<std::string>> ProjectAssumptions(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(text);
  std::string line, table, table_note;
  auto trim = [](std::string s) {
    const auto b = s.find_first_not_of(" \t\r");
    if (b == std::string::npos) return std::string();
    const auto e = s.find_last_not_of(" \t\r");
    return s.substr(b, e - b + 1);
  };
  // The comment of a line: after a '#' outside a string.
  auto split = [](const std::string& s) {
    bool quoted = false;
    for (size_t k = 0; k < s.size(); ++k) {
      if (s[k] == '"') quoted = !quoted;
      if (s[k] == '#' && !quoted) return std::make_pair(s.substr(0, k), s.substr(k + 1));
    }
    return std::make_pair(s, std::string());
  };
  int depth = 0;  // inside a multi-line array
  while (std::getline(in, line)) {
    auto [code, comment] = split(line);
    code = trim(code);
    comment = trim(comment);
    if (depth > 0) {
      for (char c : code) depth += c == '[' ? 1 : c == ']' ? -1 : 0;
      continue;
    }
    if (code.empty()) continue;
    if (code.front() == '[') {
      table = trim(code.substr(1, code.find(']') - 1));
      table_note = comment;
      continue;
    }
    const auto eq = code.find('=');
    if (eq == std::string::npos) continue;
    const std::string key = trim(code.substr(0, eq));
    std::string value = trim(code.substr(eq + 1));
    for (char c : value) depth += c == '[' ? 1 : c == ']' ? -1 : 0;
    if (depth > 0) value += " …";
    rows.push_back(
        {table.empty() ? key : table + "." + key, value, comment.empty() ? table_note : comment});
  }
  return rows;
}

}  // namespace

std::vector<Table> BuildTables(const Study& s, const std::string& project_text) {
  std::vector<Table> tables;
  const int n = s.plant.num_cells();

  Table modes;
  modes.key = "modes";
  modes.title = s.twin ? "Modes of the beam model" : "Poles of the plant as modes";
  modes.columns = {"mode", "f (Hz)", "ζ"};
  for (Eigen::Index r = 0; r < s.mode_hz.size(); ++r)
    modes.rows.push_back({std::to_string(r + 1), Num(s.mode_hz(r), 6), Num(s.mode_zeta(r), 4)});
  if (!s.twin) modes.note = "Real poles have ζ = 1; a plant file has no mode shapes.";
  if (!s.plant.has_state_space())
    modes.note = "A measured plant without a model has no poles: see the notes above.";
  tables.push_back(modes);

  Table limits;
  limits.key = "limits";
  limits.title = "Gain limits of the project's controller";
  const control::GainLimit& L = s.baseline.limit;
  limits.note = fmt::format(
      "{}. The true limit is the largest κ·g_i with a stable closed loop ({}); the quasi-static "
      "limit 1/|G_ii^qs| ignores the dynamics.{}",
      s.baseline.stability.message,
      L.method == "nyquist"
          ? "the generalized Nyquist criterion on the measured response: characteristic loci"
          : "closed-loop eigenvalues",
      L.status == control::GainLimitStatus::kFound
          ? fmt::format(" At the limit the loop goes unstable at {:.5g} Hz.", L.crossing_hz)
      : L.reason.empty() ? std::string()
                         : " " + L.reason + ".");
  limits.columns = {"cell",      "G_ii^qs (V/V)",    "1/|G_ii^qs|",
                    "g_i (V/V)", "true limit (V/V)", "true / quasi-static"};
  for (int i = 0; i < n; ++i) {
    const double qs = L.qs_gain.size() > i ? L.qs_gain(i) : std::nan("");
    const double ql = L.qs_limit.size() > i ? L.qs_limit(i) : std::nan("");
    const double g = s.bank[i].gain;
    const bool found = L.status == control::GainLimitStatus::kFound;
    const double truth = found ? g * L.scale_limit : std::nan("");
    limits.rows.push_back({std::to_string(i + 1), Num(qs, 5), Num(ql, 5), Num(g, 5),
                           found ? Num(truth, 5) : control::ToString(L.status),
                           found ? Num(truth / ql, 3) : "–"});
  }
  tables.push_back(limits);

  Table bandgaps;
  bandgaps.key = "bandgaps";
  bandgaps.title = "Bandgap metrics at each target";
  bandgaps.note = fmt::format(
      "x{}/x{}: depth in the window {:g}–{:g} × f_c; bands where A ≤ −X dB around the depth, "
      "with their mean, relative width, and the largest amplification outside (spillover). "
      "\"not valid\": a lightly damped closed-loop pole (ζ < {:g}) lies in the band.",
      n, s.project.analysis.excitation, s.project.analysis.window_lo, s.project.analysis.window_hi,
      s.project.analysis.light_damping);
  bandgaps.columns = {"f_c (Hz)",   "ζ",           "g (V/V)",       "margin",
                      "depth (dB)", "at (Hz)",     "band",          "edges (Hz)",
                      "mean (dB)",  "width / f_c", "spillover (dB)"};
  for (const TargetStudy& t : s.targets) {
    if (!t.stable) {
      bandgaps.rows.push_back(
          {Num(t.fc_hz), "–", "–", "–", "–", "–", "–", t.message, "–", "–", "–"});
      continue;
    }
    const analysis::BandgapMetrics& m = t.design.result.strain;
    for (const analysis::Band& b : m.bands) {
      std::vector<std::string> row = {Num(t.fc_hz),
                                      Num(t.design.zeta, 3) + (t.zeta_at_bound ? " (bound)" : ""),
                                      Num(t.design.gains(0), 5),
                                      Num(t.design.margin, 3),
                                      Num(m.depth_db, 4),
                                      Num(m.f_depth_hz, 5),
                                      fmt::format("{:g} dB", b.threshold_db)};
      AppendBand(b, true, &row);
      bandgaps.rows.push_back(row);
    }
  }
  tables.push_back(bandgaps);

  if (s.tip) {
    Table tip;
    tip.key = "tip";
    tip.title = "Tip/base attenuation at each target";
    tip.note =
        "a_tip/a_b (absolute tip acceleration per base acceleration) with each target's design "
        "against the open loop: the same metrics as above on this curve.";
    tip.columns = {"f_c (Hz)",   "depth (dB)", "at (Hz)",     "band",
                   "edges (Hz)", "mean (dB)",  "width / f_c", "spillover (dB)"};
    for (size_t k = 0; k < s.targets.size(); ++k) {
      const TargetStudy& t = s.targets[k];
      if (!t.stable) {
        tip.rows.push_back({Num(t.fc_hz), "–", "–", "–", t.message, "–", "–", "–"});
        continue;
      }
      const analysis::BandgapMetrics& m = s.tip->metrics[k];
      for (const analysis::Band& b : m.bands) {
        std::vector<std::string> row = {Num(t.fc_hz), Num(m.depth_db, 4), Num(m.f_depth_hz, 5),
                                        fmt::format("{:g} dB", b.threshold_db)};
        AppendBand(b, false, &row);
        tip.rows.push_back(row);
      }
    }
    tables.push_back(tip);
  }

  if (s.experiment && s.experiment->stable()) {
    const sysid::ExperimentResult& e = *s.experiment;
    Table x;
    x.key = "experiment";
    x.title = "The experiment against its prediction";
    x.columns = {"quantity", "value"};
    x.rows = ComparisonRows(e.end_to_end, e.against_continuous, s);
    x.rows.insert(
        x.rows.end(),
        {
            {"Welch segments", std::to_string(e.estimate.segments)},
            {"digital vs continuous x_n/x_e, largest (dB)",
             Num(e.cost.digital_vs_continuous_db, 3)},
            {"  of it: plant sampling (dB)", Num(e.cost.plant_sampling_db, 3)},
            {"  of it: delay (dB)", Num(e.cost.delay_effect_db, 3)},
            {"  of it: discretization and quantization (dB)", Num(e.cost.digital_vs_delayed_db, 3)},
            {"depth, digital (dB at Hz)",
             fmt::format("{:.2f} at {:.1f}", e.cost.digital_bandgap.depth_db,
                         e.cost.digital_bandgap.f_depth_hz)},
            {"depth, continuous (dB at Hz)",
             fmt::format("{:.2f} at {:.1f}", e.cost.continuous_bandgap.depth_db,
                         e.cost.continuous_bandgap.f_depth_hz)},
            {"gain limit, digital (× design gains)", Num(e.cost.digital_gain_scale_limit, 4)},
            {"gain limit, continuous (× design gains)", Num(e.cost.continuous_gain_scale_limit, 4)},
            {"saturated samples (ADC, controller, DAC, amplifier)",
             fmt::format("{} ({}, {}, {}, {})", e.record.saturation.total(),
                         e.record.saturation.adc, e.record.saturation.controller,
                         e.record.saturation.dac, e.record.saturation.amplifier)},
            {"loop simulation (× real time)", Num(e.record.real_time_factor, 3)},
        });
    if (e.estimate.segments < 2)
      x.note = "One Welch segment: the coherence is 1 by construction and does not qualify bins.";
    tables.push_back(x);
  } else {
    Table x;
    x.key = "experiment";
    x.title = "The experiment";
    x.columns = {"status"};
    x.rows = {{s.experiment_message.empty() ? "not run" : s.experiment_message}};
    tables.push_back(x);
  }

  // The tip/base estimate of a base-excited experiment: the project's own, or the run's shaker.
  const sysid::ExperimentResult* base = study::BaseExcitedExperiment(s);
  if (base) {
    const sysid::TipResult& t = *base->tip;
    Table x;
    x.key = "base_experiment";
    x.title = "Base excitation: the tip/base estimate against its prediction";
    x.columns = {"quantity", "value"};
    x.rows = ComparisonRows(t.end_to_end, t.against_continuous, s);
    x.rows.insert(
        x.rows.end(),
        {
            {"digital vs continuous a_tip/a_b, largest (dB)", Num(t.digital_vs_continuous_db, 3)},
            {"depth, digital (dB at Hz)",
             fmt::format("{:.2f} at {:.1f}", t.digital_bandgap.depth_db,
                         t.digital_bandgap.f_depth_hz)},
            {"depth, continuous (dB at Hz)",
             fmt::format("{:.2f} at {:.1f}", t.continuous_bandgap.depth_db,
                         t.continuous_bandgap.f_depth_hz)},
            {"accelerometers (kS/s)", Num(t.readings.fs_hz / 1e3, 4)},
            {"saturated samples (loop, accelerometers)",
             fmt::format("{}, {}",
                         base->record.saturation.total() - base->record.saturation.accelerometer,
                         base->record.saturation.accelerometer)},
        });
    tables.push_back(x);
  } else if (!s.base_experiment_message.empty()) {
    Table x;
    x.key = "base_experiment";
    x.title = "Base excitation";
    x.columns = {"status"};
    x.rows = {{s.base_experiment_message}};
    tables.push_back(x);
  }

  Table assumptions;
  assumptions.key = "assumptions";
  assumptions.title = "Assumptions and their sources (the project file)";
  assumptions.note =
      "Every key the project file sets, with the source its comment names (\"A\": an "
      "assumption). Keys it leaves out take the defaults documented in docs/project-file.md.";
  assumptions.columns = {"key", "value", "source"};
  assumptions.rows = ProjectAssumptions(project_text);
  tables.push_back(assumptions);
  return tables;
}

std::string RenderPage(const Page& page, const Figures& figures, const std::vector<Table>& tables,
                       const std::string& plotly_js) {
  std::string h;
  h.reserve(plotly_js.size() + (1u << 22));
  const std::string& title = page.title;
  h += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
  h += "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n";
  h += "<title>" + Escape(title) + "</title>\n";
  h += R"(<style>
body { font-family: system-ui, sans-serif; margin: 0 auto; max-width: 1400px; padding: 0 1.5em;
       color: #222; }
h1 { font-size: 1.5em; margin-top: 1em; }
h2 { font-size: 1.2em; margin-top: 2em; border-bottom: 1px solid #ddd; }
.facts { display: grid; grid-template-columns: max-content 1fr; gap: 0.2em 1em; }
.facts dt { font-weight: 600; }
.facts dd { margin: 0; }
figure.mb-figure { margin: 1.5em 0; }
figcaption { font-size: 0.92em; color: #444; max-width: 70em; }
table { border-collapse: collapse; font-size: 0.88em; margin: 0.5em 0; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: left; vertical-align: top; }
th { background: #f4f4f4; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
p.note { font-size: 0.9em; color: #444; max-width: 70em; }
nav a { margin-right: 1em; }
footer { margin: 3em 0 2em; font-size: 0.85em; color: #666; }
</style>
)";
  h += "<script>\n" + plotly_js + "\n</script>\n</head>\n<body>\n";
  h += "<h1>" + Escape(title) + "</h1>\n<dl class=\"facts\">\n";
  for (const auto& [k, v] : page.facts)
    h += "<dt>" + Escape(k) + "</dt><dd>" + Escape(v) + "</dd>\n";
  h += "</dl>\n<nav>";
  for (const Figure& f : figures.figures)
    h += "<a href=\"#fig-" + f.key + "\">" + Escape(f.title) + "</a> ";
  h += "<a href=\"#tables\">Tables</a></nav>\n";
  int number = 0;
  for (const Figure& f : figures.figures) {
    ++number;
    h += fmt::format(
        "<figure class=\"mb-figure\" id=\"fig-{0}\"><h2>Figure {1}. {2}</h2>"
        "<div class=\"mb-plot\" id=\"plot-{0}\"></div><figcaption>{3}</figcaption></figure>\n",
        f.key, number, Escape(f.title), Escape(f.caption));
  }
  h += "<section id=\"tables\">\n";
  for (const Table& t : tables) {
    h += "<h2 id=\"table-" + t.key + "\">" + Escape(t.title) + "</h2>\n";
    if (!t.note.empty()) h += "<p class=\"note\">" + Escape(t.note) + "</p>\n";
    h += "<table><thead><tr>";
    for (const auto& c : t.columns) h += "<th>" + Escape(c) + "</th>";
    h += "</tr></thead><tbody>\n";
    for (const auto& row : t.rows) {
      h += "<tr>";
      for (const auto& cell : row) {
        // Right-aligned when the whole cell is one number.
        char* end = nullptr;
        const bool numeric = !cell.empty() && (std::strtod(cell.c_str(), &end), *end == '\0');
        h += numeric ? "<td class=\"num\">" : "<td>";
        h += Escape(cell) + "</td>";
      }
      h += "</tr>\n";
    }
    h += "</tbody></table>\n";
  }
  h += "</section>\n<footer>" + Escape(page.footer) +
       " Plotly.js is inlined: the page needs no network.</footer>\n";

  json specs = json::array();
  for (const Figure& f : figures.figures)
    specs.push_back({{"key", f.key}, {"data", f.data}, {"layout", f.layout}});
  h += "<script type=\"application/json\" id=\"mb-arrays\">" + ScriptJson(figures.arrays) +
       "</script>\n";
  h += "<script type=\"application/json\" id=\"mb-figures\">" + ScriptJson(specs) + "</script>\n";
  h += R"(<script>
(function () {
  const arrays = JSON.parse(document.getElementById('mb-arrays').textContent);
  const figures = JSON.parse(document.getElementById('mb-figures').textContent);
  const resolve = (v) => (typeof v === 'string' && v.startsWith('@')) ? arrays[v.slice(1)] : v;
  const svgButton = {
    name: 'Download plot as SVG',
    icon: Plotly.Icons.disk,
    click: (gd) => Plotly.downloadImage(gd, {format: 'svg', filename: gd.id})
  };
  const drawn = figures.map((f) => {
    for (const t of f.data) { t.x = resolve(t.x); t.y = resolve(t.y); }
    return Plotly.newPlot('plot-' + f.key, f.data, f.layout, {
      responsive: true, displaylogo: false, modeBarButtonsToAdd: [svgButton],
      toImageButtonOptions: {format: 'png', filename: f.key, scale: 2}
    });
  });
  Promise.all(drawn).then(() => { document.body.dataset.rendered = 'true'; });
})();
</script>
</body>
</html>
)";
  return h;
}

std::string RenderHtml(const Study& s, const Figures& figures, const std::vector<Table>& tables,
                       const std::string& plotly_js) {
  Page page;
  page.title = fmt::format("metabeam report: {}", s.project.path);
  auto fact = [&](const std::string& k, const std::string& v) { page.facts.emplace_back(k, v); };
  fact("plant", s.plant_description);
  if (s.project.calibration) {
    const io::CalibrationSource& c = *s.project.calibration;
    std::string free;
    for (const std::string& k : c.free) free += (free.empty() ? "" : ", ") + k;
    fact("calibration",
         fmt::format("the beam model was calibrated against {}{}{} (free: {}{})", c.measured,
                     c.date.empty() ? "" : " on ", c.date, free,
                     c.sigma > 0.0 ? fmt::format("; RMS log misfit {:.3g}", c.sigma) : ""));
  }
  fact("controller", fmt::format("resonant low-pass, f_c = {:g} Hz, ζ = {:g}, g_1 = {:.5g} V/V",
                                 s.project.controller.bank.ReferenceFcHz(),
                                 s.project.controller.bank.ReferenceZeta(), s.bank[0].gain));
  fact("verdict", s.baseline.stability.message);
  for (const std::string& note : s.notes) fact("note", note);
  if (s.measured_closed_loop) {
    const study::ClosedLoopComparison& c = *s.measured_closed_loop;
    const int n = s.plant.num_cells();
    fact("measured closed loop",
         fmt::format("x{}/x{} predicted within {:.3f} dB RMS ({:.3f} dB at worst) of {} over "
                     "{:.4g}–{:.4g} Hz",
                     n, s.project.analysis.excitation, c.rms_db_error(n), c.max_db_error(n), c.file,
                     c.band_hz.first, c.band_hz.second));
  }
  if (s.baseline.limit.status == control::GainLimitStatus::kFound)
    fact("gain limit", fmt::format("{:.4g}× the project's gains", s.baseline.limit.scale_limit));
  if (s.baseline.has_response) {
    fact("bandgap", fmt::format("x{}/x{} depth {:.2f} dB at {:.1f} Hz; mean {:.2f} dB over "
                                "{:.0f}–{:.0f} Hz",
                                s.plant.num_cells(), s.project.analysis.excitation,
                                s.baseline.summary.depth_db, s.baseline.summary.f_depth_hz,
                                s.baseline.summary.mean_db, s.baseline.summary.band_lo_hz,
                                s.baseline.summary.band_hi_hz));
  }
  page.footer = "Written by metabeam run. Time per stage:";
  for (const StageTime& t : s.timings)
    page.footer += fmt::format(" {} {:.2f} s;", t.stage, t.seconds);
  return RenderPage(page, figures, tables, plotly_js);
}

std::string LoadPlotlyJs() {
  std::vector<std::string> tried;
  const char* candidates[] = {std::getenv("METABEAM_PLOTLY_JS"), METABEAM_PLOTLY_JS_DEFAULT};
  for (const char* candidate : candidates) {
    if (candidate == nullptr || *candidate == '\0') continue;
    tried.emplace_back(candidate);
    std::error_code missing;
    if (!std::filesystem::exists(candidate, missing)) continue;
    // Plotly.js 4 is about 4.6 MB minified; the cap only keeps a wrong path (a device) out.
    const std::string text = io::ReadFile(candidate, io::kMaxProjectFileBytes);
    if (text.find("plotly") == std::string::npos) {
      throw std::runtime_error(fmt::format("{} does not look like Plotly.js.", candidate));
    }
    return text;
  }
  std::string where;
  for (const auto& t : tried) where += (where.empty() ? "" : ", ") + t;
  throw std::runtime_error(fmt::format(
      "the report needs Plotly.js and found none ({}); run scripts/install-deps.sh (npm "
      "installs plotly.js-dist-min into node_modules/), or point METABEAM_PLOTLY_JS at "
      "plotly.min.js.",
      where.empty() ? "METABEAM_PLOTLY_JS is not set" : "tried " + where));
}

}  // namespace metabeam::report
