#include "metabeam/lti/balance.h"

#include <gtest/gtest.h>

#include <cmath>

namespace metabeam::lti {
namespace {

// Eigenvalues of a balanced 2×2 of order-1 entries.
constexpr double kEigenRoundOff = 1e-12;
// Balancing must undo most of a 1e11 spread; three orders of magnitude is a loose floor.
constexpr double kNormReduction = 1e-3;

TEST(BalanceTest, ReducesTheNormOfABadlyScaledMatrixWithPowerOfTwoScales) {
  // A well-scaled matrix under a wild diagonal similarity.
  Eigen::MatrixXd A0(3, 3);
  A0 << -1, 2, 0.5, 1, -3, 1, 0.2, 1, -2;
  Eigen::VectorXd t(3);
  t << 1e-6, 1.0, 1e5;
  const Eigen::MatrixXd A = t.cwiseInverse().asDiagonal() * A0 * t.asDiagonal();
  const Balanced b = Balance(A);
  EXPECT_LT(b.A.norm(), kNormReduction * A.norm());
  for (int i = 0; i < 3; ++i) {
    const double l = std::log2(b.scale[i]);
    EXPECT_EQ(l, std::round(l)) << "scale " << i << " is not a power of two";
  }
  // The similarity is exact: T⁻¹ A T reproduces the balanced matrix.
  const Eigen::MatrixXd again = b.scale.cwiseInverse().asDiagonal() * A * b.scale.asDiagonal();
  EXPECT_EQ((again - b.A).cwiseAbs().maxCoeff(), 0.0);
}

TEST(BalanceTest, LeavesEigenvaluesUnchanged) {
  Eigen::MatrixXd A(2, 2);
  A << -1, 1e8, -1e-8, -1;
  const Balanced b = Balance(A);
  Eigen::EigenSolver<Eigen::MatrixXd> e(b.A);
  for (const auto& l : e.eigenvalues()) {
    EXPECT_NEAR(l.real(), -1.0, kEigenRoundOff);
    EXPECT_NEAR(std::abs(l.imag()), 1.0, kEigenRoundOff);
  }
}

}  // namespace
}  // namespace metabeam::lti
