#include "metabeam/beam/electrical.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "metabeam/lti/frequency_evaluation.h"
#include "testing/tolerances.h"

namespace metabeam::beam {
namespace {

constexpr double kCp = 7.75e-9;

// The corners (0.4 Hz and ~20 kHz) against the same products in another order: absolute
// bounds of a few ulps of each (ε·0.4 Hz ~ 1e-16 Hz; ε·2e4 Hz ~ 4e-12 Hz, kept with room).
constexpr double kHighPassCornerHz = 1e-15;
constexpr double kLowPassCornerHz = 1e-9;
// The seed paper quotes the high-pass corner as 0.398 Hz, to four decimals.
constexpr double kPaperCornerDigitsHz = 1e-4;
// ε33T ε0 A/t ≈ 7.75e-9 F from the same four factors: a few ulps of 1e-8 F.
constexpr double kCapacitanceRoundOffF = 1e-20;

// Paper eq. 1, written out independently.
std::complex<double> Eq1(const ChargeAmplifierSpec& a, double Cp, double omega) {
  const std::complex<double> s(0.0, omega);
  return -a.feedback_resistance * s /
         ((a.feedback_resistance * a.feedback_capacitance * s + 1.0) *
          (a.input_resistance * (Cp + a.cable_capacitance) * s + 1.0));
}

TEST(ElectricalTest, ChargeAmplifierIsPaperEquationOne) {
  const ChargeAmplifierSpec a;
  const SensorFilter f = SensorFilter::ChargeAmplifier(a, kCp);
  for (double hz : {0.01, 0.4, 10.0, 1e3, 2e4, 1e6}) {
    const double w = 2 * std::numbers::pi * hz;
    EXPECT_LT(std::abs(f.Response(w) - Eq1(a, kCp, w)),
              testing::kReordered * std::abs(Eq1(a, kCp, w)))
        << hz;
  }
}

TEST(ElectricalTest, ChargeAmplifierMidBandGainAndCorners) {
  const ChargeAmplifierSpec a;
  const SensorFilter f = SensorFilter::ChargeAmplifier(a, kCp);
  EXPECT_EQ(f.passband_gain(), -1.0 / 200e-9);
  // Corner 1/(2π R_f C_f) = 0.398 Hz (seed paper).
  EXPECT_NEAR(f.high_pass_corner_hz(), 1 / (2 * std::numbers::pi * 2e6 * 200e-9),
              kHighPassCornerHz);
  EXPECT_NEAR(f.high_pass_corner_hz(), 0.3979, kPaperCornerDigitsHz);
  EXPECT_NEAR(f.low_pass_corner_hz(), 1 / (2 * std::numbers::pi * 1e3 * (kCp + 0.1e-9)),
              kLowPassCornerHz);
  // Mid-band (geometric mean of the corners) the gain is −1/C_f to within the corner ratio.
  const double mid =
      2 * std::numbers::pi * std::sqrt(f.high_pass_corner_hz() * f.low_pass_corner_hz());
  const std::complex<double> H = f.Response(mid);
  const double ratio = std::sqrt(f.high_pass_corner_hz() / f.low_pass_corner_hz());
  EXPECT_NEAR(std::abs(H) * 200e-9, 1.0, 2 * ratio * ratio);
  EXPECT_NEAR(std::arg(H), std::numbers::pi, 3 * ratio);
  // At the high-pass corner: |H| = |g| / √2 times the (tiny) low-pass factor.
  const double wc = 2 * std::numbers::pi * f.high_pass_corner_hz();
  const double lp = 1 / std::abs(std::complex<double>(1.0, wc * f.low_pass_time_constant()));
  EXPECT_NEAR(std::abs(f.Response(wc)) / (lp / (200e-9 * std::sqrt(2.0))), 1.0, testing::kRoundOff);
}

TEST(ElectricalTest, RealizationsMatchTheClosedForm) {
  const auto grid = lti::FrequencyGrid::LogarithmicHz(0.01, 1e6, 200);
  ChargeAmplifierSpec no_input_pole;
  no_input_pole.input_resistance = 0.0;
  for (const SensorFilter& f : {SensorFilter::ChargeAmplifier(ChargeAmplifierSpec{}, kCp),
                                SensorFilter::ChargeAmplifier(no_input_pole, kCp),
                                SensorFilter::VoltageMode(VoltageModeSpec{}, kCp)}) {
    const lti::StateSpace ss = f.ToStateSpace("Q", "Vs1");
    EXPECT_EQ(ss.num_states(), f.low_pass_time_constant() > 0 ? 2 : 1);
    EXPECT_EQ(ss.output_names()[0], "Vs1");
    const Eigen::VectorXcd H =
        lti::EvaluateFrequencyResponse(ss, grid, lti::EvaluationMethod::kDirect).Channel(0, 0);
    for (int k = 0; k < grid.size(); ++k) {
      const std::complex<double> exact = f.Response(grid.omega()(k));
      // A dense solve of a 1- or 2-state model against the closed form.
      EXPECT_LT(std::abs(H(k) - exact), testing::kRoundOff * std::abs(exact)) << grid.hz()(k);
    }
  }
}

TEST(ElectricalTest, VoltageModeIsAFirstOrderHighPassOnQOverCp) {
  const VoltageModeSpec v{1e6};
  const SensorFilter f = SensorFilter::VoltageMode(v, kCp);
  EXPECT_EQ(f.passband_gain(), 1 / kCp);
  EXPECT_NEAR(f.high_pass_corner_hz(), 1 / (2 * std::numbers::pi * 1e6 * kCp),
              testing::kVoltageCornerHz);
  EXPECT_EQ(f.low_pass_corner_hz(), 0.0);
  const double w = 2 * std::numbers::pi * 300.0;
  const std::complex<double> s(0.0, w);
  EXPECT_LT(std::abs(f.Response(w) - 1e6 * s / (1e6 * kCp * s + 1.0)), testing::kRoundOff / kCp);
}

TEST(ElectricalTest, PatchCapacitanceDefaultsToTheCeramicsFreeCapacitance) {
  BeamSpec spec = BeamSpec::Seed();
  // ε33T/ε0 = 1750, 10 × 10 mm, 0.2 mm: 7.75 nF (docs/theory.md §10 quotes C_p ≈ 8 nF).
  EXPECT_NEAR(PatchCapacitance(spec), 1750 * 8.8541878128e-12 * 1e-4 / 0.2e-3,
              kCapacitanceRoundOffF);
  spec.electrical.patch_capacitance = 9e-9;
  EXPECT_EQ(PatchCapacitance(spec), 9e-9);
}

TEST(ElectricalTest, EnumNamesRoundTrip) {
  for (Face f : {Face::kTop, Face::kBottom}) EXPECT_EQ(FaceFromString(ToString(f)), f);
  for (Sensing s : {Sensing::kChargeAmplifier, Sensing::kVoltage})
    EXPECT_EQ(SensingFromString(ToString(s)), s);
  EXPECT_THROW(FaceFromString("side"), std::invalid_argument);
  EXPECT_THROW(SensingFromString("charge"), std::invalid_argument);
}

TEST(ElectricalTest, RejectsNonPositiveValues) {
  ChargeAmplifierSpec a;
  a.feedback_capacitance = 0.0;
  EXPECT_THROW(SensorFilter::ChargeAmplifier(a, kCp), std::invalid_argument);
  EXPECT_THROW(SensorFilter::ChargeAmplifier(ChargeAmplifierSpec{}, -1.0), std::invalid_argument);
  EXPECT_THROW(SensorFilter::VoltageMode(VoltageModeSpec{0.0}, kCp), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::beam
