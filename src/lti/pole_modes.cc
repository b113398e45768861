#include "metabeam/lti/pole_modes.h"

#include <algorithm>
#include <cmath>
#include <tuple>

#include "metabeam/lti/frequency_grid.h"

namespace metabeam::lti {

std::vector<PoleMode> PolesAsModes(const Eigen::VectorXcd& poles) {
  std::vector<PoleMode> modes;
  for (const auto& p : poles) {
    const double wn = std::abs(p);
    const bool oscillatory = std::abs(p.imag()) > kOscillatoryTolerance * std::max(wn, 1.0);
    if (oscillatory && p.imag() < 0.0) continue;
    modes.push_back({wn / kTwoPi, wn > 0.0 ? -p.real() / wn : 0.0, oscillatory});
  }
  std::sort(modes.begin(), modes.end(), [](const PoleMode& a, const PoleMode& b) {
    return std::tie(a.f_hz, a.zeta) < std::tie(b.f_hz, b.zeta);
  });
  return modes;
}

}  // namespace metabeam::lti
