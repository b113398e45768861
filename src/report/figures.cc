#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <string>
#include <vector>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/report/report.h"
#include "report/internal/figure_kit.h"
#include "report/internal/figures_paper.h"

namespace metabeam::report {
namespace {

using nlohmann::json;
using namespace internal;  // NOLINT(google-build-using-namespace): the figures' own kit

Figure PlantGrid(const Study& s) {
  const int n = s.plant.num_cells();
  const bool closed = s.loop_closed.num_frequencies() > 0;
  Figure f = NewFigure("plant", "The plant G, open and closed loop");
  f.caption = fmt::format(
      "Magnitude of every entry G_ij(jω) of the {0}×{0} loop (sensor i, row; actuator j, "
      "column) in dB, open loop (blue){1}. The collocated diagonal, which sets the sign rule "
      "and the gain limits, is shaded.",
      n,
      closed ? fmt::format(" and closed by the project's controllers (red; resonant low-pass at "
                           "f_c = {:g} Hz, ζ = {:g})",
                           s.project.controller.bank.ReferenceFcHz(),
                           s.project.controller.bank.ReferenceZeta())
             : std::string("; the project's controllers give an unstable loop, so no closed loop "
                           "is shown"));
  json layout = {{"grid", {{"rows", n}, {"columns", n}, {"pattern", "independent"}}},
                 {"height", std::max(500, 130 * n)},
                 {"showlegend", true},
                 {"legend", {{"orientation", "h"}, {"y", 1.04}}},
                 {"margin", {{"l", 60}, {"r", 20}, {"t", 40}, {"b", 50}}},
                 {"shapes", json::array()}};
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const int k = i * n + j + 1;
      const std::string xa = AxisName("x", k), ya = AxisName("y", k);
      Eigen::VectorXcd open(s.grid.size()), cl(s.grid.size());
      for (int q = 0; q < s.grid.size(); ++q) {
        open(q) = s.loop_open(q, i, j);
        if (closed) cl(q) = s.loop_closed(q, i, j);
      }
      json t = Line("open loop", DbArray(open), kOpen, "@f", "solid", 1.0);
      t["xaxis"] = xa;
      t["yaxis"] = ya;
      t["legendgroup"] = "open";
      t["showlegend"] = k == 1;
      t["hovertemplate"] =
          fmt::format("G{}{} open<br>%{{x:.4g}} Hz<br>%{{y:.2f}} dB<extra></extra>", i + 1, j + 1);
      f.data.push_back(t);
      if (closed) {
        json c = Line("closed loop", DbArray(cl), kClosed, "@f", "solid", 1.0);
        c["xaxis"] = xa;
        c["yaxis"] = ya;
        c["legendgroup"] = "closed";
        c["showlegend"] = k == 1;
        c["hovertemplate"] = fmt::format(
            "G{}{} closed<br>%{{x:.4g}} Hz<br>%{{y:.2f}} dB<extra></extra>", i + 1, j + 1);
        f.data.push_back(c);
      }
      // Decade ticks only: the small subplots have no room for 2 and 5.
      json xaxis = {{"type", "log"},
                    {"dtick", 1},
                    {"showticklabels", i == n - 1},
                    {"exponentformat", "power"}};
      if (i == n - 1) xaxis["title"] = {{"text", fmt::format("Va{} (Hz)", j + 1)}};
      json yaxis = {{"showticklabels", j == 0}};
      if (j == 0) yaxis["title"] = {{"text", fmt::format("Vs{} (dB)", i + 1)}};
      layout[AxisName("xaxis", k)] = xaxis;
      layout[AxisName("yaxis", k)] = yaxis;
      if (i == j) {
        layout["shapes"].push_back({{"type", "rect"},
                                    {"xref", xa + " domain"},
                                    {"yref", ya + " domain"},
                                    {"x0", 0},
                                    {"x1", 1},
                                    {"y0", 0},
                                    {"y1", 1},
                                    {"fillcolor", "rgba(255, 200, 0, 0.15)"},
                                    {"line", {{"width", 0}}},
                                    {"layer", "below"}});
      }
    }
  }
  f.layout = layout;
  return f;
}

// Two panels over one log frequency axis: the top one titled `top`, the bottom one `bottom`
// (an axis), each on its share of the height.
json StackedLayout(const std::string& top, std::pair<double, double> top_domain, json bottom,
                   std::pair<double, double> bottom_domain, int height) {
  json x = LogAxis("frequency (Hz)");
  x["anchor"] = "y2";
  json y = LinearAxis(top);
  y["domain"] = json::array({top_domain.first, top_domain.second});
  bottom["domain"] = json::array({bottom_domain.first, bottom_domain.second});
  return {{"xaxis", x}, {"yaxis", y}, {"yaxis2", bottom}, {"height", height}};
}

Figure Collocated(const Study& s) {
  Figure f = NewFigure("collocated", "Collocated Bode plots");
  const bool closed = s.loop_closed.num_frequencies() > 0;
  const int n = s.plant.num_cells();
  f.caption = fmt::format(
      "Magnitude (top) and phase (bottom) of each cell's collocated G_ii, without the "
      "controller (dashed){}. Click a legend entry to hide a cell.",
      closed ? " and with all controllers closed (solid)" : "");
  for (int i = 0; i < n; ++i) {
    Eigen::VectorXcd open(s.grid.size()), cl(s.grid.size());
    for (int q = 0; q < s.grid.size(); ++q) {
      open(q) = s.loop_open(q, i, i);
      if (closed) cl(q) = s.loop_closed(q, i, i);
    }
    const std::string cell = fmt::format("cell {}", i + 1);
    for (int part = 0; part < (closed ? 2 : 1); ++part) {
      const Eigen::VectorXcd& z = part == 0 ? open : cl;
      const std::string name = cell + (part == 0 ? " open" : " closed");
      json mag = Line(name, DbArray(z), Colour(i), "@f", part == 0 ? "dash" : "solid");
      mag["legendgroup"] = cell;
      mag["hovertemplate"] = name + "<br>%{x:.4g} Hz<br>%{y:.2f} dB<extra></extra>";
      json phase = Line(name, PhaseArray(z), Colour(i), "@f", part == 0 ? "dash" : "solid");
      phase["legendgroup"] = cell;
      phase["showlegend"] = false;
      phase["xaxis"] = "x";
      phase["yaxis"] = "y2";
      phase["hovertemplate"] = name + "<br>%{x:.4g} Hz<br>%{y:.1f}°<extra></extra>";
      f.data.push_back(mag);
      f.data.push_back(phase);
    }
  }
  f.layout = StackedLayout("|G_ii| (dB)", {0.42, 1.0}, LinearAxis("phase (°)"), {0.0, 0.36}, 650);
  return f;
}

Figure Bandgaps(const Study& s) {
  Figure f = NewFigure("bandgaps", "Bandgaps at each target");
  const std::string ratio = RatioName(s);
  const Eigen::VectorXd open_db = OpenRatioDb(s);
  f.data.push_back(Line(ratio + " open loop", Array(open_db, 1e-3), "#444444", "@f", "solid", 1.5));
  json shapes = json::array();
  std::string edges;
  const double threshold =
      s.project.analysis
          .thresholds_db[analysis::PreferredBandIndex(s.project.analysis.thresholds_db)];
  for (size_t t = 0; t < s.targets.size(); ++t) {
    const TargetStudy& target = s.targets[t];
    if (!target.stable) continue;
    const Eigen::VectorXd closed = open_db + target.design.result.attenuation_db;
    f.data.push_back(Line(fmt::format("{} closed, f_c = {:g} Hz", ratio, target.fc_hz),
                          Array(closed, 1e-3), Colour(t + 1)));
    for (const analysis::Band& b : target.design.result.strain.bands) {
      if (b.threshold_db != threshold || !b.found) continue;
      shapes.push_back({{"type", "rect"},
                        {"xref", "x"},
                        {"yref", "paper"},
                        {"x0", b.f_lo_hz},
                        {"x1", b.f_hi_hz},
                        {"y0", 0},
                        {"y1", 1},
                        {"fillcolor", Colour(t + 1)},
                        {"opacity", 0.12},
                        {"line", {{"width", 0}}},
                        {"layer", "below"}});
      for (double edge : {b.f_lo_hz, b.f_hi_hz}) {
        shapes.push_back({{"type", "line"},
                          {"xref", "x"},
                          {"yref", "paper"},
                          {"x0", edge},
                          {"x1", edge},
                          {"y0", 0},
                          {"y1", 1},
                          {"line", {{"color", Colour(t + 1)}, {"width", 1}, {"dash", "dot"}}}});
      }
      edges += fmt::format("{}{:.1f}–{:.1f} Hz at f_c = {:g} Hz", edges.empty() ? "" : "; ",
                           b.f_lo_hz, b.f_hi_hz, target.fc_hz);
    }
  }
  // Below: the tip/base transmissibility, open and with each target's design.
  const bool tip = s.tip.has_value();
  if (tip) {
    json open = Line("a_tip/a_b open loop", DbArray(s.tip->open), "#444444", "@f", "solid", 1.5);
    open["yaxis"] = "y2";
    f.data.push_back(open);
    for (size_t t = 0; t < s.targets.size(); ++t) {
      if (!s.targets[t].stable) continue;
      json closed = Line(fmt::format("a_tip/a_b closed, f_c = {:g} Hz", s.targets[t].fc_hz),
                         DbArray(s.tip->targets[t]), Colour(t + 1), "@f", "dot");
      closed["yaxis"] = "y2";
      f.data.push_back(closed);
    }
  }
  std::string bound;
  for (const TargetStudy& t : s.targets) {
    if (t.stable && t.zeta_at_bound)
      bound +=
          fmt::format("{}{:g} Hz (ζ = {:g})", bound.empty() ? "" : ", ", t.fc_hz, t.design.zeta);
  }
  f.caption = fmt::format(
      "End-to-end transmissibility {0} (sensor {1} over sensor {2}, actuator {2} excited) "
      "without control (grey) and with the design at each target of [analysis] (gains at {3:g} "
      "of the true stability limit, ζ chosen for the deepest mean attenuation over the band). "
      "Shaded with dotted edges: the {4:g} dB bands{5}.{6}",
      ratio, s.plant.num_cells(), s.project.analysis.excitation, s.design_goal.margin, threshold,
      edges.empty() ? "" : " (" + edges + ")",
      bound.empty() ? ""
                    : " At " + bound +
                          " the chosen damping lies on a bound of the search range, so the "
                          "optimum may lie beyond it.");
  if (!tip) {
    f.layout = {{"xaxis", LogAxis("frequency (Hz)")},
                {"yaxis", LinearAxis("|" + ratio + "| (dB)")},
                {"shapes", shapes},
                {"height", 520}};
    return f;
  }
  f.caption +=
      " Bottom: the tip/base transmissibility a_tip/a_b (absolute tip acceleration per base "
      "acceleration, a shaker at the clamp) without control (grey) and with the same designs "
      "(dotted): the quantity the paper's block diagram minimizes.";
  f.layout = StackedLayout("|" + ratio + "| (dB)", {0.52, 1.0}, LinearAxis("|a_tip/a_b| (dB)"),
                           {0.0, 0.44}, 760);
  f.layout["shapes"] = shapes;
  return f;
}

Figure Sweeps(const Study& s) {
  Figure f = NewFigure("sweeps", "Effect of the controller gain and damping");
  const std::string ratio = RatioName(s);
  const Eigen::VectorXd open_db = OpenRatioDb(s);
  const double fc = s.project.controller.bank.ReferenceFcHz();
  int unstable = 0;
  for (int side = 0; side < 2; ++side) {
    const auto& curves = side == 0 ? s.gain_sweep : s.damping_sweep;
    const std::string xa = side == 0 ? "x" : "x2", ya = side == 0 ? "y" : "y2";
    json o = Line("open loop", Array(open_db, 1e-3), "#444444");
    o["xaxis"] = xa;
    o["yaxis"] = ya;
    o["legendgroup"] = "open";
    o["showlegend"] = side == 0;
    f.data.push_back(o);
    for (size_t k = 0; k < curves.size(); ++k) {
      const SweepCurve& c = curves[k];
      if (!c.stable) {
        ++unstable;
        continue;
      }
      const std::string name = side == 0
                                   ? fmt::format("g = {:.3g} ({:g} of the limit)", c.gain, c.value)
                                   : fmt::format("ζ = {:g}", c.value);
      json t = Line(name, Array(open_db + c.attenuation_db, 1e-3), Colour(k + 1));
      t["xaxis"] = xa;
      t["yaxis"] = ya;
      f.data.push_back(t);
    }
  }
  f.caption = fmt::format(
      "{0} at the project's f_c = {1:g} Hz. Left: the gain as a fraction of the true stability "
      "limit ({2:.4g} V/V for cell 1 at ζ = {3:g}). Right: the damping ζ at the project's gains. "
      "Higher gain deepens and widens the gap until the loop nears instability; lower damping "
      "deepens it over a narrower band.{4}",
      ratio, fc, s.sweep_gain_limit, s.project.controller.bank.ReferenceZeta(),
      unstable > 0 ? fmt::format(" {} unstable setting(s) are not drawn.", unstable) : "");
  json x = LogAxis("frequency (Hz)");
  x["domain"] = json::array({0.0, 0.47});
  x["range"] = RangeAround(fc, s.grid);
  json x2 = LogAxis("frequency (Hz)");
  x2["domain"] = json::array({0.53, 1.0});
  x2["range"] = RangeAround(fc, s.grid);
  json y = LinearAxis("|" + ratio + "| (dB)");
  json y2 = LinearAxis("");
  y2["anchor"] = "x2";
  x2["anchor"] = "y2";
  f.layout = {{"xaxis", x}, {"xaxis2", x2}, {"yaxis", y}, {"yaxis2", y2}, {"height", 520}};
  return f;
}

// An estimate (points) against the digital and the continuous predictions (and the open loop,
// if given) above its coherence, on the estimate's bins `x`.
Figure EstimateFigure(Figure f, const std::string& quantity, const Eigen::VectorXcd& est,
                      const Eigen::VectorXcd& dig, const Eigen::VectorXcd& con,
                      const Eigen::VectorXcd* open, const Eigen::VectorXd& coh,
                      const std::string& x_array) {
  json estimated = Line("estimated (H1)", DbArray(est), "#000000", x_array);
  estimated["mode"] = "markers";
  estimated["marker"] = {{"size", 3}, {"color", "#000000"}};
  f.data.push_back(estimated);
  f.data.push_back(Line("digital prediction", DbArray(dig), kClosed, x_array));
  f.data.push_back(Line("continuous prediction", DbArray(con), kOpen, x_array, "dash"));
  if (open) f.data.push_back(Line("open loop", DbArray(*open), "#888888", x_array));
  json coherence = Line("coherence", Array(coh, 1e-4), "#2ca02c", x_array);
  coherence["yaxis"] = "y2";
  f.data.push_back(coherence);
  json y2 = LinearAxis("γ²");
  y2["range"] = json::array({0.0, 1.05});
  f.layout = StackedLayout("|" + quantity + "| (dB)", {0.32, 1.0}, y2, {0.0, 0.24}, 600);
  return f;
}

Figure Experiment(const Study& s) {
  const sysid::ExperimentResult& e = *s.experiment;
  const int n = s.plant.num_cells();
  const int column = s.project.experiment.excitation_cell == n - 1 ? 0 : n - 1;
  const std::string ratio =
      fmt::format("x{}/x{}", column + 1, s.project.experiment.excitation_cell + 1);
  Figure f = NewFigure("experiment", "Experiment against prediction");
  const digital::ExcitationSpec& x = s.project.experiment.excitation;
  f.caption = fmt::format(
      "The sampled-data experiment on the twin ({:g} Hz, {} sample(s) of delay, {} excitation "
      "{}): {} estimated by Welch H1 (points), the digital loop's prediction and the ideal "
      "continuous loop's. Bottom: the coherence. Estimate against the digital prediction: "
      "{:.3f} dB RMS, {:.3f} dB max over the {:.0f} % of bins with γ² > {:g}.",
      s.project.experiment.digital.fs_hz, s.project.experiment.digital.delay_samples,
      digital::ToString(x.kind),
      x.input == digital::ExcitationInput::kBase
          ? std::string("at the base")
          : fmt::format("at actuator {}", s.project.experiment.excitation_cell + 1),
      ratio, e.end_to_end.rms_db_error, e.end_to_end.max_db_error,
      100.0 * e.end_to_end.coherent_fraction(), s.project.experiment.coherence_threshold);
  return EstimateFigure(std::move(f), ratio, e.estimated.col(column), e.digital.col(column),
                        e.continuous.col(column), nullptr, e.coherence.col(column), "@fe");
}

Figure BaseExperiment(const Study& s, const sysid::ExperimentResult& e, const std::string& x,
                      double amplitude_ms2) {
  const sysid::TipResult& t = *e.tip;
  Figure f = NewFigure("base_experiment", "Base excitation: tip/base against prediction");
  const digital::AccelerometerSpec& a = s.project.experiment.accelerometers;
  f.caption = fmt::format(
      "The sampled-data experiment with a shaker at the clamp ({} at {:g} m/s², the loop at "
      "{:g} Hz): the tip/base transmissibility a_tip/a_b estimated by Welch H1 from the two "
      "accelerometers (points; {:g} kS/s, {} bit over {:g}…{:g} V{}), the digital loop's "
      "prediction, the ideal continuous loop's and the open loop (grey). Bottom: the "
      "coherence. Estimate against the digital prediction: {:.3f} dB RMS, {:.3f} dB max over "
      "the {:.0f} % of bins with γ² > {:g}; depth {:.2f} dB at {:.1f} Hz (digital) against "
      "{:.2f} dB (continuous).",
      digital::ToString(s.project.experiment.excitation.kind), amplitude_ms2,
      s.project.experiment.digital.fs_hz, a.fs_hz(s.project.experiment.digital.fs_hz) / 1e3,
      a.adc.bits, a.adc.min_v, a.adc.max_v,
      a.oversample > 1 ? ", with its anti-aliasing filter" : ", no anti-aliasing filter",
      t.end_to_end.rms_db_error, t.end_to_end.max_db_error,
      100.0 * t.end_to_end.coherent_fraction(), s.project.experiment.coherence_threshold,
      t.digital_bandgap.depth_db, t.digital_bandgap.f_depth_hz, t.continuous_bandgap.depth_db);
  return EstimateFigure(std::move(f), "a_tip/a_b", t.estimated, t.digital, t.continuous,
                        &t.open_loop, t.coherence, x);
}

Figure MeasuredClosedLoop(const Study& s) {
  const study::ClosedLoopComparison& c = *s.measured_closed_loop;
  const int n = s.plant.num_cells();
  const std::string ratio = RatioName(s);
  Figure f = NewFigure("measured", "Measured closed loop against prediction");
  f.caption = fmt::format(
      "The closed loop with the project's controllers: {} measured ({}, points) and predicted "
      "from the plant (line), as the seed paper's Fig. 5. Over {:.4g}–{:.4g} Hz ({} points; {}) "
      "the prediction is {:.3f} dB RMS and {:.3f} dB at worst from the measurement for {}; "
      "the worst sensor is {:.3f} dB RMS.",
      ratio, c.file, c.band_hz.first, c.band_hz.second, c.f_hz.size(), c.note, c.rms_db_error(n),
      c.max_db_error(n), ratio, c.rms_db_error.head(n).maxCoeff());
  json measured = Line("measured", DbArray(c.measured_ratio), "#000000", "@fm");
  measured["mode"] = "markers";
  measured["marker"] = {{"size", 3}, {"color", "#000000"}};
  f.data.push_back(measured);
  f.data.push_back(Line("predicted", DbArray(c.predicted_ratio), kClosed, "@fm"));
  f.layout = {{"xaxis", LogAxis("frequency (Hz)")},
              {"yaxis", LinearAxis("|" + ratio + "| (dB)")},
              {"height", 480}};
  return f;
}

Figure Cells(const Study& s) {
  const int n = s.plant.num_cells();
  Figure f = NewFigure("cells", "Which cells matter");
  json cells = json::array();
  for (int i = 1; i <= n; ++i) cells.push_back(i);
  const bool slopes = s.twin.has_value();
  for (size_t t = 0; t < s.targets.size(); ++t) {
    const TargetStudy& target = s.targets[t];
    if (!target.stable) continue;
    json lost = json::array();
    for (const analysis::CellContribution& c : target.cells.cells)
      lost.push_back(c.stable ? json(Round(c.lost_db, 1e-3)) : json(nullptr));
    f.data.push_back({{"type", "bar"},
                      {"name", fmt::format("f_c = {:g} Hz", target.fc_hz)},
                      {"x", cells},
                      {"y", lost},
                      {"marker", {{"color", Colour(t + 1)}}},
                      {"legendgroup", fmt::format("t{}", t)},
                      {"hovertemplate", "cell %{x}: %{y:.2f} dB lost<extra></extra>"}});
  }
  if (slopes) {
    for (size_t t = 0; t < s.targets.size(); ++t) {
      const TargetStudy& target = s.targets[t];
      if (!target.stable) continue;
      Eigen::VectorXd strain = Eigen::VectorXd::Zero(n);
      for (int r : target.modes_near)
        for (int i = 0; i < n; ++i) strain(i) += std::abs(s.twin->slope_difference(r, i));
      if (strain.maxCoeff() > 0.0) strain /= strain.maxCoeff();
      std::string modes;
      for (int r : target.modes_near)
        modes += fmt::format("{}{} ({:.4g} Hz)", modes.empty() ? "" : ", ", r + 1,
                             s.twin->frequencies_hz(r));
      f.data.push_back({{"type", "bar"},
                        {"name", fmt::format("modes {} near {:g} Hz", modes, target.fc_hz)},
                        {"x", cells},
                        {"y", Array(strain, 1e-4)},
                        {"xaxis", "x2"},
                        {"yaxis", "y2"},
                        {"marker", {{"color", Colour(t + 1)}, {"opacity", 0.6}}},
                        {"legendgroup", fmt::format("t{}", t)},
                        {"showlegend", false},
                        {"hovertemplate", "cell %{x}: %{y:.2f}<extra></extra>"}});
    }
  }
  f.caption = fmt::format(
      "{}: the mean attenuation (dB, over the band {:g}–{:g} × f_c) lost when the "
      "controller of that cell alone is switched off, for the design at each target. The "
      "excited cell's bar is zero by construction: its controller cancels from x_n/x_e "
      "(docs/theory.md §5).{}",
      slopes ? "Left" : "Bars", s.project.analysis.band_lo, s.project.analysis.band_hi,
      slopes ? " Right: the slope difference |θ| the modes nearest each target impose across "
               "each cell's ceramic, summed and normalized to the largest: a cell a mode does "
               "not strain cannot act on it."
             : " (The plant has no mode shapes, so the modal slope differences are not shown.)");
  json x = LinearAxis("cell");
  x["dtick"] = 1;
  json y = LinearAxis("attenuation lost (dB)");
  f.layout = {{"barmode", "group"}, {"height", 460}};
  if (slopes) {
    x["domain"] = json::array({0.0, 0.47});
    json x2 = LinearAxis("cell");
    x2["dtick"] = 1;
    x2["domain"] = json::array({0.53, 1.0});
    x2["anchor"] = "y2";
    json y2 = LinearAxis("modal slope difference (normalized)");
    y2["anchor"] = "x2";
    f.layout["xaxis2"] = x2;
    f.layout["yaxis2"] = y2;
  }
  f.layout["xaxis"] = x;
  f.layout["yaxis"] = y;
  return f;
}

Figure Poles(const Study& s) {
  Figure f = NewFigure("poles", "Closed-loop poles");
  const double f_max = 1.5 * s.grid.hz()(s.grid.size() - 1);
  auto scatter = [&](const std::string& name, const Eigen::VectorXcd& poles, const char* colour,
                     const char* symbol) {
    json x = json::array(), y = json::array();
    for (const auto& p : poles) {
      if (p.imag() < 0.0 || std::abs(p) / (lti::kTwoPi) > f_max) continue;
      x.push_back(p.real());
      y.push_back(p.imag() / (lti::kTwoPi));
    }
    return json{{"type", "scatter"},
                {"mode", "markers"},
                {"name", name},
                {"x", x},
                {"y", y},
                {"marker", {{"color", colour}, {"symbol", symbol}, {"size", 7}}},
                {"hovertemplate", "Re %{x:.4g} 1/s<br>%{y:.5g} Hz<extra>" + name + "</extra>"}};
  };
  f.data.push_back(scatter("open loop", s.open_loop_poles, "#7f7f7f", "x"));
  double slowest = -1e300;
  for (size_t t = 0; t < s.targets.size(); ++t) {
    const TargetStudy& target = s.targets[t];
    if (!target.stable) continue;
    f.data.push_back(scatter(fmt::format("closed, f_c = {:g} Hz", target.fc_hz),
                             target.stability.poles, Colour(t + 1), "circle-open"));
    if (target.stability.poles.size() > 0)
      slowest = std::max(slowest, target.stability.poles.real().maxCoeff());
  }
  json shapes = json::array();
  if (slowest > -1e300) {
    shapes.push_back({{"type", "line"},
                      {"xref", "x"},
                      {"yref", "paper"},
                      {"x0", slowest},
                      {"x1", slowest},
                      {"y0", 0},
                      {"y1", 1},
                      {"line", {{"color", "#d62728"}, {"width", 1}, {"dash", "dash"}}}});
  }
  f.caption = fmt::format(
      "Poles in the s-plane (real part in 1/s, imaginary part as a frequency in Hz, up to "
      "{:.4g} Hz), open loop (×) and with the design at each target (○). The designs put the "
      "gains at {:g} of the true limit, i.e. a gain margin of {:.2g}×{}.",
      f_max, s.design_goal.margin, 1.0 / s.design_goal.margin,
      slowest > -1e300 ? fmt::format("; the dashed line marks the slowest closed-loop pole "
                                     "(Re = {:.4g} 1/s)",
                                     slowest)
                       : "");
  json x = LinearAxis("Re s (1/s)");
  json y = LinearAxis("Im s / 2π (Hz)");
  f.layout = {{"xaxis", x}, {"yaxis", y}, {"shapes", shapes}, {"height", 520}};
  return f;
}

}  // namespace

Figures BuildFigures(const Study& s) {
  Figures out;
  out.arrays["f"] = Array(s.grid.hz());
  out.figures.push_back(PlantGrid(s));
  out.figures.push_back(Collocated(s));
  out.figures.push_back(Bandgaps(s));
  if (!s.gain_sweep.empty() || !s.damping_sweep.empty()) out.figures.push_back(Sweeps(s));
  if (s.experiment && s.experiment->stable()) {
    out.arrays["fe"] = Array(s.experiment->f_hz);
    out.figures.push_back(Experiment(s));
    if (s.experiment->base_excited()) {
      out.figures.push_back(
          BaseExperiment(s, *s.experiment, "@fe", s.project.experiment.excitation.amplitude_v));
    }
  }
  if (s.base_experiment && s.base_experiment->stable()) {
    out.arrays["fb"] = Array(s.base_experiment->f_hz);
    out.figures.push_back(BaseExperiment(
        s, *s.base_experiment, "@fb",
        s.project.experiment.excitation.AtInput(digital::ExcitationInput::kBase).amplitude_v));
  }
  if (s.measured_closed_loop) {
    out.arrays["fm"] = Array(s.measured_closed_loop->f_hz);
    out.figures.push_back(MeasuredClosedLoop(s));
  }
  out.figures.push_back(Cells(s));
  if (s.plant.has_state_space()) out.figures.push_back(Poles(s));
  if (s.paper.mechanism) out.figures.push_back(MechanismFigure(s));
  if (!s.paper.gain_study.empty()) out.figures.push_back(GainStudyFigure(s));
  if (!s.paper.dips.empty()) out.figures.push_back(HighPassDipFigure(s));
  if (!s.paper.trend.empty()) out.figures.push_back(TrendFigure(s));
  if (s.paper.trade_off) out.figures.push_back(TradeOffFigure(s));
  if (s.graded && s.graded->uniform.designed()) out.figures.push_back(GradedFigure(s));
  if (s.paper.two_bands) out.figures.push_back(TwoBandsFigure(s));
  for (Figure& f : out.figures) {
    f.layout["title"] = {{"text", f.title}};
    f.layout["hovermode"] = "closest";
  }
  return out;
}

}  // namespace metabeam::report
