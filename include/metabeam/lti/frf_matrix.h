#pragma once
/// @file
/// A measured FRF matrix as laboratories record it: a frequency response with a description of
/// each channel and of what the ordinate is. The UFF58, MAT and CSV readers return it, their
/// writers take it, and identification fits it; it lives here, below every module that uses it.

#include <optional>
#include <string>
#include <vector>

#include "metabeam/lti/frequency_response.h"

namespace metabeam::lti {

/// One channel (a response or a reference) of a measured matrix.
///
/// | field     | meaning                                                   | example |
/// |-----------|-----------------------------------------------------------|---------|
/// | name      | the channel's name                                        | "Vs1"   |
/// | node      | UFF node id (0 when the source has none)                  | 101     |
/// | direction | UFF direction code: 0 scalar, ±1…±6 for ±X ±Y ±Z ±RX …    | 3       |
/// | unit      | the physical unit of the channel                          | "V"     |
struct ChannelInfo {
  std::string name;
  int node = 0;
  int direction = 0;
  std::string unit;
};

/// What the ordinate of a measured matrix is (the UFF58 function types of the same names).
enum class FunctionType {
  kFrf,               ///< frequency response function (UFF 4)
  kTransmissibility,  ///< transmissibility (UFF 5)
  kCrossSpectrum,     ///< cross spectrum (UFF 3)
  kAutoSpectrum,      ///< auto spectrum (UFF 2)
  kPsd,               ///< power spectral density (UFF 9)
  kCoherence,         ///< coherence (UFF 6)
  kTimeResponse,      ///< time response (UFF 1; the abscissa is time, not an FRF)
};
/// "frf", "transmissibility", "cross_spectrum", "auto_spectrum", "psd", "coherence",
/// "time_response".
const char* ToString(FunctionType type);
/// The inverse of ToString.
/// @throws std::invalid_argument naming the accepted values.
FunctionType FunctionTypeFromString(const std::string& name);

/// A p×m matrix of complex values over a frequency abscissa: response(k, i, j) is output i per
/// input j at response.grid().hz()(k). The abscissa may be uneven. outputs has p entries and
/// inputs m; their names are also the response's channel names.
struct FrfMatrix {
  FrequencyResponse response;
  std::vector<ChannelInfo> outputs;
  std::vector<ChannelInfo> inputs;
  FunctionType function = FunctionType::kFrf;
  /// The ordinary coherence γ²_ij of every entry on the response's grid (real parts, in [0, 1];
  /// the same shape and channels as `response`), when the file holds it beside an FRF: a UFF58
  /// file with coherence records (function type 6) for every pair of its FRF records.
  std::optional<FrequencyResponse> coherence;
  /// @throws std::invalid_argument if the channel lists do not match the response's shape,
  ///         the abscissa is not strictly increasing and finite, a value is not finite, or the
  ///         coherence has another shape or grid or a value outside [0, 1].
  void Validate() const;
};

/// The sub-matrix of the named outputs and inputs, in the order given (an empty list keeps
/// every channel of that side).
/// @throws std::invalid_argument naming a channel that is not in the matrix (and listing those
///         that are) or one named twice.
FrfMatrix SelectChannels(const FrfMatrix& m, const std::vector<std::string>& outputs,
                         const std::vector<std::string>& inputs);

}  // namespace metabeam::lti
