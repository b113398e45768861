#include "metabeam/digital/discrete_plant.h"

#include <gtest/gtest.h>

#include <cmath>

#include "testing/seed_rate.h"
#include "testing/test_plants.h"
#include "testing/tolerances.h"

namespace metabeam::digital {
namespace {

using testing::kSeedFsHz;
// 3000 steps of the discrete recursion against the continuous step response: the round-off of
// Φ and Γ accumulates over the samples (poles at |z| ≈ 1 − ζωT), relative to the largest value.
constexpr double kStepResponseTol = 1e-11;
// Per-mode closed forms against a Padé exponential of the whole model: a few ulps of Φ's largest
// entry, and more for Γ, whose entries are integrals that lose a digit to cancellation.
constexpr double kModalPhiTol = 1e-13;
constexpr double kModalGammaTol = testing::kRoundOff;

// The continuous unit-step response of output i to input j of a modal model, in closed form.
double StepResponse(const lti::ModalStateSpace& m, int i, int j, double t) {
  double y = m.D()(i, j);
  for (int r = 0; r < m.num_modes(); ++r) {
    const double w = m.omega()(r), z = m.zeta()(r), wd = w * std::sqrt(1 - z * z);
    const double e = std::exp(-z * w * t);
    const double q =
        (1 - e * (std::cos(wd * t) + z / std::sqrt(1 - z * z) * std::sin(wd * t))) / (w * w);
    const double qd = e * std::sin(wd * t) / wd;
    y += m.b()(j, r) * (m.c()(i, r) * q + m.v()(i, r) * qd);
  }
  return y;
}

// The discrete response to a held unit step on input j, output i, for `samples` samples.
std::vector<double> DiscreteStep(const DiscreteStateSpace& d, int i, int j, int samples) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(d.num_states());
  std::vector<double> y;
  for (int k = 0; k < samples; ++k) {
    y.push_back((d.C * x)(i) + d.D(i, j));
    x = d.Phi * x + d.Gamma.col(j);
  }
  return y;
}

lti::ModalStateSpace WithVelocity() {
  const lti::ModalStateSpace base = testing::IdealCollocatedModal(3, 6, 0.02, 0.4);
  Eigen::MatrixXd v = 1e-4 * base.c();  // a velocity output, as an accelerometer row has
  return lti::ModalStateSpace(base.omega(), base.zeta(), base.b(), base.c(), v, base.D());
}

TEST(DiscretePlantTest, ZohStepResponseEqualsTheContinuousOneAtTheSamples) {
  const lti::ModalStateSpace m = WithVelocity();
  const DiscreteStateSpace modal = DiscretizeZoh(m, kSeedFsHz);
  const DiscreteStateSpace general = DiscretizeZoh(m.ToStateSpace(), kSeedFsHz);
  for (int i : {0, 2}) {
    for (int j : {0, 1}) {
      const std::vector<double> a = DiscreteStep(modal, i, j, 3000);
      const std::vector<double> b = DiscreteStep(general, i, j, 3000);
      double scale = 0.0;
      for (int k = 0; k < 3000; ++k)
        scale = std::max(scale, std::abs(StepResponse(m, i, j, k / kSeedFsHz)));
      for (int k = 0; k < 3000; ++k) {
        const double exact = StepResponse(m, i, j, k / kSeedFsHz);
        EXPECT_NEAR(a[k], exact, kStepResponseTol * scale) << i << j << " sample " << k;
        EXPECT_NEAR(b[k], exact, kStepResponseTol * scale) << i << j << " sample " << k;
      }
    }
  }
}

TEST(DiscretePlantTest, ModalBlocksMatchTheMatrixExponential) {
  const lti::ModalStateSpace m = WithVelocity();
  const DiscreteStateSpace a = DiscretizeZoh(m, kSeedFsHz),
                           b = DiscretizeZoh(m.ToStateSpace(), kSeedFsHz);
  EXPECT_LT((a.Phi - b.Phi).cwiseAbs().maxCoeff(), kModalPhiTol * b.Phi.cwiseAbs().maxCoeff());
  EXPECT_LT((a.Gamma - b.Gamma).cwiseAbs().maxCoeff(),
            kModalGammaTol * b.Gamma.cwiseAbs().maxCoeff());
  EXPECT_EQ(a.C, b.C);
  EXPECT_THROW(DiscretizeZoh(m, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::digital
