// Base excitation in the sampled-data experiment: the shaker, the accelerometers, the tip/base
// transmissibility estimated against the digital loop's prediction.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "metabeam/beam/twin.h"
#include "metabeam/control/resonant_bank.h"
#include "metabeam/sysid/experiment.h"

namespace metabeam::sysid::base_excitation_test {
namespace {

// As for the actuator's chirp (experiment_test): the RMS of a 10 s record's Welch average
// against the prediction, dominated by the chirp's leakage between bins.
constexpr double kEstimateRmsDb = 0.5;
// A steady sinusoid against PredictDigitalBaseResponse: the prediction is exact for the
// stepped loop in double precision; what remains is the start's transient, of which the
// first mode's (about 10 Hz, ζ = 1 %) is down to e^{−ζω₁·11 s} ≈ 1e-3 in the last second, and
// leaks little into the phasor (measured 3e-6 at 100 Hz, 1e-8 at 1250 Hz).
constexpr double kSteadyStateRelative = 1e-5;
// Through the module's filter: the transient as above; the stopband (about 100 dB) adds at
// most 1e-5 of what lies above f_a/2 (measured 2.5e-8 in all at 1600 Hz).
constexpr double kFilteredRelative = 1e-5;

const beam::Twin& SeedTwin() {
  static const beam::Twin twin =
      beam::BuildTwin(ExperimentBeamSpec(beam::BeamSpec::Seed(), 10000.0));
  return twin;
}

control::ControllerBank SeedBank() { return control::MakeResonantBank(SeedTwin().plant, {}); }

ExperimentSpec BaseExperiment() {
  ExperimentSpec s;
  s.digital.amplifier = digital::AmplifierLimits{};
  s.excitation = s.excitation.AtInput(digital::ExcitationInput::kBase);
  return s;
}

const ExperimentResult& BaseResult() {
  static const ExperimentResult r = RunExperiment(SeedTwin().plant, SeedBank(), BaseExperiment());
  return r;
}

// The complex amplitude of x at f over its last `count` samples (a whole number of periods of
// f and of f_s, so the hold's images at f + m f_s are orthogonal to it), by least squares.
std::complex<double> Phasor(const std::vector<double>& x, double f, double fs, size_t count) {
  std::complex<double> sum = 0.0;
  const size_t start = x.size() - count;
  for (size_t j = start; j < x.size(); ++j)
    sum += x[j] * std::polar(1.0, -2 * std::numbers::pi * f * static_cast<double>(j) / fs);
  return 2.0 * sum / static_cast<double>(count);
}

// A steady sine of f Hz at the base for `seconds`, through `loop` in double precision, read
// as `acc` says: tip/base and x7/base over the last second, and the prediction at f.
struct SteadySine {
  std::complex<double> tip, y7;
  analysis::BaseResponse predicted;
};

SteadySine RunSteadySine(const digital::SampledLoop& loop, const digital::AccelerometerSpec& acc,
                         double f, double seconds) {
  const double fs = loop.spec().fs_hz, fstep = acc.steps_per_loop_sample() * fs, fa = acc.fs_hz(fs);
  std::vector<double> a(static_cast<size_t>(seconds * fstep));
  for (size_t j = 0; j < a.size(); ++j)
    a[j] = std::sin(2 * std::numbers::pi * f * static_cast<double>(j) / fstep);
  digital::SimulationRecord rec;
  digital::AccelerometerRecord read;
  loop.RunBase(a, acc, {}, &rec, &read);
  const size_t window = static_cast<size_t>(fa), loop_window = static_cast<size_t>(fs);
  const lti::FrequencyGrid grid = lti::FrequencyGrid::FromHz(Eigen::VectorXd::Constant(1, f));
  return {Phasor(read.tip, f, fa, window) / Phasor(read.base, f, fa, window),
          Phasor(rec.sensors[6], f, fs, loop_window) / Phasor(rec.injected, f, fs, loop_window),
          digital::PredictDigitalBaseResponse(
              loop, grid,
              digital::DigitalLoopGains(loop.implemented_biquads(), fs, loop.spec().delay_samples,
                                        grid))};
}

TEST(BaseExperimentTest, ASteadySineMatchesTheDigitalBaseResponseExactly) {
  // The stepped loop in double precision, no converters: the prediction should hold to the
  // transient's residue at every frequency, including the hold's factor and the reading's lag.
  digital::DigitalSpec spec;
  spec.fixed_point = false;
  spec.quantize = false;
  const int M = 5;
  const digital::SampledLoop loop(SeedTwin().plant, SeedBank(), spec, M);
  digital::AccelerometerSpec acc;
  acc.rate_multiple = M;
  acc.oversample = 1;  // the readings are the simulated instants
  for (const double f : {100.0, 500.0, 1250.0}) {
    const SteadySine r = RunSteadySine(loop, acc, f, 12.0);
    const double error = std::abs(r.tip / r.predicted.tip(0) - 1.0);
    std::printf("%.0f Hz: |tip/base| %.6g measured, %.6g predicted, relative error %.2e\n", f,
                std::abs(r.tip), std::abs(r.predicted.tip(0)), error);
    EXPECT_LT(error, kSteadyStateRelative) << f << " Hz";
    // The sensors too, at the loop's samples (ratio to the base reading at those samples).
    EXPECT_LT(std::abs(r.y7 / r.predicted.sensors(0, 6) - 1.0), kSteadyStateRelative) << f << " Hz";
  }
}

TEST(BaseExperimentTest, TheChirpEstimateMatchesTheDigitalPrediction) {
  const ExperimentResult& r = BaseResult();
  ASSERT_TRUE(r.stable());
  ASSERT_TRUE(r.base_excited());
  const TipResult& t = *r.tip;
  EXPECT_EQ(r.record.saturation.total(), 0);
  EXPECT_EQ(t.readings.fs_hz, 50000.0);
  EXPECT_EQ(t.readings.tip.size(), 5 * r.record.injected.size());
  EXPECT_GT(t.end_to_end.coherent_fraction(), 0.5);
  EXPECT_LT(t.end_to_end.rms_db_error, kEstimateRmsDb);
  // The sensors' ratios too, where coherent: the base drives the sensors to 2 % of their
  // converters' range, so the loop's quantization noise leaves fewer coherent bins.
  EXPECT_GT(r.end_to_end.coherent_bins, 100);
  EXPECT_LT(r.end_to_end.rms_db_error, kEstimateRmsDb);
  std::printf(
      "tip/base: %d of %d bins coherent; RMS %.3f dB, max %.3f dB against the digital "
      "prediction, RMS %.3f dB against the continuous one; x7/x1 under base excitation RMS "
      "%.3f dB\n",
      t.end_to_end.coherent_bins, t.end_to_end.band_bins, t.end_to_end.rms_db_error,
      t.end_to_end.max_db_error, t.against_continuous.rms_db_error, r.end_to_end.rms_db_error);
}

TEST(BaseExperimentTest, TheControllersOpenABandInTheTipResponse) {
  const TipResult& t = *BaseResult().tip;
  std::printf(
      "tip/base attenuation near 500 Hz: depth %.2f dB at %.1f Hz (digital), %.2f dB at %.1f Hz "
      "(continuous)\n",
      t.digital_bandgap.depth_db, t.digital_bandgap.f_depth_hz, t.continuous_bandgap.depth_db,
      t.continuous_bandgap.f_depth_hz);
  EXPECT_LT(t.continuous_bandgap.depth_db, -3.0);
  EXPECT_LT(t.digital_bandgap.depth_db, -3.0);
}

// The largest |dB| of the open-loop tip/base as the accelerometers read it at M f_s against
// the continuous one, over 20–2000 Hz.
double OpenTipSamplingDb(int M) {
  const digital::SampledLoop loop(SeedTwin().plant, SeedBank(), digital::DigitalSpec{}, M);
  const lti::FrequencyGrid grid = lti::FrequencyGrid::LogarithmicHz(20.0, 2000.0, 400);
  const analysis::BaseResponse d = digital::PredictDigitalBaseResponse(
      loop, grid, Eigen::MatrixXcd::Zero(grid.size(), loop.num_cells()));
  const lti::FrequencyResponse W = digital::WidenedBasePlant(SeedTwin().plant).LoopResponse(grid);
  const analysis::BaseResponse c =
      analysis::ClosedLoopBaseResponse(W, Eigen::MatrixXcd::Zero(grid.size(), loop.num_cells()));
  double worst = 0.0;
  for (int f = 0; f < grid.size(); ++f)
    worst = std::max(worst, std::abs(20 * std::log10(std::abs(d.tip(f) / c.tip(f)))));
  return worst;
}

TEST(BaseExperimentTest, TheModulesFilterKeepsTheHighModesOutOfTheBand) {
  // The experiment's beam keeps modes to 49 kHz, whose tip accelerations, read at 50 kS/s
  // without a filter, fold onto the band. Stepped at 100 kHz (what the module's filter sees)
  // the open-loop tip/base is the continuous one but for the step's hold.
  const double at5 = OpenTipSamplingDb(5), at10 = OpenTipSamplingDb(10);
  std::printf(
      "open tip/base against the continuous one: %.3f dB at most at 50 kS/s, %.4f dB at "
      "100 kS/s\n",
      at5, at10);
  EXPECT_GT(at5, 0.1);
  EXPECT_LT(at10, 0.02);
}

TEST(BaseExperimentTest, TheFilteredReadingsKeepTheRatio) {
  // With the module's filter (oversample 2) a steady sine's tip/base matches the prediction
  // at the plant's step to the filter's stopband leakage of what lies above f_a/2.
  digital::DigitalSpec spec;
  spec.fixed_point = false;
  spec.quantize = false;
  const digital::AccelerometerSpec acc;  // 50 kS/s, stepped at 100 kHz
  const digital::SampledLoop loop(SeedTwin().plant, SeedBank(), spec, acc.steps_per_loop_sample());
  const double f = 1600.0;
  const SteadySine r = RunSteadySine(loop, acc, f, 6.0);
  const double error = std::abs(r.tip / r.predicted.tip(0) - 1.0);
  std::printf("%.0f Hz through the module's filter: relative error %.2e\n", f, error);
  EXPECT_LT(error, kFilteredRelative);
}

TEST(BaseExperimentTest, APlantWithoutBaseChannelsIsRefusedByName) {
  const lti::Plant& p = SeedTwin().plant;
  const lti::Plant loop_only(p.state_space(),
                             lti::ChannelRoles{p.roles().actuators, p.roles().sensors, {}, {}});
  try {
    RunExperiment(loop_only, SeedBank(), BaseExperiment());
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("a_tip"), std::string::npos) << e.what();
  }
  ExperimentSpec s = BaseExperiment();
  s.accelerometers.rate_multiple = 0;
  try {
    RunExperiment(p, SeedBank(), s);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("accelerometers.rate_multiple"), std::string::npos);
  }
  s = BaseExperiment();
  s.accelerometers.sensitivity_v_per_ms2 = -1.0;
  EXPECT_THROW(RunExperiment(p, SeedBank(), s), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::sysid::base_excitation_test
