#include "metabeam/study/identify.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>

#include "metabeam/io/frf_file.h"
#include "metabeam/lti/frequency_grid.h"
#include "testing/temp_dir.h"

namespace metabeam::study {
namespace {

// A charge-amplified collocated pair: one mode at f0 behind a first-order high-pass at f_hp,
// G(s) = k ω0² s / ((s² + 2ζ ω0 s + ω0²)(s + a)), a = 2π f_hp. G(0) = 0, the plateau is k.
constexpr double kGain = 2.0, kF0 = 1000.0, kZeta = 0.01, kFhp = 0.4;

std::complex<double> Exact(double f_hz) {
  const std::complex<double> s(0.0, lti::kTwoPi * f_hz);
  const double w0 = lti::kTwoPi * kF0, a = lti::kTwoPi * kFhp;
  return kGain * w0 * w0 * s / ((s * s + 2.0 * kZeta * w0 * s + w0 * w0) * (s + a));
}

io::FrfMatrix Measured() {
  const lti::FrequencyGrid grid = lti::FrequencyGrid::LogarithmicHz(1.0, 3000.0, 600);
  lti::FrequencyResponse G(grid, 1, 1, {"Va1"}, {"Vs1"});
  for (int k = 0; k < grid.size(); ++k) G(k, 0, 0) = Exact(grid.hz()(k));
  io::FrfMatrix m;
  m.response = G;
  m.outputs = {{"Vs1", 0, 0, "V"}};
  m.inputs = {{"Va1", 0, 0, "V"}};
  return m;
}

// Noise-free data of exactly the fitted order: the fit reproduces it to far below this.
constexpr double kFitAgreement = 1e-6;
// Read on the plateau below the mode, G differs from k by the mode's rise (f/f0)² and the
// high-pass's f_hp/f, both about 2 % at the reading frequency (~140 Hz).
constexpr double kPlateauAccuracy = 0.05;

TEST(IdentifyStudyTest, AChargeAmplifiedMeasurementGetsItsPlateauDeclaredAsQuasiStaticGain) {
  sysid::VectorFitOptions o;
  o.order = 3;  // the pair and the high-pass's real pole
  const Identification id = IdentifyPlant(Measured(), o);
  EXPECT_LT(id.fit.report.worst_rms_rel_error, kFitAgreement);
  ASSERT_TRUE(id.quasi_static.has_value());
  EXPECT_TRUE(id.quasi_static->needed) << id.quasi_static->message;
  // The reading lies below half the mode.
  EXPECT_GT(id.quasi_static->f_hz, 1.0);
  EXPECT_LT(id.quasi_static->f_hz, 0.5 * kF0);
  ASSERT_TRUE(id.plant.declared_quasi_static_gain().has_value());
  const double declared = (*id.plant.declared_quasi_static_gain())(0, 0);
  EXPECT_NEAR(declared, Exact(id.quasi_static->f_hz).real(), kFitAgreement * kGain);
  EXPECT_NEAR(declared, kGain, kPlateauAccuracy * kGain);
  EXPECT_EQ(IdentifyJson(id.fit.report)["order"], 3);
  // The pair is in the band, at its natural frequency |p|/2π = f0 with its damping; the
  // high-pass's real pole (0.4 Hz) lies below the band.
  ASSERT_EQ(id.poles_in_band.size(), 1u);
  EXPECT_NEAR(id.poles_in_band[0].first, kF0, kFitAgreement * kF0);
  EXPECT_NEAR(id.poles_in_band[0].second, kZeta, kFitAgreement);
}

TEST(IdentifyStudyTest, ANonSquareMeasurementDeclaresNothing) {
  io::FrfMatrix m = Measured();
  const lti::FrequencyGrid& grid = m.response.grid();
  lti::FrequencyResponse G(grid, 2, 1, {"Va1"}, {"Vs1", "Vs2"});
  for (int k = 0; k < grid.size(); ++k) G(k, 0, 0) = G(k, 1, 0) = m.response(k, 0, 0);
  m.response = G;
  m.outputs = {{"Vs1", 0, 0, "V"}, {"Vs2", 0, 0, "V"}};
  sysid::VectorFitOptions o;
  o.order = 3;
  const Identification id = IdentifyPlant(m, o);
  EXPECT_FALSE(id.quasi_static.has_value());
}

TEST(IdentifyStudyTest, ReadMeasurementSelectsTheNamedChannels) {
  testing::TempDir dir("identify_study");
  const std::string path = dir / "m.csv";
  io::WriteFrfFile(Measured(), path);
  const Measurement meas = ReadMeasurement(path, {"Vs1"}, {"Va1"});
  EXPECT_EQ(meas.matrix.response.num_frequencies(), 600);
  EXPECT_THROW(ReadMeasurement(path, {"Vs9"}, {}), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::study
