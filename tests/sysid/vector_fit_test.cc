#include "metabeam/sysid/vector_fit.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/beam/twin.h"
#include "metabeam/control/resonant_bank.h"

namespace metabeam::sysid {
namespace {

using Complex = std::complex<double>;

// Exact rational data: relocation and residues are solved by QR, so only round-off remains
// (measured: at most 5e-13); 1e-8 is the acceptance bound.
constexpr double kExactRecovery = 1e-8;
// The acceptance noise: 1 % complex multiplicative noise, and the band the per-entry RMS error of
// a fit that follows the model, not the noise, must fall in.
constexpr double kNoiseLevel = 0.01;
constexpr double kNoiseErrorLow = 0.005, kNoiseErrorHigh = 0.02;
// The acceptance bounds on the twin's in-band modes: 0.1 % in frequency, 5 % in damping.
constexpr double kFrequencyTolerance = 1e-3;
constexpr double kDampingTolerance = 0.05;
// The acceptance bound on the closed-loop x7/x1 of the fitted plant against the twin's.
constexpr double kTransmissibilityDb = 0.5;
// The charge amplifier's high-pass pole, found from 1 % noisy data over 1 Hz–2 kHz: its effect
// in the band is a phase lead of 22° at 1 Hz, so its location is known to a few percent.
constexpr double kHighPassTolerance = 0.05;
// The noise-level estimate of 2000 points per entry: the median of 2000 unit exponential
// variables has a relative standard deviation of 1/(ln 2 · √2000) = 3.2 %, 1.6 % in the level,
// and four entries are averaged; 5 % is three of those deviations.
constexpr double kNoiseEstimateTolerance = 0.05;
// A smooth response sampled 2000 times over three decades is a cubic over five points to
// about (Δω/ω)⁴ ≈ 1e-10 relative; 1e-6 is the bound.
constexpr double kSmoothResidual = 1e-6;
// Residues of a symmetric fit are one solution written twice: exactly equal.
constexpr double kSymmetric = 0.0;
// A symmetric fit of 1 % noisy data follows the model to about the noise level; the symmetry
// constraint (one residue for two noisy entries) may at most double it.
constexpr double kSymmetricFitError = 2.0 * kNoiseLevel;
// The pole reflected from an unstable pair is fitted to data it cannot match exactly, so it
// lands near the mirror image −conj a, within a few percent of |a|.
constexpr double kReflectedPoleTolerance = 0.05;
// 1/|G| weights must beat uniform weights on a large dynamic range by this factor (measured:
// 0.48 against 1.3e-3, a factor 370; a factor 10 is the claim).
constexpr double kWeightedImprovement = 0.1;
// Rank-one residues have one singular value; the others are round-off, far below this relative
// rank tolerance.
constexpr double kRankOneTolerance = 1e-10;
// The growth a reduced realization may add to the fit's error: exact data fit to round-off, so
// any positive bound lets the rank-one realization through while a lost component would not be.
constexpr double kRealizationGrowth = 0.05;

// A grid of `count` log-spaced points over [lo, hi] rad/s.
lti::FrequencyGrid Grid(double lo, double hi, int count) {
  return lti::FrequencyGrid::Logarithmic(lo, hi, count);
}

// ‖a − b‖₂/‖b‖₂ over all entries and frequencies.
double RelativeDifference(const lti::FrequencyResponse& a, const lti::FrequencyResponse& b) {
  double num = 0.0, den = 0.0;
  for (size_t k = 0; k < a.data().size(); ++k) {
    num += std::norm(a.data()[k] - b.data()[k]);
    den += std::norm(b.data()[k]);
  }
  return std::sqrt(num / den);
}

// Multiplies every value by 1 + ε (ε complex Gaussian, E|ε|² = level²), seeded.
void AddNoise(lti::FrequencyResponse& G, double level, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  const double sigma = level / std::sqrt(2.0);
  for (int k = 0; k < G.num_frequencies(); ++k)
    for (int j = 0; j < G.num_inputs(); ++j)
      for (int i = 0; i < G.num_outputs(); ++i)
        G(k, i, j) *= Complex(1.0 + sigma * normal(rng), sigma * normal(rng));
}

// A pole-residue model with the given poles (pairs given by their upper member) and seeded
// random full-rank residues, p × m, plus a constant term.
PoleResidueModel RandomModel(const std::vector<Complex>& poles, int p, int m, unsigned seed,
                             double d = 0.1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  PoleResidueModel model;
  for (const Complex& a : poles) {
    Eigen::MatrixXcd R(p, m);
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < p; ++i)
        R(i, j) = std::abs(a) * Complex(normal(rng), a.imag() != 0.0 ? normal(rng) : 0.0);
    model.residues.push_back(R);
    if (a.imag() != 0.0) model.residues.push_back(R.conjugate());
  }
  model.poles.resize(static_cast<Eigen::Index>(model.residues.size()));
  int at = 0;
  for (const Complex& a : poles) {
    model.poles[at++] = a;
    if (a.imag() != 0.0) model.poles[at++] = std::conj(a);
  }
  model.D = d * Eigen::MatrixXd::Ones(p, m);
  model.E = Eigen::MatrixXd::Zero(p, m);
  model.input_names = lti::DefaultNames("u", m);
  model.output_names = lti::DefaultNames("y", p);
  return model;
}

// A known model and its exact response on a grid: the data of the recovery tests.
struct Sampled {
  PoleResidueModel truth;
  lti::FrequencyGrid grid;
  lti::FrequencyResponse data;
};
Sampled Sample(const PoleResidueModel& truth, const lti::FrequencyGrid& grid) {
  return {truth, grid, truth.Evaluate(grid)};
}

// Sorted copy of the poles (by imaginary part, then real part), for comparing pole sets.
std::vector<Complex> Sorted(const Eigen::VectorXcd& poles) {
  std::vector<Complex> v(poles.data(), poles.data() + poles.size());
  std::sort(v.begin(), v.end(), [](const Complex& a, const Complex& b) {
    return a.imag() != b.imag() ? a.imag() < b.imag() : a.real() < b.real();
  });
  return v;
}

void ExpectSamePoles(const Eigen::VectorXcd& fitted, const Eigen::VectorXcd& truth, double tol) {
  ASSERT_EQ(fitted.size(), truth.size());
  const std::vector<Complex> f = Sorted(fitted), t = Sorted(truth);
  for (size_t k = 0; k < f.size(); ++k)
    EXPECT_LT(std::abs(f[k] - t[k]), tol * std::abs(t[k])) << f[k] << " vs " << t[k];
}

// The seed twin's loop response with 1 % noise and the acceptance fit (shared by two
// tests): 2000 log-spaced points over the analysis band 1 Hz–2 kHz.
struct TwinFit {
  beam::Twin twin;
  lti::FrequencyResponse data;
  VectorFitResult fit;
};

// 8 in-band modes (16 poles), the 2.03 kHz mode just above the band, the high-pass pole, and
// room for the modes and the low-pass pole above the band.
constexpr int kTwinOrder = 24;

const TwinFit& SeedTwinFit() {
  static const TwinFit f = [] {
    beam::Twin twin = beam::BuildTwin(beam::BeamSpec::Seed());
    lti::FrequencyResponse data =
        twin.plant.LoopResponse(lti::FrequencyGrid::LogarithmicHz(1.0, 2000.0, 2000));
    AddNoise(data, kNoiseLevel, 2024);
    VectorFitOptions options;
    options.order = kTwinOrder;
    // The noise is relative, so 1/|G| weights make the residuals alike (the least-squares
    // estimate is then the maximum-likelihood one), and the small cross-couplings that shape
    // x7/x1 (the static cross-gains vanish) are fitted as well as the collocated entries. The
    // twin is reciprocal (Θ_s = −Θ_a, identical channel filters): G_ij = G_ji.
    options.weight = FitWeight::kInverseMagnitude;
    options.symmetric = true;
    VectorFitResult fit = VectorFit(data, options);
    return TwinFit{std::move(twin), std::move(data), std::move(fit)};
  }();
  return f;
}

TEST(VectorFitTest, RecoversAKnownRationalSisoModel) {
  // A real pole, two lightly damped pairs and a constant, over two decades.
  const auto [truth, grid, data] =
      Sample(RandomModel({{-40.0, 0.0}, {-3.0, 300.0}, {-25.0, 2500.0}}, 1, 1, 11, 0.3),
             Grid(10.0, 1e4, 400));
  VectorFitOptions options;
  options.order = 5;
  const VectorFitResult fit = VectorFit(data, options);
  EXPECT_TRUE(fit.report.converged()) << fit.report.message;
  EXPECT_EQ(fit.report.order, 5);
  EXPECT_EQ(fit.report.flipped_poles, 0);
  ExpectSamePoles(fit.model.poles, truth.poles, kExactRecovery);
  EXPECT_LT(fit.report.worst_rms_rel_error, kExactRecovery);
  // The real realization reproduces the pole-residue model.
  EXPECT_LT(RelativeDifference(fit.plant.LoopResponse(grid), data), kExactRecovery);
  EXPECT_NEAR(fit.model.D(0, 0), 0.3, kExactRecovery);
}

TEST(VectorFitTest, RecoversATwoByTwoModelWithKnownPoles) {
  // Full-rank residues: every pole is seen differently by each of the four entries.
  const auto [truth, grid, data] = Sample(
      RandomModel({{-2.0, 100.0}, {-8.0, 700.0}, {-30.0, 3000.0}}, 2, 2, 5), Grid(20.0, 5e3, 600));
  VectorFitOptions options;
  options.order = 6;
  const VectorFitResult fit = VectorFit(data, options);
  EXPECT_TRUE(fit.report.converged()) << fit.report.message;
  ExpectSamePoles(fit.model.poles, truth.poles, kExactRecovery);
  EXPECT_LT(fit.report.worst_rms_rel_error, kExactRecovery);
  EXPECT_EQ(fit.plant.state_space().num_states(), 6 * 2);  // column realization: N · m
  EXPECT_LT(RelativeDifference(fit.plant.LoopResponse(grid), data), kExactRecovery);
  EXPECT_EQ(fit.plant.num_cells(), 2);
  EXPECT_EQ(fit.plant.state_space().input_names(), data.input_names());
}

TEST(VectorFitTest, FitsTheSeedTwinLoopResponseAtTheNoiseLevel) {
  const TwinFit& f = SeedTwinFit();
  const VectorFitReport& r = f.fit.report;
  EXPECT_TRUE(r.converged()) << r.message;
  EXPECT_EQ(f.fit.plant.state_space().num_states(), kTwinOrder * 7);
  EXPECT_EQ(r.realized_states, kTwinOrder * 7);
  EXPECT_EQ(r.rank_tolerance, 0.0);
  // Every entry matches the data to the noise level: the fit follows the model, not the noise.
  for (int j = 0; j < 7; ++j)
    for (int i = 0; i < 7; ++i) {
      EXPECT_GT(r.rms_rel_error(i, j), kNoiseErrorLow) << i << "," << j;
      EXPECT_LT(r.rms_rel_error(i, j), kNoiseErrorHigh) << i << "," << j;
    }
  // Each twin mode in the band has a fitted pole within 0.1 % in frequency and 5 % in damping.
  int in_band = 0;
  for (Eigen::Index mode = 0; mode < f.twin.frequencies_hz.size(); ++mode) {
    const double f_hz = f.twin.frequencies_hz[mode], zeta = f.twin.damping[mode];
    if (f_hz < 1.0 || f_hz > 2000.0) continue;
    ++in_band;
    Eigen::Index best = -1;
    for (Eigen::Index k = 0; k < r.poles.size(); ++k) {
      if (r.poles[k].imag() <= 0.0) continue;
      if (best < 0 ||
          std::abs(r.pole_frequency_hz[k] - f_hz) < std::abs(r.pole_frequency_hz[best] - f_hz))
        best = k;
    }
    ASSERT_GE(best, 0);
    EXPECT_LT(std::abs(r.pole_frequency_hz[best] - f_hz), kFrequencyTolerance * f_hz)
        << "mode " << mode + 1 << " at " << f_hz << " Hz";
    EXPECT_LT(std::abs(r.pole_damping[best] - zeta), kDampingTolerance * zeta)
        << "mode " << mode + 1 << " at " << f_hz << " Hz";
  }
  EXPECT_EQ(in_band, 8);
  // The charge amplifier's high-pass (0.40 Hz) is identified as a real pole below the band.
  const double corner_hz = f.twin.sensor.high_pass_corner_hz();
  bool high_pass = false;
  for (Eigen::Index k = 0; k < r.poles.size(); ++k)
    high_pass |= r.poles[k].imag() == 0.0 &&
                 std::abs(r.pole_frequency_hz[k] - corner_hz) < kHighPassTolerance * corner_hz;
  EXPECT_TRUE(high_pass) << r.message;
  for (Eigen::Index k = 0; k < r.poles.size(); ++k) EXPECT_LT(r.poles[k].real(), 0.0);
}

TEST(VectorFitTest, FittedTwinGivesTheTwinsClosedLoopTransmissibility) {
  const TwinFit& f = SeedTwinFit();
  // One bank for both plants: the default design from the twin's quasi-static gains (the
  // fitted plant has a charge amplifier's G(0) ≈ 0 and declares no G^qs).
  const control::ControllerBank bank = control::MakeResonantBank(f.twin.plant, {});
  const lti::FrequencyGrid band = lti::FrequencyGrid::LogarithmicHz(10.0, 2000.0, 1500);
  const analysis::Transmissibility twin =
      analysis::ClosedLoopTransmissibility(f.twin.plant.LoopResponse(band), bank);
  const analysis::Transmissibility fitted =
      analysis::ClosedLoopTransmissibility(f.fit.plant.LoopResponse(band), bank);
  const Eigen::VectorXcd a = twin.EndToEnd(), b = fitted.EndToEnd();
  double worst = 0.0;
  for (Eigen::Index k = 0; k < a.size(); ++k)
    worst = std::max(worst, std::abs(20.0 * std::log10(std::abs(b[k]) / std::abs(a[k]))));
  EXPECT_LT(worst, kTransmissibilityDb);
}

TEST(VectorFitTest, RankRevealingRealizationKeepsOneStatePerPoleOfRankOneResidues) {
  // Residues c bᵀ, as a structure's modes have, on a 3×3 response: a pair and a real pole.
  PoleResidueModel model = RandomModel({{-5.0, 400.0}, {-60.0, 0.0}, {-9.0, 1500.0}}, 3, 3, 41);
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  for (Eigen::Index r = 0; r < model.poles.size(); ++r) {
    if (model.poles[r].imag() < 0.0) continue;
    const bool pair = model.poles[r].imag() > 0.0;
    Eigen::VectorXcd c(3), b(3);
    for (int i = 0; i < 3; ++i) {
      c[i] = Complex(normal(rng), pair ? normal(rng) : 0.0);
      b[i] = Complex(normal(rng), pair ? normal(rng) : 0.0);
    }
    model.residues[r] = 100.0 * c * b.transpose();
    if (pair) model.residues[r + 1] = model.residues[r].conjugate();
  }
  const lti::FrequencyGrid grid = Grid(50.0, 5e3, 300);
  const lti::FrequencyResponse exact = model.Evaluate(grid);
  const lti::StateSpace full = model.ToStateSpace(),
                        reduced = model.ToStateSpace(kRankOneTolerance);
  EXPECT_EQ(full.num_states(), 5 * 3);
  EXPECT_EQ(reduced.num_states(), 5);
  const lti::Plant plant(reduced, {{0, 1, 2}, {0, 1, 2}, {}, {}});
  EXPECT_LT(RelativeDifference(plant.LoopResponse(grid), exact), kExactRecovery);
  // A tolerance above 1 keeps nothing; 0 is the column realization.
  EXPECT_EQ(model.ToStateSpace(2.0).num_states(), 0);
  EXPECT_EQ(model.ToStateSpace(0.0).num_states(), full.num_states());
  // A fit of these data keeps the column realization by default, and finds the rank-one
  // realization when allowed to reduce.
  VectorFitOptions options;
  options.order = 5;
  const VectorFitResult column = VectorFit(exact, options);
  EXPECT_EQ(column.plant.state_space().num_states(), 15);
  EXPECT_EQ(column.report.rank_tolerance, 0.0);
  options.realization_growth = kRealizationGrowth;
  const VectorFitResult fit = VectorFit(exact, options);
  EXPECT_EQ(fit.plant.state_space().num_states(), 5) << fit.report.message;
  EXPECT_EQ(fit.report.realized_states, 5);
  EXPECT_GT(fit.report.rank_tolerance, 0.0);
  EXPECT_LT(fit.report.realized_worst_rms_rel_error, kExactRecovery);
}

TEST(VectorFitTest, FlipsTheUnstablePoleOfAnUnstableModel) {
  // The pair at 800 rad/s has Re a > 0; a stable fit can only reflect it.
  const PoleResidueModel truth =
      RandomModel({{-4.0, 200.0}, {+8.0, 800.0}, {-20.0, 2000.0}}, 1, 1, 3);
  const lti::FrequencyResponse data = truth.Evaluate(Grid(50.0, 5e3, 500));
  VectorFitOptions options;
  options.order = 6;
  const VectorFitResult fit = VectorFit(data, options);
  EXPECT_GT(fit.report.flipped_poles, 0) << fit.report.message;
  for (Eigen::Index k = 0; k < fit.report.poles.size(); ++k)
    EXPECT_LT(fit.report.poles[k].real(), 0.0) << fit.report.poles[k];
  for (const Complex& a : fit.plant.state_space().Poles()) EXPECT_LT(a.real(), 0.0) << a;
  // The reflected pole sits where the unstable one was mirrored: −conj a.
  bool reflected = false;
  for (Eigen::Index k = 0; k < fit.report.poles.size(); ++k)
    reflected |=
        std::abs(fit.report.poles[k] - Complex(-8.0, 800.0)) < kReflectedPoleTolerance * 800.0;
  EXPECT_TRUE(reflected);
  // The same model made stable needs no flip.
  PoleResidueModel stable = truth;
  for (Eigen::Index k = 0; k < stable.poles.size(); ++k)
    stable.poles[k] = Complex(-std::abs(stable.poles[k].real()), stable.poles[k].imag());
  const VectorFitResult clean = VectorFit(stable.Evaluate(Grid(50.0, 5e3, 500)), options);
  EXPECT_EQ(clean.report.flipped_poles, 0) << clean.report.message;
}

TEST(VectorFitTest, SymmetricOptionGivesSymmetricResidues) {
  PoleResidueModel truth = RandomModel({{-3.0, 150.0}, {-10.0, 900.0}}, 3, 3, 8);
  for (Eigen::MatrixXcd& R : truth.residues) R = (R + R.transpose()).eval();
  const lti::FrequencyGrid grid = Grid(30.0, 3e3, 300);
  lti::FrequencyResponse data = truth.Evaluate(grid);
  AddNoise(data, kNoiseLevel, 9);  // breaks the data's symmetry
  VectorFitOptions options;
  options.order = 4;
  options.symmetric = true;
  const VectorFitResult fit = VectorFit(data, options);
  for (const Eigen::MatrixXcd& R : fit.model.residues)
    EXPECT_LE((R - R.transpose()).cwiseAbs().maxCoeff(), kSymmetric);
  EXPECT_LE((fit.model.D - fit.model.D.transpose()).cwiseAbs().maxCoeff(), kSymmetric);
  EXPECT_LT(fit.report.worst_rms_rel_error, kSymmetricFitError);
  // Without the option the residues follow the noise and are not symmetric.
  options.symmetric = false;
  const VectorFitResult free = VectorFit(data, options);
  double asymmetry = 0.0;
  for (const Eigen::MatrixXcd& R : free.model.residues)
    asymmetry = std::max(asymmetry, (R - R.transpose()).cwiseAbs().maxCoeff());
  EXPECT_GT(asymmetry, 0.0);
}

TEST(VectorFitTest, AutomaticOrderFindsTheOrderOfASyntheticModel) {
  // Five pairs over two decades, 2 × 2.
  const PoleResidueModel truth = RandomModel(
      {{-1.0, 60.0}, {-3.0, 200.0}, {-6.0, 600.0}, {-15.0, 1500.0}, {-40.0, 4000.0}}, 2, 2, 4);
  const lti::FrequencyGrid grid = Grid(20.0, 1e4, 800);
  VectorFitOptions options;  // order = 0: automatic
  const VectorFitResult exact = VectorFit(truth.Evaluate(grid), options);
  EXPECT_EQ(exact.report.order, 10) << exact.report.message;
  EXPECT_LT(exact.report.worst_rms_rel_error, kExactRecovery);
  ASSERT_FALSE(exact.report.tried_orders.empty());
  EXPECT_EQ(exact.report.tried_orders.back(), 10);  // stops as soon as the fit is exact
  EXPECT_EQ(exact.report.order_stop, OrderStop::kRoundOff);
  // With 1 % noise the error reaches the noise level once the order is reached, and the search
  // stops there.
  lti::FrequencyResponse noisy = truth.Evaluate(grid);
  AddNoise(noisy, kNoiseLevel, 21);
  const VectorFitResult fit = VectorFit(noisy, options);
  EXPECT_EQ(fit.report.order, 10) << fit.report.message;
  EXPECT_EQ(fit.report.order_stop, OrderStop::kNoiseLevel) << fit.report.message;
  EXPECT_EQ(fit.report.tried_orders.back(), 10);
}

TEST(VectorFitTest, TheNoiseLevelIsReadFromTheDataAlone) {
  // A smooth 2 × 2 response (a real pole and a constant, no resonance) on a fine grid: over
  // five points it is a cubic to far below the noise, so the estimate sees the noise alone.
  // Its magnitude falls by a factor of about 10 over the band, from the pole's plateau to D,
  // so noise proportional to |G| and noise of one level differ.
  const PoleResidueModel truth = RandomModel({{-300.0, 0.0}}, 2, 2, 8, 0.05);
  const lti::FrequencyGrid grid = Grid(10.0, 1e4, 2000);
  const lti::FrequencyResponse exact = truth.Evaluate(grid);
  lti::FrequencyResponse noisy = exact;
  AddNoise(noisy, kNoiseLevel, 33);
  VectorFitOptions options;
  options.order = 1;
  const VectorFitResult fit = VectorFit(noisy, options);
  // With uniform weights the level is ‖noise‖ / ‖data‖, computed here from the noise drawn.
  auto realized_level = [&exact](const lti::FrequencyResponse& data) {
    double noise2 = 0.0, data2 = 0.0;
    for (size_t k = 0; k < data.data().size(); ++k) {
      noise2 += std::norm(data.data()[k] - exact.data()[k]);
      data2 += std::norm(data.data()[k]);
    }
    return std::sqrt(noise2 / data2);
  };
  const double realized = realized_level(noisy);
  EXPECT_NEAR(fit.report.noise_level, realized, kNoiseEstimateTolerance * realized);
  // The fit at the model's order follows the model, so its error is the noise.
  EXPECT_NEAR(fit.report.weighted_rel_error, realized, kNoiseEstimateTolerance * realized);
  EXPECT_EQ(fit.report.order_stop, OrderStop::kFixed);
  EXPECT_TRUE(fit.report.tried_orders.empty());
  // Noise of one RMS at every frequency (1 % of the entry's RMS), which the residuals, alike
  // in absolute and not in relative terms, tell apart from noise proportional to |G|.
  lti::FrequencyResponse flat = exact;
  std::mt19937 rng(34);
  std::normal_distribution<double> normal;
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      double rms2 = 0.0;
      for (int k = 0; k < grid.size(); ++k) rms2 += std::norm(exact(k, i, j)) / grid.size();
      const double sigma = kNoiseLevel * std::sqrt(rms2 / 2.0);
      for (int k = 0; k < grid.size(); ++k)
        flat(k, i, j) += Complex(sigma * normal(rng), sigma * normal(rng));
    }
  const double flat_realized = realized_level(flat);
  EXPECT_NEAR(VectorFit(flat, options).report.noise_level, flat_realized,
              kNoiseEstimateTolerance * flat_realized);
  // Noise-free data: only the cubic's own error remains.
  EXPECT_LT(VectorFit(exact, options).report.noise_level, kSmoothResidual);
  // Fewer than five frequencies: no estimate.
  lti::FrequencyResponse four(Grid(10.0, 1e4, 4), 1, 1);
  for (int k = 0; k < 4; ++k) four(k, 0, 0) = noisy(k, 0, 0);
  EXPECT_EQ(VectorFit(four, options).report.noise_level, 0.0);
}

TEST(VectorFitTest, InverseMagnitudeWeightsLowerTheRelativeErrorOfALargeDynamicRange) {
  // Seven modes over three decades with residues of equal size: |G| spans 1e-4 … 3 (the high
  // modes are weak, anti-resonances deep). With 1 % multiplicative noise, uniform weights spend
  // the fit on the strong low modes; 1/|G| weights give every point its relative share.
  std::mt19937 rng(13);
  std::normal_distribution<double> normal;
  PoleResidueModel truth;
  std::vector<Complex> poles;
  for (int r = 0; r < 7; ++r) {
    const double w = 30.0 * std::pow(1000.0, r / 6.0);
    const Complex a(-0.01 * w, w), R(normal(rng), normal(rng));
    poles.insert(poles.end(), {a, std::conj(a)});
    truth.residues.push_back(Eigen::MatrixXcd::Constant(1, 1, R));
    truth.residues.push_back(Eigen::MatrixXcd::Constant(1, 1, std::conj(R)));
  }
  truth.poles = Eigen::Map<Eigen::VectorXcd>(poles.data(), static_cast<Eigen::Index>(poles.size()));
  truth.D = truth.E = Eigen::MatrixXd::Zero(1, 1);
  const lti::FrequencyGrid grid = Grid(10.0, 3e4, 800);
  const lti::FrequencyResponse exact = truth.Evaluate(grid);
  lti::FrequencyResponse data = exact;
  AddNoise(data, kNoiseLevel, 5);
  // The RMS over the grid of the pointwise relative error |Ĝ − G|/|G| against the exact model.
  auto relative = [&](const VectorFitResult& fit) {
    const lti::FrequencyResponse g = fit.model.Evaluate(grid);
    double sum = 0.0;
    for (int k = 0; k < grid.size(); ++k)
      sum += std::norm((g(k, 0, 0) - exact(k, 0, 0)) / exact(k, 0, 0));
    return std::sqrt(sum / grid.size());
  };
  VectorFitOptions options;
  options.order = 14;
  const VectorFitResult uniform = VectorFit(data, options);
  options.weight = FitWeight::kInverseMagnitude;
  const VectorFitResult weighted = VectorFit(data, options);
  EXPECT_LT(relative(weighted), kWeightedImprovement * relative(uniform))
      << relative(weighted) << " vs " << relative(uniform);
  EXPECT_LT(relative(weighted), kNoiseLevel);
}

TEST(VectorFitTest, PerEntryWeightsAgreeWithTheSharedFactorOnExactData) {
  // Different constant weights per entry take the per-entry QR path; exact data must give the
  // same model as the shared factor of uniform weights.
  const auto [truth, grid, data] = Sample(
      RandomModel({{-5.0, 120.0}, {-12.0, 800.0}, {-50.0, 0.0}}, 2, 3, 17), Grid(20.0, 5e3, 300));
  VectorFitOptions options;
  options.order = 5;
  options.weight = FitWeight::kUser;
  options.user_weights.resize(grid.size(), 6);
  for (int e = 0; e < 6; ++e) options.user_weights.col(e).setConstant(1.0 + e);
  const VectorFitResult fit = VectorFit(data, options);
  ExpectSamePoles(fit.model.poles, truth.poles, kExactRecovery);
  EXPECT_LT(fit.report.worst_rms_rel_error, kExactRecovery);
  // p < m: the row realization, N · p states.
  EXPECT_EQ(fit.plant.state_space().num_states(), 5 * 2);
  EXPECT_LT(RelativeDifference(fit.plant.FullResponse(grid), data), kExactRecovery);
}

TEST(VectorFitTest, ProportionalTermIsFittedAndLeftOutOfThePlant) {
  PoleResidueModel truth = RandomModel({{-4.0, 300.0}, {-20.0, 1500.0}}, 1, 1, 23);
  truth.E(0, 0) = 2e-4;
  const lti::FrequencyGrid grid = Grid(30.0, 5e3, 300);
  VectorFitOptions options;
  options.order = 4;
  options.fit_e = true;
  const VectorFitResult fit = VectorFit(truth.Evaluate(grid), options);
  EXPECT_NEAR(fit.model.E(0, 0), 2e-4, kExactRecovery * 2e-4);
  EXPECT_LT(fit.report.worst_rms_rel_error, kExactRecovery);
  EXPECT_NE(fit.report.message.find("s E"), std::string::npos) << fit.report.message;
  // The plant is Σ R/(s − a) + D: it differs from the model by exactly s E.
  const lti::FrequencyResponse plant = fit.plant.LoopResponse(grid);
  const lti::FrequencyResponse model = fit.model.Evaluate(grid);
  for (int k = 0; k < grid.size(); k += 50)
    EXPECT_LT(std::abs(model(k, 0, 0) - plant(k, 0, 0) - Complex(0.0, grid[k]) * fit.model.E(0, 0)),
              kExactRecovery * std::abs(model(k, 0, 0)));
}

TEST(VectorFitTest, MeasuredMatrixOverloadKeepsTheChannelNames) {
  const auto [truth, grid, values] =
      Sample(RandomModel({{-3.0, 200.0}, {-9.0, 900.0}}, 2, 1, 31), Grid(50.0, 3e3, 200));
  lti::FrfMatrix measured;
  measured.response = lti::FrequencyResponse(grid, 2, 1, {"F"}, {"a1", "a2"});
  for (int k = 0; k < grid.size(); ++k) measured.response.Matrix(k) = values.Matrix(k);
  measured.outputs = {{"a1", 1, 3, "m/s^2"}, {"a2", 2, 3, "m/s^2"}};
  measured.inputs = {{"F", 1, 3, "N"}};
  VectorFitOptions options;
  options.order = 4;
  const VectorFitResult fit = VectorFit(measured, options);
  EXPECT_EQ(fit.plant.state_space().output_names(), (std::vector<std::string>{"a1", "a2"}));
  EXPECT_EQ(fit.plant.state_space().input_names(), std::vector<std::string>{"F"});
  EXPECT_EQ(fit.plant.roles().performance, std::vector<int>{1});  // p > m: a1 is the sensor
  EXPECT_LT(fit.report.worst_rms_rel_error, kExactRecovery);
  measured.function = lti::FunctionType::kCoherence;
  EXPECT_THROW(VectorFit(measured, options), std::invalid_argument);
}

TEST(VectorFitTest, AnAllZeroEntryGivesAFiniteModel) {
  // A static cross-gain of zero over the whole grid: no scale for 1/|G|, no relative error.
  PoleResidueModel truth = RandomModel({{-3.0, 200.0}, {-9.0, 900.0}}, 2, 1, 37);
  for (Eigen::MatrixXcd& R : truth.residues) R(1, 0) = 0.0;
  truth.D(1, 0) = 0.0;
  const lti::FrequencyResponse data = truth.Evaluate(Grid(50.0, 3e3, 200));
  VectorFitOptions options;
  options.order = 4;
  for (FitWeight w : {FitWeight::kUniform, FitWeight::kInverseMagnitude}) {
    options.weight = w;
    const VectorFitResult fit = VectorFit(data, options);
    EXPECT_TRUE(fit.report.rms_rel_error.allFinite()) << ToString(w);
    EXPECT_LT(fit.report.rms_rel_error(0, 0), kExactRecovery) << ToString(w);
    EXPECT_LT(fit.report.rms_rel_error(1, 0), kExactRecovery) << ToString(w);  // absolute
    EXPECT_TRUE(fit.plant.state_space().C().allFinite()) << ToString(w);
  }
}

TEST(VectorFitTest, ValidateErrorsNameTheField) {
  auto message = [](const VectorFitOptions& o, int F = 100, int p = 2, int m = 2) {
    try {
      o.Validate(F, p, m);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  VectorFitOptions o;
  EXPECT_EQ(message(o), "");
  o.order = -2;
  EXPECT_NE(message(o).find("order must be >= 0"), std::string::npos) << message(o);
  o = {};
  o.order = 200;
  EXPECT_NE(message(o).find("order 200"), std::string::npos) << message(o);
  o = {};
  o.max_order = 0;
  EXPECT_NE(message(o).find("max_order"), std::string::npos) << message(o);
  o = {};
  o.iterations = -1;
  EXPECT_NE(message(o).find("iterations"), std::string::npos) << message(o);
  o = {};
  o.tolerance = 0.0;
  EXPECT_NE(message(o).find("tolerance"), std::string::npos) << message(o);
  o = {};
  o.weight = FitWeight::kUser;
  EXPECT_NE(message(o).find("user_weights must be F × (p·m) = 100 × 4"), std::string::npos)
      << message(o);
  o.user_weights = Eigen::MatrixXd::Ones(100, 4);
  EXPECT_EQ(message(o), "");
  o.user_weights(3, 2) = -1.0;
  EXPECT_NE(message(o).find("user_weights(3, 2)"), std::string::npos) << message(o);
  o.user_weights.col(2).setZero();
  EXPECT_NE(message(o).find("user_weights column 2"), std::string::npos) << message(o);
  o.weight = FitWeight::kUniform;
  EXPECT_NE(message(o).find("user_weights is set"), std::string::npos) << message(o);
  o = {};
  o.order_patience = 0;
  EXPECT_NE(message(o).find("order_patience"), std::string::npos) << message(o);
  o = {};
  o.order_improvement = 1.0;
  EXPECT_NE(message(o).find("order_improvement"), std::string::npos) << message(o);
  o = {};
  o.order_tolerance = -0.1;
  EXPECT_NE(message(o).find("order_tolerance"), std::string::npos) << message(o);
  o.order_tolerance = std::nan("");
  EXPECT_NE(message(o).find("order_tolerance"), std::string::npos) << message(o);
  o = {};
  o.realization_growth = -0.1;
  EXPECT_NE(message(o).find("realization_growth"), std::string::npos) << message(o);
  o = {};
  o.symmetric = true;
  EXPECT_NE(message(o, 100, 2, 3).find("symmetric"), std::string::npos);
  // VectorFit validates too, and checks the data.
  lti::FrequencyResponse G(Grid(1.0, 10.0, 5), 1, 1);
  o = {};
  o.order = -1;
  EXPECT_THROW(VectorFit(G, o), std::invalid_argument);
  G(2, 0, 0) = Complex(std::nan(""), 0.0);
  EXPECT_THROW(VectorFit(G, {}), std::invalid_argument);
}

TEST(VectorFitTest, EnumSpellingsRoundTrip) {
  for (FitWeight w : {FitWeight::kUniform, FitWeight::kInverseMagnitude, FitWeight::kUser})
    EXPECT_EQ(FitWeightFromString(ToString(w)), w);
  for (FitStatus s : {FitStatus::kConverged, FitStatus::kMaxIterations, FitStatus::kIllConditioned})
    EXPECT_EQ(FitStatusFromString(ToString(s)), s);
  for (OrderStop s : {OrderStop::kFixed, OrderStop::kNoiseLevel, OrderStop::kPatience,
                      OrderStop::kRoundOff, OrderStop::kMaxOrder})
    EXPECT_EQ(OrderStopFromString(ToString(s)), s);
  EXPECT_STREQ(ToString(FitWeight::kInverseMagnitude), "inverse_magnitude");
  EXPECT_STREQ(ToString(OrderStop::kNoiseLevel), "noise_level");
  EXPECT_THROW(FitWeightFromString("relative"), std::invalid_argument);
  EXPECT_THROW(FitStatusFromString("done"), std::invalid_argument);
  EXPECT_THROW(OrderStopFromString("noise"), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::sysid
