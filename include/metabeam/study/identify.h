#pragma once
/// @file
/// What `metabeam identify` computes: a measured FRF matrix (UFF58, MAT or CSV) fitted by
/// vector fitting, with the quasi-static gain of a charge-amplified measurement declared, as a
/// plant that every command accepts.

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "metabeam/io/frf_data.h"
#include "metabeam/lti/plant.h"
#include "metabeam/sysid/quasi_static.h"
#include "metabeam/sysid/vector_fit.h"

namespace metabeam::study {

/// A measurement read for identification: the selected channels, and the readers' notes.
struct Measurement {
  io::FrfMatrix matrix;            ///< the selected outputs × inputs
  std::vector<std::string> notes;  ///< what the reader had to assume (e.g. a unit)
};

/// Reads `path` and keeps the named outputs and inputs in the order given (empty: all).
/// @throws std::invalid_argument as the readers and io::SelectChannels.
Measurement ReadMeasurement(const std::string& path, const std::vector<std::string>& outputs,
                            const std::vector<std::string>& inputs);

/// An identified plant.
struct Identification {
  sysid::VectorFitResult fit;
  /// The plant to write: the fit's, with the plateau declared as G^qs where one was needed.
  lti::Plant plant;
  /// The plateau reading (square measurements with a plateau below the first lightly damped
  /// pole only); `needed` says whether a G^qs was declared.
  std::optional<sysid::QuasiStaticEstimate> quasi_static;
  double seconds = 0.0;  ///< wall time of the fit
  /// The fitted poles with Im p ≥ 0 whose frequency |p|/2π lies in the measured band, in the
  /// fit's order: (f_hz, ζ) each.
  std::vector<std::pair<double, double>> poles_in_band;
};

/// Fits the measurement. @throws std::invalid_argument if the options do not fit the data.
Identification IdentifyPlant(const io::FrfMatrix& m, const sysid::VectorFitOptions& options);

/// The JSON `identify --json` writes (the fit report).
nlohmann::json IdentifyJson(const sysid::VectorFitReport& report);

}  // namespace metabeam::study
