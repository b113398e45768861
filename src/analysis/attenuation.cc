#include "metabeam/analysis/attenuation.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace metabeam::analysis {

Eigen::VectorXd AttenuationDb(const Eigen::VectorXcd& open_loop,
                              const Eigen::VectorXcd& closed_loop) {
  if (open_loop.size() != closed_loop.size()) {
    throw std::invalid_argument(fmt::format(
        "AttenuationDb(): open and closed loop must have the same length; got {} and {}.",
        open_loop.size(), closed_loop.size()));
  }
  Eigen::VectorXd a(open_loop.size());
  for (Eigen::Index k = 0; k < a.size(); ++k) {
    // 10 log10 of the squared magnitudes avoids two hypot calls; where a square under- or
    // overflows, the magnitudes themselves are used.
    const double ol2 = std::norm(open_loop[k]), cl2 = std::norm(closed_loop[k]);
    if (std::isnormal(ol2) && std::isnormal(cl2)) {
      a[k] = 10.0 * std::log10(cl2 / ol2);
      continue;
    }
    const double ol = std::abs(open_loop[k]), cl = std::abs(closed_loop[k]);
    if (!(ol > 0.0) || !std::isfinite(ol) || !std::isfinite(cl) || !(cl > 0.0)) {
      throw std::runtime_error(fmt::format(
          "AttenuationDb(): |T| must be finite and non-zero; at point {} open loop {}, closed loop "
          "{}.",
          k, ol, cl));
    }
    a[k] = 20.0 * std::log10(cl / ol);
  }
  return a;
}

AttenuationSummary SummarizeAttenuation(const lti::FrequencyGrid& grid,
                                        const Eigen::VectorXd& attenuation_db, double fc_hz,
                                        double window_lo, double window_hi, double band_lo,
                                        double band_hi) {
  if (attenuation_db.size() != grid.size()) {
    throw std::invalid_argument(fmt::format(
        "SummarizeAttenuation(): the attenuation must have one value per grid point ({}); got {}.",
        grid.size(), attenuation_db.size()));
  }
  if (!(fc_hz > 0.0) || !(window_hi > window_lo) || !(band_hi > band_lo) || !(window_lo > 0.0) ||
      !(band_lo > 0.0)) {
    throw std::invalid_argument(fmt::format(
        "SummarizeAttenuation(): need fc_hz > 0 and 0 < lo < hi for window and band; got fc_hz = "
        "{}, window [{}, {}], band [{}, {}].",
        fc_hz, window_lo, window_hi, band_lo, band_hi));
  }
  const Eigen::VectorXd f = grid.hz();
  AttenuationSummary s;
  s.band_lo_hz = band_lo * fc_hz;
  s.band_hi_hz = band_hi * fc_hz;
  double best = std::numeric_limits<double>::infinity();
  double integral = 0.0, width = 0.0, first_value = 0.0;
  int previous = -1;
  for (int k = 0; k < grid.size(); ++k) {
    if (f[k] >= window_lo * fc_hz && f[k] <= window_hi * fc_hz && attenuation_db[k] < best) {
      best = attenuation_db[k];
      s.f_depth_hz = f[k];
    }
    if (f[k] >= s.band_lo_hz && f[k] <= s.band_hi_hz) {
      if (previous >= 0) {
        integral += 0.5 * (attenuation_db[k] + attenuation_db[previous]) * (f[k] - f[previous]);
        width += f[k] - f[previous];
      } else {
        first_value = attenuation_db[k];
      }
      previous = k;
      ++s.points_in_band;
    }
  }
  if (!std::isfinite(best)) {
    throw std::invalid_argument(fmt::format(
        "SummarizeAttenuation(): the search window [{:.6g}, {:.6g}] Hz holds no grid point.",
        window_lo * fc_hz, window_hi * fc_hz));
  }
  if (s.points_in_band == 0) {
    throw std::invalid_argument(
        fmt::format("SummarizeAttenuation(): the band [{:.6g}, {:.6g}] Hz holds no grid point.",
                    s.band_lo_hz, s.band_hi_hz));
  }
  s.depth_db = best;
  s.mean_db = width > 0.0 ? integral / width : first_value;
  return s;
}

}  // namespace metabeam::analysis
