// The figures of the paper's explanations (study/paper.h): the α/β/D mechanism with the
// coupling scaled, the per-cell gain study, the high-pass dip and the attenuation against the
// target frequency.

#include "report/internal/figures_paper.h"

#include <fmt/format.h>

#include <cmath>
#include <string>
#include <vector>

#include "metabeam/analysis/closed_loop.h"
#include "report/internal/figure_kit.h"

namespace metabeam::report::internal {
namespace {

using nlohmann::json;

// Axes for a rows × cols grid of subplots, numbered row by row from 1; each x axis is
// logarithmic unless `log_x` is false. Titles go above each subplot as annotations.
void SubplotGrid(Figure* f, int rows, int cols, const std::vector<std::string>& titles,
                 const std::string& x_title, const std::vector<std::string>& y_titles,
                 bool log_x = true) {
  const double gap_x = 0.07, gap_y = 0.12;
  const double w = (1.0 - gap_x * (cols - 1)) / cols, h = (1.0 - gap_y * (rows - 1)) / rows;
  json annotations = json::array();
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const int k = r * cols + c + 1;
      const double x0 = c * (w + gap_x), y1 = 1.0 - r * (h + gap_y);
      json x = log_x ? LogAxis(r == rows - 1 ? x_title : "") : LinearAxis(x_title);
      x["domain"] = json::array({x0, x0 + w});
      x["anchor"] = AxisName("y", k);
      json y = LinearAxis(c == 0 || y_titles.size() > 1
                              ? y_titles[static_cast<size_t>(y_titles.size() > 1 ? k - 1 : 0)]
                              : "");
      y["domain"] = json::array({y1 - h, y1});
      y["anchor"] = AxisName("x", k);
      f->layout[k == 1 ? "xaxis" : fmt::format("xaxis{}", k)] = x;
      f->layout[k == 1 ? "yaxis" : fmt::format("yaxis{}", k)] = y;
      if (static_cast<size_t>(k - 1) < titles.size()) {
        annotations.push_back({{"text", titles[static_cast<size_t>(k - 1)]},
                               {"xref", "paper"},
                               {"yref", "paper"},
                               {"x", x0 + w / 2},
                               {"y", y1 + 0.01},
                               {"xanchor", "center"},
                               {"yanchor", "bottom"},
                               {"showarrow", false}});
      }
    }
  }
  f->layout["annotations"] = annotations;
  f->layout["height"] = 300 * rows + 160;
}

// A trace on subplot k.
json On(json trace, int k) {
  trace["xaxis"] = AxisName("x", k);
  trace["yaxis"] = AxisName("y", k);
  return trace;
}

void RangeAll(Figure* f, int panels, const std::vector<double>& fc,
              const lti::FrequencyGrid& grid) {
  for (int k = 1; k <= panels; ++k)
    f->layout[k == 1 ? "xaxis" : fmt::format("xaxis{}", k)]["range"] =
        RangeAround(fc[static_cast<size_t>(k - 1)], grid);
}

const char* kDash[] = {"dot", "dashdot", "solid", "dash"};

}  // namespace

Figure MechanismFigure(const Study& s) {
  const study::MechanismStudy& m = *s.paper.mechanism;
  Figure f = NewFigure("mechanism", "The mechanism: α, Cβ and D, with the coupling scaled");
  const std::string ratio = fmt::format("x{}/x1", m.sensor);
  const Eigen::VectorXcd open = OpenRatio(s);
  const char* term_colour[] = {"#1f77b4", "#2ca02c", "#d62728"};
  std::string means;
  for (size_t c = 0; c < m.cases.size(); ++c) {
    const study::CouplingCase& k = m.cases[c];
    const std::string factor = fmt::format("coupling ×{:g}", k.factor);
    const char* dash = kDash[c % std::size(kDash)];
    const Eigen::VectorXcd* terms[] = {&k.alpha, &k.c_beta, &k.D};
    const char* names[] = {"|α|", "|Cβ|", "|D|"};
    for (int t = 0; t < 3; ++t) {
      json line = On(Line(fmt::format("{} {}", names[t], factor), DbArray(*terms[t]),
                          term_colour[t], "@f", dash, k.factor == 1.0 ? 2.0 : 1.2),
                     1);
      line["legendgroup"] = factor;
      f.data.push_back(line);
    }
    const Eigen::VectorXcd T = k.D.cwiseInverse();
    json t = On(Line(fmt::format("|{}| = 1/|D| {}", ratio, factor), DbArray(T), Colour(c + 3), "@f",
                     dash, k.factor == 1.0 ? 2.0 : 1.2),
                2);
    t["legendgroup"] = factor;
    f.data.push_back(t);
    const Eigen::VectorXd a = study::CouplingAttenuationDb(k, open);
    means +=
        fmt::format("{}×{:g}: {:+.2f} dB", means.empty() ? "" : ", ", k.factor,
                    analysis::MeanAttenuationDb(s.grid, a, s.project.analysis.band_lo * m.fc_hz,
                                                s.project.analysis.band_hi * m.fc_hz));
  }
  f.data.push_back(On(Line(ratio + " open loop", DbArray(open), "#444444", "@f", "solid", 1.0), 2));
  SubplotGrid(&f, 1, 2, {"the terms of D = α − Cβ", "x_n/x_1 = 1/D"}, "frequency (Hz)",
              {"dB", "dB"});
  RangeAll(&f, 2, {m.fc_hz, m.fc_hz}, s.grid);
  f.caption = fmt::format(
      "Paper §4: x_{0}/x_1 = 1/D_{0} with D_{0} = α_{0} − (Cβ)_{0}, for the project's "
      "controller at f_c = {1:g} Hz (left: the terms; right: the ratio, open loop grey). "
      "Line styles: the off-diagonal entries of G22 (the coupling among cells 2…{0}) scaled "
      "×0, ×0.5, ×1 (the plant, thick) and ×2; G11, g12 and g21 are kept, so the open loop is "
      "the same. Mean attenuation over the band {2:.0f}–{3:.0f} Hz: {4}. The scaled plants are "
      "a frequency-domain construction: their stability is not checked.",
      m.sensor, m.fc_hz, s.project.analysis.band_lo * m.fc_hz, s.project.analysis.band_hi * m.fc_hz,
      means);
  return f;
}

Figure GainStudyFigure(const Study& s) {
  Figure f = NewFigure("gain_study", "Which cells' gain matters (paper Fig. 8)");
  const std::vector<study::GainStudyTarget>& targets = s.paper.gain_study;
  const int rows = static_cast<int>(targets.size());
  const analysis::Metric metrics[] = {analysis::Metric::kRatio, analysis::Metric::kResponse,
                                      analysis::Metric::kTip, analysis::Metric::kRms};
  const char* what[] = {"x_n/x_e", "x_n per d_e", "w_tip/a_base", "RMS of the sensors"};
  std::vector<std::string> titles;
  std::vector<double> fcs;
  std::string table;
  for (int r = 0; r < rows; ++r) {
    const study::GainStudyTarget& t = targets[static_cast<size_t>(r)];
    for (int c = 0; c < 4; ++c) {
      titles.push_back(fmt::format("{} at f_c = {:g} Hz", what[c], t.fc_hz));
      fcs.push_back(t.fc_hz);
    }
    if (!t.found) continue;
    for (size_t k = 0; k < t.cases.size(); ++k) {
      const study::GainStudyCase& gc = t.cases[k];
      if (!gc.stable) continue;
      for (int c = 0; c < 4; ++c) {
        const Eigen::VectorXd& a = gc.attenuation_db[static_cast<size_t>(metrics[c])];
        if (a.size() == 0) continue;
        json line = On(Line(gc.label, Array(a, 1e-3), Colour(k), "@f"), r * 4 + c + 1);
        line["legendgroup"] = gc.label;
        line["showlegend"] = r == 0 && c == 0;
        f.data.push_back(line);
      }
      table += fmt::format(
          "{}{:g} Hz, {}: {:+.1f} / {:+.1f} / {} / {:+.1f} dB", table.empty() ? "" : "; ", t.fc_hz,
          gc.label, gc.mean_db[0], gc.mean_db[1],
          gc.attenuation_db[2].size() ? fmt::format("{:+.1f}", gc.mean_db[2]) : std::string("–"),
          gc.mean_db[3]);
    }
  }
  SubplotGrid(&f, rows, 4, titles, "frequency (Hz)", {"A (dB)"});
  RangeAll(&f, rows * 4, fcs, s.grid);
  f.caption = fmt::format(
      "The project's gain rule at each f_c, scaled to {:g} of the true limit of all cells, with "
      "the controllers on in cell {} only, in the other cells only, and in all cells. "
      "Attenuation A = 20 log10 |closed/open| of four quantities: the end-to-end ratio, the end "
      "sensor's response to the disturbance, the tip per base acceleration, and the RMS over "
      "the sensors. Cell {}'s controller cancels from the ratio, so only the other three can "
      "show whether its gain matters. Mean over each band (ratio / response / tip / RMS): {}.",
      s.design_goal.margin, s.project.analysis.excitation, s.project.analysis.excitation, table);
  return f;
}

Figure HighPassDipFigure(const Study& s) {
  Figure f =
      NewFigure("highpass_dip", "The collocated loop near 0 dB, with and without the high-pass");
  const std::vector<study::HighPassDip>& dips = s.paper.dips;
  const int cols = static_cast<int>(dips.size());
  std::vector<std::string> titles;
  std::vector<double> fcs;
  const int e = s.project.analysis.excitation;
  for (int c = 0; c < cols; ++c) {
    const study::HighPassDip& d = dips[static_cast<size_t>(c)];
    titles.push_back(fmt::format("f_c = {:g} Hz", d.fc_hz));
    fcs.push_back(d.fc_hz / 3.0);
    const Eigen::VectorXcd one = Eigen::VectorXcd::Ones(d.loop.size());
    const Eigen::VectorXcd dip = (one + d.loop).cwiseInverse(),
                           dip_ideal = (one + d.loop_ideal).cwiseInverse();
    struct Trace {
      std::string name;
      const Eigen::VectorXcd* z;
      const char* colour;
      const char* dash;
    };
    const Trace traces[] = {{"|L| with the high-pass", &d.loop, kOpen, "solid"},
                            {"|L| ideal sensor", &d.loop_ideal, kOpen, "dash"},
                            {"|1/(1+L)| with the high-pass", &dip, kClosed, "solid"},
                            {"|1/(1+L)| ideal sensor", &dip_ideal, kClosed, "dash"}};
    for (const Trace& t : traces) {
      json line = On(Line(t.name, DbArray(*t.z), t.colour, "@f", t.dash), c + 1);
      line["legendgroup"] = t.name;
      line["showlegend"] = c == 0;
      f.data.push_back(line);
    }
  }
  SubplotGrid(&f, 1, cols, titles, "frequency (Hz)", {"dB"});
  for (int c = 1; c <= cols; ++c) {
    const std::string key = c == 1 ? "xaxis" : fmt::format("xaxis{}", c);
    const Eigen::VectorXd hz = s.grid.hz();
    f.layout[key]["range"] = json::array(
        {std::log10(hz(0)), std::log10(std::min(hz(hz.size() - 1), 3.0 * dips[c - 1].fc_hz))});
  }
  f.caption = fmt::format(
      "Paper §4: the loop of cell {0} alone, L = G_{0}{0} C_{0} (the controller with its sign "
      "and the gain rule's gain at each f_c), with the charge amplifier's {1:.3g} Hz high-pass "
      "(solid) and with an ideal sensor (dashed: R_f × 1e6). Where |L| approaches 0 dB the "
      "collocated response 1/(1+L) dips; below the plateau the high-pass takes |L| towards 0 "
      "and the dip vanishes, while the ideal sensor keeps it.",
      e, dips.empty() ? 0.0 : dips[0].high_pass_hz);
  return f;
}

Figure TrendFigure(const Study& s) {
  Figure f = NewFigure("trend", "Attenuation against the target frequency");
  const std::vector<study::TrendCurve>& curves = s.paper.trend;
  for (size_t c = 0; c < curves.size(); ++c) {
    json x = json::array(), depth = json::array(), mean = json::array(), width = json::array();
    for (const study::TrendPoint& p : curves[c].points) {
      x.push_back(p.fc_hz);
      depth.push_back(p.stable ? json(Round(p.depth_db, 1e-3)) : json(nullptr));
      mean.push_back(p.stable ? json(Round(p.mean_db, 1e-3)) : json(nullptr));
      width.push_back(p.stable ? json(Round(p.width_hz, 1e-3)) : json(nullptr));
    }
    const json* ys[] = {&depth, &mean, &width};
    for (int k = 0; k < 3; ++k) {
      json line{
          {"type", "scatter"},
          {"mode", "lines+markers"},
          {"name", curves[c].label},
          {"x", x},
          {"y", *ys[k]},
          {"legendgroup", curves[c].label},
          {"showlegend", k == 0},
          {"line", {{"color", Colour(c)}}},
          {"hovertemplate", "f_c %{x:.4g} Hz<br>%{y:.2f}<extra>" + curves[c].label + "</extra>"}};
      f.data.push_back(On(line, k + 1));
    }
  }
  SubplotGrid(
      &f, 1, 3,
      {"depth", "mean over the band", fmt::format("{:g} dB band width", s.paper.threshold_db)},
      "target f_c (Hz)", {"dB", "dB", "Hz"});
  f.caption = fmt::format(
      "Paper §3: the designed band at {} targets from 1.3 × the first mode to 1 kHz: identical "
      "controllers at the project's ζ along its gain rule, at {:g} of the true gain limit, on "
      "the model, on the same beam with the sensor's high-pass corner raised ×{:g}, and with an "
      "ideal sensor. Depth over the window, mean attenuation over the band, and the width of "
      "the {:g} dB band (0: none reaches it).",
      curves.empty() ? 0 : curves[0].points.size(), s.design_goal.margin,
      study::kRaisedHighPassFactor, s.paper.threshold_db);
  return f;
}

Figure TradeOffFigure(const Study& s) {
  const study::TradeOff& t = *s.paper.trade_off;
  Figure f = NewFigure("trade_off", "Mean attenuation against spillover, over ζ and gain");
  const size_t G = t.fractions.size();
  for (size_t z = 0; z < t.zetas.size(); ++z) {
    json x = json::array(), y = json::array(), text = json::array();
    for (size_t g = 0; g < G; ++g) {
      const study::TradeOffPoint& p = t.points[z * G + g];
      x.push_back(p.stable ? json(Round(p.spillover_db, 1e-3)) : json(nullptr));
      y.push_back(p.stable ? json(Round(p.mean_db, 1e-3)) : json(nullptr));
      text.push_back(fmt::format("{:g} of the limit", p.fraction));
    }
    f.data.push_back({{"type", "scatter"},
                      {"mode", "lines+markers"},
                      {"name", fmt::format("ζ = {:g}", t.zetas[z])},
                      {"x", x},
                      {"y", y},
                      {"text", text},
                      {"line", {{"color", Colour(z)}}},
                      {"hovertemplate",
                       "spillover %{x:.2f} dB<br>mean %{y:.2f} dB<br>%{text}"
                       "<extra>ζ = " +
                           fmt::format("{:g}", t.zetas[z]) + "</extra>"}});
  }
  // The chosen design at the project's f_c, if it is one of the targets.
  std::string chosen;
  for (const TargetStudy& target : s.targets) {
    if (!target.stable || std::abs(target.fc_hz - t.fc_hz) > 1e-9 * t.fc_hz) continue;
    f.data.push_back({{"type", "scatter"},
                      {"mode", "markers"},
                      {"name", "the design"},
                      {"x", json::array({Round(target.design.spillover_db, 1e-3)})},
                      {"y", json::array({Round(target.design.mean_db, 1e-3)})},
                      {"marker", {{"symbol", "star"}, {"size", 14}, {"color", "#000000"}}}});
    chosen = fmt::format(
        " The star is the design at f_c = {:g} Hz: ζ = {:.3g} at {:.2f} of the limit, mean "
        "{:+.2f} dB, spillover {:+.2f} dB at {:.1f} Hz.",
        target.fc_hz, target.design.zeta, target.design.margin, target.design.mean_db,
        target.design.spillover_db, target.design.f_spillover_hz);
  }
  json shapes = json::array();
  if (std::isfinite(t.max_spillover_db)) {
    shapes.push_back({{"type", "line"},
                      {"xref", "x"},
                      {"yref", "paper"},
                      {"x0", t.max_spillover_db},
                      {"x1", t.max_spillover_db},
                      {"y0", 0},
                      {"y1", 1},
                      {"line", {{"color", "#444444"}, {"width", 1}, {"dash", "dash"}}}});
  }
  f.layout = {{"xaxis", LinearAxis("spillover: max A outside the band (dB)")},
              {"yaxis", LinearAxis("mean A over the band (dB)")},
              {"shapes", shapes},
              {"height", 520}};
  f.caption = fmt::format(
      "Identical controllers at f_c = {:g} Hz along the project's gain rule, at fractions "
      "0.1 … 0.8 of the true limit (one line per ζ, gain rising along it). Spillover: the "
      "largest A(ω) of the end-to-end ratio over {:.0f}–{:.0f} Hz outside the band; dashed: the "
      "design limit {}.{}",
      t.fc_hz, t.spillover_lo_hz, t.spillover_hi_hz,
      std::isfinite(t.max_spillover_db)
          ? fmt::format("{:+g} dB ([design] max_spillover_db)", t.max_spillover_db)
          : std::string("(none)"),
      chosen);
  return f;
}

Figure TwoBandsFigure(const Study& s) {
  const study::TwoBandStudy& t = *s.paper.two_bands;
  Figure f = NewFigure("two_bands", "Two bands at once, as their targets approach");
  const std::string ratio = RatioName(s);
  const int n = s.plant.num_cells();
  std::string edges;
  auto band_text = [](const analysis::Band& b) {
    return b.found ? fmt::format("{:.0f}–{:.0f} Hz", b.f_lo_hz, b.f_hi_hz) : std::string("none");
  };
  for (size_t k = 0; k < t.cases.size(); ++k) {
    const study::TwoBandCase& c = t.cases[k];
    if (!c.stable) continue;
    f.data.push_back(Line(fmt::format("f_low = {:.0f} Hz", c.f_low_hz),
                          Array(c.attenuation_db, 1e-3), Colour(k)));
    edges += fmt::format("{}{:.0f} Hz: {} and {}", edges.empty() ? "" : "; ", c.f_low_hz,
                         band_text(c.low), band_text(c.high));
  }
  const study::TwoBandCase* alone[] = {&t.low_alone, &t.high_alone};
  const std::string names[] = {fmt::format("cells {}–{} alone (f_low)", t.split + 1, n),
                               fmt::format("cells 1–{} alone (f_high)", t.split)};
  for (int k = 0; k < 2; ++k) {
    if (!alone[k]->stable) continue;
    f.data.push_back(Line(names[k], Array(alone[k]->attenuation_db, 1e-3), "#444444", "@f",
                          k == 0 ? "dash" : "dot"));
  }
  json x = LogAxis("frequency (Hz)");
  const Eigen::VectorXd hz = s.grid.hz();
  const double f_high = t.cases.empty() ? 1.0 : t.cases.front().f_high_hz;
  x["range"] = json::array({std::log10(std::max(hz(0), 0.15 * f_high)),
                            std::log10(std::min(hz(hz.size() - 1), 2.0 * f_high))});
  f.layout = {{"xaxis", x}, {"yaxis", LinearAxis("A of " + ratio + " (dB)")}, {"height", 520}};
  f.caption = fmt::format(
      "Cells 1–{0} tuned to f_high = {3:g} Hz, cells {1}–{2} to f_low (the gain rule at each "
      "cell's own f_c, at {4:g} of the true limit of the whole bank; no spillover limit), for "
      "f_low from {5:.0f} Hz up to {6:.0f} Hz. Grey: each group alone with the gains of the most "
      "separated pair. The {7:g} dB bands found at f_low and at f_high: {8}.",
      t.split, t.split + 1, n, f_high, s.design_goal.margin,
      t.cases.empty() ? 0.0 : t.cases.front().f_low_hz,
      t.cases.empty() ? 0.0 : t.cases.back().f_low_hz, s.paper.threshold_db, edges);
  return f;
}

Figure GradedFigure(const Study& s) {
  const analysis::GradedComparison& g = *s.graded;
  Figure f = NewFigure("graded", "A graded array against the best uniform design for a wide band");
  const std::string ratio = RatioName(s);
  const Eigen::VectorXd open_db = OpenRatioDb(s);
  f.data.push_back(Line(ratio + " open loop", Array(open_db, 1e-3), "#444444"));
  std::string facts;
  const analysis::BandDesign* designs[] = {&g.uniform, &g.graded};
  const char* names[] = {"uniform", "graded"};
  for (int k = 0; k < 2; ++k) {
    const analysis::BandDesign& d = *designs[k];
    if (!d.designed()) continue;
    f.data.push_back(Line(fmt::format("{} closed", names[k]),
                          Array(open_db + d.result.attenuation_db, 1e-3), Colour(k + 1)));
    facts += fmt::format(
        "{}{}: f_c {}, ζ = {:.3g} at {:.2f} of the limit, mean {:+.2f} dB, spillover {:+.2f} dB",
        facts.empty() ? "" : "; ", names[k],
        d.f_first_hz == d.f_last_hz ? fmt::format("{:.4g} Hz in every cell", d.f_first_hz)
                                    : fmt::format("{:.4g} Hz (cell 1) to {:.4g} Hz (cell {})",
                                                  d.f_first_hz, d.f_last_hz, d.laws.size()),
        d.zeta, d.margin, d.mean_db, d.spillover_db);
  }
  json shapes = json::array({{{"type", "rect"},
                              {"xref", "x"},
                              {"yref", "paper"},
                              {"x0", g.band_lo_hz},
                              {"x1", g.band_hi_hz},
                              {"y0", 0},
                              {"y1", 1},
                              {"fillcolor", "#999999"},
                              {"opacity", 0.12},
                              {"line", {{"width", 0}}},
                              {"layer", "below"}}});
  json x = LogAxis("frequency (Hz)");
  x["range"] = RangeAround(std::sqrt(g.band_lo_hz * g.band_hi_hz), s.grid);
  f.layout = {{"xaxis", x},
              {"yaxis", LinearAxis("|" + ratio + "| (dB)")},
              {"shapes", shapes},
              {"height", 520}};
  f.caption = fmt::format(
      "The seed paper's outlook (grading): for the wide band {:.0f}–{:.0f} Hz (shaded), the best "
      "uniform design of a search over f_c and ζ, and a graded array whose f_c,i are log-spaced "
      "from cell 1 to cell n, searched from the uniform design (improvements only, so never "
      "worse on the band); both at the design margin with the spillover limit. {}.",
      g.band_lo_hz, g.band_hi_hz, facts);
  return f;
}

}  // namespace metabeam::report::internal
