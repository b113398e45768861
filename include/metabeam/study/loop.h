#pragma once
/// @file
/// What `metabeam transmissibility` and `stability` compute for a plant and a controller bank:
/// the verdict, the gain limit, and (for a stable loop only) the open- and closed-loop
/// transmissibility x_k/x_j.

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/control/controller_bank.h"
#include "metabeam/control/loop_plant.h"
#include "metabeam/control/stability.h"
#include "metabeam/io/frf_data.h"
#include "metabeam/lti/frequency_grid.h"
#include "metabeam/lti/plant.h"

namespace metabeam::study {

/// The loop's stability: verdict, poles and the largest stable gain scale.
struct LoopStability {
  control::StabilityReport stability;
  control::GainLimit limit;
};

/// The eigenvalue route for a state-space plant, the Nyquist route for a measured one.
/// @throws as control::AnalyzeStability and control::FindGainLimit.
LoopStability AnalyzeLoop(const control::LoopPlant& plant, const control::ControllerBank& bank);

/// The JSON `stability --json` writes: stable, status ("stable", "unstable" or
/// "insufficient_data"), method ("eigenvalues" or "nyquist"), reason (when the data cannot
/// decide), gain_limit_status, gain_scale_limit, gain_limit (identical gains only), crossing_hz
/// (the frequency at which the loop goes unstable at the limit), qs_gain, qs_limit, poles,
/// unstable_poles (empty for a measured plant).
nlohmann::json StabilityJson(const LoopStability& loop);

/// Whether a transmissibility exists: only a stable loop has a steady-state response.
enum class TransmissibilityStatus {
  kComputed,  ///< the loop is stable; open_loop and closed_loop are set
  kUnstable,  ///< the loop is unstable; nothing but the stability is set
};

/// The transmissibility of a loop, with its stability.
struct TransmissibilityResult {
  TransmissibilityStatus status = TransmissibilityStatus::kUnstable;
  LoopStability loop;
  analysis::Transmissibility open_loop, closed_loop;
};

/// Stability, gain limit and, if stable, x_k/x_j on `grid` with d injected at cell
/// `excitation` (0-based), by `method`.
/// @throws std::invalid_argument if the excitation is not a cell; std::runtime_error if a
///         ratio has no value (x_j is 0 on the grid) or a closed-loop pole lies on the grid.
TransmissibilityResult ComputeTransmissibility(const control::LoopPlant& plant,
                                               const control::ControllerBank& bank,
                                               const lti::FrequencyGrid& grid, int excitation,
                                               analysis::ClosedLoopMethod method);

/// A loop known by its measured FRF: the file read, its channels selected (sensors ×
/// actuators in cell order; empty lists: the file's outputs and inputs in order), G^qs read on
/// the measured plateau (sysid::EstimateMeasuredQuasiStaticGain).
struct MeasuredLoop {
  control::LoopPlant plant;
  std::vector<std::string> notes;  ///< the readers' assumptions and how G^qs was read
};
/// @throws std::invalid_argument naming the file and the channel: unreadable, a channel not in
///         the file, a loop that is not square, frequencies that repeat or do not increase,
///         a value that is not finite, or no measured plateau.
MeasuredLoop ReadMeasuredLoop(const std::string& path, const std::vector<std::string>& sensors,
                              const std::vector<std::string>& actuators,
                              const control::NyquistOptions& options = {});

/// The measured loop of an FRF matrix already read (e.g. handed over from Python): square, its
/// G^qs read on the plateau. `source` names the data in messages and notes.
/// @throws std::invalid_argument naming `source`: a loop that is not square, or as
///         sysid::EstimateMeasuredQuasiStaticGain and control::LoopPlant::Measured.
MeasuredLoop MeasuredLoopFrom(io::FrfMatrix matrix, const std::string& source,
                              const control::NyquistOptions& options = {});

/// @throws std::invalid_argument naming `source` unless `matrix` has one sensor per actuator.
/// `channels_named`: whether the caller chose the channels (otherwise the message says how).
void CheckSquareLoop(const io::FrfMatrix& matrix, const std::string& source,
                     bool channels_named = true);

/// How many frequencies WriteTransmissibilityCsv evaluates and writes at a time.
inline constexpr int kTransmissibilityPiece = 4096;

/// Writes `path` (atomically, as io::WriteFileAtomically) with io::FormatTransmissibilityCsv's
/// text for x_k/x_j (k the 0-based sensor) of a stable loop on `grid`, evaluating and writing
/// `piece` frequencies at a time: the memory is that of one piece whatever the grid's length, and
/// the file is the one FormatTransmissibilityCsv gives for ComputeTransmissibility on the whole
/// grid, byte for byte (each frequency is evaluated on its own). A measured plant is written on
/// its own grid (`grid` must be it), already in memory. Check the stability first
/// (AnalyzeLoop): an unstable loop has no steady-state transmissibility, and this does not look.
/// @throws as ComputeTransmissibility and io::WriteFileAtomically; std::invalid_argument if k is
///         not a cell or `piece` < 1. Nothing is left at `path` on failure.
void WriteTransmissibilityCsv(const control::LoopPlant& plant, const control::ControllerBank& bank,
                              const lti::FrequencyGrid& grid, int excitation, int k,
                              analysis::ClosedLoopMethod method, const std::string& path,
                              int piece = kTransmissibilityPiece);

}  // namespace metabeam::study
