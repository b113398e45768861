#include "metabeam/sysid/quasi_static.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <random>
#include <string>

#include "testing/errors.h"
#include "testing/seed_twin.h"
#include "testing/test_plants.h"
#include "testing/tolerances.h"

namespace metabeam::sysid {
namespace {

constexpr int kCells = 2;
constexpr double kG0 = 0.4;  // the modal core's static gain G(0) = g0 I
// Modes at 1 and 2.5 kHz, 1 % damped: a wide plateau below them.
constexpr double kFirstModeHz = 1000.0, kSecondModeHz = 2500.0;
constexpr double kZeta = 0.01;
// A charge-amplifier-like high-pass on every sensor: k s/(s + ω_hp), corner 0.4 Hz (the seed's),
// mid-band gain k.
constexpr double kCornerHz = 0.4, kMidBandGain = -5.0;
constexpr double kLoHz = 1.0, kHiHz = 500.0;

// Without a high-pass the collocated entries are most nearly real at the bottom of the range,
// where Re G differs from G(0) by the modes' rise (f/f_1)² times their share of G(0) (≤ 0.8):
// (1/1000)² · 0.8 < 1e-6.
constexpr double kLowEndRise = 1e-6;
// With the high-pass the plateau is read where its phase lead f_hp/f balances the modes' lag
// ~2ζ·share·f/f_1, f* ≈ √(f_hp f_1/(2ζ·share)) ≈ 160 Hz; there the modes have risen by about
// share·(f*/f_1)², a few per cent at most (measured 0.8 %, at 220–250 Hz), and the high-pass
// still costs (f_hp/f*)²/2 ≈ 1e-6. The header promises "a few per cent" for the seed twin.
constexpr double kPlateauAccuracy = 0.04;
// The plateau's frequency lies within a factor of two of that balance estimate.
constexpr double kBalanceFactor = 2.0;

lti::ModalStateSpace Core() {
  return testing::IdealCollocatedModal(kCells, 2, kZeta, kG0, 5, lti::kTwoPi * kFirstModeHz,
                                       lti::kTwoPi * kSecondModeHz);
}

// k s/(s + ω_hp) as a one-state SISO model.
lti::StateSpace HighPass(double corner_hz, double gain) {
  const double w = lti::kTwoPi * corner_hz;
  return lti::StateSpace(Eigen::MatrixXd::Constant(1, 1, -w), Eigen::MatrixXd::Ones(1, 1),
                         Eigen::MatrixXd::Constant(1, 1, -gain * w),
                         Eigen::MatrixXd::Constant(1, 1, gain));
}

// (s + a)/(s + b) with a = ratio·b: H(0) = ratio, H(j∞) = 1; corner b at 0.4 Hz.
lti::StateSpace LeadLag(double ratio) {
  const double b = lti::kTwoPi * kCornerHz, a = ratio * b;
  return lti::StateSpace(Eigen::MatrixXd::Constant(1, 1, -b), Eigen::MatrixXd::Ones(1, 1),
                         Eigen::MatrixXd::Constant(1, 1, a - b), Eigen::MatrixXd::Ones(1, 1));
}

lti::Plant Filtered(const lti::StateSpace& filter) {
  lti::ChannelFilters filters;
  filters.outputs.assign(kCells, filter);
  return lti::Plant(Core(), filters, testing::SquareRoles(kCells));
}

TEST(QuasiStaticTest, WithoutAHighPassGZeroIsTheQuasiStaticGainAndNoneIsNeeded) {
  const lti::Plant plant(Core(), testing::SquareRoles(kCells));
  const QuasiStaticEstimate e = EstimateQuasiStaticGain(plant, kLoHz, kHiHz);
  EXPECT_FALSE(e.needed) << e.message;
  // The most nearly real point is the bottom of the range (the modes' lag grows with f).
  EXPECT_NEAR(e.f_hz, kLoHz, testing::kRoundOff * kLoHz);
  // What is read there is Re G(j2πf), close to the known G(0) = g0 I.
  const Eigen::MatrixXcd at = plant.LoopModel().Evaluate({0.0, lti::kTwoPi * e.f_hz});
  EXPECT_LT(testing::RelativeToLargest(e.gain, Eigen::MatrixXd(at.real())), testing::kLinearSolve);
  EXPECT_LT(testing::RelativeToLargest(e.gain, kG0 * Eigen::MatrixXd::Identity(kCells, kCells)),
            kLowEndRise);
  EXPECT_NE(e.message.find("it is the quasi-static gain"), std::string::npos) << e.message;
}

TEST(QuasiStaticTest, AChargeAmplifierHighPassHidesGZeroAndThePlateauIsDeclared) {
  const lti::Plant plant = Filtered(HighPass(kCornerHz, kMidBandGain));
  // The true G(0) is 0: the estimate is needed.
  EXPECT_EQ(plant.StaticLoopGain().cwiseAbs().maxCoeff(), 0.0);
  const QuasiStaticEstimate e = EstimateQuasiStaticGain(plant, kLoHz, kHiHz);
  EXPECT_TRUE(e.needed) << e.message;
  ASSERT_EQ(e.gain.rows(), kCells);
  ASSERT_EQ(e.gain.cols(), kCells);
  // The plateau is k·G(0) of the core: k g0 on the diagonal, 0 across cells.
  const Eigen::MatrixXd expected = kMidBandGain * kG0 * Eigen::MatrixXd::Identity(kCells, kCells);
  EXPECT_LT(testing::RelativeToLargest(e.gain, expected), kPlateauAccuracy);
  for (int i = 0; i < kCells; ++i) EXPECT_LT(e.gain(i, i), 0.0) << "the sign of k is kept";
  // Read where the high-pass's lead balances the modes' lag.
  const Eigen::VectorXd share = (Core().StaticGain() - Core().D()).diagonal() / kG0;
  const double balance = std::sqrt(kCornerHz * kFirstModeHz / (2.0 * kZeta * share.maxCoeff()));
  EXPECT_GT(e.f_hz, balance / kBalanceFactor);
  EXPECT_LT(e.f_hz, balance * kBalanceFactor);
  EXPECT_NE(e.message.find("declared"), std::string::npos) << e.message;
}

TEST(QuasiStaticTest, NeededMeansGZeroBelowATenthOfThePlateau) {
  // A lead-lag (s + a)/(s + b) on the sensors: G(0) = (a/b)·g0 against a plateau ≈ g0.
  const QuasiStaticEstimate weak = EstimateQuasiStaticGain(Filtered(LeadLag(0.05)), kLoHz, kHiHz);
  EXPECT_TRUE(weak.needed) << weak.message;
  const QuasiStaticEstimate strong = EstimateQuasiStaticGain(Filtered(LeadLag(0.2)), kLoHz, kHiHz);
  EXPECT_FALSE(strong.needed) << strong.message;
  // Either way the plateau read is the core's static gain.
  const Eigen::MatrixXd expected = kG0 * Eigen::MatrixXd::Identity(kCells, kCells);
  EXPECT_LT(testing::RelativeToLargest(weak.gain, expected), kPlateauAccuracy);
  EXPECT_LT(testing::RelativeToLargest(strong.gain, expected), kPlateauAccuracy);
}

TEST(QuasiStaticTest, APoleAtZeroLeavesGZeroUndefinedAndCallsForTheEstimate) {
  // An integrator on each sensor: G(0) does not exist.
  const lti::StateSpace integrator(Eigen::MatrixXd::Zero(1, 1), Eigen::MatrixXd::Ones(1, 1),
                                   Eigen::MatrixXd::Ones(1, 1), Eigen::MatrixXd::Zero(1, 1));
  const lti::Plant plant = Filtered(integrator);
  EXPECT_THROW(plant.StaticLoopGain(), std::runtime_error);
  const QuasiStaticEstimate e = EstimateQuasiStaticGain(plant, kLoHz, kHiHz);
  EXPECT_TRUE(e.needed) << e.message;
}

TEST(QuasiStaticTest, AnEmptyOrNonPositiveRangeThrowsInvalidArgument) {
  const lti::Plant plant(Core(), testing::SquareRoles(kCells));
  EXPECT_THROW(EstimateQuasiStaticGain(plant, 0.0, 10.0), std::invalid_argument);
  EXPECT_THROW(EstimateQuasiStaticGain(plant, -1.0, 10.0), std::invalid_argument);
  EXPECT_THROW(EstimateQuasiStaticGain(plant, 10.0, 10.0), std::invalid_argument);
  EXPECT_THROW(EstimateQuasiStaticGain(plant, 10.0, 1.0), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::sysid

namespace metabeam::sysid {
namespace {

// The seed twin's collocated loop as a rig measures it: 3000 log points from `start_hz`.
lti::FrequencyResponse SeedMeasurement(double start_hz) {
  return testing::SeedTwin().plant.LoopResponse(
      lti::FrequencyGrid::LogarithmicHz(start_hz, 2000.0, 3000));
}

TEST(MeasuredQuasiStaticTest, TheFirstResonanceIsFoundBelowTheTwinsFirstMode) {
  // The seed's first mode is at 10.22 Hz; its rise begins within a few of its bandwidths.
  const double f = FirstResonanceHz(SeedMeasurement(0.1));
  const double first = testing::SeedTwin().frequencies_hz(0);
  EXPECT_LT(f, first);
  EXPECT_GT(f, 0.8 * first);
}

TEST(MeasuredQuasiStaticTest, ThePlateauOfTheTwinsMeasurementGivesItsQuasiStaticGain) {
  // The charge amplifier's high-pass makes G(0) = 0; the plateau between its 0.4 Hz corner
  // and the first mode holds G^qs to a few per cent (as EstimateQuasiStaticGain promises for
  // the model).
  const Eigen::MatrixXd truth = testing::SeedTwin().plant.QuasiStaticLoopGain();
  const QuasiStaticEstimate e = EstimateMeasuredQuasiStaticGain(SeedMeasurement(0.1), "seed.uff");
  EXPECT_TRUE(e.needed);
  EXPECT_GT(e.f_hz, 1.0);
  EXPECT_LT(e.f_hz, 5.2);
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(e.gain(i, i) / truth(i, i), 1.0, 0.04) << "cell " << i;
  EXPECT_LT((e.gain - truth).norm() / truth.norm(), 0.04);
  // The model's reading and the measurement's are one function: on the same points they agree.
  const QuasiStaticEstimate model = EstimateQuasiStaticGain(testing::SeedTwin().plant, 0.1, 5.0);
  EXPECT_NEAR(model.gain(0, 0) / e.gain(0, 0), 1.0, 0.01);
}

TEST(MeasuredQuasiStaticTest, OnePercentNoiseMovesTheMeasuredQuasiStaticGainByLessThanOnePercent) {
  lti::FrequencyResponse noisy = SeedMeasurement(0.1);
  std::mt19937 rng(15);
  std::normal_distribution<double> normal(0.0, 0.01 / std::sqrt(2.0));
  for (int k = 0; k < noisy.num_frequencies(); ++k)
    for (int j = 0; j < 7; ++j)
      for (int i = 0; i < 7; ++i) {
        const std::complex<double> v = noisy(k, i, j);
        noisy(k, i, j) = v + std::abs(v) * std::complex<double>(normal(rng), normal(rng));
      }
  const QuasiStaticEstimate clean = EstimateMeasuredQuasiStaticGain(SeedMeasurement(0.1), "a");
  const QuasiStaticEstimate e = EstimateMeasuredQuasiStaticGain(noisy, "a");
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(e.gain(i, i) / clean.gain(i, i), 1.0, 0.01);
}

TEST(MeasuredQuasiStaticTest, AMeasurementThatStartsAboveThePlateauIsRefused) {
  const std::string message = testing::InvalidArgumentMessage(
      [] { EstimateMeasuredQuasiStaticGain(SeedMeasurement(8.0), "rig.uff"); });
  EXPECT_NE(message.find("rig.uff"), std::string::npos) << message;
  EXPECT_NE(message.find("plateau"), std::string::npos) << message;
  const std::string square = testing::InvalidArgumentMessage([] {
    EstimateMeasuredQuasiStaticGain(
        lti::FrequencyResponse(lti::FrequencyGrid::LogarithmicHz(1.0, 10.0, 4), 2, 3), "rig.uff");
  });
  EXPECT_NE(square.find("square"), std::string::npos) << square;
}

}  // namespace
}  // namespace metabeam::sysid
