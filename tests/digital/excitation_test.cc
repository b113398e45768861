#include "metabeam/digital/excitation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <functional>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "testing/seed_rate.h"

namespace metabeam::digital {
namespace {

using testing::kSeedFsHz;
constexpr double kPi = std::numbers::pi;
// The brief's bound on the chirp's frequency law; rounding of the phase (|φ| ≤ 4e5 rad, so
// about 1e-10 rad) over the smallest step (2π 20 Hz / fs = 0.013 rad) gives ~1e-8.
constexpr double kFrequencyLawTolerance = 1e-6;
// A few ulps of the amplitude: the generators scale once.
constexpr double kUlpTolerance = 4e-16;
// The RMS is set by one scale factor computed from a sum of 10⁴–10⁵ squares.
constexpr double kRmsTolerance = 1e-12;
// The last phase step of a sweep: within one sample's sweep of f_hi (the sweep rate over 1e-4 s
// is below a thousandth of f_hi for every kind tested).
constexpr double kEndFrequencyTolerance = 1e-3;
// A few ulps of faded samples up to about 4 amplitudes (Gaussian tails).
constexpr double kFadeTolerance = 1e-14;
// Energy outside the band relative to inside: only rounding remains (~1e-28 measured; 1e-10
// would already be a clean band).
constexpr double kOutOfBandEnergy = 1e-20;
// Equal amplitudes on all multisine lines: the rounding of one FFT of 8192 samples.
constexpr double kFlatSpectrum = 1e-10;

// An independent radix-2 FFT (not FFTW) for checking spectra: X_k = Σ x_n e^{−j2πkn/N}.
std::vector<std::complex<double>> Fft(const std::vector<double>& x) {
  const std::size_t n = x.size();
  EXPECT_EQ(n & (n - 1), 0u) << "test FFT needs a power of two";
  std::vector<std::complex<double>> a(x.begin(), x.end());
  for (std::size_t i = 1, j = 0; i < n; ++i) {
    std::size_t bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(a[i], a[j]);
  }
  for (std::size_t len = 2; len <= n; len <<= 1) {
    for (std::size_t i = 0; i < n; i += len) {
      for (std::size_t k = 0; k < len / 2; ++k) {
        // Each twiddle from its own angle, so errors do not accumulate along k.
        const std::complex<double> w =
            std::polar(1.0, -2.0 * kPi * static_cast<double>(k) / static_cast<double>(len));
        const std::complex<double> u = a[i + k], v = a[i + k + len / 2] * w;
        a[i + k] = u + v;
        a[i + k + len / 2] = u - v;
      }
    }
  }
  return a;
}

ExcitationSpec Spec(ExcitationKind kind) {
  ExcitationSpec s;
  s.kind = kind;
  return s;
}

double Rms(const std::vector<double>& x) {
  double sum = 0.0;
  for (double v : x) sum += v * v;
  return std::sqrt(sum / static_cast<double>(x.size()));
}

double MaxAbs(const std::vector<double>& x, std::size_t from, std::size_t to) {
  double m = 0.0;
  for (std::size_t k = from; k < to; ++k) m = std::max(m, std::abs(x[k]));
  return m;
}

TEST(ExcitationTest, ChirpFrequencyFromSampleToSampleFollowsTheClosedForm) {
  // The phase is unwrapped from the samples alone: sin φ_k = d_k / a leaves φ_k mod 2π one of
  // asin(s) and π − asin(s); the one nearest the previous step's prediction is taken. Where
  // both samples are well conditioned (|s| ≤ 0.9) the phase step gives the mean frequency over
  // the sample interval, which equals f at the midpoint for the linear sweep and differs from
  // it by sinh(x)/x − 1 ≈ 1e-9 (x = ln(f_hi/f_lo) / (2 T f_s)) for the logarithmic one.
  for (ExcitationKind kind : {ExcitationKind::kLogChirp, ExcitationKind::kLinearChirp}) {
    ExcitationSpec s = Spec(kind);
    s.duration_s = 100.0;  // a long record: the closed-form phase does not drift
    s.fade_s = 0.0;
    s.amplitude_v = 0.7;
    const std::vector<double> d = GenerateExcitation(s, kSeedFsHz);
    ASSERT_EQ(d.size(), 1'000'000u);
    const double T = s.duration_s, f0 = s.f_lo_hz, f1 = s.f_hi_hz;
    auto frequency = [&](double t) {
      return kind == ExcitationKind::kLogChirp ? f0 * std::pow(f1 / f0, t / T)
                                               : f0 + (f1 - f0) * t / T;
    };
    std::vector<double> phase(d.size());
    phase[0] = std::asin(d[0] / s.amplitude_v);
    double step = 2 * kPi * f0 / kSeedFsHz;
    for (std::size_t k = 1; k < d.size(); ++k) {
      const double a = std::asin(std::clamp(d[k] / s.amplitude_v, -1.0, 1.0));
      const double predicted = phase[k - 1] + step;
      double best = 0.0, best_distance = 1e300;
      for (double c : {a, kPi - a}) {
        const double candidate = c + 2 * kPi * std::round((predicted - c) / (2 * kPi));
        if (std::abs(candidate - predicted) < best_distance) {
          best_distance = std::abs(candidate - predicted);
          best = candidate;
        }
      }
      phase[k] = best;
      step = phase[k] - phase[k - 1];
    }
    std::size_t checked = 0;
    double worst = 0.0;
    for (std::size_t k = 0; k + 1 < d.size(); ++k) {
      if (std::abs(d[k]) > 0.9 * s.amplitude_v || std::abs(d[k + 1]) > 0.9 * s.amplitude_v)
        continue;
      const double measured = (phase[k + 1] - phase[k]) * kSeedFsHz / (2 * kPi);
      const double exact = frequency((static_cast<double>(k) + 0.5) / kSeedFsHz);
      worst = std::max(worst, std::abs(measured - exact) / exact);
      ++checked;
    }
    EXPECT_GT(checked, d.size() / 2) << ToString(kind);
    EXPECT_LT(worst, kFrequencyLawTolerance) << ToString(kind);
    // The sweep ends at f_hi: the last step is within one sample's sweep of it.
    EXPECT_NEAR((phase.back() - phase[phase.size() - 2]) * kSeedFsHz / (2 * kPi), f1,
                kEndFrequencyTolerance * f1);
  }
}

TEST(ExcitationTest, ChirpPeakIsTheAmplitudeAwayFromTheFades) {
  for (ExcitationKind kind : {ExcitationKind::kLogChirp, ExcitationKind::kLinearChirp}) {
    const ExcitationSpec s = Spec(kind);
    const std::vector<double> d = GenerateExcitation(s, kSeedFsHz);
    ASSERT_EQ(d.size(), 100'000u);
    EXPECT_LE(MaxAbs(d, 0, d.size()), s.amplitude_v * (1 + kUlpTolerance)) << ToString(kind);
    // Over 0.1 … 1 s the frequency stays below f_max = 31.7 Hz (log) or 218 Hz (linear), so
    // some sample lies within π f_max / f_s rad of a crest.
    const double f_max = kind == ExcitationKind::kLogChirp ? 31.7 : 218.0;
    EXPECT_GE(MaxAbs(d, 1000, 10000), s.amplitude_v * std::cos(kPi * f_max / kSeedFsHz))
        << ToString(kind);
  }
}

TEST(ExcitationTest, FadesShapeBothEndsOfChirpAndNoiseByARaisedCosine) {
  for (ExcitationKind kind : {ExcitationKind::kLogChirp, ExcitationKind::kNoise}) {
    ExcitationSpec faded = Spec(kind);
    faded.fade_s = 0.05;
    ExcitationSpec plain = faded;
    plain.fade_s = 0.0;
    const std::vector<double> a = GenerateExcitation(faded, kSeedFsHz),
                              b = GenerateExcitation(plain, kSeedFsHz);
    ASSERT_EQ(a.size(), b.size());
    const std::size_t n = a.size(), mid = n / 2 + 17;
    // The noise is rescaled after fading (to keep the RMS), so compare up to one constant.
    const double c = a[mid] / b[mid];
    EXPECT_EQ(a[0], 0.0);
    EXPECT_EQ(a[n - 1], 0.0);
    std::size_t inside_fade = 0;
    for (std::size_t k = 0; k < n; ++k) {
      const double tau = static_cast<double>(std::min(k, n - 1 - k)) / kSeedFsHz;
      const double w = tau < faded.fade_s ? 0.5 * (1 - std::cos(kPi * tau / faded.fade_s)) : 1.0;
      if (w < 1.0) ++inside_fade;
      ASSERT_NEAR(a[k], c * w * b[k], kFadeTolerance * faded.amplitude_v)
          << ToString(kind) << " " << k;
    }
    EXPECT_EQ(inside_fade, 1000u) << ToString(kind);  // 50 ms = 500 samples at each end
    if (kind != ExcitationKind::kNoise) {
      EXPECT_EQ(c, 1.0);
    }
  }
}

TEST(ExcitationTest, MultisineHasEnergyOnlyOnItsLinesInTheBandAndPeaksAtTheAmplitude) {
  ExcitationSpec s = Spec(ExcitationKind::kMultisine);
  s.amplitude_v = 0.8;
  const int P = s.multisine_period;
  const std::vector<double> d = GenerateExcitation(s, kSeedFsHz);
  // 10 s = 100000 samples, rounded up to 13 whole periods of 8192.
  ASSERT_EQ(d.size(), 13u * 8192u);
  EXPECT_EQ(ExcitationSamples(s, kSeedFsHz), d.size());
  for (std::size_t k = P; k < d.size(); ++k) ASSERT_EQ(d[k], d[k - P]) << k;

  const std::vector<int> lines = MultisineLines(s, kSeedFsHz);
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.front(), 17);    // ⌈20 · 8192 / 10⁴⌉ = ⌈16.4⌉
  EXPECT_EQ(lines.back(), 1638);   // ⌊2000 · 8192 / 10⁴⌋ = ⌊1638.4⌋
  EXPECT_EQ(lines.size(), 1622u);  // every bin in between

  const std::vector<double> period(d.begin(), d.begin() + P);
  const std::vector<std::complex<double>> X = Fft(period);
  double in_min = 1e300, in_max = 0.0, out_max = 0.0;
  for (int k = 0; k <= P / 2; ++k) {
    const double e = std::norm(X[k]);
    if (k >= lines.front() && k <= lines.back()) {
      in_min = std::min(in_min, e);
      in_max = std::max(in_max, e);
    } else {
      out_max = std::max(out_max, e);
    }
  }
  EXPECT_LT(out_max, kOutOfBandEnergy * in_min);
  // Equal amplitudes on all lines (a flat amplitude spectrum), to rounding.
  EXPECT_LT((in_max - in_min) / in_max, kFlatSpectrum);
  EXPECT_NEAR(MaxAbs(d, 0, d.size()), s.amplitude_v, kUlpTolerance * s.amplitude_v);
  // Schroeder phases keep the crest factor low (zero phases would give √(2K) ≈ 57).
  EXPECT_LT(s.amplitude_v / Rms(period), 2.0);
  EXPECT_GT(s.amplitude_v / Rms(period), std::sqrt(2.0));
}

TEST(ExcitationTest, NoiseHasTheRequestedRmsAndNoEnergyOutsideTheBand) {
  ExcitationSpec s = Spec(ExcitationKind::kNoise);
  s.amplitude_v = 0.3;
  s.f_lo_hz = 100.0;
  s.f_hi_hz = 1500.0;
  s.duration_s = 1.6384;  // 16384 samples: a power of two for the test's FFT
  s.fade_s = 0.0;
  const std::vector<double> d = GenerateExcitation(s, kSeedFsHz);
  ASSERT_EQ(d.size(), 16384u);
  EXPECT_NEAR(Rms(d), s.amplitude_v, kRmsTolerance * s.amplitude_v);
  const std::vector<std::complex<double>> X = Fft(d);
  double in = 0.0, out = 0.0;
  for (std::size_t k = 0; k <= d.size() / 2; ++k) {
    const double f = static_cast<double>(k) * kSeedFsHz / static_cast<double>(d.size());
    (f >= s.f_lo_hz && f <= s.f_hi_hz ? in : out) += std::norm(X[k]);
  }
  EXPECT_LT(out, kOutOfBandEnergy * in);
  // The RMS holds with fades too (the record is scaled after fading).
  s.fade_s = 0.05;
  EXPECT_NEAR(Rms(GenerateExcitation(s, kSeedFsHz)), s.amplitude_v, kRmsTolerance * s.amplitude_v);
}

TEST(ExcitationTest, NoiseIsReproducibleAndSeedsDiffer) {
  ExcitationSpec s = Spec(ExcitationKind::kNoise);
  s.duration_s = 1.0;
  const std::vector<double> a = GenerateExcitation(s, kSeedFsHz),
                            b = GenerateExcitation(s, kSeedFsHz);
  EXPECT_EQ(a, b);
  s.seed = 2;
  const std::vector<double> c = GenerateExcitation(s, kSeedFsHz);
  ASSERT_EQ(c.size(), a.size());
  double difference = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k)
    difference = std::max(difference, std::abs(a[k] - c[k]));
  EXPECT_GT(difference, s.amplitude_v);
}

TEST(ExcitationTest, GaussianNoiseHasZeroMeanUnitVarianceAndGaussianShape) {
  constexpr int kSamples = 1'000'000;
  // Five standard errors of each estimate for n = 10⁶: mean 1/√n, variance √(2/n), fourth
  // moment √(96/n) (for a Gaussian, Var x⁴ = 105 − 9), P(|x| < 1) √(p(1−p)/n).
  constexpr double kMeanBound = 5 * 1e-3, kVarianceBound = 5 * 1.414e-3,
                   kKurtosisBound = 5 * 9.8e-3;
  constexpr double kInsideBound = 5 * 4.66e-4;
  GaussianNoise g(42);
  double sum = 0, sum2 = 0, sum4 = 0;
  int inside = 0;
  for (int k = 0; k < kSamples; ++k) {
    const double x = g.Next();
    sum += x;
    sum2 += x * x;
    sum4 += x * x * x * x;
    inside += std::abs(x) < 1.0;
  }
  const double n = kSamples;
  EXPECT_NEAR(sum / n, 0.0, kMeanBound);
  EXPECT_NEAR(sum2 / n, 1.0, kVarianceBound);
  EXPECT_NEAR(sum4 / n, 3.0, kKurtosisBound);
  EXPECT_NEAR(inside / n, std::erf(1.0 / std::sqrt(2.0)), kInsideBound);

  GaussianNoise a(7), b(7), c(8);
  bool differs = false;
  for (int k = 0; k < 1000; ++k) {
    const double x = a.Next();
    ASSERT_EQ(x, b.Next()) << k;
    differs = differs || x != c.Next();
  }
  EXPECT_TRUE(differs);
}

// The message of the invalid_argument thrown by Validate for the spec `edit` makes.
std::string ValidateMessage(const std::function<void(ExcitationSpec&)>& edit,
                            double fs = kSeedFsHz) {
  ExcitationSpec s;
  edit(s);
  try {
    s.Validate(fs);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no exception)";
}

TEST(ExcitationTest, ValidateNamesTheFieldAndItsValue) {
  struct Case {
    std::function<void(ExcitationSpec&)> edit;
    const char* field;
    const char* value;
  };
  const std::vector<Case> cases = {
      {[](ExcitationSpec& s) { s.f_lo_hz = 0.0; }, "f_lo_hz", "got 0"},
      {[](ExcitationSpec& s) { s.f_hi_hz = 6000.0; }, "f_hi_hz", "got 6000"},
      {[](ExcitationSpec& s) { s.f_hi_hz = 10.0; }, "f_hi_hz", "got 10"},
      {[](ExcitationSpec& s) { s.amplitude_v = -1.0; }, "amplitude_v", "got -1"},
      {[](ExcitationSpec& s) { s.duration_s = 0.0; }, "duration_s", "got 0"},
      {[](ExcitationSpec& s) { s.fade_s = 6.0; }, "fade_s", "got 6"},
      {[](ExcitationSpec& s) { s.fade_s = -0.5; }, "fade_s", "got -0.5"},
      {[](ExcitationSpec& s) { s.multisine_period = 8; }, "multisine_period", "got 8"},
      {[](ExcitationSpec& s) { s.sensor_noise_rms_v = -0.1; }, "sensor_noise_rms_v", "got -0.1"},
      {[](ExcitationSpec& s) {
         s.kind = ExcitationKind::kMultisine;
         s.duration_s = 0.5;
       },
       "duration_s", "got 0.5"},
      {[](ExcitationSpec& s) {
         s.kind = ExcitationKind::kMultisine;
         s.multisine_period = 16;
         s.f_hi_hz = 200.0;
       },
       "multisine_period", "16"},
      {[](ExcitationSpec& s) {
         s.kind = ExcitationKind::kNoise;
         s.duration_s = 5e-4;
         s.fade_s = 0.0;
         s.f_hi_hz = 1000.0;
       },
       "duration_s", "0.0005"},
  };
  for (const Case& c : cases) {
    const std::string message = ValidateMessage(c.edit);
    EXPECT_NE(message.find(c.field), std::string::npos) << message;
    EXPECT_NE(message.find(c.value), std::string::npos) << message;
    EXPECT_NE(message.find("ExcitationSpec::Validate()"), std::string::npos) << message;
  }
  EXPECT_NE(ValidateMessage([](ExcitationSpec&) {}, 0.0).find("fs_hz"), std::string::npos);
  EXPECT_EQ(ValidateMessage([](ExcitationSpec&) {}), "(no exception)");
  ExcitationSpec bad;
  bad.amplitude_v = 0.0;
  EXPECT_THROW(GenerateExcitation(bad, kSeedFsHz), std::invalid_argument);
}

TEST(ExcitationTest, KindsRoundTripThroughTheirNames) {
  for (ExcitationKind k : {ExcitationKind::kLogChirp, ExcitationKind::kLinearChirp,
                           ExcitationKind::kMultisine, ExcitationKind::kNoise}) {
    EXPECT_EQ(ExcitationKindFromString(ToString(k)), k);
  }
  EXPECT_EQ(ExcitationKindFromString("chirp"), ExcitationKind::kLogChirp);
  EXPECT_STREQ(ToString(ExcitationKind::kLinearChirp), "linear_chirp");
  try {
    ExcitationKindFromString("sweep");
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("\"sweep\""), std::string::npos) << message;
    EXPECT_NE(message.find("multisine"), std::string::npos) << message;
  }
}

}  // namespace
}  // namespace metabeam::digital
