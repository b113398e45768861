// The analyses behind the paper's explanations (study/paper.h) on the seed beam: each against a
// closed form or the full solve, and the seed's findings the docs quote asserted.

#include "metabeam/study/paper.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <limits>
#include <numbers>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/io/project.h"
#include "metabeam/study/design.h"
#include "metabeam/study/run.h"

namespace metabeam::study {
namespace {

// The seed beam on a coarser grid, two targets (the project's 500 Hz and 40 Hz), no experiment.
const Study& SeedStudy() {
  static const Study s = [] {
    io::Project p = io::ReadProject(METABEAM_SOURCE_DIR "/examples/seed.toml");
    p.analysis.points = 1500;
    p.analysis.targets_hz = {500.0, 40.0};
    StudyOptions o;
    o.experiment = false;
    return RunStudy(p, o);
  }();
  return s;
}

constexpr size_t kRatio = static_cast<size_t>(analysis::Metric::kRatio);
constexpr size_t kResponse = static_cast<size_t>(analysis::Metric::kResponse);
constexpr size_t kTip = static_cast<size_t>(analysis::Metric::kTip);
constexpr size_t kRms = static_cast<size_t>(analysis::Metric::kRms);

TEST(PaperStudyTest, TheUnscaledCouplingInvertsToTheFullSolve) {
  const Study& s = SeedStudy();
  ASSERT_TRUE(s.paper.mechanism.has_value());
  const MechanismStudy& m = *s.paper.mechanism;
  ASSERT_EQ(m.cases.size(), kCouplingFactors.size());
  const CouplingCase& plant = m.cases[2];
  ASSERT_EQ(plant.factor, 1.0);
  const analysis::Transmissibility t = analysis::ClosedLoopTransmissibility(s.loop_open, s.bank);
  double worst = 0.0;
  for (int k = 0; k < s.grid.size(); ++k) {
    const std::complex<double> T = t.ratio(k, 6);
    worst = std::max(worst, std::abs(1.0 / plant.D(k) - T) / std::abs(T));
    ASSERT_LT(std::abs(plant.alpha(k) - plant.c_beta(k) - plant.D(k)),
              1e-14 * (std::abs(plant.alpha(k)) + std::abs(plant.D(k))));
  }
  EXPECT_LT(worst, 1e-10);
  // On the seed, the coupling among cells 2…7 deepens the band: the mean attenuation over the
  // band grows from ×0 to ×1 (docs/theory.md §5.6).
  const Eigen::VectorXcd open = analysis::OpenLoopTransmissibility(s.loop_open, 0).EndToEnd();
  auto mean = [&](const CouplingCase& c) {
    return analysis::MeanAttenuationDb(s.grid, CouplingAttenuationDb(c, open), 450.0, 625.0);
  };
  EXPECT_LT(mean(m.cases[2]), mean(m.cases[1]));
  EXPECT_LT(mean(m.cases[1]), mean(m.cases[0]));
}

TEST(PaperStudyTest, TheExcitedCellsGainActsOnEveryMetricButTheRatio) {
  const Study& s = SeedStudy();
  ASSERT_EQ(s.paper.gain_study.size(), 2u);
  const GainStudyTarget& low = s.paper.gain_study[0];
  EXPECT_EQ(low.fc_hz, 40.0);
  EXPECT_EQ(s.paper.gain_study[1].fc_hz, 500.0);
  for (const GainStudyTarget& t : s.paper.gain_study) {
    ASSERT_TRUE(t.found) << t.message;
    ASSERT_EQ(t.cases.size(), 3u);
    for (const GainStudyCase& c : t.cases) ASSERT_TRUE(c.stable) << c.label;
    // Cell 1 alone: c_1 cancels from x_n/x_1 exactly (docs/theory.md §5.3), at every frequency.
    EXPECT_LT(t.cases[0].attenuation_db[kRatio].cwiseAbs().maxCoeff(), 1e-9) << t.fc_hz;
    // ... but the response and the RMS see it.
    EXPECT_LT(t.cases[0].mean_db[kResponse], -1.0) << t.fc_hz;
    EXPECT_LT(t.cases[0].mean_db[kRms], -1.0) << t.fc_hz;
    EXPECT_EQ(t.cases[0].attenuation_db[kTip].size(), s.grid.size());
  }
  // The paper's statement at a low target, in the RMS metric: cell 1's gain does almost all of
  // it, the other cells' gain is nearly redundant.
  const GainStudyCase &only1 = low.cases[0], &others = low.cases[1], &all = low.cases[2];
  EXPECT_GT(only1.mean_db[kRms] / all.mean_db[kRms], 0.9);
  EXPECT_GT(others.mean_db[kRms], 0.1 * all.mean_db[kRms]);
  // In the ratio metric it is the reverse: the other cells do all of it.
  EXPECT_NEAR(others.mean_db[kRatio], all.mean_db[kRatio], 1e-9);
}

TEST(PaperStudyTest, TheHighPassIsTheOnlyDifferenceOfTheDipsLoops) {
  const Study& s = SeedStudy();
  ASSERT_EQ(s.paper.dips.size(), 2u);
  // L/L_ideal = [jωτ/(1 + jωτ)] / [jωτ'/(1 + jωτ')], τ = R_f C_f and τ' = 1e6 τ: the charge
  // amplifier's high-pass against the ideal sensor's (docs/theory.md §3.1).
  const double tau = 1.0 / (2 * std::numbers::pi * s.paper.dips[0].high_pass_hz);
  const double tau_ideal = 1e6 * tau;
  double worst = 0.0;
  for (const HighPassDip& d : s.paper.dips) {
    for (int k = 0; k < s.grid.size(); ++k) {
      const std::complex<double> jw(0.0, s.grid[k]);
      const std::complex<double> want =
          (jw * tau / (1.0 + jw * tau)) / (jw * tau_ideal / (1.0 + jw * tau_ideal));
      worst = std::max(worst, std::abs(d.loop(k) / d.loop_ideal(k) - want) / std::abs(want));
    }
  }
  EXPECT_LT(worst, 1e-8);
  // At the grid's first point (1 Hz) the high-pass has cost a visible part of the loop gain.
  EXPECT_LT(std::abs(s.paper.dips[1].loop(0)), 0.95 * std::abs(s.paper.dips[1].loop_ideal(0)));
}

TEST(PaperStudyTest, AttenuationDiminishesTowardLowFrequencies) {
  const Study& s = SeedStudy();
  ASSERT_EQ(s.paper.trend.size(), 3u);
  const TrendCurve &model = s.paper.trend[0], &raised = s.paper.trend[1], &ideal = s.paper.trend[2];
  const size_t n = model.points.size();
  ASSERT_GE(n, 15u);
  for (const TrendCurve* c : {&model, &raised, &ideal}) {
    ASSERT_EQ(c->points.size(), n);
    for (const TrendPoint& p : c->points) ASSERT_TRUE(p.stable) << c->label << " " << p.fc_hz;
  }
  // The depth: the lowest third of the targets is shallower on average than the highest third.
  auto third = [&](const TrendCurve& c, bool low) {
    double sum = 0.0;
    const size_t k = n / 3;
    for (size_t i = 0; i < k; ++i) sum += c.points[low ? i : n - 1 - i].depth_db;
    return sum / static_cast<double>(k);
  };
  EXPECT_GT(third(model, true), third(model, false) + 6.0);
  // At every target below the second mode, raising the high-pass corner costs attenuation and
  // an ideal sensor gains it: the high-pass is what takes the low-frequency attenuation away.
  for (size_t i = 0; i < n && model.points[i].fc_hz < 60.0; ++i) {
    EXPECT_GT(raised.points[i].mean_db, model.points[i].mean_db) << model.points[i].fc_hz;
    EXPECT_LT(ideal.points[i].mean_db, model.points[i].mean_db) << model.points[i].fc_hz;
  }
}

}  // namespace
}  // namespace metabeam::study

namespace metabeam::study {
namespace {

// The seed's designs at every default target for three spillover limits.
TEST(DesignSpilloverTest, TheDefaultDesignMeetsTheLimitAndRelaxingItNeverCosts) {
  io::Project p = io::ReadProject(METABEAM_SOURCE_DIR "/examples/seed.toml");
  p.analysis.points = 1500;
  const DesignSetup setup(std::move(p));
  std::vector<std::vector<TargetDesign>> by_limit;
  for (double limit : {6.0, 10.0, std::numeric_limits<double>::infinity()}) {
    DesignOptions o;
    o.goal.max_spillover_db = limit;
    by_limit.push_back(DesignTargets(setup, o));
  }
  ASSERT_EQ(analysis::DesignGoal{}.max_spillover_db, 6.0);  // the documented default
  const std::vector<TargetDesign>& strict = by_limit[0];
  ASSERT_EQ(strict.size(), 4u);
  for (size_t t = 0; t < strict.size(); ++t) {
    const analysis::DesignChoice& d = strict[t].choice;
    ASSERT_TRUE(d.designed()) << strict[t].fc_hz << ": " << d.message;
    EXPECT_LE(d.spillover_db, 6.0) << strict[t].fc_hz;
    // The reported spillover is the curve's own, over the range outside the band.
    const auto [worst, where] =
        analysis::SpilloverDb(setup.evaluator->grid(), d.result.attenuation_db, d.band_lo_hz,
                              d.band_hi_hz, 0.5 * strict[t].fc_hz, 2.0 * strict[t].fc_hz);
    EXPECT_EQ(worst, d.spillover_db);
    EXPECT_EQ(where, d.f_spillover_hz);
    EXPECT_LE(d.margin, analysis::DesignGoal{}.margin + 1e-12);
    for (size_t k = 1; k < by_limit.size(); ++k) {
      const analysis::DesignChoice& looser = by_limit[k][t].choice;
      ASSERT_TRUE(looser.designed());
      EXPECT_LE(looser.mean_db, by_limit[k - 1][t].choice.mean_db + 1e-9)
          << strict[t].fc_hz << " Hz, limit " << k;
    }
  }
  // Without a limit the design is the one at the margin; with it, the gains are lowered or ζ
  // raised somewhere, and the spillover limited designs say so.
  bool limited = false;
  for (const TargetDesign& t : strict) limited = limited || t.choice.spillover_limited;
  for (const TargetDesign& t : by_limit[2]) EXPECT_FALSE(t.choice.spillover_limited);
  EXPECT_TRUE(limited);
}

}  // namespace
}  // namespace metabeam::study

namespace metabeam::study {
namespace {

TEST(GradedStudyTest, TheGradedArrayIsNeverWorseThanTheBestUniformDesignOnItsBand) {
  const Study& s = SeedStudy();
  ASSERT_TRUE(s.graded.has_value());
  const analysis::GradedComparison& g = *s.graded;
  EXPECT_DOUBLE_EQ(g.band_lo_hz, 350.0);
  EXPECT_DOUBLE_EQ(g.band_hi_hz, 700.0);
  ASSERT_TRUE(g.uniform.designed()) << g.uniform.message;
  ASSERT_TRUE(g.graded.designed()) << g.graded.message;
  EXPECT_LE(g.graded.mean_db, g.uniform.mean_db);
  // Each design's objective is its own curve's mean over the band, and it is stable within the
  // spillover limit.
  for (const analysis::BandDesign* d : {&g.uniform, &g.graded}) {
    EXPECT_TRUE(d->result.stable);
    EXPECT_NEAR(d->mean_db,
                analysis::MeanAttenuationDb(s.grid, d->result.attenuation_db, 350.0, 700.0), 1e-12);
    EXPECT_LE(d->spillover_db, 6.0);
    EXPECT_LE(d->margin, 0.5 + 1e-12);
  }
  // The uniform design has one f_c; the graded one's are log-spaced from cell 1 to cell 7.
  for (const auto& law : g.uniform.laws) EXPECT_EQ(law.omega_c, g.uniform.laws[0].omega_c);
  const std::vector<double> fc =
      analysis::GradedCorners(7, g.graded.f_first_hz, g.graded.f_last_hz);
  for (size_t i = 0; i < 7; ++i) {
    EXPECT_NEAR(g.graded.laws[i].omega_c / (2 * std::numbers::pi), fc[i], 1e-9 * fc[i]);
    if (i > 0) {
      EXPECT_NEAR(fc[i] / fc[i - 1], fc[1] / fc[0], 1e-12);
    }
  }
  EXPECT_DOUBLE_EQ(fc.front(), g.graded.f_first_hz);
  EXPECT_NEAR(fc.back(), g.graded.f_last_hz, 1e-12 * g.graded.f_last_hz);
}

}  // namespace
}  // namespace metabeam::study

namespace metabeam::study {
namespace {

TEST(TwoBandStudyTest, WellSeparatedGroupsOpenTheBandsEachGroupOpensAlone) {
  const Study& s = SeedStudy();
  ASSERT_TRUE(s.paper.two_bands.has_value());
  const TwoBandStudy& t = *s.paper.two_bands;
  EXPECT_EQ(t.split, 4);
  ASSERT_EQ(t.cases.size(), kTwoBandRatios.size());
  for (size_t k = 0; k < t.cases.size(); ++k) {
    EXPECT_NEAR(t.cases[k].f_low_hz, kTwoBandRatios[k] * 500.0, 1e-9);
    EXPECT_TRUE(t.cases[k].stable) << t.cases[k].f_low_hz;
  }
  // Two octaves apart (125 and 500 Hz) the two bands are each group's own: their edges lie
  // within 5 % of those of the group alone with the same gains.
  const TwoBandCase& apart = t.cases.front();
  ASSERT_TRUE(t.low_alone.stable);
  ASSERT_TRUE(t.high_alone.stable);
  ASSERT_TRUE(apart.low.found && t.low_alone.low.found);
  ASSERT_TRUE(apart.high.found && t.high_alone.high.found);
  auto close = [](double a, double b) { return std::abs(a - b) <= 0.05 * b; };
  EXPECT_TRUE(close(apart.low.f_lo_hz, t.low_alone.low.f_lo_hz))
      << apart.low.f_lo_hz << " vs " << t.low_alone.low.f_lo_hz;
  EXPECT_TRUE(close(apart.low.f_hi_hz, t.low_alone.low.f_hi_hz))
      << apart.low.f_hi_hz << " vs " << t.low_alone.low.f_hi_hz;
  EXPECT_TRUE(close(apart.high.f_lo_hz, t.high_alone.high.f_lo_hz))
      << apart.high.f_lo_hz << " vs " << t.high_alone.high.f_lo_hz;
  EXPECT_TRUE(close(apart.high.f_hi_hz, t.high_alone.high.f_hi_hz))
      << apart.high.f_hi_hz << " vs " << t.high_alone.high.f_hi_hz;
}

}  // namespace
}  // namespace metabeam::study
