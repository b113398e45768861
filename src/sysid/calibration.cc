#include "metabeam/sysid/calibration.h"

#include <ceres/ceres.h>
#include <fmt/format.h>
#include <omp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <numbers>
#include <set>
#include <stdexcept>

namespace metabeam::sysid {
namespace {

constexpr double kMm = 1e-3;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A group of --free: its key, its meaning, its file unit and how it is parameterized.
struct Group {
  const char* key;
  const char* meaning;
  int exponent;
  const char* unit;
  bool log_scale;
  bool moves_modes;  // changes the natural frequencies (the modal stage fits it)
};

const std::vector<Group>& Groups() {
  static const std::vector<Group> kGroups = {
      {"beam.thickness_mm", "the host beam's thickness h", -3, "mm", true, true},
      {"beam.youngs_modulus_gpa", "the host beam's Young's modulus E", 9, "GPa", true, true},
      {"beam.density_kg_m3", "the host beam's density ρ", 0, "kg/m³", true, true},
      {"cells.first_center_mm", "the centre of cell 1 (every cell moves with it)", -3, "mm", false,
       true},
      {"cells.pitch_mm", "the distance between neighbouring cells", -3, "mm", false, true},
      {"cells.centers_mm", "the centre of every cell, one parameter each", -3, "mm", false, true},
      {"cells.coupling", "a factor on each cell's electromechanical coupling", 0, "", true, false},
      {"damping.zeta", "the damping ratio of every mode without an override", 0, "", true, false},
      {"damping.modes", "the damping ratio of every mode inside the measured band", 0, "", true,
       false},
      {"patch.laminate.thickness_mm", "the patches' laminate thickness", -3, "mm", true, true},
      {"patch.ceramic.thickness_mm", "the patches' ceramic thickness", -3, "mm", true, true},
      {"electrical.charge_amplifier.feedback_capacitance_nf",
       "the charge amplifiers' feedback capacitance C_f", -9, "nF", true, false},
  };
  return kGroups;
}

const Group& FindGroup(const std::string& key) {
  for (const Group& g : Groups())
    if (key == g.key) return g;
  std::string known;
  for (const Group& g : Groups()) known += std::string(known.empty() ? "" : ", ") + g.key;
  throw std::invalid_argument(fmt::format(
      "calibrate: --free: unknown parameter '{}'; the free parameters are {}.", key, known));
}

double ScaleOf(const CalibrationParameter& p) { return p.log_scale ? 1.0 : kMm; }

// x (the solver's coordinates) ↔ value (SI).
double ToValue(const CalibrationParameter& p, double x) {
  return p.log_scale ? p.start * std::exp(x) : p.start + x * kMm;
}
double ToX(const CalibrationParameter& p, double value) {
  return p.log_scale ? std::log(value / p.start) : (value - p.start) / kMm;
}

std::string FileValue(const CalibrationParameter& p, double si) {
  return fmt::format("{:.6g}{}{}", si / std::pow(10.0, p.exponent), p.unit.empty() ? "" : " ",
                     p.unit);
}

}  // namespace

const std::vector<std::pair<std::string, std::string>>& CalibrationGroups() {
  static const std::vector<std::pair<std::string, std::string>> kList = [] {
    std::vector<std::pair<std::string, std::string>> list;
    for (const Group& g : Groups()) list.emplace_back(g.key, g.meaning);
    return list;
  }();
  return kList;
}

std::vector<std::string> DefaultFreeGroups() {
  return {"beam.youngs_modulus_gpa", "cells.first_center_mm", "damping.modes", "cells.coupling"};
}

std::optional<std::pair<double, double>> UniformLayout(const std::vector<double>& centers) {
  if (centers.empty()) return std::nullopt;
  const int n = static_cast<int>(centers.size());
  const double first = centers[0];
  const double pitch = n > 1 ? (centers[n - 1] - centers[0]) / (n - 1) : 0.050;
  auto matches = [&](double candidate) {
    const std::vector<double> uniform = beam::BeamSpec::UniformCenters(n, first, candidate);
    for (int i = 0; i < n; ++i)
      if (std::abs(uniform[i] - centers[i]) > 1e-12) return false;
    return true;
  };
  // The shortest decimal pitch that gives the centres: the 50 mm a user wrote, not the
  // 0.05000000000000001 m that c₁ − c₀ may round to.
  for (int digits = 1; digits <= 17; ++digits) {
    const double candidate = std::stod(fmt::format("{:.{}g}", pitch, digits));
    if (matches(candidate)) return std::pair{first, candidate};
  }
  return std::nullopt;
}

std::vector<CalibrationParameter> MakeCalibrationParameters(
    const beam::BeamSpec& spec, const beam::Twin& twin, const std::vector<std::string>& groups,
    const std::vector<ParameterBound>& bounds, std::pair<double, double> band_hz) {
  const int n = spec.num_cells();
  const double half = spec.patch.laminate.length / 2;
  const double L = spec.beam.length;
  std::set<std::string> seen;
  for (const std::string& g : groups) {
    FindGroup(g);
    if (!seen.insert(g).second)
      throw std::invalid_argument(fmt::format("calibrate: --free names {} twice.", g));
  }
  for (const char* layout : {"cells.first_center_mm", "cells.pitch_mm"}) {
    if (seen.count(layout) && seen.count("cells.centers_mm")) {
      throw std::invalid_argument(fmt::format(
          "calibrate: --free: {} and cells.centers_mm cannot both be free (centers_mm frees every "
          "centre on its own).",
          layout));
    }
  }
  const std::optional<std::pair<double, double>> uniform = UniformLayout(spec.cell_centers);

  std::vector<CalibrationParameter> out;
  // Each parameter's physical range, which a user's bound must stay inside: (lo, hi) open for
  // factors (> 0), closed for positions; and what it means, for the message.
  struct Physical {
    double lo, hi;
    std::string text;
  };
  std::vector<Physical> physical;
  const double inf = std::numeric_limits<double>::infinity();
  auto add = [&](const Group& g, std::string key, double start, double lo, double hi, int index,
                 Physical range = {0.0, std::numeric_limits<double>::infinity(),
                                   "the value must be > 0"}) {
    physical.push_back(std::move(range));
    CalibrationParameter p;
    p.key = std::move(key);
    p.group = g.key;
    p.exponent = g.exponent;
    p.unit = g.unit;
    p.log_scale = g.log_scale;
    p.start = start;
    p.lower = std::min(lo, start);
    p.upper = std::max(hi, start);
    p.index = index;
    out.push_back(std::move(p));
  };
  for (const std::string& name : groups) {
    const Group& g = FindGroup(name);
    const std::string key = g.key;
    if (key == "beam.thickness_mm") {
      add(g, key, spec.beam.thickness, spec.beam.thickness / 2, spec.beam.thickness * 2, -1);
    } else if (key == "beam.youngs_modulus_gpa") {
      add(g, key, spec.beam.youngs_modulus, spec.beam.youngs_modulus / 2,
          spec.beam.youngs_modulus * 2, -1);
    } else if (key == "beam.density_kg_m3") {
      add(g, key, spec.beam.density, spec.beam.density / 2, spec.beam.density * 2, -1);
    } else if (key == "cells.first_center_mm" || key == "cells.pitch_mm") {
      if (!uniform) {
        throw std::invalid_argument(fmt::format(
            "calibrate: --free: {} needs a uniform layout (count, pitch_mm, first_center_mm); "
            "the project's cells.centers_mm are not uniform: free cells.centers_mm instead.",
            key));
      }
      const auto [first, pitch] = *uniform;
      if (key == "cells.first_center_mm") {
        // Every laminate stays on the beam: [half, L − half − (n − 1) pitch].
        const double hi = L - half - (n - 1) * pitch;
        add(g, key, first, half, hi, -1,
            {half, hi,
             fmt::format("every laminate on the beam at the pitch {:g} mm: {:g} … {:g} mm",
                         pitch / kMm, half / kMm, hi / kMm)});
      } else {
        // Neighbours stay clear of each other, the last cell stays on the beam.
        const double hi = n > 1 ? (L - half - first) / (n - 1) : inf;
        const double lo = spec.patch.laminate.length;
        add(g, key, pitch, lo, n > 1 ? hi : pitch * 2, -1,
            {lo, hi,
             fmt::format("neighbouring laminates clear of each other and the last on the beam: "
                         "{:g} … {:g} mm",
                         lo / kMm, hi / kMm)});
      }
    } else if (key == "cells.centers_mm") {
      // Each cell keeps to its own slot, bounded by the midpoints between the start centres,
      // so that box bounds alone keep the laminates apart and on the beam.
      for (int i = 0; i < n; ++i) {
        const double c = spec.cell_centers[i];
        const double lo_slot = i == 0 ? 0.0 : 0.5 * (spec.cell_centers[i - 1] + c);
        const double hi_slot = i == n - 1 ? L : 0.5 * (spec.cell_centers[i + 1] + c);
        add(g, fmt::format("cells.centers_mm[{}]", i), c, lo_slot + half, hi_slot - half, i,
            {lo_slot + half, hi_slot - half, "each centre inside its own slot"});
      }
    } else if (key == "cells.coupling") {
      for (int i = 0; i < n; ++i)
        add(g, fmt::format("cells.coupling[{}]", i), spec.coupling(i), 0.05, beam::kMaxCoupling, i,
            {0.0, beam::kMaxCoupling, fmt::format("0 < coupling <= {:g}", beam::kMaxCoupling)});
    } else if (key == "damping.zeta") {
      add(g, key, spec.damping.zeta, 1e-4, 0.3, -1, {0.0, 1.0, "0 < zeta < 1"});
    } else if (key == "damping.modes") {
      int count = 0;
      for (int r = 0; r < twin.frequencies_hz.size(); ++r) {
        const double f = twin.frequencies_hz(r);
        if (f < band_hz.first || f > band_hz.second) continue;
        add(g, fmt::format("damping.modes[mode={}]", r + 1), twin.damping(r), 1e-4, 0.3, r + 1,
            {0.0, 1.0, "0 < zeta < 1"});
        ++count;
      }
      if (count == 0) {
        throw std::invalid_argument(
            fmt::format("calibrate: --free: damping.modes frees the modes inside the measured band "
                        "{:.6g}–{:.6g} Hz, and the model has none there.",
                        band_hz.first, band_hz.second));
      }
    } else if (key == "patch.laminate.thickness_mm") {
      const beam::PatchSpec& p = spec.patch;
      const double lo = p.ceramic.offset + p.ceramic.thickness;
      add(g, key, p.laminate.thickness, std::max(p.laminate.thickness / 2, lo),
          p.laminate.thickness * 2, -1,
          {lo, inf,
           fmt::format("the ceramic inside the laminate: at least offset + ceramic = {:g} mm",
                       lo / kMm)});
    } else if (key == "patch.ceramic.thickness_mm") {
      const beam::PatchSpec& p = spec.patch;
      const double hi = p.laminate.thickness - p.ceramic.offset;
      add(g, key, p.ceramic.thickness, p.ceramic.thickness / 2,
          std::min(p.ceramic.thickness * 2, hi), -1,
          {0.0, hi,
           fmt::format("the ceramic inside the laminate: above 0 and at most laminate − offset = "
                       "{:g} mm",
                       hi / kMm)});
    } else if (key == "electrical.charge_amplifier.feedback_capacitance_nf") {
      if (spec.electrical.sensing != beam::Sensing::kChargeAmplifier) {
        throw std::invalid_argument(
            "calibrate: --free: electrical.charge_amplifier.feedback_capacitance_nf needs "
            "electrical.sensing = \"charge_amplifier\".");
      }
      const double cf = spec.electrical.charge_amplifier.feedback_capacitance;
      add(g, key, cf, cf / 10, cf * 10, -1);
    }
  }

  for (const ParameterBound& b : bounds) {
    if (!seen.count(b.group)) {
      FindGroup(b.group);
      throw std::invalid_argument(fmt::format(
          "calibrate: --bound {}: the parameter is not free (add it to --free).", b.group));
    }
    if (b.group == "cells.centers_mm") {
      throw std::invalid_argument(
          "calibrate: --bound cells.centers_mm: each centre is bounded by its own slot (between "
          "the midpoints to its neighbours), which keeps the laminates apart; one range for "
          "every centre cannot. Free cells.first_center_mm and cells.pitch_mm to bound the "
          "layout.");
    }
    for (size_t k = 0; k < out.size(); ++k) {
      CalibrationParameter& p = out[k];
      if (p.group != b.group) continue;
      const auto shown = [&](double v) { return FileValue(p, v); };
      if (!(std::isfinite(b.lower) && std::isfinite(b.upper) && b.lower < b.upper)) {
        throw std::invalid_argument(fmt::format(
            "calibrate: --bound {}: the lower bound must be below the upper; got {} … {}.", b.group,
            shown(b.lower), shown(b.upper)));
      }
      // The default bounds are the physical range (with the factor-of-2 trust region of the
      // materials): a user's bound may narrow it and widen the trust region, not leave the
      // physics. Factors' ranges are open at 0 (and at 1 for damping), positions' closed.
      const Physical& range = physical[k];
      const double slack = 1e-12 * std::max(1.0, std::abs(range.hi));
      const bool open = p.log_scale;
      const bool physical_low = open ? b.lower > range.lo : b.lower >= range.lo - slack;
      const bool physical_high =
          (p.group.rfind("damping.", 0) == 0) ? b.upper < range.hi : b.upper <= range.hi + slack;
      if (!physical_low || !physical_high) {
        throw std::invalid_argument(
            fmt::format("calibrate: --bound {}: {} … {} leaves the physical range ({}).", b.group,
                        shown(b.lower), shown(b.upper), range.text));
      }
      if (!(b.lower <= p.start && p.start <= b.upper)) {
        throw std::invalid_argument(
            fmt::format("calibrate: --bound {}: {} … {} does not hold the start value {} of {}.",
                        b.group, shown(b.lower), shown(b.upper), shown(p.start), p.key));
      }
      p.lower = b.lower;
      p.upper = b.upper;
    }
  }
  return out;
}

beam::BeamSpec ApplyParameters(beam::BeamSpec spec, const std::vector<CalibrationParameter>& p,
                               const Eigen::VectorXd& values) {
  const int n = spec.num_cells();
  std::optional<std::pair<double, double>> layout;
  for (size_t k = 0; k < p.size(); ++k) {
    const double v = values[static_cast<Eigen::Index>(k)];
    const std::string& g = p[k].group;
    if (g == "beam.thickness_mm") {
      spec.beam.thickness = v;
    } else if (g == "beam.youngs_modulus_gpa") {
      spec.beam.youngs_modulus = v;
    } else if (g == "beam.density_kg_m3") {
      spec.beam.density = v;
    } else if (g == "cells.first_center_mm" || g == "cells.pitch_mm") {
      if (!layout) layout = UniformLayout(spec.cell_centers);
      if (!layout) throw std::invalid_argument("calibrate: the cell layout is not uniform.");
      (g == "cells.first_center_mm" ? layout->first : layout->second) = v;
    } else if (g == "cells.centers_mm") {
      spec.cell_centers[p[k].index] = v;
    } else if (g == "cells.coupling") {
      if (spec.cell_coupling.empty()) spec.cell_coupling.assign(n, 1.0);
      spec.cell_coupling[p[k].index] = v;
    } else if (g == "damping.zeta") {
      spec.damping.zeta = v;
    } else if (g == "damping.modes") {
      auto& modes = spec.damping.per_mode;
      const auto it = std::find_if(modes.begin(), modes.end(),
                                   [&](const auto& m) { return m.first == p[k].index; });
      if (it != modes.end())
        it->second = v;
      else
        modes.emplace_back(p[k].index, v);
    } else if (g == "patch.laminate.thickness_mm") {
      spec.patch.laminate.thickness = v;
    } else if (g == "patch.ceramic.thickness_mm") {
      spec.patch.ceramic.thickness = v;
    } else if (g == "electrical.charge_amplifier.feedback_capacitance_nf") {
      spec.electrical.charge_amplifier.feedback_capacitance = v;
    }
  }
  if (layout) spec.cell_centers = beam::BeamSpec::UniformCenters(n, layout->first, layout->second);
  std::sort(spec.damping.per_mode.begin(), spec.damping.per_mode.end());
  return spec;
}

double Mac(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const double ab = a.dot(b), aa = a.squaredNorm(), bb = b.squaredNorm();
  if (!(aa > 0.0 && bb > 0.0)) return 0.0;
  return ab * ab / (aa * bb);
}

namespace {

// ω_r (rad/s) of the one-mode fit over bins a…b (see FindMeasuredPeaks); NaN if it fails.
double ResonanceInWindow(const lti::FrequencyResponse& H, int a, int b, double w0) {
  const int count = b - a + 1, n = H.num_outputs(), m = H.num_inputs();
  // s scaled by w0: s̃ = jω/w0; d(s̃) = s̃² + α₁ s̃ + α₀.
  Eigen::VectorXd weight = Eigen::VectorXd::Ones(count);
  double a0 = 1.0, a1 = 0.0;
  for (int pass = 0; pass < 4; ++pass) {
    // The numerator n₀ + n₁s̃ + n₂s̃² with complex coefficients (the sensor's high-pass turns
    // the residues by a few degrees near the first mode), split into real and imaginary rows:
    // the columns are Re and Im of n₀, n₁, n₂.
    Eigen::MatrixXd basis(2 * count, 6);
    for (int q = 0; q < count; ++q) {
      const double u = H.grid()[a + q] / w0;
      const double wq = weight[q];
      // n₀: (1, 0), (0, 1); s̃ n₁ = ju n₁: (0, u), (−u, 0); s̃² n₂ = −u² n₂: (−u², 0), (0, −u²)
      basis.row(2 * q) << wq, 0.0, 0.0, -u * wq, -u * u * wq, 0.0;
      basis.row(2 * q + 1) << 0.0, wq, u * wq, 0.0, 0.0, -u * u * wq;
    }
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(basis);
    const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(2 * count, 6);
    Eigen::MatrixXd A(2 * count * n * m, 2);
    Eigen::VectorXd rhs(2 * count * n * m);
    int row = 0;
    for (int j = 0; j < m; ++j) {
      for (int i = 0; i < n; ++i) {
        Eigen::MatrixXd block(2 * count, 3);  // columns: H α₀, H s̃ α₁, H s̃² (→ rhs)
        for (int q = 0; q < count; ++q) {
          const double u = H.grid()[a + q] / w0;
          const std::complex<double> h = H(a + q, i, j) * weight[q];
          const std::complex<double> hs = h * std::complex<double>(0.0, u);
          const std::complex<double> hss = -h * u * u;
          block.row(2 * q) << h.real(), hs.real(), hss.real();
          block.row(2 * q + 1) << h.imag(), hs.imag(), hss.imag();
        }
        // Project out the numerator: residual H·d − N, N free in span(basis).
        block -= Q * (Q.transpose() * block);
        // Scale each entry to unit size so that every entry counts.
        const double scale = block.col(2).norm();
        if (!(scale > 0.0)) continue;
        A.block(row, 0, 2 * count, 2) = block.leftCols(2) / scale;
        rhs.segment(row, 2 * count) = -block.col(2) / scale;
        row += 2 * count;
      }
    }
    if (row == 0) return std::numeric_limits<double>::quiet_NaN();
    const Eigen::Vector2d sol = A.topRows(row).colPivHouseholderQr().solve(rhs.head(row));
    a0 = sol[0];
    a1 = sol[1];
    if (!(a0 > 0.0)) return std::numeric_limits<double>::quiet_NaN();
    for (int q = 0; q < count; ++q) {
      const double u = H.grid()[a + q] / w0;
      weight[q] = 1.0 / std::abs(std::complex<double>(a0 - u * u, a1 * u));
    }
    weight /= weight.maxCoeff();
  }
  return w0 * std::sqrt(a0);
}

}  // namespace

std::vector<MeasuredPeak> FindMeasuredPeaks(const lti::FrequencyResponse& measured) {
  const int F = measured.num_frequencies();
  const Eigen::VectorXd f = measured.grid().hz();
  Eigen::VectorXd s(F);
  for (int k = 0; k < F; ++k) s[k] = measured.Matrix(k).cwiseAbs2().sum();
  std::vector<MeasuredPeak> peaks;
  const double span = std::log1p(kCalibrationPeakSpan);
  for (int k = 1; k + 1 < F; ++k) {
    if (!(s[k] >= s[k - 1] && s[k] > s[k + 1])) continue;
    double left = std::numeric_limits<double>::infinity(), right = left;
    bool left_reached = false, right_reached = false;
    for (int q = k - 1; q >= 0; --q) {
      if (std::log(f[k] / f[q]) > span) {
        left_reached = true;
        break;
      }
      left = std::min(left, s[q]);
      if (s[q] > s[k]) break;  // a higher point: not the highest within the span
    }
    for (int q = k + 1; q < F; ++q) {
      if (std::log(f[q] / f[k]) > span) {
        right_reached = true;
        break;
      }
      right = std::min(right, s[q]);
      if (s[q] > s[k]) break;
    }
    if (!left_reached || !right_reached) continue;
    bool highest = true;
    for (int q = k - 1; q >= 0 && std::log(f[k] / f[q]) <= span; --q) highest &= s[q] <= s[k];
    for (int q = k + 1; q < F && std::log(f[q] / f[k]) <= span; ++q) highest &= s[q] < s[k];
    if (!highest) continue;
    if (!(s[k] >= kCalibrationPeakProminence * std::max(left, right))) continue;
    // The resonance of a one-mode model fitted over the bins above half the peak (at least
    // three on each side): every entry H_ij(s) = N_ij(s)/(s² + a₁s + a₀) with its own complex
    // second-order numerator (the mode's residue, a background and its slope) and the
    // denominator shared. Linear least squares in a₀, a₁ once the numerators are projected
    // out, reweighted by 1/|d(s)| of the previous pass (Sanathanan–Koerner) so that the bias
    // of the linearization goes; ω_r = √a₀. The peak of Σ|H_ij|² itself sits off the
    // resonance by up to ~0.5 % where a background adds to the mode on one side.
    int a = k, b = k;
    while (a > 0 && s[a - 1] >= 0.5 * s[k]) --a;
    while (b + 1 < F && s[b + 1] >= 0.5 * s[k]) ++b;
    a = std::max(0, std::min(a, k - 3));
    b = std::min(F - 1, std::max(b, k + 3));
    const double wk = measured.grid()[k];
    const double x = ResonanceInWindow(measured, a, b, wk);
    if (!(x > 0.0) || x < measured.grid()[a] || x > measured.grid()[b]) continue;
    MeasuredPeak peak;
    peak.f_hz = x / (2 * std::numbers::pi);
    const Eigen::MatrixXd im = measured.Matrix(k).imag();
    const Eigen::MatrixXd sym = 0.5 * (im + im.transpose());
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(sym);
    Eigen::Index best = 0;
    eig.eigenvalues().cwiseAbs().maxCoeff(&best);
    peak.shape = eig.eigenvectors().col(best);
    peaks.push_back(std::move(peak));
  }
  return peaks;
}

std::vector<ModePair> PairModes(const beam::Twin& twin, const std::vector<MeasuredPeak>& peaks,
                                std::pair<double, double> band_hz) {
  const int n = twin.spec.num_cells();
  std::vector<bool> used(peaks.size(), false);
  std::vector<ModePair> pairs;
  const double span = std::log1p(kPairSpan);
  for (int r = 0; r < twin.frequencies_hz.size(); ++r) {
    const double fr = twin.frequencies_hz(r);
    if (fr < band_hz.first || fr > band_hz.second) continue;
    const Eigen::VectorXd shape = twin.mechanical.c().topRows(n).col(r);
    int best = -1;
    double best_distance = span, best_mac = 0.0;
    for (size_t q = 0; q < peaks.size(); ++q) {
      if (used[q]) continue;
      const double distance = std::abs(std::log(peaks[q].f_hz / fr));
      const double mac = Mac(shape, peaks[q].shape);
      if (distance <= best_distance && mac >= kPairMac) {
        best = static_cast<int>(q);
        best_distance = distance;
        best_mac = mac;
      }
    }
    if (best < 0) continue;
    used[best] = true;
    pairs.push_back({r + 1, best, fr, peaks[best].f_hz, best_mac});
  }
  return pairs;
}

namespace {

// The model that both stages evaluate: the beam model with the parameters set, its twin built.
class Model {
 public:
  Model(beam::BeamSpec base, std::vector<CalibrationParameter> parameters)
      : base_(std::move(base)), parameters_(std::move(parameters)) {}

  int size() const { return static_cast<int>(parameters_.size()); }
  const std::vector<CalibrationParameter>& parameters() const { return parameters_; }

  Eigen::VectorXd Values(const double* x) const {
    Eigen::VectorXd v(size());
    for (int k = 0; k < size(); ++k) v[k] = ToValue(parameters_[k], x[k]);
    return v;
  }
  beam::BeamSpec Spec(const double* x) const {
    return ApplyParameters(base_, parameters_, Values(x));
  }
  // The twin at x, or nothing if the parameters make the model invalid.
  std::optional<beam::Twin> Build(const double* x) const {
    ++evaluations_;
    try {
      return beam::BuildTwin(Spec(x));
    } catch (const std::exception&) {
      return std::nullopt;
    }
  }
  long evaluations() const { return evaluations_.load(); }

  // The step of parameter k at x for central differences, inside the bounds: (x_minus, x_plus).
  std::pair<double, double> Step(int k, double x, double step, double lower_x,
                                 double upper_x) const {
    double lo = x - step, hi = x + step;
    if (hi > upper_x) {
      hi = x;
      lo = x - step;
    } else if (lo < lower_x) {
      lo = x;
      hi = x + step;
    }
    (void)k;
    return {lo, hi};
  }

 private:
  beam::BeamSpec base_;
  std::vector<CalibrationParameter> parameters_;
  mutable std::atomic<long> evaluations_{0};
};

// A cost function whose residuals are r(x) from `fill`. Its Jacobian: the columns marked
// `numeric` by central differences (in parallel), the others as `fill` writes them when given a
// Jacobian (row-major, N × p) to fill.
class CentralDifferenceCost : public ceres::CostFunction {
 public:
  using Fill = std::function<bool(const double* x, double* r, double* J)>;
  CentralDifferenceCost(int residuals, const Model& model, Fill fill, std::vector<bool> numeric,
                        double step, Eigen::VectorXd lower_x, Eigen::VectorXd upper_x)
      : model_(model),
        fill_(std::move(fill)),
        numeric_(std::move(numeric)),
        step_(step),
        lower_(std::move(lower_x)),
        upper_(std::move(upper_x)) {
    set_num_residuals(residuals);
    mutable_parameter_block_sizes()->push_back(model.size());
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const int p = model_.size(), N = num_residuals();
    const double* x = parameters[0];
    double* J = jacobians ? jacobians[0] : nullptr;
    if (J) std::fill(J, J + static_cast<size_t>(N) * p, 0.0);
    if (!fill_(x, residuals, J)) return false;
    if (!J) return true;
    std::vector<int> columns;
    for (int k = 0; k < p; ++k)
      if (numeric_[k]) columns.push_back(k);
    std::atomic<bool> ok{true};
    const int count = static_cast<int>(columns.size());
#pragma omp parallel for schedule(dynamic, 1)
    for (int c = 0; c < count; ++c) {
      if (!ok) continue;
      const int k = columns[c];
      std::vector<double> xs(x, x + p), r_lo(N), r_hi(N);
      const auto [lo, hi] = model_.Step(k, x[k], step_, lower_[k], upper_[k]);
      xs[k] = lo;
      const bool ok_lo = lo == x[k] ? (std::copy(residuals, residuals + N, r_lo.begin()), true)
                                    : fill_(xs.data(), r_lo.data(), nullptr);
      xs[k] = hi;
      const bool ok_hi = hi == x[k] ? (std::copy(residuals, residuals + N, r_hi.begin()), true)
                                    : fill_(xs.data(), r_hi.data(), nullptr);
      if (!ok_lo || !ok_hi) {
        ok = false;
        continue;
      }
      const double h = hi - lo;
      for (int i = 0; i < N; ++i) J[static_cast<size_t>(i) * p + k] = (r_hi[i] - r_lo[i]) / h;
    }
    return ok;
  }

 private:
  const Model& model_;
  Fill fill_;
  std::vector<bool> numeric_;
  double step_;
  Eigen::VectorXd lower_, upper_;
};

class Progress : public ceres::IterationCallback {
 public:
  explicit Progress(std::string stage) : stage_(std::move(stage)) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    std::fprintf(stderr, "calibrate: %s iteration %d: cost %.6g, step %s\n", stage_.c_str(),
                 s.iteration, s.cost, s.step_is_successful ? "taken" : "rejected");
    return ceres::SOLVER_CONTINUE;
  }

 private:
  std::string stage_;
};

ceres::Solver::Options SolverOptions(const CalibrationOptions& options) {
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  o.max_num_iterations = options.max_iterations;
  o.function_tolerance = 1e-12;
  o.gradient_tolerance = 1e-14;
  o.parameter_tolerance = 1e-12;
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  o.num_threads = 1;
  return o;
}

// The per-entry RMS of |ln(G/H)| over the grid.
Eigen::MatrixXd RmsLogError(const lti::FrequencyResponse& G, const lti::FrequencyResponse& H) {
  const int n = H.num_outputs(), m = H.num_inputs(), F = H.num_frequencies();
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(n, m);
  for (int k = 0; k < F; ++k)
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < n; ++i) sum(i, j) += std::norm(std::log(G(k, i, j) / H(k, i, j)));
  return (sum / F).cwiseSqrt();
}

// ±sd of a parameter in the solver's coordinate: % for a factor, mm for a position.
std::string SpreadText(const CalibrationParameter& p, double sd_x) {
  return p.log_scale ? fmt::format("±{:.2g} %", 100 * sd_x) : fmt::format("±{:.2g} mm", sd_x);
}

std::string CombinationText(const CalibrationParameter& a, const CalibrationParameter& b,
                            const Eigen::Matrix2d& cov_x) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov_x);
  const Eigen::Vector2d v = eig.eigenvectors().col(0);  // smallest variance
  const double sd = std::sqrt(std::max(eig.eigenvalues()[0], 0.0));
  const double k = v[1] / v[0];
  if (a.log_scale && b.log_scale) {
    return fmt::format("what the data determine is {} × {}^{:.3g}, to ±{:.2g} %", a.key, b.key, k,
                       100 * sd * std::abs(1.0 / v[0]));
  }
  return fmt::format(
      "what the data determine is the combination {} + {:.3g} × {} (in the solver's units: "
      "ln for factors, mm for positions), to ±{:.2g}",
      a.key, k, b.key, sd * std::abs(1.0 / v[0]));
}

}  // namespace

Eigen::ArrayXd CoherenceWeights(const lti::FrequencyResponse& coherence) {
  const int F = coherence.num_frequencies(), p = coherence.num_outputs(),
            m = coherence.num_inputs();
  Eigen::ArrayXd w(static_cast<Eigen::Index>(F) * p * m);
  Eigen::Index q = 0;
  const double full = kCoherenceFull / (1.0 - kCoherenceFull);
  for (int k = 0; k < F; ++k)
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < p; ++i) {
        const double g = coherence(k, i, j).real();
        if (!(g >= 0.0 && g <= 1.0)) {
          throw std::invalid_argument(fmt::format(
              "calibrate: the coherence of entry ({}, {}) at {:.6g} Hz is {}; coherence lies in "
              "[0, 1].",
              i + 1, j + 1, coherence.grid()[k] / (2 * std::numbers::pi), g));
        }
        w[q++] = g >= kCoherenceFull ? 1.0 : std::sqrt(g / (1.0 - g) / full);
      }
  return w;
}

CalibrationResult Calibrate(const beam::BeamSpec& start,
                            const std::vector<CalibrationParameter>& parameters,
                            const lti::FrequencyResponse& measured,
                            const CalibrationOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  const int n = start.num_cells();
  if (measured.num_outputs() != n || measured.num_inputs() != n) {
    throw std::invalid_argument(fmt::format(
        "calibrate: the measurement is {}×{} and the beam model has {} cells: it needs one "
        "sensor and one actuator per cell.",
        measured.num_outputs(), measured.num_inputs(), n));
  }
  if (parameters.empty()) throw std::invalid_argument("calibrate: no free parameters.");
  const int F = measured.num_frequencies();
  const Eigen::Index values = static_cast<Eigen::Index>(F) * n * n;
  if (options.weights.size() != 0 && options.weights.size() != values) {
    throw std::invalid_argument(fmt::format("calibrate: {} weights for {} measured values.",
                                            options.weights.size(), values));
  }
  if (options.weights.size() != 0 &&
      !(options.weights.isFinite().all() && (options.weights >= 0.0).all() &&
        (options.weights > 0.0).any())) {
    throw std::invalid_argument(
        "calibrate: the weights must be finite and ≥ 0, and not all 0 (a coherence of 0 "
        "everywhere leaves nothing to fit).");
  }
  const bool weighted = options.weights.size() != 0;
  for (int k = 0; k < F; ++k) {
    if (!measured.Matrix(k).allFinite() || (measured.Matrix(k).array().abs() == 0.0).any()) {
      throw std::invalid_argument(fmt::format(
          "calibrate: the measurement has a zero or non-finite entry at {:.6g} Hz: the log "
          "residual needs every entry nonzero.",
          measured.grid()[k] / (2 * std::numbers::pi)));
    }
  }
  const int threads = options.threads > 0 ? options.threads : omp_get_max_threads();
  const int saved_threads = omp_get_max_threads();
  omp_set_num_threads(threads);
  struct Restore {
    int t;
    ~Restore() { omp_set_num_threads(t); }
  } restore{saved_threads};

  beam::BeamSpec base = start;
  if (!base.modes.count) base.modes.count = beam::SelectedModeCount(start);
  const Model model(base, parameters);
  const int p = model.size();
  const lti::FrequencyGrid& grid = measured.grid();
  const Eigen::VectorXd f_hz = grid.hz();
  const std::pair<double, double> band{f_hz.minCoeff(), f_hz.maxCoeff()};

  Eigen::VectorXd lower_x(p), upper_x(p);
  for (int k = 0; k < p; ++k) {
    lower_x[k] = ToX(parameters[k], parameters[k].lower);
    upper_x[k] = ToX(parameters[k], parameters[k].upper);
  }
  std::vector<double> x(p, 0.0);

  CalibrationResult result;
  result.parameters = parameters;
  Eigen::VectorXd start_values(p);
  for (int k = 0; k < p; ++k) start_values[k] = parameters[k].start;
  result.start = start_values;

  const std::optional<beam::Twin> start_twin = model.Build(x.data());
  if (!start_twin) {
    beam::BuildTwin(base);  // throws the model's own error
    throw std::runtime_error("calibrate: the start model cannot be built.");
  }
  result.peaks = FindMeasuredPeaks(measured);
  result.pairs_start = PairModes(*start_twin, result.peaks, band);

  // Stage 1: the natural frequencies to the measured peaks.
  std::vector<int> modal;
  for (int k = 0; k < p; ++k)
    for (const Group& g : Groups())
      if (parameters[k].group == g.key && g.moves_modes) modal.push_back(k);
  if (options.modal_stage && !modal.empty()) {
    const std::vector<ModePair> pairs = result.pairs_start;
    if (pairs.size() < modal.size()) {
      result.warnings.push_back(fmt::format(
          "the modal first stage was skipped: {} model modes paired with measured peaks, fewer "
          "than the {} parameters that move the modes.",
          pairs.size(), modal.size()));
    } else {
      const int N = static_cast<int>(pairs.size());
      auto fill = [&](const double* xs, double* r, double*) {
        const std::optional<beam::Twin> twin = model.Build(xs);
        if (!twin) return false;
        for (int q = 0; q < N; ++q) {
          r[q] = std::log(twin->frequencies_hz(pairs[q].mode - 1) / pairs[q].measured_hz);
        }
        return true;
      };
      ceres::Problem problem;
      std::vector<bool> numeric_modal(p, false);
      for (int k : modal) numeric_modal[k] = true;
      auto* cost =
          new CentralDifferenceCost(N, model, fill, numeric_modal, options.step, lower_x, upper_x);
      problem.AddResidualBlock(cost, nullptr, x.data());
      for (int k = 0; k < p; ++k) {
        problem.SetParameterLowerBound(x.data(), k, lower_x[k]);
        problem.SetParameterUpperBound(x.data(), k, upper_x[k]);
      }
      std::vector<int> fixed;
      for (int k = 0; k < p; ++k)
        if (std::find(modal.begin(), modal.end(), k) == modal.end()) fixed.push_back(k);
      if (!fixed.empty()) problem.SetManifold(x.data(), new ceres::SubsetManifold(p, fixed));
      ceres::Solver::Options o = SolverOptions(options);
      Progress progress("modal stage");
      if (options.progress) o.callbacks.push_back(&progress);
      ceres::Solver::Summary summary;
      ceres::Solve(o, &problem, &summary);
      result.iterations_modal = static_cast<int>(summary.iterations.size()) - 1;
    }
  }

  // Stage 2: the FRF.
  const int N = 2 * F * n * n;
  // The columns with a closed form: a cell's coupling c_k scales row k and column k of G, so
  // ∂ln G_ij/∂ln c_k = δ_ik + δ_jk; a mode's damping enters only its own term of the modal sum,
  // ∂G_ij/∂ln ζ_r = S(ω) k_a c_ir b_jr · (−2jω_r ω ζ_r) h_r², h_r = 1/(ω_r² − ω² + 2jζ_rω_rω).
  std::vector<bool> numeric(p, true);
  for (int k = 0; k < p; ++k) {
    if (parameters[k].group == "cells.coupling" || parameters[k].group == "damping.modes")
      numeric[k] = false;
  }
  const Eigen::VectorXd& omega = grid.omega();
  auto fill = [&](const double* xs, double* r, double* J) {
    const std::optional<beam::Twin> twin = model.Build(xs);
    if (!twin) return false;
    const lti::FrequencyResponse G = twin->plant.LoopResponse(grid);
    size_t q = 0;
    for (int k = 0; k < F; ++k) {
      for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i) {
          const std::complex<double> ratio = G(k, i, j) / measured(k, i, j);
          if (!(std::isfinite(ratio.real()) && std::isfinite(ratio.imag()) && ratio != 0.0))
            return false;
          const std::complex<double> l = std::log(ratio);
          const double w = weighted ? options.weights[static_cast<Eigen::Index>(q / 2)] : 1.0;
          r[q++] = w * l.real();
          r[q++] = w * l.imag();
        }
      }
    }
    if (!J) return true;
    const Eigen::MatrixXd& c = twin->mechanical.c();
    const Eigen::MatrixXd& b = twin->mechanical.b();
    for (int col = 0; col < p; ++col) {
      if (numeric[col]) continue;
      const CalibrationParameter& par = parameters[col];
      if (par.group == "cells.coupling") {
        size_t row = 0;
        for (int k = 0; k < F; ++k) {
          for (int j = 0; j < n; ++j) {
            for (int i = 0; i < n; ++i) {
              const double w = weighted ? options.weights[static_cast<Eigen::Index>(row / 2)] : 1.0;
              J[row * p + col] = w * ((i == par.index) + (j == par.index));
              J[(row + 1) * p + col] = 0.0;
              row += 2;
            }
          }
        }
      } else {
        const int m = par.index - 1;
        const double wr = twin->mechanical.omega()[m], zr = twin->mechanical.zeta()[m];
        size_t row = 0;
        for (int k = 0; k < F; ++k) {
          const double w = omega[k];
          const std::complex<double> h =
              1.0 / std::complex<double>(wr * wr - w * w, 2 * zr * wr * w);
          const std::complex<double> factor = twin->sensor.Response(w) * twin->actuator_gain *
                                              std::complex<double>(0.0, -2 * wr * w * zr) * h * h;
          for (int j = 0; j < n; ++j) {
            for (int i = 0; i < n; ++i) {
              const double wt =
                  weighted ? options.weights[static_cast<Eigen::Index>(row / 2)] : 1.0;
              const std::complex<double> d = wt * factor * c(i, m) * b(j, m) / G(k, i, j);
              J[row * p + col] = d.real();
              J[(row + 1) * p + col] = d.imag();
              row += 2;
            }
          }
        }
      }
    }
    return true;
  };
  ceres::Problem problem;
  auto* cost = new CentralDifferenceCost(N, model, fill, numeric, options.step, lower_x, upper_x);
  problem.AddResidualBlock(cost, nullptr, x.data());
  for (int k = 0; k < p; ++k) {
    problem.SetParameterLowerBound(x.data(), k, lower_x[k]);
    problem.SetParameterUpperBound(x.data(), k, upper_x[k]);
  }
  {
    const lti::FrequencyResponse G0 = start_twin->plant.LoopResponse(grid);
    result.rms_log_error_start = RmsLogError(G0, measured);
  }
  ceres::Solver::Options o = SolverOptions(options);
  Progress progress("FRF stage");
  if (options.progress) o.callbacks.push_back(&progress);
  ceres::Solver::Summary summary;
  ceres::Solve(o, &problem, &summary);
  result.iterations = static_cast<int>(summary.iterations.size()) - 1;
  result.cost_start = summary.initial_cost;
  result.cost = summary.final_cost;
  // A value of weight 0 (coherence 0) carries no information: it is not counted.
  result.residuals = weighted ? 2 * static_cast<int>((options.weights > 0.0).count()) : N;
  result.converged = summary.termination_type == ceres::CONVERGENCE;
  result.termination = summary.message;
  result.sigma =
      result.residuals > p ? std::sqrt(2 * summary.final_cost / (result.residuals - p)) : kNaN;

  result.values = model.Values(x.data());
  result.calibrated = ApplyParameters(start, parameters, result.values);

  // Uncertainty: the covariance of x from the Jacobian at the solution, scaled by σ².
  result.standard_uncertainty = Eigen::VectorXd::Constant(p, kNaN);
  result.correlation = Eigen::MatrixXd::Constant(p, p, kNaN);
  Eigen::MatrixXd cov_x = Eigen::MatrixXd::Constant(p, p, kNaN);
  {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.null_space_rank = 0;  // fail on a rank-deficient Jacobian rather than drop directions
    co.num_threads = 1;
    ceres::Covariance covariance(co);
    std::vector<std::pair<const double*, const double*>> blocks = {{x.data(), x.data()}};
    if (covariance.Compute(blocks, &problem)) {
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> c(p, p);
      covariance.GetCovarianceBlock(x.data(), x.data(), c.data());
      cov_x = c * (result.sigma * result.sigma);
    } else {
      // Rank deficient: the directions of JᵀJ whose eigenvalue is below the reciprocal
      // condition number Ceres uses (1e-14 of the largest) are not determined by the data. A
      // parameter with weight in one of them is undetermined (NaN); the others keep the
      // covariance of the determined directions.
      std::vector<double> r(static_cast<size_t>(N));
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> J(N, p);
      const double* xs[] = {x.data()};
      double* js[] = {J.data()};
      if (cost->Evaluate(xs, r.data(), js)) {
        const Eigen::MatrixXd A = J.transpose() * J;
        const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(A);
        const Eigen::VectorXd& lambda = es.eigenvalues();
        const Eigen::MatrixXd& V = es.eigenvectors();
        const double floor = co.min_reciprocal_condition_number * lambda.maxCoeff();
        Eigen::MatrixXd pinv = Eigen::MatrixXd::Zero(p, p);
        std::vector<bool> undetermined(static_cast<size_t>(p), false);
        for (int i = 0; i < p; ++i) {
          if (lambda[i] > floor) {
            pinv += V.col(i) * V.col(i).transpose() / lambda[i];
          } else {
            for (int k = 0; k < p; ++k)
              if (std::abs(V(k, i)) > 1e-6) undetermined[static_cast<size_t>(k)] = true;
          }
        }
        cov_x = pinv * (result.sigma * result.sigma);
        std::string names;
        for (int k = 0; k < p; ++k) {
          if (!undetermined[static_cast<size_t>(k)]) continue;
          cov_x.row(k).setConstant(kNaN);
          cov_x.col(k).setConstant(kNaN);
          names += (names.empty() ? "" : ", ") + parameters[k].key;
        }
        result.warnings.push_back(fmt::format(
            "these data do not determine {} (the Jacobian at the solution is rank deficient: "
            "the FRF does not change, or changes only in a combination, when they move); free "
            "fewer parameters or bound them by another measurement.",
            names));
      } else {
        result.warnings.push_back(
            "the covariance could not be computed: the Jacobian at the solution is rank "
            "deficient.");
      }
    }
  }
  for (int k = 0; k < p; ++k) {
    const double var = cov_x(k, k);
    if (!(var > 0.0)) continue;
    const double sd_x = std::sqrt(var);
    result.standard_uncertainty[k] =
        parameters[k].log_scale ? result.values[k] * sd_x : sd_x * ScaleOf(parameters[k]);
  }
  for (int a = 0; a < p; ++a) {
    for (int b = 0; b < p; ++b) {
      if (cov_x(a, a) > 0.0 && cov_x(b, b) > 0.0)
        result.correlation(a, b) = cov_x(a, b) / std::sqrt(cov_x(a, a) * cov_x(b, b));
    }
  }
  for (int a = 0; a < p; ++a) {
    for (int b = a + 1; b < p; ++b) {
      const double rho = result.correlation(a, b);
      if (!(std::abs(rho) > options.correlation_warning)) continue;
      Eigen::Matrix2d c2;
      c2 << cov_x(a, a), cov_x(a, b), cov_x(b, a), cov_x(b, b);
      result.warnings.push_back(fmt::format(
          "{} and {} cannot be separated by these data (correlation {:+.4f}): {}; each alone is "
          "known only to {} and {}.",
          parameters[a].key, parameters[b].key, rho,
          CombinationText(parameters[a], parameters[b], c2),
          SpreadText(parameters[a], std::sqrt(cov_x(a, a))),
          SpreadText(parameters[b], std::sqrt(cov_x(b, b)))));
    }
  }
  for (int k = 0; k < p; ++k) {
    const double tol = 1e-9 * std::max(1.0, std::abs(upper_x[k] - lower_x[k]));
    if (x[k] <= lower_x[k] + tol || x[k] >= upper_x[k] - tol) {
      result.warnings.push_back(fmt::format(
          "{} ended at its {} bound {}: the fit wants it further; widen the bound with --bound "
          "if that is physical, or free other parameters.",
          parameters[k].key, x[k] <= lower_x[k] + tol ? "lower" : "upper",
          FileValue(parameters[k],
                    x[k] <= lower_x[k] + tol ? parameters[k].lower : parameters[k].upper)));
    }
  }

  const std::optional<beam::Twin> end_twin = model.Build(x.data());
  if (end_twin) {
    result.rms_log_error = RmsLogError(end_twin->plant.LoopResponse(grid), measured);
    result.pairs = PairModes(*end_twin, result.peaks, band);
  }
  result.twin_evaluations = model.evaluations();
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace metabeam::sysid
