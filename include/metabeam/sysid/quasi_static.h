#pragma once
/// @file
/// The quasi-static loop gain of an identified plant (docs/theory.md §3–4).

#include <Eigen/Dense>
#include <optional>
#include <string>

#include "metabeam/lti/plant.h"

namespace metabeam::sysid {

/// The quasi-static gain of a plant whose measured response has a low-frequency electrical
/// high-pass (a charge amplifier, or voltage-mode sensing): its G(0) is 0, while the sign rule
/// and the gain limit need G^qs, the plateau between the high-pass corner and the first mode.
struct QuasiStaticEstimate {
  bool needed = false;   ///< G(0) is small against the plateau: a G^qs is declared
  double f_hz = 0.0;     ///< where the plateau was read
  Eigen::MatrixXd gain;  ///< n×n: Re G(j 2π f_hz), the loop block
  std::string message;   ///< one line saying what was decided and why
};

/// Reads the plateau of a square loop response on its own grid, between f_lo_hz and f_hi_hz:
/// the frequency where the collocated entries are most nearly real, Σ_i |Im G_ii| / |G_ii|
/// smallest, and G^qs = Re G averaged over the points within a factor `span` of it (1: that
/// point alone, for a model; kPlateauSpan for a measurement, whose noise then averages down).
/// The one reading of the plateau, for a model's response (EstimateQuasiStaticGain) and for a
/// measured one (EstimateMeasuredQuasiStaticGain). `needed` is set.
/// @throws std::invalid_argument if the response is not square, no point lies in the range or
///         span < 1.
QuasiStaticEstimate ReadPlateau(const lti::FrequencyResponse& loop, double f_lo_hz, double f_hi_hz,
                                double span);

/// Looks for the plateau on a log grid over [f_lo_hz, f_hi_hz] (the measured band below the
/// first lightly damped pole): the frequency where the collocated entries are most nearly
/// real, Σ_i |Im G_ii| / |G_ii| smallest. The estimate is needed when max_i |G_ii(0)| is below
/// a tenth of |G_ii| there. For the seed twin (high-pass corner 0.4 Hz, first mode 10.2 Hz) the
/// plateau read this way is within a few per cent of the true G^qs.
/// @throws std::invalid_argument if the range is empty or not positive.
QuasiStaticEstimate EstimateQuasiStaticGain(const lti::Plant& plant, double f_lo_hz,
                                            double f_hi_hz);

/// The quasi-static gain of an identified plant fitted to a square (sensors × actuators)
/// measurement, read on its plateau: a charge-amplified
/// measurement has G(0) = 0, so the sign rule and the gain fraction need the plateau declared
/// as G^qs. The plateau lies below the first lightly damped pole: the lowest pole with
/// Im p > 0, damping below kPlateauPoleDamping and a frequency above the measurement's first
/// point f_lo_hz bounds it, and EstimateQuasiStaticGain reads it on [f_lo_hz, f_first / 2].
/// Returns nothing when the window is empty (f_first / 2 ≤ f_lo_hz).
/// @param poles the plant's poles (rad/s), e.g. VectorFitReport::poles.
/// @param f_lo_hz, f_hi_hz the measured band (Hz); f_hi_hz bounds f_first when no pole does.
std::optional<QuasiStaticEstimate> EstimatePlateauGain(const lti::Plant& plant,
                                                       const Eigen::VectorXcd& poles,
                                                       double f_lo_hz, double f_hi_hz);

/// Where the first resonance of a measured loop response begins: the lowest frequency whose
/// neighbourhood (a factor kPeakSpan either side) holds values of Σ_i |G_ii| more than
/// kResonanceRise apart; the last frequency if there is none.
double FirstResonanceHz(const lti::FrequencyResponse& loop);

/// G^qs of a plant known only by its measured square loop response: ReadPlateau on
/// [f_first_point, FirstResonanceHz / 2]. `source` names the file in messages.
/// @throws std::invalid_argument if the response is not square or the measurement starts above
///         half its first resonance (the plateau was not measured).
QuasiStaticEstimate EstimateMeasuredQuasiStaticGain(const lti::FrequencyResponse& loop,
                                                    const std::string& source);

/// ReadPlateau averages over the points within this factor of the plateau's frequency
/// (assumption: a plateau is flat to well under 1 % over ±10 %).
inline constexpr double kPlateauSpan = 1.1;
/// FirstResonanceHz's spread of a resonance within its neighbourhood (assumption: a mode with
/// ζ ≲ 0.02 moves Σ|G_ii| by more even where it adds only a few per cent to the static
/// collocated gain, as the first mode does; a first-order high-pass flank moves it by ≈ 10 %, a
/// measurement's noise of ≲ 2 % less).
inline constexpr double kResonanceRise = 1.2;
/// FirstResonanceHz's neighbourhood, a frequency factor either side (assumption: a few
/// half-power bandwidths of a mode with ζ ≈ 0.01).
inline constexpr double kPeakSpan = 1.05;

/// A pole with less damping than this is "lightly damped" for EstimatePlateauGain: structural
/// modes (ζ ≈ 0.01) are, the sensor's high-pass and fitted real poles are not (assumption).
inline constexpr double kPlateauPoleDamping = 0.2;

}  // namespace metabeam::sysid
