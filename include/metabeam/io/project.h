#pragma once
/// @file
/// Project files (TOML): what `metabeam run` reads. docs/project-file.md lists every key.
///
/// A project names its plant in one of three ways, exactly one of which must be present:
///
/// ```toml
/// [plant]
/// file = "ideal_plant.json"      # a metabeam.statespace/1 plant, relative to the project file
/// ```
/// or a measured open-loop FRF matrix (docs/measured-data.md):
/// ```toml
/// [plant]
/// frf = "rig/open_loop.uff"     # UFF58/58b, MAT or CSV: sensors × actuators
/// sensors = ["Vs1", "Vs2"]      # cell order (default: the file's outputs in order)
/// actuators = ["Va1", "Va2"]    # (default: the file's inputs in order)
/// model = "none"                # or "fit": vector fit a state-space model first
/// ```
/// or describes the beam model (beam/beam_spec.h; file units in the key names, SI in the struct):
/// ```toml
/// [beam]                        # the host beam (docs/theory.md §10)
/// length_mm = 400.0
/// [cells]                       # count + pitch_mm + first_center_mm, or centers_mm = [...]
/// count = 7
/// [patch.laminate]              # also [patch], [patch.ceramic], [patch.bond]
/// width_mm = 13.0
/// [damping]                     # also [electrical], [electrical.*], [mesh], [modes]
/// zeta = 0.01
/// ```
/// followed in both forms by
/// ```toml
/// [controller]
/// law = "resonant_low_pass"     # the only law so far (paper §2.5)
/// fc_hz = 500.0                 # targeted frequency f_c, Hz
/// zeta = 0.1                    # controller damping ζ_c
/// gain_fraction = 0.5           # g_i = gain_fraction / |G_ii^qs|  (or give `gain`)
/// # gain = 4.0                  # absolute gain g, V/V, the same for every cell
/// sign = "auto"                 # "auto" (σ_i = −sign G_ii^qs), or +1 / −1
///
/// [analysis]
/// f_start_hz = 1.0
/// f_stop_hz = 2000.0
/// points = 4000
/// spacing = "log"               # or "linear"
/// excitation = 1                # the excited cell (1-based)
/// window = [0.85, 1.3]          # search window for the depth, × f_c
/// band = [0.9, 1.25]            # band of the mean attenuation, × f_c
/// ```
/// Every other key is optional; defaults are those shown, from docs/theory.md §6 and §10, and for
/// the beam model those of `beam::BeamSpec::Seed()`. The tables [cells], [patch], [damping],
/// [electrical], [mesh] and [modes] are allowed only with [beam]. Unknown keys and tables are
/// errors. The beam's `modes.frequency_of_interest_hz` is `analysis.f_stop_hz`.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "metabeam/analysis/bandgap.h"
#include "metabeam/analysis/design.h"
#include "metabeam/beam/beam_spec.h"
#include "metabeam/control/resonant_bank.h"
#include "metabeam/lti/frequency_grid.h"
#include "metabeam/sysid/experiment.h"

namespace metabeam::io {

/// The [controller] table: the law and the bank relative to the plant (resonant_bank.h holds
/// the defaults and their sources).
struct ControllerConfig {
  std::string law = "resonant_low_pass";
  control::ResonantBankSpec bank;
};

/// The [analysis] table.
struct AnalysisConfig {
  double f_start_hz = 1.0;    ///< docs/theory.md §10
  double f_stop_hz = 2000.0;  ///< docs/theory.md §10
  int points = 4000;          ///< docs/theory.md §10
  bool log_spacing = true;    ///< docs/theory.md §10
  int excitation = 1;         ///< 1-based cell; the paper excites actuator 1 (§2.5)
  double window_lo = analysis::BandWindow{}.window_lo;  ///< depth search window (BandWindow)
  double window_hi = analysis::BandWindow{}.window_hi;
  double band_lo = analysis::BandWindow{}.band_lo;  ///< band of the mean attenuation, × f_c
  double band_hi = analysis::BandWindow{}.band_hi;
  /// Design targets f_c, high to low (docs/theory.md §10: between and near modes, as the paper's
  /// bandgap figure).
  std::vector<double> targets_hz = {500.0, 250.0, 120.0, 40.0};
  /// Band thresholds, dB (analysis::BandThresholds).
  std::vector<double> thresholds_db = analysis::BandThresholds::Default();
  /// Closed-loop poles inside a band with less damping invalidate it
  /// (analysis::BandThresholds::kLightDamping).
  double light_damping = analysis::BandThresholds::kLightDamping;
  /// The depth window and the band of this table, × f_c.
  analysis::BandWindow window() const { return {window_lo, window_hi, band_lo, band_hi}; }
};

/// [plant] frf = "...": a plant known by its measured open-loop FRF matrix.
struct MeasuredPlantConfig {
  /// The FRF file (UFF58/58b, MAT or CSV), resolved against the project's folder.
  std::string frf;
  /// The sensor and actuator channel names in cell order; empty: the file's outputs and inputs
  /// in their order.
  std::vector<std::string> sensors, actuators;
  /// "none": analyse on the measured grid with no model; "fit": vector fit a model first.
  std::string model = "none";
  /// Open-loop poles of G C in the right half-plane (a structure on a rig: none).
  int unstable_poles = 0;
};

/// [measured]: measurements to compare the predictions with.
struct MeasuredConfig {
  /// The sensors' response to the disturbance injected at [analysis] excitation's actuator
  /// with the project's controllers on, resolved against the project's folder; empty: none.
  std::string closed_loop;
};

/// [calibration]: where a calibrated beam model came from (`metabeam calibrate` writes it;
/// docs/calibration.md). Allowed only with [beam]; it changes no number, it names the source.
struct CalibrationSource {
  /// The measured FRF file, resolved against the project's folder.
  std::string measured;
  std::string date;               ///< YYYY-MM-DD
  std::vector<std::string> free;  ///< the free parameters' keys
  double sigma = 0.0;             ///< the RMS log misfit at the solution (0: not given)
};

/// A parsed project.
/// [design]: what `run` and `design` design for, beyond [analysis]. Unset keys keep
/// analysis::DesignGoal's defaults (its table names their sources).
struct DesignConfig {
  std::optional<double> margin;                              ///< fraction of the true gain limit
  std::optional<std::pair<double, double>> zeta_range;       ///< [ζ_min, ζ_max]
  std::optional<double> max_spillover_db;                    ///< +inf: no limit
  std::optional<std::pair<double, double>> spillover_range;  ///< × f_c
  bool operator==(const DesignConfig&) const = default;
};

/// `base` with the keys `design` sets.
analysis::DesignGoal ApplyDesignConfig(const DesignConfig& design, analysis::DesignGoal base);

struct Project {
  std::string path;  ///< the project file as given
  /// plant.file resolved against the project's folder; empty when the project has a [beam]
  /// or a measured plant.
  std::string plant_file;
  /// [plant] frf: a measured plant (then plant_file is empty and beam unset).
  std::optional<MeasuredPlantConfig> measured_plant;
  MeasuredConfig measured;
  /// [calibration]: set when the beam model was calibrated against a measurement.
  std::optional<CalibrationSource> calibration;
  /// The beam model, in SI units, validated (`BeamSpec::Validate()`); unset when the project
  /// names a plant file. `modes.frequency_of_interest_hz` is `analysis.f_stop_hz`.
  std::optional<beam::BeamSpec> beam;
  ControllerConfig controller;
  AnalysisConfig analysis;
  DesignConfig design;
  /// [digital], [excitation] and [estimation]: the sampled-data experiment. Defaults: the
  /// seed's implementation (docs/theory.md §7, §10) and a 10 s log chirp at actuator 1; with a
  /// [beam], the amplifier limits of electrical.actuator_amplifier (output within the patch
  /// limits, biased at the middle). `fc_hz` is controller.fc_hz.
  sysid::ExperimentSpec experiment;
  /// The line of every key given in the file, by its full name ("analysis.points",
  /// "cells.count"), for messages about values found wrong after parsing (KeyPlace).
  std::map<std::string, int> key_lines;
};

/// "seed.toml:93" for a key given on line 93 of the project file, or "seed.toml" for a key
/// left at its default.
std::string KeyPlace(const Project& project, const std::string& key);

/// Whether `text` is a calendar date YYYY-MM-DD (a real day: months 01–12, days in the month,
/// 29 February in leap years only), the form of calibration.date.
bool IsIsoDate(const std::string& text);

/// Parses project text; `source` names the file in messages and anchors relative paths.
/// @throws std::invalid_argument naming the key, its line, the value and what was expected,
///         e.g. "seed.toml:12: controller.zeta must be > 0; got -0.1.". A beam model that fails
///         `BeamSpec::Validate()` is reported at the line of the offending key, or of the
///         nearest key or table that set it (e.g. cells.pitch_mm for a centre computed from it).
Project ParseProject(const std::string& text, const std::string& source);
/// Reads a project file. @throws std::invalid_argument as ParseProject or if unreadable.
Project ReadProject(const std::string& path);

/// The frequency grid of an [analysis] table: `points` points from f_start_hz to f_stop_hz,
/// logarithmic or linear (Hz on the way in, rad/s in the grid).
lti::FrequencyGrid AnalysisGrid(const AnalysisConfig& analysis);

/// The bandgap metric options of an [analysis] table (window, thresholds, light damping) for a
/// target f_c in Hz.
analysis::BandgapOptions BandgapOptionsFor(const AnalysisConfig& analysis, double fc_hz);

/// The design goal of an [analysis] table at a target f_c (Hz): `base` (margin, damping range,
/// per-cell search) with fc_hz, the loop signs σ_i, the bandgap options (BandgapOptionsFor) and
/// the objective's band [band_lo·f_c, band_hi·f_c] Hz set. What `run` and `design` both design
/// for; DesignGoal::Validate checks it when it is used.
analysis::DesignGoal DesignGoalFor(const AnalysisConfig& analysis, analysis::DesignGoal base,
                                   const Eigen::VectorXd& signs, double fc_hz);

}  // namespace metabeam::io
