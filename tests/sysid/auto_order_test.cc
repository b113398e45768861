// The automatic order of vector fitting (sysid/vector_fit.h) on a measurement it must not stop
// early on: the committed 7×7 FRF of a charge-amplified metabeam with 12 modes in the band and
// 1 % noise, and the same response without noise, both written by an independent model
// (tests/data/identify/make_rig_measurement.py). The files are read with the io module's UFF58
// reader only to load them; the fit under test sees the matrix.

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <string>

#include "metabeam/io/frf_file.h"
#include "metabeam/sysid/vector_fit.h"

namespace metabeam::sysid {
namespace {

// The acceptance bound on ‖G_fit − G_true‖_F / ‖G_true‖_F over the grid, with G_true the
// noiseless response: a quarter of the noise's own 1 %, so that a fit passes only when it
// follows the model and not the noise (the given order 30 reaches 0.37 %, 24 reaches 3.2 %).
constexpr double kAcceptance = 0.005;
// 12 lightly damped modes lie in the band: fewer poles than 12 pairs cannot follow them.
constexpr int kModePoles = 24;
// The data's noise is 1 % of |G| per point by construction; the estimate read from the data
// (VectorFitReport::noise_level) is biased up by what remains of the resonances in its
// residuals, about 4 % at this grid's 4.5 points per half-power bandwidth.
constexpr double kNoiseEstimateLow = 0.95, kNoiseEstimateHigh = 1.10;
// The noise drawn: 73 500 values of RMS 1 % of |G|, whose Frobenius norm the few points at the
// resonance peaks dominate, so the realized level is 1 % only to a few per cent (0.986 %).
constexpr double kDrawnNoise = 0.01, kDrawnNoiseTolerance = 0.0005;

// Each automatic search below fits 4, 6, …, 30 poles to 49 × 1500 points from fresh starting
// poles: 3.3 s in the release tree, but 340 s without optimization (measured with the dev
// preset's flags), more than the 300 s test timeout. The searches run in the release, asan and
// CI trees, which define NDEBUG; the dev preset's Debug build does not.
#ifdef NDEBUG
constexpr bool kSearchAffordable = true;
#else
constexpr bool kSearchAffordable = false;
#endif
constexpr const char* kUnaffordable =
    "an automatic order search on the 7×7×1500 rig file takes minutes without optimization; it "
    "runs in the release and asan trees";

struct RigData {
  io::FrfMatrix measured, noiseless;
};

const RigData& Rig() {
  static const RigData data{
      io::ReadFrfFile(METABEAM_SOURCE_DIR "/tests/data/identify/rig_measurement.uff"),
      io::ReadFrfFile(METABEAM_SOURCE_DIR "/tests/data/identify/rig_noiseless.uff")};
  return data;
}

// The fit `metabeam identify --order auto` makes with its defaults (uniform weights), shared
// by the tests below.
const VectorFitResult& DefaultFit() {
  static const VectorFitResult fit = VectorFit(Rig().measured, VectorFitOptions{});
  return fit;
}

// ‖a − b‖_F / ‖b‖_F over every entry and frequency.
double RelativeDistance(const lti::FrequencyResponse& a, const lti::FrequencyResponse& b) {
  double num = 0.0, den = 0.0;
  for (size_t k = 0; k < a.data().size(); ++k) {
    num += std::norm(a.data()[k] - b.data()[k]);
    den += std::norm(b.data()[k]);
  }
  return std::sqrt(num / den);
}

// ‖a‖_F over every entry and frequency.
double Norm(const lti::FrequencyResponse& a) {
  double sum = 0.0;
  for (const std::complex<double>& v : a.data()) sum += std::norm(v);
  return std::sqrt(sum);
}

// The plant the fit returns, against the noiseless response.
double DistanceToTruth(const VectorFitResult& fit) {
  const lti::FrequencyResponse& truth = Rig().noiseless.response;
  return RelativeDistance(fit.plant.FullResponse(truth.grid()), truth);
}

// The search's curve: one entry per order tried, 4, 6, 8, … up to the last, and the order
// returned among them with its own figures.
void ExpectCompleteCurve(const VectorFitReport& r) {
  ASSERT_FALSE(r.tried_orders.empty());
  ASSERT_EQ(r.tried_errors.size(), r.tried_orders.size());
  ASSERT_EQ(r.tried_weighted_errors.size(), r.tried_orders.size());
  for (size_t n = 0; n < r.tried_orders.size(); ++n)
    EXPECT_EQ(r.tried_orders[n], 4 + 2 * static_cast<int>(n));
  bool found = false;
  for (size_t n = 0; n < r.tried_orders.size(); ++n) {
    if (r.tried_orders[n] != r.order) continue;
    found = true;
    EXPECT_EQ(r.tried_errors[n], r.worst_rms_rel_error);
    EXPECT_EQ(r.tried_weighted_errors[n], r.weighted_rel_error);
  }
  EXPECT_TRUE(found) << r.message;
}

TEST(AutoOrderTest, TheRigFilesHoldTheDocumentedMeasurement) {
  for (const io::FrfMatrix* m : {&Rig().measured, &Rig().noiseless}) {
    ASSERT_EQ(m->response.num_outputs(), 7);
    ASSERT_EQ(m->response.num_inputs(), 7);
    ASSERT_EQ(m->response.num_frequencies(), 1500);
    EXPECT_EQ(m->outputs.front().name, "Vs1");
    EXPECT_EQ(m->outputs.back().name, "Vs7");
    EXPECT_EQ(m->inputs.front().name, "Va1");
    EXPECT_EQ(m->inputs.back().name, "Va7");
  }
  const Eigen::VectorXd f = Rig().measured.response.grid().hz();
  EXPECT_DOUBLE_EQ(f(0), 2.0);
  EXPECT_DOUBLE_EQ(f(f.size() - 1), 1500.0);
  // The noise is 1 % of |G|: the two files differ by that much.
  EXPECT_NEAR(RelativeDistance(Rig().measured.response, Rig().noiseless.response), kDrawnNoise,
              kDrawnNoiseTolerance);
}

TEST(AutoOrderTest, TheDefaultAutomaticOrderFollowsTheNoiselessResponse) {
  if (!kSearchAffordable) GTEST_SKIP() << kUnaffordable;
  const VectorFitReport& r = DefaultFit().report;
  EXPECT_GE(r.order, kModePoles) << r.message;
  EXPECT_LE(DistanceToTruth(DefaultFit()), kAcceptance) << r.message;
  ExpectCompleteCurve(r);
}

TEST(AutoOrderTest, TheRecommendedLoopFitFollowsTheNoiselessResponse) {
  if (!kSearchAffordable) GTEST_SKIP() << kUnaffordable;
  // What docs/frf-files.md recommends for a metabeam: relative error, reciprocity.
  VectorFitOptions options;
  options.weight = FitWeight::kInverseMagnitude;
  options.symmetric = true;
  const VectorFitResult fit = VectorFit(Rig().measured, options);
  const VectorFitReport& r = fit.report;
  EXPECT_GE(r.order, kModePoles) << r.message;
  EXPECT_LE(DistanceToTruth(fit), kAcceptance) << r.message;
  ExpectCompleteCurve(r);
}

TEST(AutoOrderTest, TheSearchStopsAtTheEstimatedNoiseLevel) {
  if (!kSearchAffordable) GTEST_SKIP() << kUnaffordable;
  const VectorFitReport& r = DefaultFit().report;
  // With uniform weights noise_level estimates ‖G_measured − G_true‖_F / ‖G_measured‖_F.
  const double realized = RelativeDistance(Rig().measured.response, Rig().noiseless.response) *
                          Norm(Rig().noiseless.response) / Norm(Rig().measured.response);
  EXPECT_GT(r.noise_level, kNoiseEstimateLow * realized);
  EXPECT_LT(r.noise_level, kNoiseEstimateHigh * realized);
  EXPECT_EQ(r.order_stop, OrderStop::kNoiseLevel) << r.message;
  EXPECT_LE(r.weighted_rel_error, r.noise_level);
}

TEST(AutoOrderTest, WithoutTheNoiseLevelStopPatienceEndsTheSearchPastTheFloor) {
  if (!kSearchAffordable) GTEST_SKIP() << kUnaffordable;
  // The search runs on until order_patience orders in a row bring nothing (the floor, from 30
  // poles on, drifts down by a few per cent as poles fit the noise), and returns the first
  // order of the floor, order_patience orders before the last one tried.
  VectorFitOptions patient;
  patient.stop_at_noise = false;
  const VectorFitResult fit = VectorFit(Rig().measured, patient);
  const VectorFitReport& r = fit.report;
  EXPECT_EQ(r.order_stop, OrderStop::kPatience) << r.message;
  EXPECT_GE(r.order, kModePoles) << r.message;
  EXPECT_EQ(r.tried_orders.back(), r.order + 2 * patient.order_patience) << r.message;
  EXPECT_LE(DistanceToTruth(fit), kAcceptance) << r.message;
  ExpectCompleteCurve(r);
}

}  // namespace
}  // namespace metabeam::sysid
