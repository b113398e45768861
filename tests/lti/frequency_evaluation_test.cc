#include "metabeam/lti/frequency_evaluation.h"

#include <gtest/gtest.h>

#include "testing/test_plants.h"

namespace metabeam::lti {
namespace {

// The accuracy promised for general state-space evaluation (frequency_evaluation.h).
constexpr double kPromisedAccuracy = 1e-9;
// Modal sums are exact up to a few roundings per term.
constexpr double kModalRoundOff = 1e-13;

// A 2-state solve of order-1 numbers.
constexpr double kSmallSolveRoundOff = 1e-14;

// A 200-state model: 100 modes with ζ = 0.1 % log-spaced over three decades (1…1000 rad/s),
// 3 inputs and 3 outputs, hidden behind an orthogonal mixing of all states and a state scaling
// spread over four decades (HidingSimilarity), so the evaluator sees a dense, badly scaled A.
struct HardModel {
  ModalStateSpace modal;
  StateSpace ss;
};

HardModel MakeHardModel() {
  ModalStateSpace modal = testing::IdealCollocatedModal(3, 100, 0.001, 1.0, 11, 1.0, 1000.0);
  StateSpace ss = modal.ToStateSpace().Transformed(testing::HidingSimilarity(modal, 5, 2.0));
  return {std::move(modal), std::move(ss)};
}

FrequencyGrid HardGrid(const ModalStateSpace& modal) {
  // A log grid plus points within 0.01 % of every resonance, where errors would show. (The
  // direct route costs a dense 200-state complex LU per point, so the log grid is coarse: the
  // hard points are the resonances.)
  std::vector<double> w;
  const FrequencyGrid base = FrequencyGrid::Logarithmic(0.3, 3000.0, 150);
  for (int k = 0; k < base.size(); ++k) w.push_back(base[k]);
  for (int r = 0; r < modal.num_modes(); ++r) w.push_back(modal.omega()[r] * (1.0 + 1e-4));
  std::sort(w.begin(), w.end());
  w.erase(std::unique(w.begin(), w.end()), w.end());
  return FrequencyGrid(Eigen::Map<Eigen::VectorXd>(w.data(), static_cast<Eigen::Index>(w.size())));
}

TEST(FrequencyEvaluationTest, HessenbergMatchesTheDirectSolveOnALightlyDampedWideModel) {
  const HardModel m = MakeHardModel();
  const FrequencyGrid grid = HardGrid(m.modal);
  const FrequencyResponse direct = EvaluateFrequencyResponse(m.ss, grid, EvaluationMethod::kDirect);
  const FrequencyResponse hess =
      EvaluateFrequencyResponse(m.ss, grid, EvaluationMethod::kHessenberg);
  EXPECT_LT(testing::WorstRelativeError(hess, direct), kPromisedAccuracy);
}

TEST(FrequencyEvaluationTest, HessenbergAndEigenMatchTheModalSum) {
  const HardModel m = MakeHardModel();
  const FrequencyGrid grid = HardGrid(m.modal);
  const FrequencyResponse exact = EvaluateFrequencyResponse(m.modal, grid);
  EXPECT_LT(testing::WorstRelativeError(
                EvaluateFrequencyResponse(m.ss, grid, EvaluationMethod::kHessenberg), exact),
            kPromisedAccuracy);
  EXPECT_LT(testing::WorstRelativeError(
                EvaluateFrequencyResponse(m.ss, grid, EvaluationMethod::kEigen), exact),
            kPromisedAccuracy);
}

TEST(FrequencyEvaluationTest, ModalSumEqualsTheClosedFormOfOneMode) {
  Eigen::VectorXd w(1), z(1);
  w << 10.0;
  z << 0.05;
  Eigen::MatrixXd b(1, 1), c(1, 1), v(1, 1), D(1, 1);
  b << 2.0;
  c << 3.0;
  v << 0.5;
  D << 0.1;
  const ModalStateSpace modal(w, z, b, c, v, D);
  const FrequencyGrid grid = FrequencyGrid::Linear(0.0, 30.0, 7);
  const FrequencyResponse h = EvaluateFrequencyResponse(modal, grid);
  for (int k = 0; k < grid.size(); ++k) {
    const std::complex<double> s(0.0, grid[k]);
    const std::complex<double> expected = (3.0 + 0.5 * s) * 2.0 / (s * s + 1.0 * s + 100.0) + 0.1;
    EXPECT_LT(std::abs(h(k, 0, 0) - expected), kModalRoundOff * std::abs(expected));
  }
}

TEST(FrequencyEvaluationTest, EigenRouteFallsBackOnADefectiveMatrix) {
  // A Jordan block: G(s) = 1/(s + 1)², no eigenvector basis exists.
  Eigen::MatrixXd A(2, 2), B(2, 1), C(1, 2), D = Eigen::MatrixXd::Zero(1, 1);
  A << -1, 1, 0, -1;
  B << 0, 1;
  C << 1, 0;
  const StateSpace ss(A, B, C, D);
  const FrequencyGrid grid = FrequencyGrid::Logarithmic(0.01, 100.0, 50);
  for (auto method : {EvaluationMethod::kEigen, EvaluationMethod::kHessenberg}) {
    const FrequencyResponse h = EvaluateFrequencyResponse(ss, grid, method);
    for (int k = 0; k < grid.size(); ++k) {
      const std::complex<double> s(0.0, grid[k]);
      const std::complex<double> expected = 1.0 / ((s + 1.0) * (s + 1.0));
      EXPECT_LT(std::abs(h(k, 0, 0) - expected), kSmallSolveRoundOff)
          << ToString(method) << " at " << grid[k];
    }
  }
}

TEST(FrequencyEvaluationTest, APoleOnTheGridIsAnError) {
  Eigen::MatrixXd A(2, 2), B(2, 1), C(1, 2), D = Eigen::MatrixXd::Zero(1, 1);
  A << 0, 1, -4, 0;  // undamped, poles ±2j
  B << 0, 1;
  C << 1, 0;
  const FrequencyGrid grid = FrequencyGrid::Linear(1.0, 3.0, 3);
  EXPECT_THROW(EvaluateFrequencyResponse(StateSpace(A, B, C, D), grid), std::runtime_error);
}

TEST(FrequencyEvaluationTest, MethodNamesRoundTrip) {
  for (auto m :
       {EvaluationMethod::kHessenberg, EvaluationMethod::kEigen, EvaluationMethod::kDirect})
    EXPECT_EQ(EvaluationMethodFromString(ToString(m)), m);
  EXPECT_THROW(EvaluationMethodFromString("fast"), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::lti
