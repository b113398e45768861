// The main job: `run`, a project analysed end to end into a report.

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "cli_options.h"
#include "cli_output.h"
#include "commands.h"
#include "metabeam/io/project.h"
#include "metabeam/report/report.h"
#include "metabeam/study/budget.h"
#include "metabeam/study/project_plant.h"
#include "metabeam/study/run.h"

namespace metabeam::cli {
namespace {

struct RunCommand {
  std::string project_path, out_dir, json_path;
  bool no_experiment = false;

  void Add(CLI::App& app, Action& run) {
    CLI::App* cmd = app.add_subcommand(
        "run",
        "the main job: a project file analysed end to end, into a report with its figures and "
        "data");
    cmd->add_option("project", project_path, "project file (TOML)")->required();
    cmd->add_option("--out", out_dir,
                    "folder for report.html, summary.json, the figures' data (CSV, data.mat), "
                    "plant.json and the controller bank (default: out/<project name>)");
    cmd->add_option("--json", json_path, "also write the summary as JSON to this file");
    cmd->add_flag("--no-experiment", no_experiment, "skip the sampled-data experiment");
    cmd->callback([this, &run] { run = [this] { return Run(); }; });
  }

  int Run() const {
    const auto start = std::chrono::steady_clock::now();
    const io::Project project = io::ReadProject(project_path);
    // Before any work: the report cannot be written without it.
    const std::string plotly = report::LoadPlotlyJs();
    study::StudyOptions options;
    options.experiment = !no_experiment;
    const int stages = study::StudyStageCount(project, options);
    int stage = 0;
    options.progress = [&](const std::string& what) {
      fmt::print(stderr, "[{}/{}] {} …\n", ++stage, stages + 1, what);
    };
    const std::string dir =
        out_dir.empty()
            ? (std::filesystem::path("out") / std::filesystem::path(project_path).stem()).string()
            : out_dir;
    // Before any work: every output, checked against every input.
    const std::vector<std::string> inputs = ProjectInputs(project_path, project);
    report::CheckReportDestination(dir, inputs, {json_path});
    CheckOutputs({json_path}, inputs);
    {
      const study::ModelSize size = ProjectSize(project);
      std::optional<study::ModelSize> experiment;
      if (options.experiment) {
        experiment = project.beam ? ProjectSize(study::ExperimentProject(project)) : size;
      }
      CheckResources(study::EstimateRun(project, size, experiment));
    }
    const study::Study s = study::RunStudy(project, options);
    if (s.twin)
      for (const auto& note : s.twin->notes) fmt::print(stderr, "note: {}\n", note);
    for (const auto& note : s.notes) fmt::print(stderr, "note: {}\n", note);
    fmt::print(stderr, "[{}/{}] report …\n", ++stage, stages + 1);
    const report::WrittenReport written = report::WriteReport(s, dir, plotly);
    PrintRunSummary(s);
    if (!json_path.empty()) WriteJsonFile(json_path, written.summary);
    const double total = SecondsSince(start);
    fmt::print("report      {}/report.html ({} files)\n", written.dir, written.files.size());
    fmt::print("time        {:.2f} s:", total);
    for (const auto& t : s.timings) fmt::print(" {} {:.3f} s;", t.stage, t.seconds);
    fmt::print(" report {:.3f} s\n", written.seconds);
    return kExitOk;
  }

  void PrintRunSummary(const study::Study& s) const {
    const int n = s.plant.num_cells();
    const auto& spec = s.project.controller.bank;
    const auto& ac = s.project.analysis;
    fmt::print("project     {}\n", project_path);
    if (s.plant.has_state_space()) {
      fmt::print("plant       {}; {} states{}\n", s.plant_description,
                 s.plant.model().state_space().num_states(),
                 s.twin ? " with the electrical chain" : "");
    } else {
      fmt::print("plant       {}; no model (analysed on the measured grid)\n", s.plant_description);
    }
    if (s.mode_hz.size() > 0) {
      fmt::print("modes       {} from {:.4g} to {:.4g} Hz\n", s.mode_hz.size(), s.mode_hz(0),
                 s.mode_hz(s.mode_hz.size() - 1));
    } else {
      fmt::print("modes       none: the plant has no model\n");
    }
    std::vector<double> gains;
    for (const auto& law : s.bank.laws()) gains.push_back(law.gain);
    const auto [g_min, g_max] = std::minmax_element(gains.begin(), gains.end());
    fmt::print("controller  resonant low-pass, f_c = {:.6g} Hz{}, zeta = {:.3g}{}, ",
               spec.ReferenceFcHz(), spec.fcs_hz.empty() ? "" : " (geometric mean over cells)",
               spec.ReferenceZeta(), spec.zetas.empty() ? "" : " (mean over cells)");
    if (spec.gain) {
      fmt::print("g = {:.6g}", *spec.gain);
    } else {
      fmt::print("g_i = {:.3g}/|G_ii^qs| ({:.6g}…{:.6g})", spec.gain_fraction, *g_min, *g_max);
    }
    fmt::print(", sign {}\n",
               spec.sign ? fmt::format("{:+g}", *spec.sign) : std::string("auto (-sign G_ii^qs)"));
    fmt::print("verdict     {}\n", s.baseline.stability.message);
    fmt::print("            {}\n", GainLimitLine(s.baseline.limit));
    const std::string ratio = fmt::format("x{}/x{}", n, ac.excitation);
    if (s.baseline.has_response) {
      const auto& m = s.baseline.summary;
      fmt::print(
          "{:<11} depth {:.2f} dB at {:.1f} Hz (window {:.0f}–{:.0f} Hz); mean {:.2f} dB "
          "over {:.0f}–{:.0f} Hz\n",
          ratio, m.depth_db, m.f_depth_hz, ac.window_lo * spec.ReferenceFcHz(),
          ac.window_hi * spec.ReferenceFcHz(), m.mean_db, m.band_lo_hz, m.band_hi_hz);
    } else {
      fmt::print("{:<11} no bandgap: the loop is unstable\n", ratio);
    }
    for (const study::TargetStudy& t : s.targets) {
      if (!t.stable) {
        fmt::print("target      {:g} Hz: no stable design ({})\n", t.fc_hz, t.message);
        continue;
      }
      const analysis::BandgapMetrics& m = t.design.result.strain;
      // The bands follow the thresholds' order: the quoted one is the preferred threshold's.
      const analysis::Band& b = m.bands[analysis::PreferredBandIndex(ac.thresholds_db)];
      const std::string band =
          b.found ? fmt::format("{:g} dB band {:.1f}–{:.1f} Hz{}", b.threshold_db, b.f_lo_hz,
                                b.f_hi_hz, b.valid() ? "" : " (not valid)")
                  : fmt::format("no {:g} dB band", b.threshold_db);
      fmt::print(
          "target      {:g} Hz: zeta {:.3g}{}, g {:.4g} ({:.2f} of the limit); depth {:.2f} dB at "
          "{:.1f} Hz; {}; mean {:.2f} dB over {:.0f}–{:.0f} Hz; spillover {:+.2f} dB at {:.0f} "
          "Hz{}\n",
          t.fc_hz, t.design.zeta, t.zeta_at_bound ? " (search bound)" : "", t.design.gains(0),
          t.design.margin, m.depth_db, m.f_depth_hz, band, t.design.mean_db, t.design.band_lo_hz,
          t.design.band_hi_hz, t.design.spillover_db, t.design.f_spillover_hz,
          t.design.spillover_limited ? " (gain lowered to meet the limit)" : "");
    }
    if (s.graded) {
      const analysis::GradedComparison& g = *s.graded;
      auto line = [&](const char* what, const analysis::BandDesign& d) {
        if (!d.designed()) {
          fmt::print("{:<11} {:g}–{:g} Hz: none ({})\n", what, g.band_lo_hz, g.band_hi_hz,
                     d.message);
          return;
        }
        fmt::print(
            "{:<11} {:g}–{:g} Hz: f_c {:.4g}{} Hz, zeta {:.3g} ({:.2f} of the limit); mean "
            "{:.2f} dB; spillover {:+.2f} dB\n",
            what, g.band_lo_hz, g.band_hi_hz, d.f_first_hz,
            d.f_last_hz == d.f_first_hz ? std::string() : fmt::format("…{:.4g}", d.f_last_hz),
            d.zeta, d.margin, d.mean_db, d.spillover_db);
      };
      line("uniform", g.uniform);
      line("graded", g.graded);
    }
    if (s.experiment && s.experiment->stable() && s.experiment->end_to_end.coherent_bins == 0) {
      // No coherent bin: the comparison has no result to quote.
      fmt::print("experiment  no bin could be compared (none of {} has coherence > {:g})\n",
                 s.experiment->end_to_end.band_bins, s.project.experiment.coherence_threshold);
    } else if (s.experiment && s.experiment->stable()) {
      const auto& e = *s.experiment;
      fmt::print(
          "experiment  estimated vs digital prediction: RMS {:.3f} dB, max {:.3f} dB over {:.0f} % "
          "of bins; digital depth {:.2f} dB vs continuous {:.2f} dB\n",
          e.end_to_end.rms_db_error, e.end_to_end.max_db_error,
          100.0 * e.end_to_end.coherent_fraction(), e.cost.digital_bandgap.depth_db,
          e.cost.continuous_bandgap.depth_db);
    } else {
      fmt::print("experiment  {}\n", s.experiment_message);
    }
    if (const sysid::ExperimentResult* b = study::BaseExcitedExperiment(s)) {
      const sysid::TipResult& t = *b->tip;
      fmt::print(
          "base        tip/base estimated vs digital prediction: RMS {:.3f} dB, max {:.3f} dB over "
          "{:.0f} % of bins; digital depth {:.2f} dB vs continuous {:.2f} dB\n",
          t.end_to_end.rms_db_error, t.end_to_end.max_db_error,
          100.0 * t.end_to_end.coherent_fraction(), t.digital_bandgap.depth_db,
          t.continuous_bandgap.depth_db);
    } else if (!s.base_experiment_message.empty()) {
      fmt::print("base        {}\n", s.base_experiment_message);
    }
    if (s.measured_closed_loop) {
      const study::ClosedLoopComparison& c = *s.measured_closed_loop;
      fmt::print(
          "measured    closed loop vs prediction, {}: RMS {:.3f} dB, max {:.3f} dB over "
          "{:.4g}–{:.4g} Hz ({} points); worst sensor RMS {:.3f} dB\n",
          ratio, c.rms_db_error(n), c.max_db_error(n), c.band_hz.first, c.band_hz.second,
          c.f_hz.size(), c.rms_db_error.head(n).maxCoeff());
    }
  }
};

}  // namespace

void AddRunCommand(CLI::App& app, Action& run) {
  // The command object lives as long as the program: its options are bound to its members.
  static RunCommand command;
  command.Add(app, run);
}

}  // namespace metabeam::cli
