// The plant commands: `modes` and `model` (a project's plant), `transmissibility` and
// `stability` (a plant file with given controllers).

#include <fmt/format.h>

#include <algorithm>
#include <optional>
#include <stdexcept>
#include <string>

#include "cli_options.h"
#include "cli_output.h"
#include "commands.h"
#include "metabeam/analysis/closed_loop.h"
#include "metabeam/control/resonant_bank.h"
#include "metabeam/io/atomic_file.h"
#include "metabeam/io/frf_csv.h"
#include "metabeam/io/plant_json.h"
#include "metabeam/io/project.h"
#include "metabeam/io/transmissibility_csv.h"
#include "metabeam/study/budget.h"
#include "metabeam/study/loop.h"
#include "metabeam/study/modes.h"
#include "metabeam/study/project_plant.h"

namespace metabeam::cli {
namespace {

void PrintNotes(const study::ProjectPlant& loaded) {
  if (loaded.twin)
    for (const auto& note : loaded.twin->notes) fmt::print(stderr, "note: {}\n", note);
  for (const auto& note : loaded.notes) fmt::print(stderr, "note: {}\n", note);
}

// The loop of `stability` and `transmissibility`: a plant file (--plant) or a measured FRF
// (--frf, with --sensors and --actuators naming its channels in cell order).
struct LoopSource {
  std::string plant_path, frf_path, sensors, actuators;
  int unstable_poles = 0;
  CLI::Option* sensors_option = nullptr;
  CLI::Option* actuators_option = nullptr;
  CLI::Option* unstable_option = nullptr;

  void Add(CLI::App* cmd) {
    CLI::Option* plant =
        cmd->add_option("--plant", plant_path, "plant JSON file (metabeam.statespace/1)");
    CLI::Option* frf = cmd->add_option(
        "--frf", frf_path,
        "measured open-loop FRF matrix (UFF58, MAT or CSV), sensors × actuators: the loop is "
        "analysed on its grid, stability by the Nyquist criterion");
    plant->excludes(frf);
    sensors_option = cmd->add_option("--sensors", sensors,
                                     "with --frf: sensor channels in cell order, comma-separated");
    actuators_option = cmd->add_option(
        "--actuators", actuators, "with --frf: actuator channels in cell order, comma-separated");
    unstable_option = cmd->add_option("--unstable-poles", unstable_poles,
                                      "with --frf: open-loop poles in the right half-plane")
                          ->capture_default_str();
  }

  std::string path() const { return frf_path.empty() ? plant_path : frf_path; }

  control::LoopPlant Load() const {
    if (plant_path.empty() && frf_path.empty())
      throw std::invalid_argument("give the plant: --plant FILE or --frf FILE.");
    if (frf_path.empty()) {
      for (const CLI::Option* o : {sensors_option, actuators_option, unstable_option}) {
        if (o->count() > 0)
          throw std::invalid_argument(fmt::format("{} needs --frf.", o->get_name()));
      }
      return control::LoopPlant(io::ReadPlantJson(plant_path));
    }
    if (unstable_poles < 0) {
      throw std::invalid_argument(
          fmt::format("--unstable-poles must be >= 0; got {}.", unstable_poles));
    }
    control::NyquistOptions options;
    options.open_loop_unstable_poles = unstable_poles;
    study::MeasuredLoop loop =
        study::ReadMeasuredLoop(frf_path, ParseNames(sensors), ParseNames(actuators), options);
    for (const auto& note : loop.notes) fmt::print(stderr, "note: {}\n", note);
    return std::move(loop.plant);
  }

  // The sizes for the resource estimates (a measured loop holds no states).
  study::ModelSize Size(const control::LoopPlant& plant) const {
    return study::SizeOfLoopPlant(plant, plant.has_state_space() ? plant_path : frf_path);
  }
};

struct ModesCommand {
  std::string project_path, json_path;

  void Add(CLI::App& app, Action& run) {
    CLI::App* cmd = app.add_subcommand(
        "modes",
        "natural frequencies, damping, modal slope differences and quasi-static gains "
        "of a project's beam model (poles and gains of a plant file)");
    cmd->add_option("project", project_path, "project file (TOML)")->required();
    cmd->add_option("--json", json_path, "also write the results as JSON");
    cmd->callback([this, &run] { run = [this] { return Run(); }; });
  }

  int Run() const {
    const io::Project project = io::ReadProject(project_path);
    CheckOutputs({json_path}, ProjectInputs(project_path, project));
    if (project.measured_plant && project.measured_plant->model == "none") {
      throw std::invalid_argument(fmt::format(
          "{}: modes needs a model: a measured plant with plant.model = \"none\" has no poles; "
          "set plant.model = \"fit\", or fit one with metabeam identify.",
          io::KeyPlace(project, "plant.model")));
    }
    if (project.measured_plant) {
      const study::ProjectPlant loaded = study::LoadProjectPlant(project);
      PrintNotes(loaded);
      fmt::print("project     {}\n", project_path);
      PrintPlantModes(loaded.plant.model(), loaded.description);
      if (!json_path.empty())
        WriteJsonFile(json_path, study::PlantModesJson(loaded.plant.model(), loaded.description));
      return kExitOk;
    }
    if (!project.beam) {
      // A plant file (e.g. identified from measured FRFs): its poles and quasi-static gain;
      // slope differences need the mode shapes of a beam model.
      const lti::Plant plant = io::ReadPlantJson(project.plant_file);
      CheckResources(study::EstimateModel(study::SizeOfPlant(plant, project.plant_file)));
      fmt::print("project     {}\n", project_path);
      PrintPlantModes(plant, project.plant_file);
      if (!json_path.empty())
        WriteJsonFile(json_path, study::PlantModesJson(plant, project.plant_file));
      return kExitOk;
    }
    CheckResources(study::EstimateModel(ProjectSize(project)));
    const study::ProjectPlant loaded = study::LoadProjectPlant(project);
    PrintNotes(loaded);
    const beam::Twin& twin = *loaded.twin;
    const int n = twin.spec.num_cells();
    fmt::print("project     {}\n", project_path);
    PrintModelLine(twin);
    fmt::print(
        "\nmodes, and the slope difference each (mass-normalized) mode imposes across each "
        "cell's ceramic (rad/kg^0.5):\n");
    fmt::print("{:>5} {:>11} {:>8} ", "mode", "f (Hz)", "zeta");
    for (int i = 1; i <= n; ++i) fmt::print(" {:>10}", fmt::format("cell {}", i));
    fmt::print("\n");
    for (int r = 0; r < twin.mechanical.num_modes(); ++r) {
      fmt::print("{:>5} {:>11.6g} {:>8.4g} ", r + 1, twin.frequencies_hz(r), twin.damping(r));
      for (int i = 0; i < n; ++i) fmt::print(" {:>+10.3e}", twin.slope_difference(r, i));
      fmt::print("\n");
    }
    PrintQuasiStaticGain(study::SummarizeQuasiStaticGain(twin.quasi_static_gain));
    if (!json_path.empty()) WriteJsonFile(json_path, study::ModesJson(twin));
    return kExitOk;
  }
};

struct ModelCommand {
  std::string project_path, out, f_hz, json_path;
  bool log = false;

  void Add(CLI::App& app, Action& run) {
    CLI::App* cmd = app.add_subcommand(
        "model",
        "build a project's beam model (or read its plant file) and write it as a plant file, "
        "or its frequency response as CSV");
    cmd->add_option("project", project_path, "project file (TOML)")->required();
    cmd->add_option("--out", out,
                    "file to write: the plant JSON (metabeam.statespace/1), or with --f-hz the "
                    "frequency response of all channels as CSV")
        ->required();
    cmd->add_option("--f-hz", f_hz, "frequency grid START:STOP:COUNT in Hz: write the response");
    cmd->add_flag("--log", log, "logarithmic grid (default linear)");
    cmd->add_option("--json", json_path, "also write the modes and gains as JSON");
    cmd->callback([this, &run] { run = [this] { return Run(); }; });
  }

  int Run() const {
    const io::Project project = io::ReadProject(project_path);
    if (f_hz.empty() && log) throw std::invalid_argument("--log needs --f-hz.");
    CheckOutputs({out, json_path}, ProjectInputs(project_path, project));
    if (project.measured_plant && project.measured_plant->model == "none") {
      throw std::invalid_argument(fmt::format(
          "{}: model needs a model: a measured plant with plant.model = \"none\" has none; set "
          "plant.model = \"fit\", or fit one with metabeam identify.",
          io::KeyPlace(project, "plant.model")));
    }
    {
      const study::ModelSize size = ProjectSize(project);
      CheckResources(f_hz.empty() ? study::EstimateModel(size)
                                  : study::EstimateFullResponse(size, ParseGridHz(f_hz, log).size(),
                                                                fmt::format("--f-hz {}", f_hz)));
    }
    const study::ProjectPlant loaded = study::LoadProjectPlant(project);
    PrintNotes(loaded);
    fmt::print("project     {}\n", project_path);
    if (loaded.twin)
      PrintModelLine(*loaded.twin);
    else
      fmt::print("plant       {}\n", loaded.description);
    const lti::Plant& plant = loaded.plant.model();
    const lti::StateSpace& ss = plant.state_space();
    if (f_hz.empty()) {
      io::WritePlantJson(plant, out);
      fmt::print("wrote       {}: {} states, {} inputs, {} outputs, with G^qs\n", out,
                 ss.num_states(), ss.num_inputs(), ss.num_outputs());
    } else {
      const lti::FrequencyGrid grid = ParseGridHz(f_hz, log);
      io::WriteFileAtomically(out, io::FormatFrfCsv(plant.FullResponse(grid)));
      fmt::print("wrote       {}: {} × {} channels at {} frequencies ({:.6g}–{:.6g} Hz)\n", out,
                 ss.num_outputs(), ss.num_inputs(), grid.size(), grid[0] / lti::kTwoPi,
                 grid[grid.size() - 1] / lti::kTwoPi);
    }
    if (!json_path.empty()) {
      WriteJsonFile(json_path, loaded.twin ? study::ModesJson(*loaded.twin)
                                           : study::PlantModesJson(plant, project.plant_file));
    }
    return kExitOk;
  }
};

struct TransmissibilityCommand {
  LoopSource source;
  std::string f_hz, out, method = "full";
  ControllerOptions controller;
  int cell = 1, ratio = 0;
  CLI::Option* ratio_option = nullptr;  // given or not: the default is the last cell
  bool log = false;

  void Add(CLI::App& app, Action& run) {
    CLI::App* cmd = app.add_subcommand(
        "transmissibility",
        "open- and closed-loop x_K/x_J of a plant file or a measured FRF, written as CSV");
    source.Add(cmd);
    controller.Add(cmd);
    cmd->add_option("--cell", cell, "excited cell J (1-based)")->capture_default_str();
    ratio_option =
        cmd->add_option("--ratio", ratio, "sensor K of x_K/x_J (default: the last cell, x_n/x_J)");
    cmd->add_option("--f-hz", f_hz,
                    "frequency grid START:STOP:COUNT in Hz (with --plant; --frf uses its grid)");
    cmd->add_flag("--log", log, "logarithmic grid (default linear)");
    cmd->add_option("--method", method, "full (LU solve) or block (block elimination)")
        ->capture_default_str();
    cmd->add_option("--out", out, "CSV file to write: f_hz,ol_re,ol_im,cl_re,cl_im")->required();
    cmd->callback([this, &run] { run = [this] { return Run(); }; });
  }

  int Run() const {
    CheckOutputs({out}, {source.path()});
    if (!source.frf_path.empty() && !f_hz.empty()) {
      throw std::invalid_argument(
          "--f-hz does not go with --frf: a measured loop is known on its own grid only, and the "
          "CSV is written there.");
    }
    if (source.frf_path.empty() && f_hz.empty())
      throw std::invalid_argument("--f-hz is required with --plant.");
    if (!source.frf_path.empty() && log) throw std::invalid_argument("--log needs --f-hz.");
    const control::LoopPlant plant = source.Load();
    const int n = plant.num_cells();
    if (cell < 1 || cell > n) {
      throw std::invalid_argument(fmt::format("--cell must be in 1…{}; got {}.", n, cell));
    }
    // Not given: the last cell, x_n/x_J.
    const int k = ratio_option->count() > 0 ? ratio : n;
    if (k < 1 || k > n)
      throw std::invalid_argument(fmt::format("--ratio must be a cell in 1…{}; got {}.", n, k));
    const auto method_enum = analysis::ClosedLoopMethodFromString(method);
    const lti::FrequencyGrid grid =
        plant.measured() ? plant.measured()->grid() : ParseGridHz(f_hz, log);
    CheckResources(study::EstimateTransmissibility(source.Size(plant), grid.size(),
                                                   plant.measured()
                                                       ? fmt::format("--frf {}", source.frf_path)
                                                       : fmt::format("--f-hz {}", f_hz)));
    const control::ResonantBankSpec spec = controller.Spec(n);
    const control::ControllerBank bank =
        controller.Named([&] { return control::MakeResonantBank(plant, spec); });
    const study::LoopStability loop =
        controller.Named([&] { return study::AnalyzeLoop(plant, bank); });
    fmt::print("verdict: {}\n{}\n", loop.stability.message, GainLimitLine(loop.limit));
    if (!loop.stability.decided) {
      return ReportUnstable(fmt::format(
          "the measured grid cannot decide the closed loop's stability ({}); extend the grid or "
          "measure more points before trusting a closed-loop response.",
          loop.stability.reason));
    }
    if (!loop.stability.stable) {
      return ReportUnstable(fmt::format(
          "the closed loop is {}; an unstable loop has no steady-state transmissibility (lower "
          "--gain or flip --sign).",
          loop.stability.message));
    }
    // Written piece by piece: a long grid costs time, not memory.
    controller.Named([&] {
      study::WriteTransmissibilityCsv(plant, bank, grid, cell - 1, k - 1, method_enum, out);
    });
    fmt::print("wrote {}: x{}/x{} at {} frequencies ({:.6g}–{:.6g} Hz)\n", out, k, cell,
               grid.size(), grid[0] / lti::kTwoPi, grid[grid.size() - 1] / lti::kTwoPi);
    return kExitOk;
  }
};

struct StabilityCommand {
  LoopSource source;
  std::string json_path;
  ControllerOptions controller;
  int poles = 8;

  void Add(CLI::App& app, Action& run) {
    CLI::App* cmd = app.add_subcommand(
        "stability",
        "closed-loop verdict and the largest stable gain of a plant file (closed-loop poles) or "
        "of a measured FRF (generalized Nyquist criterion)");
    source.Add(cmd);
    controller.Add(cmd);
    cmd->add_option("--poles", poles, "how many poles nearest the imaginary axis to print")
        ->capture_default_str();
    cmd->add_option("--json", json_path, "also write the results as JSON");
    cmd->callback([this, &run] { run = [this] { return Run(); }; });
  }

  int Run() const {
    if (poles < 0) throw std::invalid_argument(fmt::format("--poles must be >= 0; got {}.", poles));
    CheckOutputs({json_path}, {source.path()});
    const control::LoopPlant plant = source.Load();
    const control::ResonantBankSpec spec = controller.Spec(plant.num_cells());
    const control::ControllerBank bank =
        controller.Named([&] { return control::MakeResonantBank(plant, spec); });
    CheckResources(study::EstimateLoop(source.Size(plant)));
    const study::LoopStability loop =
        controller.Named([&] { return study::AnalyzeLoop(plant, bank); });
    const control::StabilityReport& report = loop.stability;
    fmt::print("verdict: {}\n", report.message);
    if (!plant.has_state_space()) {
      fmt::print(
          "method: generalized Nyquist criterion on {} measured frequencies ({} "
          "open-loop unstable poles declared)\n",
          plant.measured()->num_frequencies(), plant.nyquist_options().open_loop_unstable_poles);
    }
    const int shown = std::min<int>(poles, static_cast<int>(report.poles.size()));
    if (plant.has_state_space()) {
      fmt::print("closed-loop poles with the largest real parts ({} of {}):\n", shown,
                 report.poles.size());
    }
    if (plant.has_state_space()) {
      fmt::print("{:>14} {:>15}    {:>13}   {:>14}\n", "Re (1/s)", "Im (rad/s)", "frequency",
                 "damping");
      for (int i = 0; i < shown; ++i) fmt::print("{}\n", FormatPole(report.poles[i]));
    }
    fmt::print("{}\n", GainLimitLine(loop.limit));
    fmt::print("quasi-static gains G_ii^qs (V/V):");
    for (int i = 0; i < static_cast<int>(loop.limit.qs_gain.size()); ++i)
      fmt::print(" {:.6g}", loop.limit.qs_gain[i]);
    fmt::print("\n");
    if (!json_path.empty()) WriteJsonFile(json_path, study::StabilityJson(loop));
    return kExitOk;
  }
};

// The paper's §4 mechanism: x_k/x_1 = 1/D_k, D_k = α_k − c β_k (docs/theory.md §5).
struct DecomposeCommand {
  LoopSource source;
  std::string project_path, f_hz, out;
  ControllerOptions controller;
  int ratio = 0;
  CLI::Option* ratio_option = nullptr;
  bool log = false;

  void Add(CLI::App& app, Action& run) {
    CLI::App* cmd = app.add_subcommand(
        "decompose",
        "the α/β/D decomposition of x_K/x_1 (x_K/x_1 = 1/D, D = α − C β; paper §4) of a plant "
        "file, a measured FRF or a project's plant, written as CSV");
    CLI::Option* project =
        cmd->add_option("project", project_path, "project file (TOML) whose plant to use");
    source.Add(cmd);
    project->excludes(cmd->get_option("--plant"));
    project->excludes(cmd->get_option("--frf"));
    controller.Add(cmd);
    ratio_option = cmd->add_option("--ratio", ratio, "sensor K of x_K/x_1, 2…n (default: n)");
    cmd->add_option("--f-hz", f_hz,
                    "frequency grid START:STOP:COUNT in Hz (default: a project's analysis grid; "
                    "--frf uses its own grid)");
    cmd->add_flag("--log", log, "logarithmic grid (default linear)");
    cmd->add_option("--out", out,
                    "CSV file to write: f_hz,alpha_re,alpha_im,beta_re,beta_im,d_re,d_im")
        ->required();
    cmd->callback([this, &run] { run = [this] { return Run(); }; });
  }

  int Run() const {
    std::vector<std::string> inputs = {source.path()};
    std::optional<io::Project> project;
    if (!project_path.empty()) {
      project = io::ReadProject(project_path);
      inputs = ProjectInputs(project_path, *project);
    }
    CheckOutputs({out}, inputs);
    if (!f_hz.empty() && (!source.frf_path.empty() || (project && project->measured_plant))) {
      throw std::invalid_argument(
          "--f-hz does not go with a measured FRF: a measured loop is known on its own grid "
          "only, and the CSV is written there.");
    }
    if (log && f_hz.empty()) throw std::invalid_argument("--log needs --f-hz.");
    if (!project && source.frf_path.empty() && f_hz.empty())
      throw std::invalid_argument("--f-hz is required with --plant.");
    std::optional<control::LoopPlant> loaded;
    if (project) {
      for (const CLI::Option* o :
           {source.sensors_option, source.actuators_option, source.unstable_option}) {
        if (o->count() > 0) {
          throw std::invalid_argument(fmt::format(
              "{} needs --frf; a project names its channels in [plant].", o->get_name()));
        }
      }
      CheckResources(study::EstimateModel(ProjectSize(*project)));
      study::ProjectPlant p = study::LoadProjectPlant(*project);
      for (const auto& note : p.notes) fmt::print(stderr, "note: {}\n", note);
      loaded = std::move(p.plant);
    } else {
      loaded = source.Load();
    }
    const control::LoopPlant& plant = *loaded;
    const int n = plant.num_cells();
    if (n < 2) {
      throw std::invalid_argument(
          fmt::format("decompose needs at least 2 cells; the plant has {}.", n));
    }
    const int k = ratio_option->count() > 0 ? ratio : n;
    if (k < 2 || k > n)
      throw std::invalid_argument(fmt::format("--ratio must be a cell in 2…{}; got {}.", n, k));
    const lti::FrequencyGrid grid =
        plant.measured()
            ? plant.measured()->grid()
            : (f_hz.empty() ? study::ProjectGrid(*project, plant) : ParseGridHz(f_hz, log));
    CheckResources(study::EstimateTransmissibility(
        project ? ProjectSize(*project) : source.Size(plant), grid.size(),
        f_hz.empty() ? std::string("the analysis grid") : fmt::format("--f-hz {}", f_hz)));
    const control::ControllerBank bank =
        controller.Named([&] { return control::MakeResonantBank(plant, controller.Spec(n)); });
    const study::LoopStability loop =
        controller.Named([&] { return study::AnalyzeLoop(plant, bank); });
    fmt::print("verdict: {}\n{}\n", loop.stability.message, GainLimitLine(loop.limit));
    if (!loop.stability.decided || !loop.stability.stable) {
      return ReportUnstable(fmt::format(
          "the closed loop is {}; x_k/x_1 = 1/D_k is a steady-state ratio only for a stable loop "
          "(lower --gain or flip --sign).",
          loop.stability.decided ? loop.stability.message : "undecided on the measured grid"));
    }
    const analysis::Decomposition d =
        controller.Named([&] { return analysis::Decompose(plant.LoopResponse(grid), bank); });
    io::WriteFileAtomically(out, io::FormatDecompositionCsv(d, k - 1));
    if (!d.has_beta()) {
      fmt::print(
          "note: cells 2…{} have different controllers, so β_k is not defined (C2 ≠ c I); the "
          "columns cbeta_re, cbeta_im hold the controllers' term (Cβ)_k = α_k − D_k instead\n",
          n);
    }
    fmt::print("wrote {}: α, β and D of x{}/x1 at {} frequencies ({:.6g}–{:.6g} Hz)\n", out, k,
               grid.size(), grid[0] / lti::kTwoPi, grid[grid.size() - 1] / lti::kTwoPi);
    return kExitOk;
  }
};

}  // namespace

void AddModelCommands(CLI::App& app, Action& run) {
  // The command objects live as long as the program: their options are bound to their members.
  static ModesCommand modes;
  static ModelCommand model;
  modes.Add(app, run);
  model.Add(app, run);
}

void AddLoopCommands(CLI::App& app, Action& run) {
  static TransmissibilityCommand transmissibility;
  static StabilityCommand stability;
  static DecomposeCommand decompose;
  transmissibility.Add(app, run);
  stability.Add(app, run);
  decompose.Add(app, run);
}

}  // namespace metabeam::cli
