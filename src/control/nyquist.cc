#include "metabeam/control/nyquist.h"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <utility>
#include <vector>

namespace metabeam::control {
namespace {

using Complex = std::complex<double>;
constexpr double kDegree = std::numbers::pi / 180.0;
// Relative difference below which a crossing found between grid points is the quasi-static one
// (assumption: a plateau flat to 1e-6, as G(jω_0) is to G(0) when ω_0 is 1000 times below the
// first mode).
constexpr double kPlateauTie = 1e-6;
// Largest relative change of a locus over the grid's first octave on a quasi-static plateau
// (assumption: 5 %, which a single mode's static line meets below 1/8 of its frequency and
// 1 % noise on the data does not spoil).
constexpr double kPlateauChange = 0.05;

void CheckLoop(const lti::FrequencyResponse& loop, const ControllerBank& bank) {
  const int n = bank.size();
  if (loop.num_outputs() != n || loop.num_inputs() != n) {
    throw std::invalid_argument(
        fmt::format("Nyquist: the loop response is {}×{}, the bank has {} cells (sensors × "
                    "actuators must be n×n, in cell order)",
                    loop.num_outputs(), loop.num_inputs(), n));
  }
  const int f = loop.num_frequencies();
  if (f < 2) {
    throw std::invalid_argument(
        fmt::format("Nyquist: the loop response has {} frequencies; at least 2 are needed", f));
  }
  const Eigen::VectorXd& w = loop.grid().omega();
  if (!(w[0] > 0.0)) {
    throw std::invalid_argument(
        "Nyquist: the grid starts at 0 Hz; the data route needs frequencies above 0 (the loop "
        "at the first one is taken as its quasi-static value)");
  }
  for (int k = 0; k < f; ++k) {
    if (!std::isfinite(w[k]) || (k > 0 && !(w[k] > w[k - 1]))) {
      throw std::invalid_argument(fmt::format(
          "Nyquist: the frequencies must be finite and strictly increasing (at point {})", k + 1));
    }
    if (!loop.Matrix(k).allFinite()) {
      throw std::invalid_argument(
          fmt::format("Nyquist: the loop response is not finite at {:.6g} Hz", w[k] / lti::kTwoPi));
    }
  }
}

// L(jω_k) = G(jω_k) C(jω_k), C diagonal: column j of G times C_j.
Eigen::MatrixXcd LoopAt(const lti::FrequencyResponse& loop, const Eigen::MatrixXcd& c, int k) {
  return loop.Matrix(k) * c.row(k).transpose().asDiagonal();
}

double Hz(const lti::FrequencyResponse& loop, int k) {
  return loop.grid().omega()[k] / lti::kTwoPi;
}

// The eigenvalues of L over the grid, F×n, each column one locus: the eigenvalues at k + 1 are
// assigned to the loci by nearest distance (pairs taken in increasing distance).
// `given`: the eigenvalues of L at every frequency (F×n, any order within a row), or null to
// compute them.
Eigen::MatrixXcd TrackedLoci(const lti::FrequencyResponse& loop, const Eigen::MatrixXcd& c,
                             const Eigen::MatrixXcd* given) {
  const int f = loop.num_frequencies(), n = static_cast<int>(c.cols());
  if (given && (given->rows() != f || given->cols() != n)) {
    throw std::invalid_argument(
        fmt::format("Nyquist: the given loop eigenvalues are {}×{}; the loop needs {}×{}.",
                    given->rows(), given->cols(), f, n));
  }
  Eigen::MatrixXcd loci(f, n);
  Eigen::ComplexEigenSolver<Eigen::MatrixXcd> solver;
  std::vector<std::pair<double, std::pair<int, int>>> pairs;
  pairs.reserve(static_cast<size_t>(n) * n);
  std::vector<char> used_locus(n), used_value(n);
  Eigen::VectorXcd values(n);
  for (int k = 0; k < f; ++k) {
    if (given) {
      values = given->row(k).transpose();
    } else {
      solver.compute(LoopAt(loop, c, k), /*computeEigenvectors=*/false);
      if (solver.info() != Eigen::Success) {
        throw std::runtime_error(fmt::format(
            "Nyquist: the eigenvalues of G C at {:.6g} Hz did not converge", Hz(loop, k)));
      }
      values = solver.eigenvalues();
    }
    if (k == 0) {
      loci.row(0) = values.transpose();
      continue;
    }
    pairs.clear();
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b) pairs.push_back({std::abs(loci(k - 1, a) - values[b]), {a, b}});
    std::sort(pairs.begin(), pairs.end());
    std::fill(used_locus.begin(), used_locus.end(), 0);
    std::fill(used_value.begin(), used_value.end(), 0);
    for (const auto& [distance, ab] : pairs) {
      const auto [a, b] = ab;
      if (used_locus[a] || used_value[b]) continue;
      loci(k, a) = values[b];
      used_locus[a] = used_value[b] = 1;
    }
  }
  return loci;
}

// The cubic through locus j at the grid points k − 1 … k + 2 (shifted to stay on the grid; the
// grid has at least 4 points), in log ω, plus `offset`: value(x) is the locus at ω = e^x.
struct LocusCubic {
  double u[4];
  Complex y[4];
  LocusCubic(const lti::FrequencyResponse& loop, const Eigen::MatrixXcd& loci, int j, int k,
             Complex offset) {
    const Eigen::VectorXd& w = loop.grid().omega();
    const int first = std::clamp(k - 1, 0, loop.num_frequencies() - 4);
    for (int i = 0; i < 4; ++i) {
      u[i] = std::log(w[first + i]);
      y[i] = offset + loci(first + i, j);
    }
  }
  // Lagrange form.
  Complex value(double x) const {
    Complex sum = 0.0;
    for (int i = 0; i < 4; ++i) {
      double weight = 1.0;
      for (int m = 0; m < 4; ++m)
        if (m != i) weight *= (x - u[m]) / (u[i] - u[m]);
      sum += weight * y[i];
    }
    return sum;
  }
};

struct Crossing {
  double scale = std::numeric_limits<double>::infinity();
  double hz = 0.0;
  int interval = -1;  // k of [k, k+1], −1 for the quasi-static crossing
  int locus = -1;
};

// Where locus j crosses the real axis inside [k, k + 1], by the cubic through the locus at
// k − 1 … k + 2 (shifted to stay on the grid) in log frequency: (log ω, the locus there).
std::pair<double, Complex> LocateCrossing(const lti::FrequencyResponse& loop,
                                          const Eigen::MatrixXcd& loci, int j, int k) {
  const int f = loop.num_frequencies();
  const Eigen::VectorXd& w = loop.grid().omega();
  double lo = std::log(w[k]), hi = std::log(w[k + 1]);
  double f_lo = loci(k, j).imag();
  if (f < 4) {  // a straight line between the two points
    const double t = f_lo / (f_lo - loci(k + 1, j).imag());
    return {lo + t * (hi - lo), loci(k, j) + t * (loci(k + 1, j) - loci(k, j))};
  }
  const LocusCubic cubic(loop, loci, j, k, 0.0);
  // The cubic passes through the grid values, so its imaginary part changes sign in [lo, hi]:
  // bisection down to round-off.
  for (int it = 0; it < 60 && hi - lo > 1e-15 * std::abs(hi); ++it) {
    const double mid = 0.5 * (lo + hi), f_mid = cubic.value(mid).imag();
    if ((f_mid < 0.0) == (f_lo < 0.0)) {
      lo = mid;
      f_lo = f_mid;
    } else {
      hi = mid;
    }
  }
  const double x = 0.5 * (lo + hi);
  return {x, cubic.value(x)};
}

// Below the first frequency the loop is taken to keep its value there (a quasi-static plateau)
// or to fall to 0 (a high-pass below the grid): either way a factor 1 + κλ of det(I + κ G C)
// must not turn round the origin on the way. That holds when κ|λ| ≤ tail_loop_gain (the factor
// stays in the right half-plane) or when λ is on a plateau: within start_phase_deg of the real
// axis and changing by at most kPlateauChange over the grid's first octave (a stretch between
// two modes is nearly real too, but not flat). Empty when every locus passes, else why not.
std::string CheckStart(const lti::FrequencyResponse& loop, const Eigen::MatrixXcd& loci,
                       double scale, const NyquistOptions& options) {
  const Eigen::VectorXd& w = loop.grid().omega();
  int octave = 0;
  while (octave + 1 < loop.num_frequencies() && w[octave] < 2.0 * w[0]) ++octave;
  for (int j = 0; j < loci.cols(); ++j) {
    const Complex l = loci(0, j);
    if (scale * std::abs(l) <= options.tail_loop_gain) continue;
    const double off = std::atan2(std::abs(l.imag()), std::abs(l.real())) / kDegree;
    const double change = std::abs(loci(octave, j) - l) / std::abs(l);
    if (off > options.start_phase_deg || w[octave] < 2.0 * w[0] || change > kPlateauChange) {
      return fmt::format(
          "at the first frequency, {:.6g} Hz, the loop is {:.3g} in magnitude, {:.1f}° off the "
          "real axis and changes by {:.0f} % over the next octave (it must be below {:g}, or "
          "within {:g}° of the real axis and flat to {:g} % over an octave): the grid must "
          "start in the quasi-static range, below the first mode",
          Hz(loop, 0), scale * std::abs(l), off, 100.0 * change, options.tail_loop_gain,
          options.start_phase_deg, 100.0 * kPlateauChange);
    }
  }
  return {};
}

std::string CheckTail(const lti::FrequencyResponse& loop, double radius, double scale,
                      const NyquistOptions& options) {
  if (scale * radius > options.tail_loop_gain) {
    return fmt::format(
        "at the last frequency, {:.6g} Hz, the loop gain (spectral radius of G C) is still "
        "{:.3g} (at most {:g}): the grid must reach where the controllers have rolled off",
        Hz(loop, loop.num_frequencies() - 1), scale * radius, options.tail_loop_gain);
  }
  return {};
}

// The change of arg(1 + λ_j) over [ω_k, ω_{k+1}]. Where the chord between the two values stays
// far from the origin (it is shorter than half their distance from it) the principal angle
// of their ratio is the change; nearer −1 the locus is followed on the cubic through its
// neighbours (LocateCrossing's), in steps short against the distance. `why` is set when the
// locus moves too far between the two points to be followed (max_locus_step) or passes
// through −1 itself.
double FactorTurn(const lti::FrequencyResponse& loop, const Eigen::MatrixXcd& loci, int j, int k,
                  const NyquistOptions& options, std::string* why) {
  const Complex a = 1.0 + loci(k, j), b = 1.0 + loci(k + 1, j);
  const double chord = std::abs(b - a), near = std::min(std::abs(a), std::abs(b));
  if (chord <= 0.5 * near) return std::arg(b / a);
  const double size = std::max(std::abs(loci(k, j)), std::abs(loci(k + 1, j)));
  const int f = loop.num_frequencies();
  if (chord > options.max_locus_step * size || f < 4) {
    *why = fmt::format(
        "between {:.6g} and {:.6g} Hz a locus of G C passes near −1 and moves by {:.2f} of its "
        "size (at most {:g}): too few points there to follow it",
        Hz(loop, k), Hz(loop, k + 1), chord / size, options.max_locus_step);
    return 0.0;
  }
  const Eigen::VectorXd& w = loop.grid().omega();
  const LocusCubic cubic(loop, loci, j, k, 1.0);
  const double lo = std::log(w[k]), hi = std::log(w[k + 1]);
  // Steps of the parameter short enough that each chord stays below a quarter of the distance,
  // refined where the locus comes nearer.
  double turn = 0.0, x = lo;
  Complex prev = a;
  int steps = 0;
  while (x < hi) {
    double dx = (hi - lo) / 16.0;
    Complex next;
    for (;;) {
      next = cubic.value(std::min(hi, x + dx));
      if (std::abs(next - prev) <= 0.25 * std::min(std::abs(prev), std::abs(next)) ||
          dx < 1e-12 * (hi - lo))
        break;
      dx *= 0.5;
    }
    if (std::abs(next) == 0.0 || ++steps > 100000) {
      *why = fmt::format(
          "a locus of G C passes through −1 between {:.6g} and {:.6g} Hz: the "
          "loop is on the boundary of stability",
          Hz(loop, k), Hz(loop, k + 1));
      return 0.0;
    }
    turn += std::arg(next / prev);
    prev = next;
    x = std::min(hi, x + dx);
  }
  return turn;
}

}  // namespace

void NyquistOptions::Validate() const {
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument(
          fmt::format("NyquistOptions: {} must be positive and finite; got {}", name, v));
    }
  };
  if (open_loop_unstable_poles < 0) {
    throw std::invalid_argument(fmt::format(
        "NyquistOptions: open_loop_unstable_poles must be ≥ 0; got {}", open_loop_unstable_poles));
  }
  positive(tail_loop_gain, "tail_loop_gain");
  if (!(tail_loop_gain < 1.0)) {
    throw std::invalid_argument(fmt::format(
        "NyquistOptions: tail_loop_gain must be below 1 (a loop gain of 1 can still reach −1); "
        "got {}",
        tail_loop_gain));
  }
  positive(start_phase_deg, "start_phase_deg");
  positive(max_locus_step, "max_locus_step");
  positive(max_scale, "max_scale");
}

Eigen::MatrixXcd LoopEigenvalues(const lti::FrequencyResponse& loop, const Eigen::VectorXd& d) {
  const int f = loop.num_frequencies(), n = loop.num_inputs();
  if (loop.num_outputs() != n || d.size() != n) {
    throw std::invalid_argument(fmt::format(
        "LoopEigenvalues(): need a square loop and one scale per input; got {}×{} and {}.",
        loop.num_outputs(), n, d.size()));
  }
  Eigen::MatrixXcd out(f, n);
  Eigen::ComplexEigenSolver<Eigen::MatrixXcd> solver;
  for (int k = 0; k < f; ++k) {
    solver.compute(loop.Matrix(k) * d.asDiagonal(), /*computeEigenvectors=*/false);
    if (solver.info() != Eigen::Success) {
      throw std::runtime_error(fmt::format(
          "Nyquist: the eigenvalues of G D at {:.6g} Hz did not converge", Hz(loop, k)));
    }
    out.row(k) = solver.eigenvalues().transpose();
  }
  return out;
}

NyquistReport NyquistStability(const lti::FrequencyResponse& loop, const ControllerBank& bank,
                               const NyquistOptions& options,
                               const Eigen::MatrixXcd* loop_eigenvalues) {
  options.Validate();
  CheckLoop(loop, bank);
  const int f = loop.num_frequencies(), n = bank.size();
  const Eigen::MatrixXcd loci = TrackedLoci(loop, bank.Evaluate(loop.grid()), loop_eigenvalues);
  NyquistReport report;
  auto undecided = [&](std::string reason) {
    report.decided = false;
    report.stable = false;
    report.reason = std::move(reason);
    report.message = "insufficient data: " + report.reason;
    return report;
  };
  // det(I + G C) = Π (1 + λ_i): its phase is the sum of the factors' phases, each followed
  // along its locus.
  // ω = 0 … ω_0 (CheckStart): each factor starts on the real axis, at 1 or, for a plateau
  // beyond −1, on the negative side.
  if (std::string why = CheckStart(loop, loci, 1.0, options); !why.empty())
    return undecided(std::move(why));
  double total = 0.0;
  for (int j = 0; j < n; ++j) {
    const Complex factor = 1.0 + loci(0, j);
    total += std::arg(factor / (factor.real() >= 0.0 ? 1.0 : -1.0));
  }
  for (int j = 0; j < n; ++j) {
    for (int k = 0; k + 1 < f; ++k) {
      std::string why;
      total += FactorTurn(loop, loci, j, k, options, &why);
      if (!why.empty()) return undecided(std::move(why));
    }
  }
  // ω_F … ∞: every locus has rolled off below tail_loop_gain < 1, so each factor stays in the
  // right half-plane and returns to 1 by its principal angle.
  if (std::string why = CheckTail(loop, loci.row(f - 1).cwiseAbs().maxCoeff(), 1.0, options);
      !why.empty())
    return undecided(std::move(why));
  for (int j = 0; j < n; ++j) total -= std::arg(1.0 + loci(f - 1, j));
  // Counterclockwise turns of det(I + G C) over ω from −∞ to ∞ are Δarg(0…∞)/π (the response
  // at −ω is the conjugate), and the closed loop has P minus that many poles with Re s > 0.
  report.winding = total / std::numbers::pi;
  const double z = options.open_loop_unstable_poles - report.winding;
  const double rounded = std::round(z);
  if (std::abs(z - rounded) > 0.25 || rounded < 0.0) {
    return undecided(fmt::format(
        "the phase of det(I + G C) turns by {:.3f}·π over the grid, which is no count of "
        "closed-loop poles with {} open-loop unstable poles declared",
        report.winding, options.open_loop_unstable_poles));
  }
  report.decided = true;
  report.unstable_poles = static_cast<int>(rounded);
  report.stable = report.unstable_poles == 0;
  report.message = report.stable
                       ? "stable (Nyquist: det(I + G C) does not encircle 0)"
                       : fmt::format("unstable (Nyquist: {} closed-loop pole{} with Re s > 0)",
                                     report.unstable_poles, report.unstable_poles == 1 ? "" : "s");
  return report;
}

const char* ToString(NyquistLimitStatus status) {
  switch (status) {
    case NyquistLimitStatus::kFound:
      return "found";
    case NyquistLimitStatus::kUnbounded:
      return "unbounded";
    case NyquistLimitStatus::kUnstableAtZero:
      return "unstable_at_zero";
    case NyquistLimitStatus::kZeroGains:
      return "zero_gains";
    case NyquistLimitStatus::kInsufficientData:
      return "insufficient_data";
  }
  return "unknown";
}

NyquistGainLimit FindNyquistGainLimit(const lti::FrequencyResponse& loop,
                                      const ControllerBank& bank, const NyquistOptions& options,
                                      const Eigen::MatrixXcd* loop_eigenvalues) {
  options.Validate();
  CheckLoop(loop, bank);
  NyquistGainLimit result;
  auto insufficient = [&](std::string reason) {
    result.status = NyquistLimitStatus::kInsufficientData;
    result.scale_limit = 0.0;
    result.reason = std::move(reason);
    result.message = "insufficient data: " + result.reason;
    return result;
  };
  bool any_gain = false;
  for (const ResonantLowPass& law : bank.laws()) any_gain = any_gain || law.gain != 0.0;
  if (!any_gain) {
    result.status = NyquistLimitStatus::kZeroGains;
    result.message = "every gain is 0: no direction to search";
    return result;
  }
  if (options.open_loop_unstable_poles > 0) {
    result.status = NyquistLimitStatus::kUnstableAtZero;
    result.message = fmt::format(
        "the open loop has {} unstable poles declared: it is unstable "
        "at scale 0",
        options.open_loop_unstable_poles);
    return result;
  }
  const int f = loop.num_frequencies();
  const Eigen::MatrixXcd c = bank.Evaluate(loop.grid());
  const Eigen::MatrixXcd loci = TrackedLoci(loop, c, loop_eigenvalues);

  Crossing best;
  // ω → 0: a locus that starts on the negative real axis crosses −1/κ there (a real pole
  // through s = 0).
  for (int j = 0; j < loci.cols(); ++j) {
    const Complex l = loci(0, j);
    const double off = std::atan2(std::abs(l.imag()), std::abs(l.real())) / kDegree;
    if (l.real() < 0.0 && off <= options.start_phase_deg) {
      const double scale = -1.0 / loci(0, j).real();
      if (scale < best.scale) best = {scale, 0.0, -1, j};
    }
  }
  for (int j = 0; j < loci.cols(); ++j) {
    for (int k = 0; k + 1 < f; ++k) {
      const Complex a = loci(k, j), b = loci(k + 1, j);
      if ((a.imag() < 0.0) == (b.imag() < 0.0) || (a.real() >= 0.0 && b.real() >= 0.0)) continue;
      const auto [u, value] = LocateCrossing(loop, loci, j, k);
      if (!(value.real() < 0.0)) continue;
      const double scale = -1.0 / value.real();
      // A sign change of Im λ on the quasi-static plateau (round-off on a locus that lies on
      // the real axis there) is the quasi-static crossing itself: it replaces that one only if
      // it is lower by more than the plateau's own spread.
      const bool lower =
          best.interval < 0 ? scale < best.scale * (1.0 - kPlateauTie) : scale < best.scale;
      if (lower) best = {scale, std::exp(u) / lti::kTwoPi, k, j};
    }
  }
  const double radius = loci.row(f - 1).cwiseAbs().maxCoeff();
  if (!(best.scale <= options.max_scale)) {
    if (std::string why = CheckTail(loop, radius, options.max_scale, options); !why.empty())
      return insufficient(std::move(why));
    if (std::string why = CheckStart(loop, loci, options.max_scale, options); !why.empty())
      return insufficient(std::move(why));
    result.status = NyquistLimitStatus::kUnbounded;
    result.scale_limit = options.max_scale;
    result.message = fmt::format("no locus of G C crosses the negative real axis up to scale {:g}",
                                 options.max_scale);
    return result;
  }
  if (std::string why = CheckTail(loop, radius, best.scale, options); !why.empty())
    return insufficient(std::move(why));
  if (std::string why = CheckStart(loop, loci, best.scale, options); !why.empty())
    return insufficient(std::move(why));
  // Every crossing must be resolved: near it, a locus moves between neighbours by at most
  // max_locus_step of its distance from the origin there (1/κ).
  if (best.interval >= 0) {
    const int k = best.interval, j = best.locus;
    const double step = std::abs(loci(k + 1, j) - loci(k, j)) * best.scale;
    if (step > options.max_locus_step) {
      return insufficient(fmt::format(
          "between {:.6g} and {:.6g} Hz a locus of G C moves by {:.2f} of its distance from 0 "
          "where it crosses the negative real axis (at most {:g}): too few points there",
          Hz(loop, k), Hz(loop, k + 1), step, options.max_locus_step));
    }
  }
  result.status = NyquistLimitStatus::kFound;
  result.scale_limit = best.scale;
  result.crossing_hz = best.hz;
  result.message =
      best.interval < 0
          ? fmt::format(
                "κ* = {:.6g}: a real pole crosses into Re s > 0 through s = 0 "
                "(the quasi-static crossing)",
                best.scale)
          : fmt::format("κ* = {:.6g}: the loop goes unstable at {:.6g} Hz", best.scale, best.hz);
  return result;
}

}  // namespace metabeam::control
