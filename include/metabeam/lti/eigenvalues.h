#pragma once
/// @file
/// Eigenvalues of a real square matrix that do not depend on one QR iteration converging.

#include <Eigen/Dense>

namespace metabeam::lti {

/// The eigenvalues of the real square matrix A, in no particular order. Balance A first
/// (Balance()) for accuracy; A is used as given.
///
/// Eigen's real Schur iteration (Francis double shift) can stall on some matrices whatever its
/// iteration budget: a 130-state closed loop of an identified plant is one. A stalled iteration
/// is retried on Aᵀ (the same eigenvalues, another sequence of shifts) and then by the complex
/// Schur iteration on A, whose single shifts converge where the double shifts stalled.
/// @throws std::runtime_error naming `who` if none of the three converges.
Eigen::VectorXcd Eigenvalues(const Eigen::MatrixXd& A, const char* who);

}  // namespace metabeam::lti
