#pragma once
/// @file
/// What `metabeam simulate` and `export` compute: the sampled-data experiment of the seed paper
/// (§2.6) on the project's plant (the FPGA's controllers, a signal at one actuator, Welch H1
/// estimation, the comparison with the digital and the continuous predictions), and the
/// controller bank as the firmware takes it.

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "metabeam/control/controller_bank.h"
#include "metabeam/digital/excitation.h"
#include "metabeam/digital/export.h"
#include "metabeam/io/project.h"
#include "metabeam/study/project_plant.h"
#include "metabeam/sysid/experiment.h"

namespace metabeam::study {

/// What `simulate` may change of the project's [excitation] (unset: the project's value).
struct SimulateOptions {
  std::optional<double> duration_s;
  std::optional<double> amplitude_v;  ///< V at an actuator, m/s² at the base
  std::optional<digital::ExcitationKind> kind;
  /// Where the excitation enters. A change of input without an amplitude takes that input's
  /// default amplitude (the project's is in the other unit).
  std::optional<digital::ExcitationInput> input;
  bool record_commands = false;  ///< keep every command (for a time series)
  /// @throws std::invalid_argument naming the field unless duration_s and amplitude_v, where
  ///         given, are finite and > 0.
  void Validate() const;
};

/// The experiment ready to run: the project as the experiment needs it (modes up to
/// modes.cutoff_factor × f_s), its spec, plant and controllers.
struct SimulationSetup {
  io::Project project;           ///< modes kept up to modes.cutoff_factor × f_s
  sysid::ExperimentSpec spec;    ///< the project's, with the options applied
  ProjectPlant loaded;           ///< the plant the experiment runs on
  control::ControllerBank bank;  ///< the project's controllers for that plant
};

/// Builds the experiment of `project` with `options` applied.
/// @throws std::invalid_argument naming the field or key (SimulateOptions::Validate, the
///         experiment's spec, excitation.cell) for bad values.
SimulationSetup PrepareSimulation(const io::Project& project, const SimulateOptions& options);

/// Runs it. An unstable digital loop is an outcome: ExperimentResult::stable() is false and
/// nothing but the stability is set.
sysid::ExperimentResult RunSimulation(const SimulationSetup& setup);

/// The largest coefficient error and pole displacement over the quantized biquads
/// (digital::QuantizationReport of each cell).
struct QuantizationSummary {
  double max_coefficient_error = 0.0, max_pole_displacement = 0.0;
};
/// The worst of ExperimentResult::quantization over the cells (zeros if it is empty).
QuantizationSummary SummarizeQuantization(const sysid::ExperimentResult& r);

/// `estimated.csv`: f_hz, then per cell re_k, im_k, coherence_k of the estimated x_k/x_e.
std::string EstimatedCsv(const sysid::ExperimentResult& r);
/// `predicted.csv`: f_hz, then per cell the digital and the continuous predictions (re, im).
std::string PredictedCsv(const sysid::ExperimentResult& r);
/// `time_series.csv`: t_s, the injected signal (d_v, or with the base excited the base
/// acceleration a_base_ms2), the sensors and the commands.
std::string TimeSeriesCsv(const digital::SimulationRecord& rec, bool base = false);
/// `tip.csv` (base excitation only): f_hz, the estimated a_tip/a_base (re, im, coherence), the
/// digital and the continuous predictions and the continuous open loop (re, im each).
/// @throws std::invalid_argument if the experiment did not excite the base.
std::string TipCsv(const sysid::ExperimentResult& r);
/// The JSON `simulate --json` writes.
nlohmann::json ExperimentJson(const sysid::ExperimentResult& r, const sysid::ExperimentSpec& spec);

/// The project's controller bank exported at [digital]'s rate, method, delay and formats.
digital::ControllerExport ExportProjectBank(const io::Project& project, const ProjectPlant& loaded);
/// The export of any bank with the project's [digital] settings (sampling rate, discretization,
/// delay, fixed-point formats), its source the project file.
/// @throws std::invalid_argument as digital::MakeControllerExport.
digital::ControllerExport ExportBank(const io::Project& project,
                                     const control::ControllerBank& bank);

}  // namespace metabeam::study
