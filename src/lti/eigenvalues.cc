#include "metabeam/lti/eigenvalues.h"

#include <fmt/format.h>

#include <complex>
#include <stdexcept>

namespace metabeam::lti {

Eigen::VectorXcd Eigenvalues(const Eigen::MatrixXd& A, const char* who) {
  if (A.rows() != A.cols()) {
    throw std::invalid_argument(
        fmt::format("{}: the matrix must be square; got {}×{}.", who, A.rows(), A.cols()));
  }
  if (A.rows() == 0) return {};
  {
    const Eigen::EigenSolver<Eigen::MatrixXd> es(A, /*computeEigenvectors=*/false);
    if (es.info() == Eigen::Success) return es.eigenvalues();
  }
  {
    const Eigen::EigenSolver<Eigen::MatrixXd> es(A.transpose(), /*computeEigenvectors=*/false);
    if (es.info() == Eigen::Success) return es.eigenvalues();
  }
  const Eigen::ComplexEigenSolver<Eigen::MatrixXcd> es(A.cast<std::complex<double>>(),
                                                       /*computeEigenvectors=*/false);
  if (es.info() == Eigen::Success) return es.eigenvalues();
  throw std::runtime_error(fmt::format(
      "{}: the eigenvalue iteration did not converge ({}×{} matrix; real QR on A and on Aᵀ and "
      "complex QR all stalled).",
      who, A.rows(), A.cols()));
}

}  // namespace metabeam::lti
