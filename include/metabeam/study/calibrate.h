#pragma once
/// @file
/// What `metabeam calibrate` computes: a beam-model project calibrated against a measured
/// open-loop FRF matrix (sysid/calibration.h), as a complete project file, a JSON report and
/// the twins before and after for the report's figures.

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "metabeam/beam/twin.h"
#include "metabeam/io/project.h"
#include "metabeam/lti/frequency_response.h"
#include "metabeam/sysid/calibration.h"

namespace metabeam::study {

/// The request.
struct CalibrateRequest {
  std::string measured;  ///< the measured file (UFF58/58b, MAT, CSV)
  /// Channel names in cell order (empty: the file's outputs and inputs in their order), as
  /// plant.sensors and plant.actuators of a measured project.
  std::vector<std::string> sensors, actuators;
  std::vector<std::string> free;  ///< empty: sysid::DefaultFreeGroups()
  /// Bounds in file units, "KEY=LO:HI" each (e.g. "beam.thickness_mm=1.8:2.2").
  std::vector<std::string> bounds;
  /// The file the calibrated project will be written to: its folder anchors the relative
  /// paths inside it.
  std::string out;
  /// "calibrated against FILE on DATE": the date (YYYY-MM-DD); empty: today (UTC).
  std::string date;
  /// The command that made the calibration, written into the project's header so that it can
  /// be made again (empty: none written).
  std::string command;
  sysid::CalibrationOptions options;
};

/// The outcome.
struct Calibration {
  sysid::CalibrationResult result;
  io::Project project;     ///< the project as read
  io::Project calibrated;  ///< with the calibrated beam model
  std::string text;        ///< the calibrated project file
  /// The twins of the start and the calibrated model (always set by CalibrateProject).
  std::optional<beam::Twin> start_twin, calibrated_twin;
  lti::FrequencyResponse measured;  ///< the selected channels, in cell order
  /// Whether the file held coherence, which then weighted the bins (sysid::CoherenceWeights).
  bool coherence_weighted = false;
  std::vector<std::string> notes;  ///< what the readers assumed, one line each
};

/// Today's date in UTC, YYYY-MM-DD (the default of CalibrateRequest::date).
std::string TodayUtc();

/// Parses "KEY=LO:HI" (file units) into a bound in SI units.
/// @throws std::invalid_argument naming the text.
sysid::ParameterBound ParseBound(const std::string& text);

/// Calibrates the project's beam model against the measurement.
/// @throws std::invalid_argument if the project has no [beam] (naming plant.file or plant.frf),
///         the measurement's channels do not match the cells, the file holds another kind of
///         data, or the free parameters or bounds are wrong.
Calibration CalibrateProject(const io::Project& project, const CalibrateRequest& request);

/// The JSON report (`calibrate --json`): format "metabeam.calibration/1".
nlohmann::json CalibrationJson(const Calibration& calibration, const CalibrateRequest& request);

}  // namespace metabeam::study
