#pragma once
/// @file
/// Plant files: a state-space model with channel roles as JSON (`metabeam.statespace/1`).
///
/// ```json
/// {"format": "metabeam.statespace/1",
///  "A": [[...], ...], "B": [[...], ...], "C": [[...], ...], "D": [[...], ...],
///  "inputs": ["Va1", ...], "outputs": ["Vs1", ...],
///  "actuators": [0, ...], "sensors": [0, ...],
///  "disturbances": [...], "performance": [...]}
/// ```
/// Matrices are row-major nested arrays (A n×n, B n×m, C p×n, D p×m, with m = |inputs| and
/// p = |outputs|; for n = 0, A and B are `[]` and C is p empty rows). Indices are 0-based;
/// actuator i pairs with sensor i. `disturbances` and `performance` are optional.
/// Units are SI (docs/theory.md §1): the loop block maps actuator volts to sensor volts.

#include <string>

#include "metabeam/lti/plant.h"

namespace metabeam::io {

/// The format tag written and required by this version.
inline constexpr const char* kPlantFormat = "metabeam.statespace/1";

/// Parses a plant from JSON text. `source` names the origin in messages (e.g. the file name).
/// @throws std::invalid_argument with one message naming the field, what was found and what
///         was expected (e.g. "plant.json: field 'B' row 3 must have 7 numbers; got 6.").
lti::Plant ParsePlantJson(const std::string& text, const std::string& source = "plant JSON");
/// Reads a plant file. @throws std::invalid_argument as ParsePlantJson, or if unreadable.
lti::Plant ReadPlantJson(const std::string& path);

/// The JSON text of a plant (doubles printed to round-trip exactly).
std::string FormatPlantJson(const lti::Plant& plant);
/// Writes a plant file atomically (atomic_file.h). @throws std::runtime_error on I/O failure.
void WritePlantJson(const lti::Plant& plant, const std::string& path);

}  // namespace metabeam::io
