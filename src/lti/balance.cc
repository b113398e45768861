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
      const double c = A.col(i).norm();
      const double r = A.row(i).norm();
      // Off-diagonal norms: remove the diagonal entry's contribution.
      const double d = std::abs(A(i, i));
      const double c_off = std::sqrt(std::max(c * c - d * d, 0.0));
      const double r_off = std::sqrt(std::max(r * r - d * d, 0.0));
      if (c_off == 0.0 || r_off == 0.0) continue;
      double g = r_off / kRadix, f = 1.0;
      double cc = c_off;
      const double s = c_off + r_off;
      while (cc < g) {
        f *= kRadix;
        cc *= kRadix;
        g /= kRadix;
        if (f > 1e150) break;
      }
      g = (r_off / f) * kRadix;
      while (cc >= g) {
        f /= kRadix;
        cc /= kRadix;
        g *= kRadix;
        if (f < 1e-150) break;
      }
      if ((cc + r_off / f) < kImprovement * s) {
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
