#include "metabeam/sysid/experiment.h"

#include <gtest/gtest.h>

#include "metabeam/beam/twin.h"
#include "metabeam/control/resonant_bank.h"

namespace metabeam::sysid {
namespace {

// The chirp's H1 estimate against the digital prediction over the band: the RMS error of a
// 10 s record's Welch average, dominated by the chirp's leakage between bins (measured ~0.1 dB).
constexpr double kEstimateRmsDb = 0.5;
// The digital depth with the model's modes doubled: converged to this (measured ~0.1 dB).
constexpr double kModeConvergenceDb = 0.5;

// The seed beam with its modes kept up to 5 × f_s, as the experiment needs (42 modes).
const beam::Twin& SeedTwin() {
  static const beam::Twin twin =
      beam::BuildTwin(ExperimentBeamSpec(beam::BeamSpec::Seed(), 10000.0));
  return twin;
}

control::ControllerBank SeedBank() { return control::MakeResonantBank(SeedTwin().plant, {}); }

// The seed experiment: fixed-point biquads at 10 kHz, one sample of delay, 16-bit converters,
// the BD300's limits around its bias, a log chirp at actuator 1.
ExperimentSpec SeedExperiment() {
  ExperimentSpec s;
  s.digital.amplifier = digital::AmplifierLimits{};
  return s;
}

const ExperimentResult& SeedResult() {
  static const ExperimentResult r = RunExperiment(SeedTwin().plant, SeedBank(), SeedExperiment());
  return r;
}

TEST(ExperimentTest, SeedChirpEstimateMatchesTheDigitalPrediction) {
  const ExperimentResult& r = SeedResult();
  EXPECT_EQ(r.record.saturation.total(), 0);
  EXPECT_GT(r.end_to_end.coherent_fraction(), 0.5);
  EXPECT_LT(r.end_to_end.rms_db_error, kEstimateRmsDb);
  std::printf(
      "x7/x1: %d of %d bins coherent (> 0.98); RMS %.3f dB, max %.3f dB; against the "
      "continuous prediction RMS %.3f dB\n",
      r.end_to_end.coherent_bins, r.end_to_end.band_bins, r.end_to_end.rms_db_error,
      r.end_to_end.max_db_error, r.against_continuous.rms_db_error);
}

TEST(ExperimentTest, DigitalPredictionDiffersFromTheContinuousOneByWhatTheDelayExplains) {
  const ExperimentResult& r = SeedResult();
  const DigitalCost& c = r.cost;
  std::printf(
      "digital vs continuous %.2f dB; plant sampling %.2f dB; delay %.2f dB; left "
      "after sampling and delay %.3f dB; depth %.2f dB (digital) vs %.2f dB "
      "(continuous); gain limits %.3f vs %.3f\n",
      c.digital_vs_continuous_db, c.plant_sampling_db, c.delay_effect_db, c.digital_vs_delayed_db,
      c.digital_bandgap.depth_db, c.continuous_bandgap.depth_db, c.digital_gain_scale_limit,
      c.continuous_gain_scale_limit);
  // The digital loop is not the continuous one: the sampled plant and the delay both move it.
  EXPECT_GT(c.digital_vs_continuous_db, 1.0);
  EXPECT_GT(c.delay_effect_db, 0.5);
  // Once the sampled plant and the delay are accounted for, what remains (Tustin with prewarp,
  // exact at f_c, and 29-bit coefficients) is a small fraction of the delay's effect.
  EXPECT_LT(c.digital_vs_delayed_db, 0.2 * c.delay_effect_db);
  // The estimate follows the digital loop, not the continuous one.
  EXPECT_GT(r.against_continuous.rms_db_error, r.end_to_end.rms_db_error);
}

// The digital loop's x7/x1 depth with the modes kept up to cutoff × f_hz.
double DigitalDepth(double cutoff_factor, double f_hz) {
  beam::BeamSpec spec = beam::BeamSpec::Seed();
  spec.modes.cutoff_factor = cutoff_factor;
  spec.modes.frequency_of_interest_hz = f_hz;
  const beam::Twin twin = beam::BuildTwin(spec);
  ExperimentSpec s = SeedExperiment();
  s.excitation.kind = digital::ExcitationKind::kMultisine;
  s.excitation.duration_s = 0.9;  // one period of 8192 samples
  const ExperimentResult r =
      RunExperiment(twin.plant, control::MakeResonantBank(twin.plant, {}), s);
  EXPECT_TRUE(r.stable());
  return r.cost.digital_bandgap.depth_db;
}

TEST(ExperimentTest, TheDigitalPredictionConvergesWithTheModesKeptAboveTheSampleRate) {
  // Modes near and above f_s alias into the band under the hold. With them kept to 5 × f_s
  // the digital depth moves by less than 0.5 dB when the model doubles; with the continuous
  // analysis's selection (5 × 2 kHz, 21 modes) it is off by several dB.
  const double experiment = DigitalDepth(5.0, 10000.0), doubled = DigitalDepth(10.0, 10000.0);
  const double continuous_selection = DigitalDepth(5.0, 2000.0);
  std::printf(
      "digital x7/x1 depth: %.2f dB (modes to 50 kHz), %.2f dB (100 kHz), %.2f dB "
      "(10 kHz)\n",
      experiment, doubled, continuous_selection);
  EXPECT_NEAR(experiment, doubled, kModeConvergenceDb);
  EXPECT_GT(std::abs(continuous_selection - experiment), 3.0);
}

TEST(ExperimentTest, AnUnstableDigitalLoopIsAResultWithoutAnEstimate) {
  ExperimentSpec s = SeedExperiment();
  s.digital.delay_samples = 5;  // the limit falls to ≈ 0.13× the design gains
  const ExperimentResult r = RunExperiment(SeedTwin().plant, SeedBank(), s);
  EXPECT_FALSE(r.stable());
  EXPECT_GT(r.stability.spectral_radius, 1.0);
  EXPECT_LT(r.stability.gain_scale_limit, 1.0);
  EXPECT_TRUE(r.record.injected.empty());
  EXPECT_EQ(r.f_hz.size(), 0);
}

TEST(ExperimentTest, AnExcitationThatClipsTheAmplifierIsReported) {
  ExperimentSpec s = SeedExperiment();
  s.excitation.amplitude_v = 4.0;  // beyond the amplifier's ±1.49 V of linear command swing
  s.excitation.duration_s = 2.0;
  s.welch.segment_length = 4096;
  const ExperimentResult r = RunExperiment(SeedTwin().plant, SeedBank(), s);
  EXPECT_GT(r.record.saturation.amplifier, 0);
}

TEST(ExperimentTest, InvalidSpecsNameTheField) {
  ExperimentSpec s = SeedExperiment();
  s.coherence_threshold = 1.5;
  try {
    RunExperiment(SeedTwin().plant, SeedBank(), s);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("coherence_threshold"), std::string::npos);
  }
  s = SeedExperiment();
  s.excitation_cell = 7;
  EXPECT_THROW(RunExperiment(SeedTwin().plant, SeedBank(), s), std::invalid_argument);
  s = SeedExperiment();
  s.excitation.duration_s = 0.5;  // shorter than one 8192-sample segment
  EXPECT_THROW(RunExperiment(SeedTwin().plant, SeedBank(), s), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::sysid
