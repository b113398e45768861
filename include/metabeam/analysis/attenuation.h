#pragma once
/// @file
/// Attenuation of a transmissibility by the controllers, and its summary near the target.

#include <Eigen/Dense>
#include <string>

#include "metabeam/analysis/bandgap.h"
#include "metabeam/lti/frequency_grid.h"

namespace metabeam::analysis {

/// A(ω) = 20 log10(|T_cl(jω)| / |T_ol(jω)|) in dB; negative values are attenuation
/// (docs/theory.md §6). @throws std::invalid_argument if the lengths differ;
/// std::runtime_error if an open-loop value is zero (the ratio has no value there).
Eigen::VectorXd AttenuationDb(const Eigen::VectorXcd& open_loop,
                              const Eigen::VectorXcd& closed_loop);

/// The attenuation near a target frequency.
struct AttenuationSummary {
  double depth_db = 0.0;    ///< min A over the search window (dB)
  double f_depth_hz = 0.0;  ///< where the minimum lies (a grid point, Hz)
  double mean_db = 0.0;     ///< mean A over the band, trapezoidal in frequency (dB)
  double band_lo_hz = 0.0;  ///< the band used for mean_db (Hz)
  double band_hi_hz = 0.0;
  int points_in_band = 0;  ///< grid points inside the band
};

/// Summarizes A on `grid` for the target `fc_hz`: the depth is sought in
/// [window_lo·f_c, window_hi·f_c] and the mean is taken over [band_lo·f_c, band_hi·f_c]
/// (defaults: BandWindow, bandgap.h), by the trapezoidal rule on the grid
/// points inside it (a single point counts as its own value).
/// @throws std::invalid_argument if the ranges are empty or hold no grid point (names them).
AttenuationSummary SummarizeAttenuation(const lti::FrequencyGrid& grid,
                                        const Eigen::VectorXd& attenuation_db, double fc_hz,
                                        double window_lo = BandWindow{}.window_lo,
                                        double window_hi = BandWindow{}.window_hi,
                                        double band_lo = BandWindow{}.band_lo,
                                        double band_hi = BandWindow{}.band_hi);

}  // namespace metabeam::analysis
