#pragma once
// Plants with known properties, shared by the tests.

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>

#include "metabeam/lti/frequency_response.h"
#include "metabeam/lti/modal_state_space.h"
#include "metabeam/lti/plant.h"

namespace metabeam::testing {

inline lti::ChannelRoles SquareRoles(int n) {
  lti::ChannelRoles roles;
  for (int i = 0; i < n; ++i) {
    roles.actuators.push_back(i);
    roles.sensors.push_back(i);
  }
  return roles;
}

/// An ideal collocated modal plant: G(s) = Σ_r ψ_r ψ_rᵀ/(s² + 2ζω_r s + ω_r²) + D with
/// D = g0 I − Σ_r ψ_r ψ_rᵀ/ω_r², so G(0) = g0 I exactly (like a cantilever, whose static
/// cross-gains vanish). ψ is a seeded random m×N matrix; modes are log-spaced over
/// [w_lo, w_hi]. The static correction is symmetric, so G is negative-imaginary.
inline lti::ModalStateSpace IdealCollocatedModal(int n, int modes, double zeta, double g0,
                                                 unsigned seed = 7, double w_lo = 60.0,
                                                 double w_hi = 6e4) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  Eigen::VectorXd omega(modes), z = Eigen::VectorXd::Constant(modes, zeta);
  Eigen::MatrixXd psi(n, modes);
  for (int r = 0; r < modes; ++r) {
    omega[r] = w_lo * std::pow(w_hi / w_lo, modes > 1 ? double(r) / (modes - 1) : 0.0);
    for (int i = 0; i < n; ++i) psi(i, r) = normal(rng) * omega[r] * 0.1;
  }
  Eigen::MatrixXd modal_static =
      psi * omega.array().square().inverse().matrix().asDiagonal() * psi.transpose();
  // Scale ψ so that the modal part stays below g0 on the diagonal, keeping D's diagonal > 0.
  const double worst = modal_static.diagonal().maxCoeff();
  psi *= std::sqrt(0.8 * g0 / worst);
  modal_static *= 0.8 * g0 / worst;
  const Eigen::MatrixXd D = g0 * Eigen::MatrixXd::Identity(n, n) - modal_static;
  return lti::ModalStateSpace(omega, z, psi, psi, D, lti::DefaultNames("Va", n),
                              lti::DefaultNames("Vs", n));
}

inline lti::Plant IdealCollocatedPlant(int n, int modes, double zeta, double g0,
                                       unsigned seed = 7) {
  return lti::Plant(IdealCollocatedModal(n, modes, zeta, g0, seed), SquareRoles(n));
}

/// A state change x = T z that hides a modal model's structure without making it worse
/// conditioned than a physical model: T = S Q P, with S = diag(1/ω_r, 1) per mode (so that the
/// blocks become [0 ω; −ω −2ζω], the scaling a physical model in energy coordinates has), Q a
/// seeded random orthogonal matrix (mixes every state, norm-preserving), and P a diagonal of
/// seeded powers of ten in [10^−spread, 10^spread] (a state scaling that balancing can undo).
inline Eigen::MatrixXd HidingSimilarity(const lti::ModalStateSpace& modal, unsigned seed,
                                        double spread) {
  const int n = 2 * modal.num_modes();
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::VectorXd s(n), p(n);
  for (int r = 0; r < modal.num_modes(); ++r) {
    s[2 * r] = 1.0 / modal.omega()[r];
    s[2 * r + 1] = 1.0;
  }
  Eigen::MatrixXd R(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) R(i, j) = normal(rng);
  const Eigen::MatrixXd Q = Eigen::HouseholderQR<Eigen::MatrixXd>(R).householderQ();
  for (int i = 0; i < n; ++i) p[i] = std::pow(10.0, spread * u(rng));
  return s.asDiagonal() * Q * p.asDiagonal();
}

/// Largest of |a_i − b_i| over the largest |b_i|: an error relative to the biggest entry.
template <typename A, typename B>
double RelativeToLargest(const A& a, const B& b) {
  const double scale = b.cwiseAbs().maxCoeff();
  return (a - b).cwiseAbs().maxCoeff() / (scale > 0.0 ? scale : 1.0);
}

/// The largest entry-wise relative error max |a_ij − b_ij|/|b_ij| (entries with b_ij = 0 must
/// match exactly). Unlike RelativeToLargest it does not let a large entry hide the error of a
/// small one, e.g. a deeply attenuated x_n/x_1 next to the unit x_1/x_1.
template <typename A, typename B>
double EntrywiseRelative(const A& a, const B& b) {
  double worst = 0.0;
  for (Eigen::Index j = 0; j < b.cols(); ++j)
    for (Eigen::Index i = 0; i < b.rows(); ++i) {
      const double scale = std::abs(b(i, j));
      const double err = std::abs(a(i, j) - b(i, j));
      worst = std::max(worst, scale > 0.0 ? err / scale : (err > 0.0 ? HUGE_VAL : 0.0));
    }
  return worst;
}

/// The worst over the grid of RelativeToLargest(a(jω_k), b(jω_k)).
inline double WorstRelativeError(const lti::FrequencyResponse& a, const lti::FrequencyResponse& b) {
  double worst = 0.0;
  for (int k = 0; k < a.num_frequencies(); ++k)
    worst = std::max(worst, RelativeToLargest(a.Matrix(k), b.Matrix(k)));
  return worst;
}

}  // namespace metabeam::testing
