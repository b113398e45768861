#include "metabeam/digital/sampled_loop.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "metabeam/beam/twin.h"
#include "metabeam/control/resonant_bank.h"
#include "metabeam/control/stability.h"
#include "testing/seed_rate.h"
#include "testing/seed_twin.h"
#include "testing/tolerances.h"

namespace metabeam::digital {
namespace {

using testing::kSeedFsHz;
constexpr double kLoopPi = std::numbers::pi;
// The loop's run against the closed-loop recursion, the same arithmetic reordered over 3000
// steps of a contracting recursion.
constexpr double kRecursionTol = testing::kRoundOff;
// A sine of 0.2 V excites the sensors far above this: the comparison above is not vacuous.
constexpr double kVisibleResponse = 1e-3;
// The prediction's frequency-domain algebra against a dense solve of the closed-loop state-space
// model, whose discrete poles crowd z = 1: ε times that condition for the response, and more
// for the ratios, quotients of such values.
constexpr double kPredictionTol = 1e-9;
constexpr double kPredictionRatioTol = 1e-8;
// 100 periods of a steady sine after 10 s against the prediction: the residue of the transient
// of the slowest loop mode, far below a millionth of the amplitude.
constexpr double kSteadySineTol = 1e-6;
// 32-bit controllers against double ones: far below a 16-bit converter step (~3e-4 of range).
constexpr double kFixedPointEffect = 1e-5;
// A converter output on its grid: a code is an integer up to the rounding of (v − min)/lsb.
constexpr double kOnTheCodeGrid = 1e-6;
// One sample of delay barely moves the gain limit (the charge amplifier's phase lead absorbs
// it): within 10 % of the continuous one.
constexpr double kOneSampleLimitShift = 0.1;
// The digital limit is bisected on the spectral radius; 1e-4 either side is decisive.
constexpr double kAroundTheLimit = 1e-4;

using testing::SeedTwin;

control::ControllerBank SeedBank(double fc_hz = 500.0) {
  control::ResonantBankSpec spec;
  spec.fc_hz = fc_hz;
  return control::MakeResonantBank(SeedTwin().plant, spec);
}

// The ideal digital loop: double biquads, no converter effects, no amplifier limits.
DigitalSpec Ideal(int delay) {
  DigitalSpec s;
  s.delay_samples = delay;
  s.fixed_point = false;
  s.quantize = false;
  return s;
}

std::vector<double> Sine(double f_hz, double amplitude, int samples) {
  std::vector<double> d(samples);
  for (int k = 0; k < samples; ++k) d[k] = amplitude * std::sin(2 * kLoopPi * f_hz * k / kSeedFsHz);
  return d;
}

TEST(SampledLoopTest, IdealLoopEqualsTheDiscreteClosedLoopRecursion) {
  const control::ControllerBank bank = SeedBank();
  for (int delay : {0, 1, 3}) {
    const SampledLoop loop(SeedTwin().plant, bank, Ideal(delay));
    const DiscreteClosedLoop cl = CloseDigitalLoop(loop.kernel(), loop.biquads(), delay, 0);
    const std::vector<double> d = Sine(480.0, 0.2, 3000);
    const SimulationRecord rec = loop.Run(d);
    Eigen::VectorXd w = Eigen::VectorXd::Zero(cl.A.rows());
    double worst = 0.0, scale = 0.0;
    for (int k = 0; k < 3000; ++k) {
      const Eigen::VectorXd y = cl.C * w;
      for (int i = 0; i < 7; ++i) {
        worst = std::max(worst, std::abs(y(i) - rec.sensors[i][k]));
        scale = std::max(scale, std::abs(y(i)));
      }
      w = cl.A * w + cl.B * d[k];
    }
    EXPECT_GT(scale, kVisibleResponse);
    EXPECT_LT(worst, kRecursionTol * scale) << "delay " << delay;
    EXPECT_EQ(rec.saturation.total(), 0);
  }
}

TEST(SampledLoopTest, PredictionEqualsTheClosedLoopTransferFunction) {
  const control::ControllerBank bank = SeedBank();
  const SampledLoop loop(SeedTwin().plant, bank, Ideal(1));
  const DiscreteClosedLoop cl = CloseDigitalLoop(loop.kernel(), loop.biquads(), 1, 0);
  Eigen::VectorXd hz(5);
  hz << 12.0, 150.0, 480.0, 510.0, 1800.0;
  const lti::FrequencyGrid grid = lti::FrequencyGrid::FromHz(hz);
  const analysis::Transmissibility t =
      PredictDigitalTransmissibility(loop.kernel(), loop.biquads(), 1, grid, 0);
  for (int f = 0; f < grid.size(); ++f) {
    const std::complex<double> z = std::polar(1.0, grid.omega()(f) / kSeedFsHz);
    Eigen::MatrixXcd M = -cl.A.cast<std::complex<double>>();
    M.diagonal().array() += z;
    const Eigen::VectorXcd T = cl.C.cast<std::complex<double>>() *
                               M.partialPivLu().solve(cl.B.cast<std::complex<double>>());
    // The prediction's response is T = (I + G_d z⁻¹ C_d)⁻¹ G_d e_1 per unit command; the
    // state-space one per unit injected signal, which passes the same delay first.
    const std::complex<double> lag = std::polar(1.0, -grid.omega()(f) / kSeedFsHz);
    for (int k = 0; k < 7; ++k) {
      EXPECT_LT(std::abs(t.response(f, k) * lag - T(k)), kPredictionTol * T.cwiseAbs().maxCoeff())
          << hz(f) << " cell " << k;
    }
    for (int k = 1; k < 7; ++k) {
      EXPECT_LT(std::abs(t.ratio(f, k) - T(k) / T(0)), kPredictionRatioTol * std::abs(T(k) / T(0)));
    }
  }
}

TEST(SampledLoopTest, SteadySineMatchesThePrediction) {
  // Time domain against frequency domain without the state-space detour: the last whole
  // periods of a long sine give each sensor's amplitude and phase by least squares.
  const control::ControllerBank bank = SeedBank();
  const SampledLoop loop(SeedTwin().plant, bank, Ideal(1));
  const double f0 = 500.0;     // 20 samples per period
  const int samples = 100000;  // 10 s, after a 1 s raised-cosine onset that barely excites
                               // the lightly damped first mode
  std::vector<double> d = Sine(f0, 0.1, samples);
  for (int k = 0; k < 10000; ++k) d[k] *= 0.5 - 0.5 * std::cos(kLoopPi * k / 10000);
  const SimulationRecord rec = loop.Run(d);
  const lti::FrequencyGrid grid = lti::FrequencyGrid::FromHz(Eigen::VectorXd::Constant(1, f0));
  const analysis::Transmissibility t =
      PredictDigitalTransmissibility(loop.kernel(), loop.biquads(), 1, grid, 0);
  const std::complex<double> lag = std::polar(1.0, -2 * kLoopPi * f0 / kSeedFsHz);
  for (int i = 0; i < 7; ++i) {
    std::complex<double> acc = 0.0;
    const int last = 2000;  // 100 periods
    for (int k = samples - last; k < samples; ++k)
      acc += rec.sensors[i][k] * std::polar(1.0, -2 * kLoopPi * f0 * k / kSeedFsHz);
    // y = Im(0.1 T e^{jωk}) ⇒ Σ y e^{−jωk} = 0.1 T N/(2j).
    const std::complex<double> measured = acc * std::complex<double>(0, 2) / (0.1 * last);
    const std::complex<double> predicted = t.response(0, i) * lag;
    EXPECT_LT(std::abs(measured - predicted), kSteadySineTol * std::abs(predicted)) << "cell " << i;
  }
}

TEST(SampledLoopTest, FixedPointLoopStaysCloseToTheDoubleOne) {
  const control::ControllerBank bank = SeedBank();
  DigitalSpec fixed = Ideal(1);
  fixed.fixed_point = true;
  const SampledLoop a(SeedTwin().plant, bank, Ideal(1)), b(SeedTwin().plant, bank, fixed);
  ASSERT_EQ(b.quantization().size(), 7u);
  const std::vector<double> d = Sine(510.0, 0.2, 20000);
  const SimulationRecord ra = a.Run(d), rb = b.Run(d);
  double worst = 0.0, scale = 0.0;
  for (int i = 0; i < 7; ++i) {
    for (int k = 0; k < 20000; ++k) {
      worst = std::max(worst, std::abs(ra.sensors[i][k] - rb.sensors[i][k]));
      scale = std::max(scale, std::abs(ra.sensors[i][k]));
    }
  }
  EXPECT_GT(worst, 0.0);                        // the formats do change the answer …
  EXPECT_LT(worst, kFixedPointEffect * scale);  // … by far less than a converter step
  EXPECT_EQ(rb.saturation.controller, 0);
}

TEST(SampledLoopTest, ConvertersQuantizeToTheirStep) {
  const control::ControllerBank bank = SeedBank();
  DigitalSpec s = Ideal(1);
  s.quantize = true;
  const SampledLoop loop(SeedTwin().plant, bank, s);
  const SimulationRecord rec = loop.Run(Sine(300.0, 0.3, 4000));
  const double lsb = s.adc.lsb();
  EXPECT_DOUBLE_EQ(lsb, 20.0 / 65536.0);
  for (int i = 0; i < 7; ++i) {
    for (int k = 0; k < 4000; k += 37) {
      const double code = (rec.sensors[i][k] - s.adc.min_v) / lsb;
      EXPECT_NEAR(code, std::round(code), kOnTheCodeGrid);
      const double dac = (rec.commands[i][k] - s.dac.min_v) / s.dac.lsb();
      EXPECT_NEAR(dac, std::round(dac), kOnTheCodeGrid);
    }
  }
  EXPECT_EQ(rec.saturation.total(), 0);
}

TEST(SampledLoopTest, AnExcitationThatClipsTheAmplifierIsCounted) {
  const control::ControllerBank bank = SeedBank();
  DigitalSpec s;  // the seed: fixed point, converters, and the BD300 around a 150 V bias
  s.amplifier = AmplifierLimits{};
  const SampledLoop loop(SeedTwin().plant, bank, s);
  // ±1.485 V of command is the amplifier's linear swing (150 V / 101 V/V).
  const SimulationRecord small = loop.Run(Sine(200.0, 0.5, 5000));
  EXPECT_EQ(small.saturation.amplifier, 0);
  const SimulationRecord large = loop.Run(Sine(200.0, 3.0, 5000));
  EXPECT_GT(large.saturation.amplifier, 500);
  EXPECT_EQ(large.saturation.dac, 0);
  const SimulationRecord huge = loop.Run(Sine(200.0, 12.0, 5000));
  EXPECT_GT(huge.saturation.dac, 0);
  // Every clipped command is clipped again by the amplifier, whose range is narrower.
  EXPECT_GE(huge.saturation.amplifier, huge.saturation.dac);
}

TEST(SampledLoopTest, LongDelaysLowerTheDigitalGainLimit) {
  // The continuous seed loop loses stability at its first mode (≈ 9 Hz), where the charge
  // amplifier's high-pass adds phase lead; a sample or so of lag there barely moves the limit.
  // From two samples of delay on, the lag near the controller's resonance makes a loop mode
  // at several hundred Hz unstable first, and the limit falls.
  const control::ControllerBank bank = SeedBank();
  const SampledLoop loop(SeedTwin().plant, bank, Ideal(1));
  DigitalStability d[4];
  for (int k = 0; k < 4; ++k) d[k] = AnalyzeDigitalStability(loop.kernel(), loop.biquads(), k);
  const control::GainLimit c = control::FindGainLimit(SeedTwin().plant, bank);
  EXPECT_TRUE(d[1].stable);
  EXPECT_LT(d[1].spectral_radius, 1.0);
  EXPECT_NEAR(d[0].gain_scale_limit / c.scale_limit, 1.0, kOneSampleLimitShift);
  EXPECT_NEAR(d[1].gain_scale_limit / c.scale_limit, 1.0, kOneSampleLimitShift);
  EXPECT_LT(d[2].gain_scale_limit, 0.8 * d[1].gain_scale_limit);
  EXPECT_LT(d[3].gain_scale_limit, 0.8 * d[2].gain_scale_limit);
  // Just below the limit every pole is inside the unit circle, just above one is not.
  auto radius = [&](double kappa, int delay) {
    std::vector<Biquad> b = loop.biquads();
    for (Biquad& q : b) {
      q.b0 *= kappa;
      q.b1 *= kappa;
      q.b2 *= kappa;
    }
    return CloseDigitalLoop(loop.kernel(), b, delay).A.eigenvalues().cwiseAbs().maxCoeff();
  };
  for (int k : {1, 2}) {
    EXPECT_LT(radius(d[k].gain_scale_limit * (1 - kAroundTheLimit), k), 1.0);
    EXPECT_GT(radius(d[k].gain_scale_limit * (1 + kAroundTheLimit), k), 1.0);
  }
}

TEST(SampledLoopTest, InvalidSpecsNameTheField) {
  const control::ControllerBank bank = SeedBank();
  DigitalSpec s;
  s.delay_samples = -1;
  try {
    SampledLoop(SeedTwin().plant, bank, s);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("digital.delay_samples"), std::string::npos);
  }
  s = DigitalSpec{};
  s.adc.bits = 0;
  EXPECT_THROW(SampledLoop(SeedTwin().plant, bank, s), std::invalid_argument);
  s = DigitalSpec{};
  s.fs_hz = 800.0;  // 500 Hz is above Nyquist
  try {
    SampledLoop(SeedTwin().plant, bank, s);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cell 1"), std::string::npos) << e.what();
  }
  const SampledLoop loop(SeedTwin().plant, bank, DigitalSpec{});
  SimulationOptions o;
  o.excitation_cell = 7;
  EXPECT_THROW(loop.Run({0.0, 1.0}, o), std::invalid_argument);
}

TEST(SampledLoopTest, TheDigitalLimitSaysHowItCameOut) {
  const SampledLoop loop(SeedTwin().plant, SeedBank(), Ideal(1));
  EXPECT_EQ(AnalyzeDigitalStability(loop.kernel(), loop.biquads(), 1).limit_status,
            control::GainLimitStatus::kFound);
  // Controllers that do nothing: stable at every scale tried, so the limit is a lower bound
  // (the largest scale tried that was stable), not a number to trust as a limit.
  std::vector<Biquad> silent = loop.biquads();
  for (Biquad& q : silent) q.b0 = q.b1 = q.b2 = 0.0;
  const double max_scale = 50.0;
  const DigitalStability s = AnalyzeDigitalStability(loop.kernel(), silent, 1, max_scale);
  EXPECT_TRUE(s.stable);
  EXPECT_EQ(s.limit_status, control::GainLimitStatus::kUnbounded);
  EXPECT_TRUE(std::isfinite(s.gain_scale_limit));
  EXPECT_LE(s.gain_scale_limit, max_scale);
}

}  // namespace
}  // namespace metabeam::digital
