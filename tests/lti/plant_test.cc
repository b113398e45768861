#include "metabeam/lti/plant.h"

#include <gtest/gtest.h>

#include "testing/test_plants.h"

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
