#include "metabeam/study/design.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "metabeam/analysis/design.h"
#include "metabeam/io/project.h"

namespace metabeam::study {
namespace {

// The excited cell's controller cancels from x_n/x_1 exactly in exact arithmetic; the means
// of two closed loops solved separately differ by the round-off of ~100 grid points.
constexpr double kCancelledCellDb = 1e-9;

// The seed plant file with a coarse grid: a design in a fraction of a second.
io::Project DesignProject() {
  io::Project p = io::ReadProject(METABEAM_SOURCE_DIR "/examples/ideal_plant_file.toml");
  p.analysis.points = 600;
  return p;
}

const DesignSetup& QuickSetup() {
  static const DesignSetup setup(DesignProject());
  return setup;
}

TEST(DesignStudyTest, TheObjectiveBandIsTheProjectsAnalysisBandUnlessGiven) {
  io::Project p = DesignProject();
  p.analysis.band_lo = 0.95;
  p.analysis.band_hi = 1.1;
  const DesignSetup setup(p);
  DesignOptions options;
  options.targets_hz = {500.0};
  const std::vector<TargetDesign> from_project = DesignTargets(setup, options);
  ASSERT_EQ(from_project.size(), 1u);
  ASSERT_TRUE(from_project[0].choice.designed()) << from_project[0].choice.message;
  EXPECT_DOUBLE_EQ(from_project[0].choice.band_lo_hz, 0.95 * 500.0);
  EXPECT_DOUBLE_EQ(from_project[0].choice.band_hi_hz, 1.1 * 500.0);
  options.band_hz = {{460.0, 600.0}};
  const std::vector<TargetDesign> given = DesignTargets(setup, options);
  EXPECT_DOUBLE_EQ(given[0].choice.band_lo_hz, 460.0);
  EXPECT_DOUBLE_EQ(given[0].choice.band_hi_hz, 600.0);
}

TEST(DesignStudyTest, EveryProjectTargetIsDesignedWithTheProjectsSigns) {
  const std::vector<TargetDesign> designs = DesignTargets(QuickSetup(), {});
  ASSERT_EQ(designs.size(), QuickSetup().project.analysis.targets_hz.size());
  for (const TargetDesign& t : designs) {
    ASSERT_TRUE(t.choice.designed()) << t.fc_hz << ": " << t.choice.message;
    for (size_t i = 0; i < t.choice.laws.size(); ++i)
      EXPECT_EQ(t.choice.laws[i].sign, QuickSetup().signs[static_cast<Eigen::Index>(i)]);
    // The true limit of a resonant low-pass loop lies below the quasi-static one.
    ASSERT_TRUE(t.limits.quasi_static_limit.has_value());
    EXPECT_LT(t.limits.true_limit, *t.limits.quasi_static_limit) << t.fc_hz;
    EXPECT_FALSE(t.limits.true_limit_without_high_pass.has_value());  // a plant file
    const nlohmann::json j = DesignJson(t, QuickSetup().signs);
    EXPECT_EQ(j["status"], "designed");
    // At the margin, or below it where the spillover limit lowered the gains.
    if (t.choice.spillover_limited)
      EXPECT_LT(j["margin"].get<double>(), analysis::DesignGoal{}.margin);
    else
      EXPECT_DOUBLE_EQ(j["margin"].get<double>(), analysis::DesignGoal{}.margin);
    EXPECT_LE(j["spillover_db"].get<double>(), analysis::DesignGoal{}.max_spillover_db);
  }
}

TEST(DesignStudyTest, ABadTargetIsBadInput) {
  DesignOptions options;
  options.targets_hz = {-5.0};
  EXPECT_THROW(DesignTargets(QuickSetup(), options), std::invalid_argument);
}

TEST(DesignStudyTest, ExcitingTheLastCellIsRefusedNamingTheKey) {
  io::Project p = DesignProject();
  p.analysis.excitation = 7;
  try {
    const DesignSetup setup(p);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("analysis.excitation"), std::string::npos) << e.what();
  }
}

TEST(SweepStudyTest, TheBestPointIsTheStablePointWithTheDeepestPreferredBand) {
  SweepOptions options;
  options.gains = {2.0, 4.0, 6.0, 20.0};
  options.zetas = {0.1, 0.2};
  options.fcs_hz = {500.0};
  const SweepResult sweep = RunProjectSweep(QuickSetup(), options);
  ASSERT_EQ(sweep.points.size(), 8u);
  ASSERT_EQ(sweep.best.size(), 1u);
  const int pick = sweep.preferred;
  EXPECT_EQ(sweep.spec.bandgap.thresholds_db[static_cast<size_t>(pick)], 6.0);
  ASSERT_GE(sweep.best[0].point, 0);
  const analysis::SweepPoint* best = &sweep.points[static_cast<size_t>(sweep.best[0].point)];
  EXPECT_TRUE(best->result.stable);
  EXPECT_TRUE(best->result.strain.bands[static_cast<size_t>(sweep.preferred)].valid());
  int stable = 0;
  for (const analysis::SweepPoint& p : sweep.points) {
    stable += p.result.stable ? 1 : 0;
    if (!p.result.stable || !p.result.strain.bands[pick].valid()) continue;
    EXPECT_LE(best->result.strain.bands[pick].mean_db, p.result.strain.bands[pick].mean_db);
  }
  EXPECT_EQ(sweep.stable, stable);
  // The table has a header and one row per point; the JSON one entry per point.
  const std::string csv = SweepTableCsv(QuickSetup(), sweep);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 9);
  EXPECT_EQ(SweepJson(QuickSetup(), sweep)["points"].size(), 8u);
}

TEST(CellsStudyTest, AnUnstableDesignIsAnOutcomeNotAnError) {
  io::Project p = DesignProject();
  p.controller.bank.gain_fraction = 5.0;  // far above the limit
  const DesignSetup setup(p);
  const CellsResult r = AnalyzeCells(setup, 500.0);
  EXPECT_EQ(r.importance.status, analysis::CellImportanceStatus::kUnstableDesign);
  EXPECT_TRUE(r.importance.cells.empty());
  EXPECT_EQ(CellsJson(setup, r)["status"], "unstable_design");
}

TEST(CellsStudyTest, EveryCellOfAStableDesignIsSwitchedOffInTurn) {
  const CellsResult r = AnalyzeCells(QuickSetup(), 500.0);
  ASSERT_EQ(r.importance.status, analysis::CellImportanceStatus::kAnalyzed);
  ASSERT_EQ(r.importance.cells.size(), 7u);
  int stable = 0;
  for (size_t i = 0; i < r.importance.cells.size(); ++i) {
    EXPECT_EQ(r.importance.cells[i].cell, static_cast<int>(i) + 1);  // 1-based, in order
    stable += r.importance.cells[i].stable ? 1 : 0;
  }
  EXPECT_GT(stable, 0);
  // The excited cell's own controller cancels from x_n/x_1 (docs/theory.md §5.2): switching it
  // off loses nothing (within the round-off of the mean over the band).
  const analysis::CellContribution& first = r.importance.cells[0];
  ASSERT_TRUE(first.stable);
  EXPECT_NEAR(first.lost_db, 0.0, kCancelledCellDb);
  // Some other cell's controller does the work.
  double most = 0.0;
  for (const analysis::CellContribution& c : r.importance.cells)
    if (c.stable) most = std::max(most, c.lost_db);
  EXPECT_GT(most, kCancelledCellDb);
}

}  // namespace
}  // namespace metabeam::study
