#include "metabeam/lti/balance.h"

#include <cmath>

namespace metabeam::lti {

Balanced Balance(const Eigen::MatrixXd& A_in) {
  Balanced out{A_in, Eigen::VectorXd::Ones(A_in.rows())};
  Eigen::MatrixXd& A = out.A;
  const Eigen::Index n = A.rows();
  constexpr double kRadix = 2.0;
  // Stop when a sweep improves no row/column pair by more than 5 %, as in dgebal.
  constexpr double kImprovement = 0.95;
  bool converged = false;
  for (int sweep = 0; sweep < 100 && !converged; ++sweep) {
    converged = true;
    for (Eigen::Index i = 0; i < n; ++i) {
      // Full row and column norms, diagonal included, as LAPACK's dgebal does since 3.5: the
      // diagonal is invariant under the scaling, so including it changes no decision of
      // substance and avoids the cancellation of subtracting it. stableNorm() cannot overflow.
      const double c = A.col(i).stableNorm();
      const double r = A.row(i).stableNorm();
      if (c == 0.0 || r == 0.0) continue;
      double g = r / kRadix, f = 1.0;
      double cc = c;
      const double s = c + r;
      while (cc < g) {
        f *= kRadix;
        cc *= kRadix;
        g /= kRadix;
        if (f > 1e150) break;
      }
      g = (r / f) * kRadix;
      while (cc >= g) {
        f /= kRadix;
        cc /= kRadix;
        g *= kRadix;
        if (f < 1e-150) break;
      }
      if ((cc + r / f) < kImprovement * s) {
        converged = false;
        out.scale(i) *= f;
        A.row(i) /= f;
        A.col(i) *= f;
      }
    }
  }
  return out;
}

}  // namespace metabeam::lti
