#include "metabeam/lti/modal_state_space.h"

#include <gtest/gtest.h>

#include "metabeam/lti/frequency_evaluation.h"
#include "testing/test_plants.h"

namespace metabeam::lti {
namespace {

// A static gain summed over 6 modes: a few roundings of numbers of order 1.
constexpr double kSumRoundOff = 1e-14;
// Eigenvalues of a 16-state model hidden by a similarity, relative to their size.
constexpr double kEigenvalueTol = 1e-9;

// Conversions pass through an eigendecomposition of a 16-state model.
constexpr double kConversionTol = 1e-10;

TEST(ModalStateSpaceTest, StateSpaceRealizationHasTheModalResponse) {
  const ModalStateSpace modal = testing::IdealCollocatedModal(3, 8, 0.01, 1.0);
  const FrequencyGrid grid = FrequencyGrid::Logarithmic(1.0, 1e5, 300);
  EXPECT_LT(testing::WorstRelativeError(
                EvaluateFrequencyResponse(modal.ToStateSpace(), grid, EvaluationMethod::kDirect),
                EvaluateFrequencyResponse(modal, grid)),
            kConversionTol);
}

TEST(ModalStateSpaceTest, StaticGainIsTheResidueSumPlusFeedthrough) {
  const ModalStateSpace modal = testing::IdealCollocatedModal(4, 6, 0.01, 2.5);
  // By construction of the test plant, G(0) = 2.5 I exactly.
  EXPECT_LT((modal.StaticGain() - 2.5 * Eigen::MatrixXd::Identity(4, 4)).cwiseAbs().maxCoeff(),
            kSumRoundOff);
}

TEST(ModalStateSpaceTest, RecoversTheModalFormFromASimilarStateSpace) {
  const ModalStateSpace modal = testing::IdealCollocatedModal(3, 8, 0.02, 1.0);
  const StateSpace hidden =
      modal.ToStateSpace().Transformed(testing::HidingSimilarity(modal, 9, 1.0));
  const ModalStateSpace back = ModalStateSpace::FromStateSpace(hidden);
  for (int r = 0; r < 8; ++r) {
    EXPECT_NEAR(back.omega()[r], modal.omega()[r], kEigenvalueTol * modal.omega()[r]);
    EXPECT_NEAR(back.zeta()[r], 0.02, kEigenvalueTol);
  }
  const FrequencyGrid grid = FrequencyGrid::Logarithmic(1.0, 1e5, 300);
  EXPECT_LT(testing::WorstRelativeError(EvaluateFrequencyResponse(back, grid),
                                        EvaluateFrequencyResponse(modal, grid)),
            kConversionTol);
}

TEST(ModalStateSpaceTest, RejectsRealPolesAndNonClassicalDamping) {
  Eigen::MatrixXd A(2, 2), B(2, 1), C(1, 2), D = Eigen::MatrixXd::Zero(1, 1);
  A << -1, 0, 0, -2;
  B << 1, 1;
  C << 1, 1;
  EXPECT_THROW(ModalStateSpace::FromStateSpace(StateSpace(A, B, C, D)), std::invalid_argument);
  // Two inputs entering one mode with different phases: (jω I − A)⁻¹ B has no real b_r.
  Eigen::MatrixXd A2(2, 2), B2(2, 2), C2(1, 2), D2 = Eigen::MatrixXd::Zero(1, 2);
  A2 << 0, 1, -100, -1;
  B2 << 1, 0, 0, 1;
  C2 << 1, 0;
  try {
    ModalStateSpace::FromStateSpace(StateSpace(A2, B2, C2, D2));
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("not in phase"), std::string::npos) << e.what();
  }
}

TEST(ModalStateSpaceTest, ValidatesItsFields) {
  Eigen::VectorXd w(1), z(1);
  w << -1.0;
  z << 0.01;
  EXPECT_THROW(ModalStateSpace(w, z, Eigen::MatrixXd::Ones(1, 1), Eigen::MatrixXd::Ones(1, 1),
                               Eigen::MatrixXd::Zero(1, 1)),
               std::invalid_argument);
  w << 1.0;
  EXPECT_THROW(ModalStateSpace(w, z, Eigen::MatrixXd::Ones(1, 2), Eigen::MatrixXd::Ones(1, 1),
                               Eigen::MatrixXd::Zero(1, 1)),
               std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::lti
