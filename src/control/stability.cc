#include "metabeam/control/stability.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <utility>
#include <vector>

#include "internal/crossing.h"
#include "metabeam/lti/balance.h"
#include "metabeam/lti/eigenvalues.h"
#include "metabeam/lti/frequency_grid.h"

namespace metabeam::control {

namespace {

// Entries of the closed loop must stay below this magnitude (a margin of eight decades under
// the largest double for the sums and the balancing that follow).
constexpr double kLoopRange = 1e300;

double MaxAbs(const Eigen::MatrixXd& M) { return M.size() ? M.cwiseAbs().maxCoeff() : 0.0; }

// A bound on the closed loop's entries, linear in the gains: each controller's realization
// holds σ g ω_c² and ω_c², and the interconnection multiplies them by the plant's B, C and D.
// Returns the bound and the cell that sets it.
std::pair<double, int> LoopProductBound(const lti::Plant& plant, const ControllerBank& bank) {
  const lti::StateSpace& P = plant.state_space();
  const double plant_factor =
      std::max(1.0, MaxAbs(P.B())) * std::max(1.0, MaxAbs(P.C())) * std::max(1.0, MaxAbs(P.D()));
  double worst = 0.0;
  int cell = 0;
  for (int i = 0; i < bank.size(); ++i) {
    const ResonantLowPass& law = bank.laws()[static_cast<size_t>(i)];
    const double w2 = law.omega_c * law.omega_c;
    const double bound = std::abs(law.gain) * w2 * std::max(1.0, w2) * plant_factor;
    if (!(bound <= worst)) {
      worst = bound;
      cell = i;
    }
  }
  return {worst, cell};
}

}  // namespace

lti::StateSpace CloseLoop(const lti::Plant& plant, const ControllerBank& bank) {
  const int n = plant.num_cells();
  if (bank.size() != n) {
    throw std::invalid_argument(fmt::format(
        "CloseLoop(): the controller bank must have one controller per cell ({}); got {}.", n,
        bank.size()));
  }
  if (const auto [bound, cell] = LoopProductBound(plant, bank); !(bound < kLoopRange)) {
    const ResonantLowPass& law = bank.laws()[static_cast<size_t>(cell)];
    const lti::StateSpace& P = plant.state_space();
    throw std::invalid_argument(fmt::format(
        "CloseLoop(): the controller of cell {} (gain {:g} V/V at f_c = {:g} Hz) with the "
        "plant's largest |B|, |C|, |D| ({:g}, {:g}, {:g}) gives closed-loop entries beyond the "
        "range of double (g ω_c² max(1, ω_c²) |B| |C| |D| = {:g} > {:g}); lower the gain or f_c.",
        cell + 1, law.gain, law.omega_c / (2.0 * std::numbers::pi), MaxAbs(P.B()), MaxAbs(P.C()),
        MaxAbs(P.D()), bound, kLoopRange));
  }
  const lti::StateSpace& P = plant.state_space();
  const lti::StateSpace K = bank.ToStateSpace();
  const int np = P.num_states(), nk = K.num_states(), p = P.num_outputs(), m = P.num_inputs();
  Eigen::MatrixXd Ea = Eigen::MatrixXd::Zero(m, n), Es = Eigen::MatrixXd::Zero(p, n);
  for (int i = 0; i < n; ++i) {
    Ea(plant.roles().actuators[i], i) = 1.0;
    Es(plant.roles().sensors[i], i) = 1.0;
  }
  // y = C x + D w − D Ea (Ck xk + Dk Esᵀ y)  ⇒  (I + D Ea Dk Esᵀ) y = C x + D w − D Ea Ck xk.
  const Eigen::MatrixXd loop =
      Eigen::MatrixXd::Identity(p, p) + P.D() * Ea * K.D() * Es.transpose();
  Eigen::FullPivLU<Eigen::MatrixXd> lu(loop);
  // The algebraic loop is solvable only if I + D Ea Dk Esᵀ is invertible; a reciprocal
  // condition near round-off means the interconnection is ill-posed.
  constexpr double kIllPosedRcond = 1e-12;
  if (!lu.isInvertible() || lu.rcond() < kIllPosedRcond) {
    throw std::runtime_error(fmt::format(
        "CloseLoop(): the loop is ill-posed: I + D·Dc is singular (reciprocal condition {:.3g}).",
        lu.rcond()));
  }
  Eigen::MatrixXd Cy(p, np + nk);
  Cy << P.C(), -P.D() * Ea * K.C();
  Cy = lu.solve(Cy);
  const Eigen::MatrixXd Dy = lu.solve(P.D());
  Eigen::MatrixXd Ycx(n, np + nk);
  Ycx << Eigen::MatrixXd::Zero(n, np), K.C();
  Ycx += K.D() * Es.transpose() * Cy;
  const Eigen::MatrixXd Ycw = K.D() * Es.transpose() * Dy;

  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(np + nk, np + nk);
  A.topLeftCorner(np, np) = P.A();
  A.bottomRightCorner(nk, nk) = K.A();
  A.topRows(np) -= P.B() * Ea * Ycx;
  A.bottomRows(nk) += K.B() * Es.transpose() * Cy;
  Eigen::MatrixXd B(np + nk, m);
  B << P.B() - P.B() * Ea * Ycw, K.B() * Es.transpose() * Dy;
  return lti::StateSpace(std::move(A), std::move(B), std::move(Cy), Dy, P.input_names(),
                         P.output_names());
}

Eigen::VectorXd DefaultSigns(const lti::Plant& plant) {
  Eigen::VectorXd qs;
  try {
    qs = plant.QuasiStaticGains();
  } catch (const std::runtime_error& e) {
    throw std::invalid_argument(fmt::format(
        "DefaultSigns(): {} The sign rule needs G(0), so give the sign explicitly.", e.what()));
  }
  return SignRule(qs);
}

Eigen::VectorXd SignRule(const Eigen::VectorXd& qs) {
  Eigen::VectorXd sign(qs.size());
  for (Eigen::Index i = 0; i < qs.size(); ++i) {
    if (!(qs[i] != 0.0) || !std::isfinite(qs[i])) {
      throw std::invalid_argument(fmt::format(
          "DefaultSigns(): the quasi-static gain of cell {} is {}; the sign rule needs a finite, "
          "non-zero G_ii^qs, so give the sign explicitly.",
          i + 1, qs[i]));
    }
    sign[i] = qs[i] > 0.0 ? -1.0 : 1.0;
  }
  return sign;
}

StabilityReport AnalyzeStability(const lti::Plant& plant, const ControllerBank& bank) {
  const lti::StateSpace cl = CloseLoop(plant, bank);
  StabilityReport report;
  // Eigenvalues carry an absolute error of about ε‖A‖ (balanced), so a real part within a few
  // hundred ε‖A‖ of zero cannot be called negative: such a pole counts as not stable.
  constexpr double kMarginFactor = 1e-13;
  if (cl.num_states() > 0) {
    const lti::Balanced balanced = lti::Balance(cl.A());
    report.poles = lti::Eigenvalues(balanced.A, "AnalyzeStability()");
    report.margin = kMarginFactor * balanced.A.cwiseAbs().colwise().sum().maxCoeff();
  }
  // Largest real part first; within a conjugate pair, the upper pole first.
  std::sort(report.poles.begin(), report.poles.end(), [](const auto& a, const auto& b) {
    return a.real() != b.real() ? a.real() > b.real() : a.imag() > b.imag();
  });
  for (const auto& pole : report.poles)
    if (pole.real() >= -report.margin) report.unstable_poles.push_back(pole);
  report.stable = report.unstable_poles.empty();
  if (report.poles.size() == 0) {
    report.message = "stable (static loop, no poles)";
  } else if (report.stable) {
    report.message = fmt::format("stable; slowest pole {:.6g}{:+.6g}j 1/s", report.poles[0].real(),
                                 report.poles[0].imag());
  } else {
    report.message = fmt::format(
        "unstable; {} pole(s) with Re >= {:.3g} 1/s (marginal or unstable), largest Re {:.6g} 1/s",
        report.unstable_poles.size(), -report.margin, report.poles[0].real());
  }
  return report;
}

double StabilityReport::Instability() const {
  return poles.size() == 0 ? -std::numeric_limits<double>::infinity() : poles[0].real() + margin;
}

const char* ToString(GainLimitStatus status) {
  switch (status) {
    case GainLimitStatus::kFound:
      return "found";
    case GainLimitStatus::kUnbounded:
      return "unbounded";
    case GainLimitStatus::kUnstableAtZero:
      return "unstable_at_zero";
    case GainLimitStatus::kZeroGains:
      return "zero_gains";
    case GainLimitStatus::kInsufficientData:
      return "insufficient_data";
  }
  return "unknown";
}

void GainLimitOptions::Validate() const {
  if (!(max_scale > 1.0) || !std::isfinite(max_scale)) {
    throw std::invalid_argument(
        fmt::format("GainLimitOptions: max_scale must be finite and > 1; got {}.", max_scale));
  }
  if (!(relative_tolerance > 0.0 && relative_tolerance < 0.1)) {
    throw std::invalid_argument(fmt::format(
        "GainLimitOptions: relative_tolerance must be in (0, 0.1); got {}.", relative_tolerance));
  }
  if (scan_points < 1) {
    throw std::invalid_argument(
        fmt::format("GainLimitOptions: scan_points must be >= 1; got {}.", scan_points));
  }
}

GainLimit FindGainLimit(const lti::Plant& plant, const ControllerBank& bank,
                        const GainLimitOptions& options) {
  options.Validate();
  GainLimit out;
  try {
    out.qs_gain = plant.QuasiStaticGains();
    out.qs_limit = out.qs_gain.cwiseAbs().cwiseInverse();
  } catch (const std::runtime_error&) {
    // A pole at s = 0 leaves G(0) undefined; the true limit is still found from the poles.
  }
  out.identical_gains = true;
  for (const auto& law : bank.laws()) out.identical_gains &= law.gain == bank[0].gain;
  bool any_gain = false;
  for (const auto& law : bank.laws()) any_gain = any_gain || law.gain > 0.0;
  if (!any_gain) {
    out.status = GainLimitStatus::kZeroGains;
    out.message = "every controller gain is 0, so there is no gain direction to search";
    return out;
  }
  // The verdict at a scale as a number (StabilityReport::Instability), continuous in the
  // scale, so that the final bracket shrinks superlinearly.
  auto abscissa = [&](double scale) {
    return AnalyzeStability(plant, bank.WithGainScaled(scale)).Instability();
  };
  auto finish = [&](double scale, GainLimitStatus status, std::string message) {
    out.status = status;
    out.scale_limit = scale;
    out.gain_limit = out.identical_gains ? scale * bank[0].gain : 0.0;
    out.message = std::move(message);
    return out;
  };
  const double f_zero = abscissa(0.0);
  if (!(f_zero < 0.0)) {
    return finish(0.0, GainLimitStatus::kUnstableAtZero,
                  "the open loop (all gains 0) is already unstable");
  }
  // Scales whose closed loop would leave the range of double are not tried (CloseLoop refuses
  // them); the search then ends at the largest one that stays in range.
  double max_scale = options.max_scale;
  if (const double bound = LoopProductBound(plant, bank).first; bound > 0.0)
    max_scale = std::max(1.0, std::min(max_scale, 0.5 * kLoopRange / bound));
  // The scales tried while doubling, with their values: the scan below lands on them again
  // (hi·k/16 is hi/2^j exactly for k = 16/2^j), and a scale is never solved twice.
  std::vector<std::pair<double, double>> tried;
  auto at = [&](double scale) {
    for (const auto& [x, f] : tried)
      if (x == scale) return f;
    const double f = abscissa(scale);
    tried.emplace_back(scale, f);
    return f;
  };
  double hi = 1.0, f_hi = at(hi);
  while (f_hi < 0.0) {
    if (hi >= max_scale) {
      return finish(hi, GainLimitStatus::kUnbounded,
                    fmt::format("stable up to gain scale {:.3g} (the largest tried)", hi));
    }
    hi = std::min(2.0 * hi, max_scale);
    f_hi = at(hi);
  }
  // Scan (0, hi] for the first unstable sample, so that an instability window below hi is found.
  double lo = 0.0, f_lo = f_zero;
  for (int k = 1; k <= options.scan_points; ++k) {
    const double s = hi * k / options.scan_points;
    const double f = at(s);
    if (!(f < 0.0)) {
      hi = s;
      f_hi = f;
      break;
    }
    lo = s;
    f_lo = f;
  }
  lo = internal::RefineCrossing(abscissa, lo, f_lo, hi, f_hi, options.relative_tolerance);
  // The pole nearest the axis at the limit is the one that crosses: its frequency.
  const StabilityReport at_limit = AnalyzeStability(plant, bank.WithGainScaled(lo));
  if (at_limit.poles.size() > 0) out.crossing_hz = std::abs(at_limit.poles[0].imag()) / lti::kTwoPi;
  return finish(lo, GainLimitStatus::kFound,
                fmt::format("stable for gain scales below {:.9g}", lo));
}

}  // namespace metabeam::control
