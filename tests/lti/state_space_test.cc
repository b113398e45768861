#include "metabeam/lti/state_space.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "testing/test_plants.h"

namespace metabeam::lti {
namespace {

// Round-off of a similarity transform by a well-conditioned T on a 6-state model.
constexpr double kSimilarityTol = 1e-12;

// A 2-state solve or eigenproblem of order-1 numbers: a few ulps.
constexpr double kSmallRoundOff = 1e-14;

StateSpace SmallModel() {
  Eigen::MatrixXd A(2, 2), B(2, 1), C(1, 2), D(1, 1);
  A << 0, 1, -4, -0.4;
  B << 0, 1;
  C << 1, 0;
  D << 0.5;
  return StateSpace(A, B, C, D);
}

TEST(StateSpaceTest, EvaluatesTheClosedFormOfASecondOrderSystem) {
  const StateSpace ss = SmallModel();
  const std::complex<double> s(0.0, 3.0);
  const std::complex<double> expected = 1.0 / (s * s + 0.4 * s + 4.0) + 0.5;
  EXPECT_LT(std::abs(ss.Evaluate(s)(0, 0) - expected), kSmallRoundOff);
}

TEST(StateSpaceTest, RejectsMismatchedShapesAndNamesTheMatrix) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2, 2), B = Eigen::MatrixXd::Zero(3, 1),
                  C = Eigen::MatrixXd::Zero(1, 2), D = Eigen::MatrixXd::Zero(1, 1);
  try {
    StateSpace(A, B, C, D);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("B must have 2 rows"), std::string::npos) << e.what();
  }
  EXPECT_THROW(StateSpace(A, Eigen::MatrixXd::Zero(2, 1), C, Eigen::MatrixXd::Zero(2, 1)),
               std::invalid_argument);
}

TEST(StateSpaceTest, RejectsNonFiniteEntries) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(1, 1);
  A(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(StateSpace(A, Eigen::MatrixXd::Zero(1, 1), Eigen::MatrixXd::Zero(1, 1),
                          Eigen::MatrixXd::Zero(1, 1)),
               std::invalid_argument);
}

TEST(StateSpaceTest, GivesDefaultNamesAndRejectsDuplicates) {
  const StateSpace ss = SmallModel();
  EXPECT_EQ(ss.input_names(), std::vector<std::string>{"u1"});
  EXPECT_EQ(ss.output_names(), std::vector<std::string>{"y1"});
  EXPECT_THROW(StateSpace(Eigen::MatrixXd::Zero(0, 0), Eigen::MatrixXd::Zero(0, 2),
                          Eigen::MatrixXd::Zero(1, 0), Eigen::MatrixXd::Zero(1, 2), {"a", "a"}),
               std::invalid_argument);
}

TEST(StateSpaceTest, SimilarityTransformLeavesTheResponseUnchanged) {
  const StateSpace ss = testing::IdealCollocatedModal(3, 3, 0.02, 1.0).ToStateSpace();
  const Eigen::MatrixXd T =
      testing::HidingSimilarity(testing::IdealCollocatedModal(3, 3, 0.02, 1.0), 3, 1.0);
  const StateSpace tt = ss.Transformed(T);
  for (double w : {1.0, 100.0, 1e3, 3e4}) {
    const Eigen::MatrixXcd a = ss.Evaluate({0.0, w}), b = tt.Evaluate({0.0, w});
    EXPECT_LT(testing::RelativeToLargest(b, a), kSimilarityTol) << "at ω = " << w;
  }
  EXPECT_THROW(ss.Transformed(Eigen::MatrixXd::Zero(6, 6)), std::invalid_argument);
}

TEST(StateSpaceTest, SelectKeepsTheChosenChannels) {
  const StateSpace ss = testing::IdealCollocatedModal(3, 4, 0.02, 1.0).ToStateSpace();
  const StateSpace sub = ss.Select({2, 0}, {1});
  const Eigen::MatrixXcd full = ss.Evaluate({0.0, 50.0}), part = sub.Evaluate({0.0, 50.0});
  EXPECT_EQ(part(0, 0), full(2, 1));
  EXPECT_EQ(part(1, 0), full(0, 1));
  EXPECT_EQ(sub.output_names(), (std::vector<std::string>{"Vs3", "Vs1"}));
  EXPECT_EQ(ss.InputIndex("Va2"), 1);
  EXPECT_THROW(ss.InputIndex("nope"), std::invalid_argument);
  EXPECT_THROW(ss.Select({5}, {0}), std::invalid_argument);
}

TEST(StateSpaceTest, PolesAreTheEigenvaluesOfA) {
  const Eigen::VectorXcd p = SmallModel().Poles();
  ASSERT_EQ(p.size(), 2);
  for (const auto& pole : p) {
    EXPECT_NEAR(pole.real(), -0.2, kSmallRoundOff);
    EXPECT_NEAR(std::abs(pole.imag()), std::sqrt(4.0 - 0.04), kSmallRoundOff);
  }
}

}  // namespace
}  // namespace metabeam::lti
