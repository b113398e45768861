#include "metabeam/lti/plant.h"

#include <gtest/gtest.h>

#include "testing/test_plants.h"
#include "testing/tolerances.h"

namespace metabeam::lti {
namespace {

// Modal sum versus a Hessenberg solve of the 20-state realization.
constexpr double kRoutesAgree = 1e-11;
// G(0) of order 0.25 summed over 6 modes or solved from A: a few roundings.
constexpr double kStaticRoundOff = 1e-13;

TEST(PlantTest, ModalAndStateSpaceLoopResponsesAgree) {
  const ModalStateSpace modal = testing::IdealCollocatedModal(4, 10, 0.01, 1.0);
  const Plant a(modal, testing::SquareRoles(4));
  const Plant b(modal.ToStateSpace(), testing::SquareRoles(4));
  const FrequencyGrid grid = FrequencyGrid::LogarithmicHz(1.0, 2000.0, 200);
  const FrequencyResponse ga = a.LoopResponse(grid), gb = b.LoopResponse(grid);
  for (int k = 0; k < grid.size(); ++k)
    EXPECT_LT(testing::RelativeToLargest(gb.Matrix(k), ga.Matrix(k)), kRoutesAgree);
  EXPECT_EQ(ga.input_names()[0], "Va1");
}

TEST(PlantTest, LoopBlockFollowsTheRoles) {
  const ModalStateSpace modal = testing::IdealCollocatedModal(3, 5, 0.01, 1.0);
  ChannelRoles roles;
  roles.actuators = {2, 0};
  roles.sensors = {1, 2};
  const Plant p(modal, roles);
  const FrequencyGrid grid = FrequencyGrid::Linear(10.0, 20.0, 2);
  const FrequencyResponse full = p.FullResponse(grid), loop = p.LoopResponse(grid);
  EXPECT_EQ(loop(1, 0, 1), full(1, 1, 0));
  EXPECT_EQ(loop(1, 1, 0), full(1, 2, 2));
  EXPECT_EQ(p.num_cells(), 2);
}

TEST(PlantTest, QuasiStaticGainsAreTheDiagonalOfGAtZero) {
  const Plant modal(testing::IdealCollocatedModal(3, 6, 0.01, 0.25), testing::SquareRoles(3));
  const Plant ss(modal.state_space(), testing::SquareRoles(3));
  for (const Plant* p : {&modal, &ss}) {
    const Eigen::VectorXd qs = p->QuasiStaticGains();
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(qs[i], 0.25, kStaticRoundOff);
    EXPECT_NEAR(p->StaticLoopGain()(0, 1), 0.0, kStaticRoundOff);
  }
}

// A first-order high-pass k·s/(s + a) and a pure gain, as SISO models.
StateSpace HighPass(double k, double a) {
  return StateSpace(Eigen::MatrixXd::Constant(1, 1, -a), Eigen::MatrixXd::Constant(1, 1, k * a),
                    Eigen::MatrixXd::Constant(1, 1, -1.0), Eigen::MatrixXd::Constant(1, 1, k));
}
StateSpace Gain(double k) {
  return StateSpace(Eigen::MatrixXd(0, 0), Eigen::MatrixXd(0, 1), Eigen::MatrixXd(1, 0),
                    Eigen::MatrixXd::Constant(1, 1, k));
}

TEST(PlantTest, AFilterWithAPoleAtZeroLeavesTheStaticGainUndefined) {
  // An integrator on one sensor: both routes to G(0), the modal core's and the series
  // realization's, say that it does not exist, instead of returning a finite number.
  const ModalStateSpace modal = testing::IdealCollocatedModal(2, 4, 0.01, 0.5);
  const StateSpace integrator(Eigen::MatrixXd::Zero(1, 1), Eigen::MatrixXd::Ones(1, 1),
                              Eigen::MatrixXd::Ones(1, 1), Eigen::MatrixXd::Zero(1, 1));
  ChannelFilters filters;
  filters.outputs = {integrator, Gain(2.0)};
  const Plant factored(modal, filters, testing::SquareRoles(2));
  const Plant realized(factored.state_space(), testing::SquareRoles(2));
  EXPECT_THROW(factored.StaticLoopGain(), std::runtime_error);
  EXPECT_THROW(realized.StaticLoopGain(), std::runtime_error);
  EXPECT_THROW(factored.QuasiStaticGains(), std::runtime_error);
  // A declared G^qs takes over.
  EXPECT_EQ(factored.WithQuasiStaticGain(Eigen::Matrix2d::Identity()).QuasiStaticGains(),
            Eigen::Vector2d::Ones());
}

TEST(PlantTest, ChannelFiltersRescaleTheModalSumAndMatchTheSeriesRealization) {
  const ModalStateSpace modal = testing::IdealCollocatedModal(3, 6, 0.02, 0.5);
  ChannelFilters filters;
  filters.inputs = {Gain(2.0), Gain(-3.0), Gain(0.5)};
  filters.outputs = {HighPass(4.0, 10.0), HighPass(1.0, 2.0), Gain(7.0)};
  const Plant plant(modal, filters, testing::SquareRoles(3));
  EXPECT_EQ(plant.state_space().num_states(), 12 + 2);
  const FrequencyGrid grid = FrequencyGrid::LogarithmicHz(0.1, 2000.0, 300);
  const FrequencyResponse core = EvaluateFrequencyResponse(modal, grid);
  const FrequencyResponse fast = plant.LoopResponse(grid);
  const FrequencyResponse full = plant.FullResponse(grid);
  const FrequencyResponse realized =
      EvaluateFrequencyResponse(plant.state_space(), grid, EvaluationMethod::kDirect);
  const double in[] = {2.0, -3.0, 0.5};
  for (int k = 0; k < grid.size(); ++k) {
    const std::complex<double> s(0.0, grid.omega()(k));
    const std::complex<double> out[] = {4.0 * s / (s + 10.0), s / (s + 2.0), 7.0};
    Eigen::MatrixXcd expected(3, 3);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) expected(i, j) = out[i] * core.Matrix(k)(i, j) * in[j];
    // The filters are applied as the same products in another order; the realization is a
    // dense solve of the 14-state series model.
    EXPECT_LT(testing::RelativeToLargest(fast.Matrix(k), expected), testing::kReordered);
    EXPECT_LT(testing::RelativeToLargest(full.Matrix(k), expected), testing::kReordered);
    EXPECT_LT(testing::RelativeToLargest(realized.Matrix(k), expected), testing::kLinearSolve);
  }
  // The high-pass makes G(0) vanish on its rows; the declared G^qs then decides.
  EXPECT_EQ(plant.StaticLoopGain().row(0).cwiseAbs().maxCoeff(), 0.0);
  const Eigen::Matrix3d qs = Eigen::Matrix3d::Identity() * 0.25;
  const Plant declared = plant.WithQuasiStaticGain(qs);
  EXPECT_EQ(declared.QuasiStaticGains(), Eigen::Vector3d::Constant(0.25));
  EXPECT_EQ(declared.QuasiStaticLoopGain(), qs);
  EXPECT_FALSE(plant.declared_quasi_static_gain().has_value());
  EXPECT_THROW(plant.WithQuasiStaticGain(Eigen::Matrix2d::Identity()), std::invalid_argument);
}

TEST(PlantTest, RejectsBadChannelFilters) {
  const ModalStateSpace modal = testing::IdealCollocatedModal(2, 3, 0.02, 0.5);
  ChannelFilters wrong_count;
  wrong_count.inputs = {Gain(1.0)};
  EXPECT_THROW(Plant(modal, wrong_count, testing::SquareRoles(2)), std::invalid_argument);
  ChannelFilters not_siso;
  not_siso.outputs = {Gain(1.0), StateSpace(Eigen::MatrixXd(0, 0), Eigen::MatrixXd(0, 2),
                                            Eigen::MatrixXd(1, 0), Eigen::MatrixXd::Ones(1, 2))};
  EXPECT_THROW(Plant(modal, not_siso, testing::SquareRoles(2)), std::invalid_argument);
}

TEST(PlantTest, RejectsBadRoles) {
  const ModalStateSpace modal = testing::IdealCollocatedModal(3, 2, 0.01, 1.0);
  ChannelRoles roles = testing::SquareRoles(3);
  roles.sensors.pop_back();
  EXPECT_THROW(Plant(modal, roles), std::invalid_argument);
  roles = testing::SquareRoles(3);
  roles.actuators[1] = 7;
  EXPECT_THROW(Plant(modal, roles), std::invalid_argument);
  roles = testing::SquareRoles(3);
  roles.sensors[1] = 0;
  EXPECT_THROW(Plant(modal, roles), std::invalid_argument);
  EXPECT_THROW(Plant(modal, ChannelRoles{}), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::lti
