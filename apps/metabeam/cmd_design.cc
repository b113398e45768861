// The design commands on a project: `design` (the controllers for a target at a margin),
// `sweep` (gain × damping × target) and `cells` (which cells matter).

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "cli_options.h"
#include "cli_output.h"
#include "commands.h"
#include "metabeam/io/atomic_file.h"
#include "metabeam/io/project.h"
#include "metabeam/lti/frequency_grid.h"
#include "metabeam/study/budget.h"
#include "metabeam/study/design.h"
#include "metabeam/study/json.h"
#include "metabeam/study/paper.h"

namespace metabeam::cli {
namespace {

// Creates the output folder `path` (and its parents). @throws std::invalid_argument if it cannot.
std::filesystem::path CreateOutputDir(const std::string& path) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec) throw std::invalid_argument(fmt::format("cannot create '{}': {}.", path, ec.message()));
  return path;
}

// The project's setup (its notes printed on stderr).
study::DesignSetup LoadSetup(io::Project project) {
  study::DesignSetup setup(std::move(project));
  if (setup.loaded.twin)
    for (const auto& note : setup.loaded.twin->notes) fmt::print(stderr, "note: {}\n", note);
  for (const auto& note : setup.loaded.notes) fmt::print(stderr, "note: {}\n", note);
  return setup;
}

struct DesignCommand {
  std::string project_path, json_path, band, fcs, max_spillover = "";
  analysis::DesignGoal goal;  // margin, ζ range, per cell: the library's defaults
  bool per_cell = false, graded = false;
  CLI::Option *margin_option = nullptr, *zeta_min_option = nullptr, *zeta_max_option = nullptr;

  void Add(CLI::App& app, Action& run) {
    CLI::App* cmd = app.add_subcommand(
        "design", "choose the controller gain (and damping) for a target at a stability margin");
    cmd->add_option("project", project_path, "project file (TOML)")->required();
    cmd->add_option("--fc-hz", fcs,
                    "targeted frequency f_c (Hz), or a list a,b,c (default: analysis.targets_hz)");
    margin_option = AddNumberOption(cmd, "--margin", goal.margin,
                                    "fraction of the true gain limit (default: design.margin)");
    margin_option->capture_default_str();
    cmd->add_option("--max-spillover-db", max_spillover,
                    "largest spillover a design may have, dB, or none (default: "
                    "design.max_spillover_db, +6)");
    cmd->add_option("--band", band,
                    "band LO:HI in Hz for the objective (default: the project's analysis.band × "
                    "f_c)");
    zeta_min_option =
        AddNumberOption(cmd, "--zeta-min", goal.zeta_min, "smallest controller damping");
    zeta_min_option->capture_default_str();
    zeta_max_option =
        AddNumberOption(cmd, "--zeta-max", goal.zeta_max, "largest controller damping");
    zeta_max_option->capture_default_str();
    cmd->add_flag("--per-cell", per_cell, "tune one gain per cell (default: identical gains)");
    cmd->add_flag("--graded", graded,
                  "with --band LO:HI: a graded array (one f_c per cell, log-spaced) for the wide "
                  "band, against the best uniform design");
    cmd->add_option("--json", json_path, "also write the results as JSON");
    cmd->callback([this, &run] { run = [this] { return Run(); }; });
  }

  int Run() const {
    io::Project project = io::ReadProject(project_path);
    // Before any work: every output, checked against every input.
    CheckOutputs({json_path}, ProjectInputs(project_path, project));
    study::DesignOptions options;
    if (!fcs.empty()) options.targets_hz = ParseList(fcs, "--fc-hz");
    for (double fc : options.targets_hz)
      if (!(fc > 0.0)) throw std::invalid_argument(fmt::format("--fc-hz must be > 0; got {}.", fc));
    if (!(goal.margin > 0.0 && goal.margin < 1.0))
      throw std::invalid_argument(fmt::format("--margin must be in (0, 1); got {}.", goal.margin));
    // The project's [design] first, then what the command line gives.
    options.goal = io::ApplyDesignConfig(project.design, goal);
    if (margin_option->count() > 0) options.goal.margin = goal.margin;
    if (zeta_min_option->count() > 0) options.goal.zeta_min = goal.zeta_min;
    if (zeta_max_option->count() > 0) options.goal.zeta_max = goal.zeta_max;
    if (!max_spillover.empty()) {
      if (max_spillover == "none") {
        options.goal.max_spillover_db = std::numeric_limits<double>::infinity();
      } else {
        const double v = ParseNumber(max_spillover, "--max-spillover-db");
        if (!(v > 0.0)) {
          throw std::invalid_argument(
              fmt::format("--max-spillover-db must be > 0 dB or none; got {}.", max_spillover));
        }
        options.goal.max_spillover_db = v;
      }
    }
    options.goal.per_cell = per_cell;
    if (!band.empty()) options.band_hz = ParseBandHz(band, "--band");
    if (graded) return RunGraded(std::move(project), options);
    const size_t targets =
        fcs.empty() ? project.analysis.targets_hz.size() : options.targets_hz.size();
    CheckResources(study::EstimateDesign(
        project, ProjectSize(project), static_cast<double>(targets),
        fcs.empty() ? study::ProjectDriver(project, "analysis.targets_hz",
                                           fmt::format("[{} values]", targets))
                    : fmt::format("--fc-hz ({} values)", targets)));
    const study::DesignSetup setup = LoadSetup(std::move(project));
    options.progress = [](double fc) {
      fmt::print(stderr, "designing for f_c = {:.6g} Hz ...\n", fc);
    };
    const std::vector<study::TargetDesign> designs = study::DesignTargets(setup, options);
    nlohmann::json docs = nlohmann::json::array();
    int code = kExitOk;
    for (size_t t = 0; t < designs.size(); ++t) {
      if (t > 0) fmt::print("\n");
      Print(setup, designs[t]);
      docs.push_back(study::DesignJson(designs[t], setup.signs));
      if (!designs[t].choice.designed()) {
        // No design is a result, but not the one asked for.
        code = designs[t].choice.status == analysis::DesignStatus::kUnstableAtZero ? kExitUnstable
                                                                                   : kExitFailed;
        fmt::print(stderr, "metabeam: no design at f_c = {:g} Hz: {}.\n", designs[t].fc_hz,
                   designs[t].choice.message);
      }
    }
    if (!json_path.empty() && code == kExitOk)
      WriteJsonFile(json_path, docs.size() == 1 ? docs[0] : nlohmann::json{{"designs", docs}});
    return code;
  }

  int RunGraded(io::Project project, const study::DesignOptions& options) const {
    if (!options.band_hz)
      throw std::invalid_argument("--graded needs --band LO:HI, the wide band in Hz.");
    if (!fcs.empty())
      throw std::invalid_argument("--graded takes its f_c from --band, not --fc-hz.");
    if (per_cell) throw std::invalid_argument("--graded and --per-cell cannot be combined.");
    const auto [lo, hi] = *options.band_hz;
    if (!(lo > 0.0 && hi > lo))
      throw std::invalid_argument(fmt::format("--band must satisfy 0 < LO < HI; got {}.", band));
    CheckResources(study::EstimateDesign(project, ProjectSize(project), 2.0,
                                         fmt::format("--graded --band {}", band)));
    const study::DesignSetup setup = LoadSetup(std::move(project));
    fmt::print(stderr, "designing a graded array for {:g}–{:g} Hz ...\n", lo, hi);
    const analysis::GradedComparison g = study::DesignGradedBand(setup, options.goal, lo, hi);
    fmt::print("project     {}\nplant       {}\n", project_path, setup.loaded.description);
    fmt::print(
        "objective   mean attenuation over {:g}–{:g} Hz at {:.2f} of the true gain limit, "
        "spillover within {}\n",
        lo, hi, options.goal.margin,
        std::isfinite(options.goal.max_spillover_db)
            ? fmt::format("{:+g} dB", options.goal.max_spillover_db)
            : std::string("no limit"));
    for (const auto* d : {&g.uniform, &g.graded}) {
      const char* what = d == &g.uniform ? "uniform" : "graded";
      if (!d->designed()) {
        fmt::print("{:<11} none ({})\n", what, d->message);
        continue;
      }
      fmt::print("{:<11} f_c", what);
      for (const auto& law : d->laws) fmt::print(" {:.4g}", law.omega_c / lti::kTwoPi);
      fmt::print(
          " Hz, zeta {:.4g}, {:.2f} of the limit; mean {:.2f} dB; spillover {:+.2f} dB at "
          "{:.1f} Hz\n",
          d->zeta, d->margin, d->mean_db, d->spillover_db, d->f_spillover_hz);
    }
    if (!g.uniform.designed()) {
      fmt::print(stderr, "metabeam: no design for {:g}–{:g} Hz: {}.\n", lo, hi, g.uniform.message);
      return g.uniform.status == analysis::DesignStatus::kUnstableAtZero ? kExitUnstable
                                                                         : kExitFailed;
    }
    if (!json_path.empty()) WriteJsonFile(json_path, study::GradedJson(g));
    return kExitOk;
  }

  void Print(const study::DesignSetup& setup, const study::TargetDesign& t) const {
    const analysis::DesignChoice& d = t.choice;
    const int n = setup.loaded.plant.num_cells();
    fmt::print("project     {}\nplant       {}\n", project_path, setup.loaded.description);
    if (!d.designed()) {
      fmt::print("design      f_c = {:.6g} Hz: none ({})\n", t.fc_hz, d.message);
      return;
    }
    fmt::print(
        "objective   mean attenuation of x{}/x{} over {:.1f}–{:.1f} Hz at {:.2f} of the "
        "true gain limit\n",
        n, setup.project.analysis.excitation, d.band_lo_hz, d.band_hi_hz, d.margin);
    fmt::print("design      f_c = {:.6g} Hz, zeta = {:.4g}, sign", t.fc_hz, d.zeta);
    for (int i = 0; i < static_cast<int>(setup.signs.size()); ++i)
      fmt::print(" {:+g}", setup.signs[i]);
    fmt::print("\n            g =");
    for (int i = 0; i < static_cast<int>(d.gains.size()); ++i) fmt::print(" {:.6g}", d.gains[i]);
    fmt::print(" V/V; true limit {:.6g}× these gains\n", d.scale_limit);
    fmt::print("achieved    mean {:.2f} dB over the band ({} designs evaluated)\n", d.mean_db,
               d.evaluations);
    fmt::print(
        "spillover   {:+.2f} dB at {:.1f} Hz over {:.1f}–{:.1f} Hz (limit {}){}\n", d.spillover_db,
        d.f_spillover_hz, t.goal.spillover_lo * t.fc_hz, t.goal.spillover_hi * t.fc_hz,
        std::isfinite(t.goal.max_spillover_db) ? fmt::format("{:+g} dB", t.goal.max_spillover_db)
                                               : std::string("none"),
        d.spillover_limited ? "; the gains were lowered below the margin to meet it" : "");
    const study::CellOneLimits& L = t.limits;
    if (L.quasi_static_limit) {
      const double qs = *L.quasi_static_limit;
      fmt::print(
          "limits      cell 1: true {:.6g} V/V = {:.3f} of the quasi-static 1/|G_11^qs| = "
          "{:.6g}",
          L.true_limit, L.true_limit / qs, qs);
      if (L.true_limit_without_high_pass) {
        const double g = *L.true_limit_without_high_pass;
        fmt::print("; without the sensor high-pass {:.6g} ({:.3f})", g, g / qs);
      }
    } else {
      fmt::print("limits      cell 1: true {:.6g} V/V; no quasi-static limit (G(0) undefined)",
                 L.true_limit);
    }
    fmt::print("\n");
    PrintBandgap("strain", d.result.strain);
    PrintBandgap("rms", d.result.rms);
    if (d.result.tip) PrintBandgap("tip", *d.result.tip);
  }
};

struct SweepCommand {
  std::string project_path, out_dir, json_path, gains, zetas, fcs;
  bool curves = false;

  void Add(CLI::App& app, Action& run) {
    CLI::App* cmd = app.add_subcommand(
        "sweep", "bandgap metrics over every combination of gain, damping and target frequency");
    cmd->add_option("project", project_path, "project file (TOML)")->required();
    cmd->add_option("--gain", gains, "gains g (V/V): A:B:N or a,b,c")->required();
    cmd->add_option("--zeta", zetas, "controller damping: A:B:N or a,b,c")->required();
    cmd->add_option("--fc-hz", fcs,
                    "target frequencies (Hz): a,b,c or A:B:N (default: analysis.targets_hz)");
    cmd->add_option("--out", out_dir, "folder for sweep.csv, sweep.json (and curves.csv)");
    cmd->add_flag("--curves", curves, "also write each point's closed-loop x_n/x_j (curves.csv)");
    cmd->add_option("--json", json_path, "also write the table as JSON to this file");
    cmd->callback([this, &run] { run = [this] { return Run(); }; });
  }

  int Run() const {
    if (curves && out_dir.empty()) throw std::invalid_argument("--curves needs --out.");
    io::Project project = io::ReadProject(project_path);
    std::vector<std::string> out_files = {"sweep.csv", "sweep.json"};
    if (curves) out_files.push_back("curves.csv");
    CheckOutputs({json_path}, ProjectInputs(project_path, project), out_dir, out_files);
    study::SweepOptions options;
    options.gains = ParseValues(gains, "--gain");
    options.zetas = ParseValues(zetas, "--zeta");
    if (!fcs.empty()) options.fcs_hz = ParseValues(fcs, "--fc-hz");
    options.keep_curves = curves;
    const size_t targets =
        options.fcs_hz.empty() ? project.analysis.targets_hz.size() : options.fcs_hz.size();
    CheckResources(study::EstimateSweep(
        project, ProjectSize(project), static_cast<double>(options.gains.size()),
        static_cast<double>(options.zetas.size()), static_cast<double>(targets), curves,
        fmt::format("--gain {} × --zeta {} × {} targets ({} points)", gains, zetas, targets,
                    options.gains.size() * options.zetas.size() * targets)));
    const study::DesignSetup setup = LoadSetup(std::move(project));
    Progress progress(
        fmt::format("sweep of {} points", options.gains.size() * options.zetas.size() * targets));
    options.progress = [&](int d, int t) { progress(d, t); };
    const study::SweepResult sweep = study::RunProjectSweep(setup, options);
    const auto& th = sweep.spec.bandgap.thresholds_db;
    fmt::print("project     {}\nplant       {}\n", project_path, setup.loaded.description);
    fmt::print(
        "sweep       {} gains × {} dampings × {} targets = {} points, {} stable, in {:.2f} "
        "s\n",
        sweep.spec.gains.size(), sweep.spec.zetas.size(), sweep.spec.fcs_hz.size(),
        sweep.points.size(), sweep.stable, sweep.seconds);
    for (const study::SweepBest& best : sweep.best) {
      if (best.point >= 0) {
        const analysis::SweepPoint& p = sweep.points[static_cast<size_t>(best.point)];
        const analysis::Band& b = p.result.strain.bands[sweep.preferred];
        fmt::print(
            "f_c {:>7.6g} Hz: best {:g} dB band {:.1f}–{:.1f} Hz, mean {:.2f} dB at g = "
            "{:.6g}, zeta = {:.4g} ({:.2f} of the limit)\n",
            best.fc_hz, th[sweep.preferred], b.f_lo_hz, b.f_hi_hz, b.mean_db, p.gain, p.zeta,
            p.margin);
      } else {
        fmt::print("f_c {:>7.6g} Hz: no stable point with a valid {:g} dB band\n", best.fc_hz,
                   th.empty() ? 0.0 : th[sweep.preferred]);
      }
    }
    const nlohmann::json doc = study::SweepJson(setup, sweep);
    if (!out_dir.empty()) {
      const std::filesystem::path dir = CreateOutputDir(out_dir);
      if (curves)
        io::WriteFileAtomically((dir / "curves.csv").string(), study::SweepCurvesCsv(setup, sweep));
      io::WriteFileAtomically((dir / "sweep.csv").string(), study::SweepTableCsv(setup, sweep));
      WriteJsonFile((dir / "sweep.json").string(), doc, 1);
      fmt::print("wrote       {}/\n", out_dir);
    }
    if (!json_path.empty()) WriteJsonFile(json_path, doc, 1);
    return kExitOk;
  }
};

struct CellsCommand {
  std::string project_path, json_path, metric = "ratio";
  double fc_hz = 0.0;

  void Add(CLI::App& app, Action& run) {
    CLI::App* cmd = app.add_subcommand(
        "cells", "which cells matter: the attenuation lost when each controller is switched off");
    cmd->add_option("project", project_path, "project file (TOML)")->required();
    AddNumberOption(cmd, "--fc-hz", fc_hz, "targeted frequency f_c (Hz)")->required();
    cmd->add_option("--metric", metric,
                    "rank the cells by: ratio (x_n/x_e), response (x_n per d_e), tip "
                    "(w_tip/a_base) or rms (all sensors)")
        ->capture_default_str();
    cmd->add_option("--json", json_path, "also write the results as JSON");
    cmd->callback([this, &run] { run = [this] { return Run(); }; });
  }

  int Run() const {
    if (!(fc_hz > 0.0))
      throw std::invalid_argument(fmt::format("--fc-hz must be > 0; got {}.", fc_hz));
    analysis::Metric rank_by;
    try {
      rank_by = analysis::MetricFromString(metric);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string("--metric: ") + e.what());
    }
    io::Project project = io::ReadProject(project_path);
    CheckOutputs({json_path}, ProjectInputs(project_path, project));
    const study::ModelSize size = ProjectSize(project);
    // Each cell switched off is one more design evaluation at the target.
    CheckResources(
        study::EstimateDesign(project, size, 1.0 + size.cells,
                              fmt::format("--fc-hz {:g} over {} cells", fc_hz, size.cells)));
    const study::DesignSetup setup = LoadSetup(std::move(project));
    const study::CellsResult r = study::AnalyzeCells(setup, fc_hz);
    const analysis::CellImportance& imp = r.importance;
    const auto& ac = setup.project.analysis;
    const int n = setup.loaded.plant.num_cells();
    fmt::print("project     {}\nplant       {}\n", project_path, setup.loaded.description);
    fmt::print(
        "design      the project's controllers at f_c = {:.6g} Hz (zeta {:.3g}, g_1 = "
        "{:.6g})\n",
        fc_hz, r.spec.zeta, r.laws[0].gain);
    if (imp.status == analysis::CellImportanceStatus::kUnstableDesign) {
      return ReportUnstable(fmt::format(
          "the project's controllers at f_c = {:g} Hz are unstable: there is no attenuation to "
          "lose (lower controller.gain_fraction).",
          fc_hz));
    }
    const size_t chosen = static_cast<size_t>(rank_by);
    if (!imp.has_metric[chosen]) {
      throw std::invalid_argument(fmt::format(
          "--metric {}: the plant has no base input and tip output (a plant file or a measured "
          "plant); choose ratio, response or rms.",
          metric));
    }
    const char* what[analysis::kMetricCount] = {"x_n/x_e", "x_n per d_e", "w_tip/a_base",
                                                "RMS of all sensors per d_e"};
    fmt::print("all on      mean attenuation over {:.1f}–{:.1f} Hz (n = {}, e = {}):\n",
               r.band_lo_hz, r.band_hi_hz, n, ac.excitation);
    for (int m = 0; m < analysis::kMetricCount; ++m) {
      if (!imp.has_metric[static_cast<size_t>(m)]) continue;
      fmt::print("            {:<9} {:>+8.2f} dB  ({})\n",
                 ToString(static_cast<analysis::Metric>(m)),
                 imp.metric_mean_db[static_cast<size_t>(m)], what[m]);
    }
    fmt::print("\nattenuation lost (dB) when each controller is switched off, ranked by {}:\n",
               metric);
    const beam::Twin* twin = setup.loaded.twin ? &*setup.loaded.twin : nullptr;
    fmt::print("{:>5}", "cell");
    for (int m = 0; m < analysis::kMetricCount; ++m)
      if (imp.has_metric[static_cast<size_t>(m)])
        fmt::print(" {:>10}", ToString(static_cast<analysis::Metric>(m)));
    for (int m : r.modes_near)
      fmt::print(" {:>16}", fmt::format("dθ mode {} ({:.0f} Hz)", m + 1, twin->frequencies_hz(m)));
    fmt::print("\n");
    std::vector<int> order = imp.Ranking(rank_by);
    for (const analysis::CellContribution& c : imp.cells)
      if (!c.stable) order.push_back(c.cell);
    for (int cell : order) {
      const analysis::CellContribution& c = imp.cells[static_cast<size_t>(cell - 1)];
      fmt::print("{:>5}", c.cell);
      for (int m = 0; m < analysis::kMetricCount; ++m) {
        if (!imp.has_metric[static_cast<size_t>(m)]) continue;
        if (c.stable)
          fmt::print(" {:>+10.2f}", c.metric_lost_db[static_cast<size_t>(m)]);
        else
          fmt::print(" {:>10}", "unstable");
      }
      for (int m : r.modes_near) fmt::print(" {:>+16.3e}", twin->slope_difference(m, c.cell - 1));
      fmt::print("\n");
    }
    if (!json_path.empty()) WriteJsonFile(json_path, study::CellsJson(setup, r, rank_by));
    return kExitOk;
  }
};

}  // namespace

void AddDesignCommands(CLI::App& app, Action& run) {
  static DesignCommand design;
  static SweepCommand sweep;
  static CellsCommand cells;
  design.Add(app, run);
  sweep.Add(app, run);
  cells.Add(app, run);
}

}  // namespace metabeam::cli
