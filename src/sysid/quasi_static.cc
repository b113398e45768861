#include "metabeam/sysid/quasi_static.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "metabeam/lti/frequency_grid.h"

namespace metabeam::sysid {

QuasiStaticEstimate EstimateQuasiStaticGain(const lti::Plant& plant, double f_lo_hz,
                                            double f_hi_hz) {
  if (!(f_lo_hz > 0.0) || !(f_hi_hz > f_lo_hz)) {
    throw std::invalid_argument(fmt::format(
        "EstimateQuasiStaticGain(): need 0 < f_lo_hz < f_hi_hz; got {} and {}.", f_lo_hz, f_hi_hz));
  }
  const int n = plant.num_cells();
  const lti::FrequencyGrid grid = lti::FrequencyGrid::LogarithmicHz(f_lo_hz, f_hi_hz, 400);
  const lti::FrequencyResponse G = plant.LoopResponse(grid);
  int best = 0;
  double best_score = std::numeric_limits<double>::infinity();
  for (int k = 0; k < grid.size(); ++k) {
    double score = 0.0;
    for (int i = 0; i < n; ++i) score += std::abs(G(k, i, i).imag()) / std::abs(G(k, i, i));
    if (score < best_score) {
      best_score = score;
      best = k;
    }
  }
  QuasiStaticEstimate e;
  e.f_hz = grid.hz()(best);
  e.gain = G.Matrix(best).real();
  // G(0) from the state space; a pole at 0 leaves it undefined, which also calls for G^qs.
  double dc_ratio = std::numeric_limits<double>::infinity();
  try {
    const Eigen::MatrixXd g0 = plant.StaticLoopGain();
    dc_ratio = 0.0;
    for (int i = 0; i < n; ++i)
      dc_ratio = std::max(dc_ratio, std::abs(g0(i, i)) / std::abs(e.gain(i, i)));
  } catch (const std::runtime_error&) {
  }
  e.needed = !(dc_ratio >= 0.1) || !std::isfinite(dc_ratio);
  e.message = e.needed ? fmt::format(
                             "G(0) is {:.3g} of the plateau: G^qs declared as Re G at {:.4g} Hz, "
                             "where the collocated entries are most nearly real",
                             dc_ratio, e.f_hz)
                       : fmt::format(
                             "G(0) is {:.3g} of the plateau at {:.4g} Hz: it is the quasi-static "
                             "gain",
                             dc_ratio, e.f_hz);
  return e;
}

std::optional<QuasiStaticEstimate> EstimatePlateauGain(const lti::Plant& plant,
                                                       const Eigen::VectorXcd& poles,
                                                       double f_lo_hz, double f_hi_hz) {
  double first = f_hi_hz;
  for (const auto& p : poles) {
    const double f = std::abs(p) / lti::kTwoPi;
    const double zeta = -p.real() / std::abs(p);
    if (p.imag() > 0.0 && zeta < kPlateauPoleDamping && f > f_lo_hz) first = std::min(first, f);
  }
  if (!(0.5 * first > f_lo_hz)) return std::nullopt;
  return EstimateQuasiStaticGain(plant, f_lo_hz, 0.5 * first);
}

}  // namespace metabeam::sysid
