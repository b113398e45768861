#pragma once
/// @file
/// Frequency responses of every channel as CSV.

#include <string>

#include "metabeam/lti/frequency_response.h"

namespace metabeam::io {

/// CSV with one row per grid point: `f_hz`, then for every output i and input j (outputs
/// outer, inputs inner) the columns `re(OUT/IN)` and `im(OUT/IN)` with the channel names, for
/// example `f_hz,re(Vs1/Va1),im(Vs1/Va1),re(Vs1/Va2),...`. Values have 17 significant digits, so
/// they round-trip.
std::string FormatFrfCsv(const lti::FrequencyResponse& response);

}  // namespace metabeam::io
