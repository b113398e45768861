#pragma once
// The stable end of a bracketed stability crossing, found in few evaluations: the gain-limit
// searches of the continuous loop (control/stability.cc), of the sweeps' own brackets
// (analysis/sweep.cc) and of the sampled-data loop (digital/sampled_loop.cc).

#include <algorithm>
#include <cmath>

namespace metabeam::internal {

// The stable end of a bracket [lo, hi] of a stability crossing, narrowed until hi − lo is at
// most `relative_tolerance` of hi: f(lo) < 0 <= f(hi) on entry and at every step. Brent's method
// (R. P. Brent, "Algorithms for Minimization without Derivatives", 1973, ch. 4): inverse
// quadratic or linear interpolation where it shrinks the bracket fast enough, bisection where
// it does not, and a step of at least the tolerance, so the bracket closes in a few steps where
// f is smooth and never more slowly than by bisection (to a constant factor). `f` is a
// continuous measure of instability, negative exactly where the loop is called stable.
template <typename F>
double RefineCrossing(F&& f, double lo, double f_lo, double hi, double f_hi,
                      double relative_tolerance) {
  // b: the newest point, c: the point on the other side of the crossing, a: the previous b.
  double a = lo, fa = f_lo, b = hi, fb = f_hi, c = a, fc = fa;
  double d = b - a, e = d;
  auto stable = [](double v) { return v < 0.0; };
  for (;;) {
    if (stable(fb) == stable(fc)) {
      c = a;
      fc = fa;
      d = e = b - a;
    }
    if (std::abs(fc) < std::abs(fb)) {
      a = b;
      b = c;
      c = a;
      fa = fb;
      fb = fc;
      fc = fa;
    }
    const double step_min = 0.5 * relative_tolerance * std::max(b, c);
    const double m = 0.5 * (c - b);
    if (!(std::abs(m) > step_min) || !std::isfinite(fb) || !std::isfinite(fc)) break;
    if (std::abs(e) >= step_min && std::abs(fa) > std::abs(fb) && std::isfinite(fa)) {
      const double s = fb / fa;
      double p, q;
      if (a == c) {
        p = 2.0 * m * s;
        q = 1.0 - s;
      } else {
        const double qa = fa / fc, r = fb / fc;
        p = s * (2.0 * m * qa * (qa - r) - (b - a) * (r - 1.0));
        q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
      }
      if (p > 0.0) {
        q = -q;
      } else {
        p = -p;
      }
      if (2.0 * p < std::min(3.0 * m * q - std::abs(step_min * q), std::abs(e * q))) {
        e = d;
        d = p / q;
      } else {
        d = e = m;
      }
    } else {
      d = e = m;
    }
    a = b;
    fa = fb;
    b += std::abs(d) > step_min ? d : (m > 0.0 ? step_min : -step_min);
    fb = f(b);
  }
  // A value that is not finite ends the interpolation early; bisect the rest of the way.
  double s_lo = stable(fb) ? b : c, s_hi = stable(fb) ? c : b;
  while (s_hi - s_lo > relative_tolerance * s_hi) {
    const double mid = 0.5 * (s_lo + s_hi);
    (stable(f(mid)) ? s_lo : s_hi) = mid;
  }
  return s_lo;
}

}  // namespace metabeam::internal
