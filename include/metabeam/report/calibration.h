#pragma once
/// @file
/// The report of a calibration (`metabeam calibrate --report DIR`): the measured FRFs against
/// the twin before and after, the modes, the MAC matrix, the residual per entry, the parameters
/// with their uncertainty and their correlation, as one self-contained HTML page with the JSON
/// report beside it.

#include <string>
#include <vector>

#include "metabeam/report/report.h"
#include "metabeam/study/calibrate.h"

namespace metabeam::report {

/// The figures, in order: the collocated FRFs G_ii measured, before and after; the transfer
/// FRFs G_i1 the same way; the modal frequencies' errors against the measured resonances,
/// before and after; the MAC matrix of the calibrated modes against the measured resonances;
/// the RMS log error of every entry, before and after; the parameters' changes with their
/// standard uncertainty; the correlation matrix.
Figures BuildCalibrationFigures(const study::Calibration& calibration);

/// The tables: the parameters, the modes, the warnings, the RMS log error per entry.
std::vector<Table> BuildCalibrationTables(const study::Calibration& calibration);

/// The MAC of every calibrated model mode inside the measured band (rows) against every
/// measured resonance (columns), with the modes' numbers.
struct MacMatrix {
  std::vector<int> modes;
  Eigen::MatrixXd mac;
};
MacMatrix CalibrationMac(const study::Calibration& calibration);

/// Writes report.html and calibration.json into `dir` (WriteReportFolder: checked first,
/// swapped in at once, `inputs` protected).
/// @throws std::invalid_argument naming the path.
WrittenReport WriteCalibrationReport(const study::Calibration& calibration,
                                     const study::CalibrateRequest& request, const std::string& dir,
                                     const std::string& plotly_js,
                                     const std::vector<std::string>& inputs);

}  // namespace metabeam::report
