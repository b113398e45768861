#pragma once
/// @file
/// The main job of `metabeam run`: a project analysed end to end, every result a report shows
/// (seed paper §3): the plant, stability limits, a design at each target, the closed-loop
/// bandgaps and their metrics, the effect of gain and damping, which cells matter, and the
/// sampled-data experiment against its prediction.

#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "metabeam/analysis/design.h"
#include "metabeam/analysis/design_analysis.h"
#include "metabeam/analysis/graded.h"
#include "metabeam/beam/twin.h"
#include "metabeam/control/loop_plant.h"
#include "metabeam/control/stability.h"
#include "metabeam/io/project.h"
#include "metabeam/lti/frequency_response.h"
#include "metabeam/lti/plant.h"
#include "metabeam/study/paper.h"
#include "metabeam/sysid/experiment.h"

namespace metabeam::study {

/// What RunStudy does beyond the project file, and whom it tells.
struct StudyOptions {
  /// Called at the start of each stage with a line such as "design at f_c = 500 Hz".
  std::function<void(const std::string&)> progress;
  /// The gain sweep: fractions of the true gain limit at the project's ζ (the paper's gain
  /// figure spans low gain to near instability; assumption).
  std::vector<double> gain_fractions = {0.1, 0.25, 0.5, 0.75, 0.95};
  /// The damping sweep at the project's gains (the paper's ζ figure; assumption).
  std::vector<double> zetas = {0.02, 0.05, 0.1, 0.2, 0.4};
  /// The design helper's margin and damping search range (fc_hz, the band, the signs and the
  /// bandgap options are set per target from the project): analysis::DesignGoal's defaults.
  analysis::DesignGoal design;
  /// Run the sampled-data experiment ([digital], [excitation], [estimation]).
  bool experiment = true;
  /// With the experiment, also run it with the base excited (a shaker at the clamp, the tip/base
  /// transmissibility from the accelerometers; docs/theory.md §8.6) when [excitation] drives an
  /// actuator and the plant has the base and tip channels (a beam model).
  bool base_experiment = true;
  /// Run the analyses behind the paper's explanations (study/paper.h).
  bool paper = true;
  /// The wide band of the graded-against-uniform comparison, × the project's f_c (assumption:
  /// 0.7–1.4, about twice the width of [analysis] band; docs/theory.md §6.9).
  std::pair<double, double> graded_band = {0.7, 1.4};
};

/// The design at one target of [analysis] targets_hz and what it achieves.
struct TargetStudy {
  double fc_hz = 0.0;
  bool stable = false;  ///< a stable design exists (else `message` says why, nothing else is set)
  std::string message;
  analysis::DesignStatus status = analysis::DesignStatus::kNoStableDesign;
  analysis::DesignChoice design;       ///< laws, ζ, gains, margin, metrics; curves kept
  control::StabilityReport stability;  ///< closed-loop poles of the design
  analysis::CellImportance cells;      ///< each controller switched off in turn
  std::vector<int> modes_near;         ///< modes nearest f_c (0-based; beam model only)
  /// The chosen ζ lies on a bound of the search range: the optimum may lie beyond it.
  bool zeta_at_bound = false;
};

/// One curve of the gain or damping sweep.
struct SweepCurve {
  double value = 0.0;  ///< the gain fraction of the limit, or ζ
  double gain = 0.0;   ///< the gain g (V/V) of cell 1
  bool stable = false;
  Eigen::VectorXd attenuation_db;  ///< A(ω) of x_n/x_e (stable only)
  analysis::BandgapMetrics metrics;
};

/// The wall time of one stage of RunStudy.
struct StageTime {
  std::string stage;
  double seconds = 0.0;
};

/// The measured closed loop ([measured] closed_loop) against its prediction from the plant
/// with the project's controllers (seed paper Fig. 5).
struct ClosedLoopComparison {
  std::string file;
  /// The frequencies compared (the file's, inside band_hz), Hz.
  Eigen::VectorXd f_hz;
  /// The sensors' response to d at the excited cell's actuator (F×n): measured and predicted.
  Eigen::MatrixXcd measured, predicted;
  /// x_n/x_e from both.
  Eigen::VectorXcd measured_ratio, predicted_ratio;
  /// Per sensor (n entries) then x_n/x_e (the last entry): the RMS and the largest |dB error|,
  /// 20 log10 |predicted/measured|, over the band.
  Eigen::VectorXd rms_db_error, max_db_error;
  std::pair<double, double> band_hz;
  std::string note;  ///< how the band was chosen
};

/// The tip/base transmissibility a_tip/a_b on the study's grid (docs/theory.md §5.4), for a
/// plant with the base and tip channels: without control, with the project's controller and
/// with each target's design.
struct TipStudy {
  Eigen::VectorXcd open;
  Eigen::VectorXcd project;  ///< empty when the project's controller is unstable
  /// Per target of Study::targets: a_tip/a_b with its design (empty without a stable design),
  /// and the attenuation metrics of it against `open` at the target's f_c.
  std::vector<Eigen::VectorXcd> targets;
  std::vector<analysis::BandgapMetrics> metrics;
};

/// Everything a report shows.
struct Study {
  Study(io::Project project_in, control::LoopPlant plant_in, control::ControllerBank bank_in)
      : project(std::move(project_in)), plant(std::move(plant_in)), bank(std::move(bank_in)) {}

  io::Project project;
  /// The plant: a state-space model, or a measured response (then the poles, the modes and the
  /// experiment are left out, and `notes` says so).
  control::LoopPlant plant;
  /// What the run decided that a reader should know, one line each (the plant's notes, what
  /// was skipped and why).
  std::vector<std::string> notes;
  std::optional<ClosedLoopComparison> measured_closed_loop;
  std::optional<beam::Twin> twin;  ///< set for a beam model
  std::string plant_description;
  lti::FrequencyGrid grid;  ///< the [analysis] grid, or a measured plant's grid
  /// The modes: natural frequencies and damping of the beam model, or the plant's poles as
  /// modes (oscillatory pairs and real poles, by frequency) for a plant file.
  Eigen::VectorXd mode_hz, mode_zeta;
  Eigen::VectorXcd open_loop_poles;

  /// The project's own controller ([controller]): verdict, gain limit, transmissibility.
  control::ControllerBank bank;
  analysis::DesignAnalysis baseline;
  /// The loop on the grid without and with the project's controller: G (sensors × actuators)
  /// and the closed loop y = (I + G C)⁻¹ G d, d injected at the actuators.
  lti::FrequencyResponse loop_open, loop_closed;

  std::vector<TargetStudy> targets;  ///< [analysis] targets_hz, high to low
  /// The design goal every target started from (StudyOptions::design): its margin and damping
  /// range; fc_hz, the band and the signs were set per target.
  analysis::DesignGoal design_goal;

  /// The sweeps, at the project's f_c.
  std::vector<SweepCurve> gain_sweep, damping_sweep;
  double sweep_gain_limit = 0.0;  ///< the true limit of cell 1 at the project's ζ

  /// The mechanism, the per-cell gain study, the high-pass dip and the trend (study/paper.h).
  PaperStudy paper;
  /// A graded array against the best uniform design for StudyOptions::graded_band (unset when
  /// the project's controller has a zero gain, whose direction grades nothing).
  std::optional<analysis::GradedComparison> graded;

  /// a_tip/a_b without and with control (a plant with the base and tip channels).
  std::optional<TipStudy> tip;

  /// The experiment, if run: with the beam model's modes to modes.cutoff_factor × f_s.
  std::optional<sysid::ExperimentResult> experiment;
  std::string experiment_message;  ///< why it was not run, or was unstable
  /// The same experiment with the base excited (StudyOptions::base_experiment), at the base's
  /// default amplitude; unset when [excitation] already drives the base.
  std::optional<sysid::ExperimentResult> base_experiment;
  std::string base_experiment_message;  ///< why it was not run, or was unstable

  std::vector<StageTime> timings;
};

/// Runs the whole study of `project`. A target without a stable design, an unstable project
/// controller or an unstable digital loop are outcomes recorded in the Study, not errors.
/// @throws std::invalid_argument for a project that cannot be analysed (e.g. the excitation is
///         the last cell, or the experiment's spec does not fit the plant), naming the file and
///         the field; std::runtime_error for a computation that fails (e.g. a closed-loop pole
///         on the grid).
Study RunStudy(const io::Project& project, const StudyOptions& options = {});

/// The base-excited experiment of a study: the project's own when [excitation] drives the base,
/// else the run's shaker experiment (Study::base_experiment); null when neither ran stable.
const sysid::ExperimentResult* BaseExcitedExperiment(const Study& s);

/// The number of stages RunStudy announces through StudyOptions::progress for `project` (the
/// experiment counted when asked for and the plant has a model; it is skipped, uncounted, when
/// the project's controller turns out unstable).
int StudyStageCount(const io::Project& project, const StudyOptions& options);

/// Checks that each of the project's targets has grid points in its depth window and band
/// (else its metrics do not exist). @throws std::invalid_argument naming the target.
void CheckTargetsOnGrid(const io::Project& project, const lti::FrequencyGrid& grid);

/// Compares the measured closed loop in `path` (outputs: the plant's sensors, matched by name;
/// one input, or the one named as the excited cell's actuator) with the prediction
/// y = (I + G C)⁻¹ G e_j from `plant` and `bank` on the file's grid (a measured plant's grid
/// must be the file's). The band is the whole file's grid.
/// @throws std::invalid_argument naming the file and the channel if the channels do not
///         match, the grids differ or a value is not finite.
ClosedLoopComparison CompareClosedLoop(const std::string& path, const control::LoopPlant& plant,
                                       const control::ControllerBank& bank, int excitation);

}  // namespace metabeam::study
