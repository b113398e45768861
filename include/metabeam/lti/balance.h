#pragma once
/// @file
/// Diagonal balancing of a state matrix (Parlett–Reinsch, radix 2).

#include <Eigen/Dense>

namespace metabeam::lti {

/// The result of Balance(): T⁻¹ A T with T = diag(scale), entries powers of two, so the
/// similarity introduces no rounding error.
struct Balanced {
  Eigen::MatrixXd A;      ///< n×n balanced matrix T⁻¹ A T
  Eigen::VectorXd scale;  ///< n diagonal of T (powers of two)
};

/// Balances A so that every row and column (off-diagonal part) have comparable norms; this
/// reduces the norm of A and makes eigenvalues and shifted solves more accurate on models whose
/// states have very different scales. Eigenvalues are unchanged. The algorithm is the one of
/// LAPACK's dgebal without permutations (Parlett & Reinsch 1969).
Balanced Balance(const Eigen::MatrixXd& A);

}  // namespace metabeam::lti
