#include "metabeam/analysis/bandgap.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace metabeam::analysis {
namespace {

// Where the line through (f0, a0), (f1, a1) reaches `level`.
double Crossing(double f0, double a0, double f1, double a1, double level) {
  if (a1 == a0) return f0;
  return f0 + (level - a0) * (f1 - f0) / (a1 - a0);
}

}  // namespace

void BandWindow::Validate() const {
  auto check = [](double lo, double hi, const char* name) {
    if (!(std::isfinite(lo) && std::isfinite(hi) && lo > 0.0 && hi > lo)) {
      throw std::invalid_argument(fmt::format(
          "BandWindow: {} must satisfy 0 < lo < hi (× f_c); got [{}, {}].", name, lo, hi));
    }
  };
  check(window_lo, window_hi, "the window");
  check(band_lo, band_hi, "the band");
}

int PreferredBandIndex(const std::vector<double>& thresholds_db) {
  if (thresholds_db.empty())
    throw std::invalid_argument("PreferredBandIndex(): the list of thresholds is empty.");
  for (size_t k = 0; k < thresholds_db.size(); ++k)
    if (thresholds_db[k] == BandThresholds::kPreferredDb) return static_cast<int>(k);
  return 0;
}

void BandgapOptions::Validate() const {
  if (!(fc_hz > 0.0) || !std::isfinite(fc_hz))
    throw std::invalid_argument(fmt::format("BandgapOptions: fc_hz must be > 0; got {}.", fc_hz));
  if (!(window_lo > 0.0 && window_hi > window_lo)) {
    throw std::invalid_argument(
        fmt::format("BandgapOptions: the window must satisfy 0 < lo < hi; got [{}, {}].", window_lo,
                    window_hi));
  }
  for (double x : thresholds_db) {
    if (!(x > 0.0) || !std::isfinite(x)) {
      throw std::invalid_argument(
          fmt::format("BandgapOptions: thresholds must be > 0 dB; got {}.", x));
    }
  }
  if (!(light_damping >= 0.0 && light_damping < 1.0)) {
    throw std::invalid_argument(
        fmt::format("BandgapOptions: light_damping must be in [0, 1); got {}.", light_damping));
  }
}

BandgapMetrics ComputeBandgapMetrics(const Eigen::VectorXd& f, const Eigen::VectorXd& a,
                                     const BandgapOptions& options, const Eigen::VectorXcd& poles) {
  options.Validate();
  const Eigen::Index F = f.size();
  if (a.size() != F || F < 2) {
    throw std::invalid_argument(fmt::format(
        "ComputeBandgapMetrics(): need at least 2 frequencies and one value per frequency; got "
        "{} and {}.",
        F, a.size()));
  }
  for (Eigen::Index k = 1; k < F; ++k) {
    if (!(f[k] > f[k - 1])) {
      throw std::invalid_argument(
          fmt::format("ComputeBandgapMetrics(): frequencies must increase; f[{}] = {} after {}.", k,
                      f[k], f[k - 1]));
    }
  }
  BandgapMetrics m;
  Eigen::Index deepest = -1;
  const double lo = options.window_lo * options.fc_hz, hi = options.window_hi * options.fc_hz;
  for (Eigen::Index k = 0; k < F; ++k) {
    if (f[k] >= lo && f[k] <= hi && (deepest < 0 || a[k] < a[deepest])) deepest = k;
  }
  if (deepest < 0) {
    throw std::invalid_argument(fmt::format(
        "ComputeBandgapMetrics(): the search window [{:.6g}, {:.6g}] Hz holds no grid point.", lo,
        hi));
  }
  m.depth_db = a[deepest];
  m.f_depth_hz = f[deepest];

  for (double x : options.thresholds_db) {
    Band b;
    b.threshold_db = x;
    const double level = -x;
    if (a[deepest] <= level) {
      b.found = true;
      Eigen::Index i0 = deepest, i1 = deepest;  // the contiguous run of points with A <= −X
      while (i0 > 0 && a[i0 - 1] <= level) --i0;
      while (i1 < F - 1 && a[i1 + 1] <= level) ++i1;
      b.open_lo = i0 == 0;
      b.open_hi = i1 == F - 1;
      b.f_lo_hz = b.open_lo ? f[0] : Crossing(f[i0 - 1], a[i0 - 1], f[i0], a[i0], level);
      b.f_hi_hz = b.open_hi ? f[F - 1] : Crossing(f[i1], a[i1], f[i1 + 1], a[i1 + 1], level);
      // Trapezoidal mean over [f_lo, f_hi], with A = −X at interpolated edges.
      double integral = 0.0;
      double fp = b.f_lo_hz, ap = b.open_lo ? a[0] : level;
      for (Eigen::Index k = i0; k <= i1; ++k) {
        integral += 0.5 * (ap + a[k]) * (f[k] - fp);
        fp = f[k];
        ap = a[k];
      }
      integral += 0.5 * (ap + (b.open_hi ? a[F - 1] : level)) * (b.f_hi_hz - fp);
      const double width = b.f_hi_hz - b.f_lo_hz;
      b.mean_db = width > 0.0 ? integral / width : a[deepest];
      b.rel_width = width / options.fc_hz;
      b.spillover_db = -std::numeric_limits<double>::infinity();
      for (Eigen::Index k = 0; k < F; ++k) {
        if ((k < i0 || k > i1) && a[k] > b.spillover_db) {
          b.spillover_db = a[k];
          b.f_spillover_hz = f[k];
        }
      }
      if (!std::isfinite(b.spillover_db)) b.spillover_db = 0.0;  // the band spans the grid
      for (Eigen::Index r = 0; r < poles.size(); ++r) {
        const double wn = std::abs(poles[r]);
        if (!(wn > 0.0)) continue;
        const double zeta = -poles[r].real() / wn;
        const double hz = wn / (2 * std::numbers::pi);
        if (poles[r].imag() > 0.0 && zeta < options.light_damping && hz >= b.f_lo_hz &&
            hz <= b.f_hi_hz) {
          b.light_poles.push_back(poles[r]);
        }
      }
    }
    m.bands.push_back(std::move(b));
  }
  return m;
}

}  // namespace metabeam::analysis
