// Measured FRFs: `identify` (a plant fitted by vector fitting) and `convert` (between UFF58,
// MAT and CSV).

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli_options.h"
#include "cli_output.h"
#include "commands.h"
#include "metabeam/io/frf_file.h"
#include "metabeam/io/plant_json.h"
#include "metabeam/study/budget.h"
#include "metabeam/study/identify.h"

namespace metabeam::cli {
namespace {

struct IdentifyCommand {
  std::string measured, out_path, json_path, order = "auto", weight = "uniform", outputs, inputs;
  bool symmetric = false, no_d = false, with_e = false, reduce = false;
  int max_order = sysid::VectorFitOptions{}.max_order;

  void Add(CLI::App& app, Action& run) {
    CLI::App* cmd = app.add_subcommand(
        "identify", "fit a plant to measured FRFs (UFF58, MAT or CSV) by vector fitting");
    cmd->add_option("measured", measured, "measured FRF file: .uff/.unv, .mat or .csv")->required();
    cmd->add_option("--order", order, "number of poles, or auto")->capture_default_str();
    cmd->add_option("--max-order", max_order, "largest order tried by --order auto")
        ->capture_default_str();
    cmd->add_option("--weight", weight, "uniform or inverse_magnitude")->capture_default_str();
    cmd->add_option("--outputs", outputs,
                    "the sensors to fit, e.g. Vs1,Vs2,... (default: every output)");
    cmd->add_option("--inputs", inputs,
                    "the actuators to fit, in the sensors' order (default: every input)");
    cmd->add_flag("--symmetric", symmetric, "reciprocal plant: symmetric residues");
    cmd->add_flag("--no-d", no_d, "no constant term D");
    cmd->add_flag("--e", with_e, "fit a proportional term s E (judged, not kept in the plant)");
    cmd->add_flag("--reduce", reduce,
                  "a lower-order plant: drop the residues' singular components that move no "
                  "entry by more than 5 % of the fit error (faster analyses; see "
                  "docs/frf-files.md)");
    cmd->add_option("--out", out_path, "the identified plant (JSON)")->required();
    cmd->add_option("--json", json_path, "also write the fit report as JSON");
    cmd->callback([this, &run] { run = [this] { return Run(); }; });
  }

  sysid::VectorFitOptions Options() const {
    sysid::VectorFitOptions o;
    if (order == "auto") {
      o.order = 0;
    } else {
      const double v = ParseNumber(order, "--order");
      if (v != std::floor(v) || v < 1 || v > 10000)
        throw std::invalid_argument(
            fmt::format("--order must be a positive integer or auto; got '{}'.", order));
      o.order = static_cast<int>(v);
    }
    o.max_order = max_order;
    o.weight = sysid::FitWeightFromString(weight);
    if (o.weight == sysid::FitWeight::kUser)
      throw std::invalid_argument("--weight user needs weights; use uniform or inverse_magnitude.");
    o.symmetric = symmetric;
    o.fit_d = !no_d;
    o.fit_e = with_e;
    if (reduce) o.realization_growth = sysid::VectorFitOptions::kReducedRealizationGrowth;
    return o;
  }

  int Run() const {
    const sysid::VectorFitOptions o = Options();
    CheckOutputs({out_path, json_path}, {measured});
    const study::Measurement meas =
        study::ReadMeasurement(measured, ParseNames(outputs), ParseNames(inputs));
    const io::FrfMatrix& m = meas.matrix;
    for (const auto& note : meas.notes) fmt::print(stderr, "note: {}\n", note);
    o.Validate(m.response.num_frequencies(), m.response.num_outputs(), m.response.num_inputs());
    CheckResources(study::EstimateIdentify(
        m.response.num_frequencies(), m.response.num_outputs(), m.response.num_inputs(),
        o.order > 0 ? o.order : o.max_order,
        o.order > 0 ? fmt::format("--order {}", o.order)
                    : fmt::format("--max-order {} on {} ({} frequencies)", o.max_order, measured,
                                  m.response.num_frequencies())));
    const auto& f = m.response.grid();
    const double f_lo = f[0] / lti::kTwoPi, f_hi = f[f.size() - 1] / lti::kTwoPi;
    fmt::print("measured    {}: {} {}×{}, {} points, {:.6g}–{:.6g} Hz\n", measured,
               io::ToString(m.function), m.outputs.size(), m.inputs.size(), f.size(), f_lo, f_hi);
    fmt::print(
        stderr, "fitting {} …\n",
        o.order > 0 ? fmt::format("{} poles", o.order) : std::string("with the order found"));
    const study::Identification id = study::IdentifyPlant(m, o);
    const sysid::VectorFitReport& rep = id.fit.report;
    fmt::print("fit         {} poles, {} iterations, {} in {:.2f} s\n", rep.order, rep.iterations,
               sysid::ToString(rep.status), id.seconds);
    fmt::print(
        "error       worst relative RMS error per entry {:.3g}, weighted {:.3g} ({} unstable poles "
        "flipped)\n",
        rep.worst_rms_rel_error, rep.weighted_rel_error, rep.flipped_poles);
    if (rep.noise_level > 0.0)
      fmt::print("noise       {:.3g}, estimated from the data (weighted as the fit)\n",
                 rep.noise_level);
    if (!rep.tried_orders.empty()) {
      fmt::print("orders tried ({}):\n{:>6} {:>14} {:>14}\n", sysid::ToString(rep.order_stop),
                 "poles", "weighted error", "worst entry");
      for (size_t n = 0; n < rep.tried_orders.size(); ++n) {
        fmt::print("{:>6} {:>14.4g} {:>14.4g}{}\n", rep.tried_orders[n],
                   rep.tried_weighted_errors[n], rep.tried_errors[n],
                   rep.tried_orders[n] == rep.order ? "  chosen" : "");
      }
    }
    fmt::print("poles in the band:\n{:>6} {:>14} {:>10}\n", "pole", "f (Hz)", "zeta");
    int shown = 0;
    for (const auto& [f_hz, zeta] : id.poles_in_band)
      fmt::print("{:>6} {:>14.6g} {:>10.4g}\n", ++shown, f_hz, zeta);
    if (!rep.message.empty()) fmt::print("note        {}\n", rep.message);
    if (id.quasi_static) fmt::print("quasi-static {}\n", id.quasi_static->message);
    if (rep.rank_tolerance > 0.0) {
      fmt::print(
          "realization {} states: residue components below {:.0e} of each pole's largest "
          "dropped (worst entry error {:.3g})\n",
          rep.realized_states, rep.rank_tolerance, rep.realized_worst_rms_rel_error);
    }
    io::WritePlantJson(id.plant, out_path);
    fmt::print("wrote       {} ({} states)\n", out_path, id.plant.state_space().num_states());
    if (!json_path.empty()) WriteJsonFile(json_path, study::IdentifyJson(rep));
    return kExitOk;
  }
};

struct ConvertCommand {
  std::string in_path, out_path;
  bool info = false;

  void Add(CLI::App& app, Action& run) {
    CLI::App* cmd = app.add_subcommand(
        "convert", "convert measured FRFs between UFF58, MAT and CSV (by extension), or --info");
    cmd->add_option("in", in_path, "input file: .uff/.unv, .mat or .csv")->required();
    cmd->add_option("out", out_path, "output file: .uff, .mat or .csv");
    cmd->add_flag("--info", info, "print what the input holds instead");
    cmd->callback([this, &run] { run = [this] { return Run(); }; });
  }

  int Run() const {
    if (info) {
      if (!out_path.empty()) throw std::invalid_argument("--info takes no output file.");
      fmt::print("{}", io::DescribeFrfFile(in_path));
      return kExitOk;
    }
    if (out_path.empty()) throw std::invalid_argument("convert needs an output file (or --info).");
    io::FrfFormatOf(out_path);  // reject an unknown extension before reading
    CheckOutputs({out_path}, {in_path});
    std::vector<std::string> notes;
    const io::FrfMatrix m = io::ReadFrfFile(in_path, &notes);
    for (const auto& note : notes) fmt::print(stderr, "note: {}\n", note);
    io::WriteFrfFile(m, out_path);
    fmt::print("wrote       {} ({}, {} {}×{}, {} points)\n", out_path,
               io::ToString(io::FrfFormatOf(out_path)), io::ToString(m.function), m.outputs.size(),
               m.inputs.size(), m.response.num_frequencies());
    return kExitOk;
  }
};

}  // namespace

void AddFrfCommands(CLI::App& app, Action& run) {
  static IdentifyCommand identify;
  static ConvertCommand convert;
  identify.Add(app, run);
  convert.Add(app, run);
}

}  // namespace metabeam::cli
