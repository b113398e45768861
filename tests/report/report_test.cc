#include "metabeam/report/report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/io/frf_csv.h"
#include "metabeam/io/project.h"
#include "testing/temp_dir.h"

namespace metabeam::report {
namespace {

namespace fs = std::filesystem;

// The closed loop by (I + G C)⁻¹ G and the closed-loop transmissibility by the analysis
// module's full solve are two routes to one number: they agree to round-off.
constexpr double kRoutesAgree = 1e-9;

// The seed plant file (40 states) with a quick grid and without the sampled-data experiment:
// the study in a fraction of a second.
io::Project QuickProject() {
  io::Project p = io::ReadProject(METABEAM_SOURCE_DIR "/examples/seed_plant_file.toml");
  p.analysis.points = 600;
  p.analysis.targets_hz = {500.0, 120.0};
  return p;
}

StudyOptions NoExperiment() {
  StudyOptions o;
  o.experiment = false;
  return o;
}

const Study& QuickStudy() {
  static const Study s = RunStudy(QuickProject(), NoExperiment());
  return s;
}

TEST(StudyTest, ClosedLoopMatchesTheTransmissibilityOfTheFullSolve) {
  const Study& s = QuickStudy();
  ASSERT_TRUE(s.baseline.stability.stable);
  ASSERT_EQ(s.loop_closed.num_frequencies(), s.grid.size());
  // d at actuator e: y = G_cl(:, e) d, so x_n/x_e = G_cl(n, e)/G_cl(e, e).
  const int n = s.plant.num_cells(), e = s.project.analysis.excitation - 1;
  const Eigen::VectorXcd reference = s.baseline.closed_loop.EndToEnd();
  for (int k = 0; k < s.grid.size(); ++k) {
    const std::complex<double> ratio = s.loop_closed(k, n - 1, e) / s.loop_closed(k, e, e);
    EXPECT_LT(std::abs(ratio - reference(k)), kRoutesAgree * std::abs(reference(k))) << k;
  }
}

TEST(StudyTest, DesignsEveryTargetAndTimesEveryStage) {
  const Study& s = QuickStudy();
  ASSERT_EQ(s.targets.size(), 2u);
  for (const TargetStudy& t : s.targets) {
    ASSERT_TRUE(t.stable) << t.message;
    EXPECT_NEAR(t.design.margin, 0.5, 1e-3);
    // The design's gains are at half the limit: the loop is stable, with poles left of 0.
    EXPECT_TRUE(t.stability.stable);
    EXPECT_LT(t.design.result.strain.depth_db, -3.0) << t.fc_hz;
    EXPECT_EQ(t.cells.cells.size(), 7u);
    EXPECT_TRUE(t.modes_near.empty());  // a plant file has no mode shapes
  }
  EXPECT_FALSE(s.experiment.has_value());
  EXPECT_EQ(s.experiment_message, "not run");
  ASSERT_FALSE(s.timings.empty());
  EXPECT_EQ(s.timings.front().stage, "plant");
  for (const StageTime& t : s.timings) EXPECT_GE(t.seconds, 0.0) << t.stage;
}

TEST(StudyTest, GainSweepDeepensTheGapBelowTheLimit) {
  const Study& s = QuickStudy();
  ASSERT_EQ(s.gain_sweep.size(), 5u);
  for (const SweepCurve& c : s.gain_sweep) EXPECT_TRUE(c.stable) << c.value;  // all below 1
  // More gain, deeper gap (the paper's gain figure), up to near the limit.
  EXPECT_LT(s.gain_sweep[3].metrics.depth_db, s.gain_sweep[0].metrics.depth_db);
  EXPECT_NEAR(s.gain_sweep[0].gain, 0.1 * s.sweep_gain_limit, 1e-9 * s.sweep_gain_limit);
  ASSERT_EQ(s.damping_sweep.size(), 5u);
}

TEST(StudyTest, PolesAsModesListsEachPairOnceByFrequency) {
  Eigen::VectorXcd poles(5);
  poles << std::complex<double>(-2.0, 200.0), std::complex<double>(-2.0, -200.0),
      std::complex<double>(-50.0, 0.0), std::complex<double>(-1.0, 10.0),
      std::complex<double>(-1.0, -10.0);
  Eigen::VectorXd f, zeta;
  PolesAsModes(poles, &f, &zeta);
  ASSERT_EQ(f.size(), 3);
  EXPECT_NEAR(f(0), std::abs(poles(3)) / (2 * M_PI), 1e-12);
  EXPECT_NEAR(f(1), 50.0 / (2 * M_PI), 1e-12);
  EXPECT_DOUBLE_EQ(zeta(1), 1.0);
  EXPECT_NEAR(zeta(2), 2.0 / std::abs(poles(0)), 1e-15);
}

TEST(StudyTest, ExcitingTheLastCellIsRefusedWithTheField) {
  io::Project p = QuickProject();
  p.analysis.excitation = 7;
  try {
    RunStudy(p, NoExperiment());
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("analysis.excitation"), std::string::npos) << e.what();
  }
}

TEST(FiguresTest, TraceCountsFollowTheStudy) {
  const Study& s = QuickStudy();
  const Figures f = BuildFigures(s);
  std::vector<std::string> keys;
  for (const Figure& fig : f.figures) {
    keys.push_back(fig.key);
    EXPECT_FALSE(fig.caption.empty()) << fig.key;
  }
  // No experiment in this study: no experiment figure.
  EXPECT_EQ(keys, (std::vector<std::string>{"plant", "collocated", "bandgaps", "sweeps", "cells",
                                            "poles"}));
  const int n = 7;
  EXPECT_EQ(f.figures[0].traces(), 2 * n * n);  // open and closed per entry
  EXPECT_EQ(f.figures[1].traces(), 4 * n);      // magnitude and phase, open and closed
  EXPECT_EQ(f.figures[2].traces(), 1 + 2);      // open loop and one per target
  EXPECT_EQ(f.figures[3].traces(), 2 + 5 + 5);  // open loop per side and every stable curve
  EXPECT_EQ(f.figures[4].traces(), 2);          // lost attenuation per target (no slopes)
  EXPECT_EQ(f.figures[5].traces(), 1 + 2);      // open-loop poles and one set per target
  EXPECT_EQ(f.arrays["f"].size(), static_cast<size_t>(s.grid.size()));
}

TEST(FiguresTest, AssumptionsTableQuotesTheProjectFileSources) {
  const Study& s = QuickStudy();
  const std::string text =
      "[controller]\nfc_hz = 500.0  # paper §3\nzeta = 0.1\n[analysis]  # REFERENCE §10\n"
      "targets_hz = [500.0,\n  250.0]  # (A)\npoints = 4000\n";
  const std::vector<Table> tables = BuildTables(s, text);
  const Table& a = tables.back();
  ASSERT_EQ(a.key, "assumptions");
  ASSERT_EQ(a.rows.size(), 4u);
  EXPECT_EQ(a.rows[0], (std::vector<std::string>{"controller.fc_hz", "500.0", "paper §3"}));
  EXPECT_EQ(a.rows[1][2], "");
  // A key without a comment takes its table's.
  EXPECT_EQ(a.rows[3], (std::vector<std::string>{"analysis.points", "4000", "REFERENCE §10"}));
  EXPECT_EQ(a.rows[2][1], "[500.0, …");
}

TEST(ReportTest, WritesEveryFileAndReplacesAnOldReportWhole) {
  testing::TempDir tmp("metabeam_report");
  const Study& s = QuickStudy();
  const std::string dir = tmp / "out";
  fs::create_directories(dir);
  std::ofstream(dir + "/stale.txt") << "from an earlier run";
  const std::string plotly = "/* plotly stand-in */ window.Plotly = {};";
  const WrittenReport w = WriteReport(s, dir, plotly);
  for (const char* name :
       {"report.html", "summary.json", "plant.json", "controllers.json", "controllers.h",
        "data.mat", "plant_open.csv", "plant_closed.csv", "bandgaps.csv", "sweep_gain.csv",
        "sweep_damping.csv", "cells.csv", "poles.csv", "modes.csv", "transmissibility.csv"})
    EXPECT_TRUE(fs::exists(dir + "/" + name)) << name;
  EXPECT_FALSE(fs::exists(dir + "/stale.txt"));  // the folder was replaced, not merged
  EXPECT_EQ(tmp.Entries(), 1);                   // no temporary or old folder left beside it
  const auto summary = nlohmann::json::parse(std::ifstream(dir + "/summary.json"));
  EXPECT_EQ(summary["cells"], 7);
  EXPECT_EQ(summary["report"]["figures"][0]["traces"], 98);
  EXPECT_EQ(summary["targets"].size(), 2u);
  // The plant's open-loop response reads back from its CSV.
  const io::FrfMatrix back = io::ReadFrfCsv(dir + "/plant_open.csv");
  EXPECT_EQ(back.response.num_frequencies(), s.grid.size());
  std::ifstream html(dir + "/report.html");
  const std::string page((std::istreambuf_iterator<char>(html)), {});
  EXPECT_NE(page.find(plotly), std::string::npos);
  EXPECT_NE(page.find("id=\"plot-bandgaps\""), std::string::npos);
  EXPECT_EQ(page.find("</script>\n</script>"), std::string::npos);
}

TEST(ReportTest, AnUnwritableFolderIsAnErrorNamingIt) {
  testing::TempDir tmp("metabeam_report");
  std::ofstream(tmp / "file") << "x";
  const std::string dir = tmp / "file/out";
  try {
    WriteReport(QuickStudy(), dir, "Plotly");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(tmp / "file"), std::string::npos) << e.what();
  }
}

TEST(ReportTest, PlotlyIsFoundOrTheErrorSaysHowToInstallIt) {
  // The build's own copy (node_modules, from scripts/install-deps.sh) or the environment's.
  const char* saved = std::getenv("METABEAM_PLOTLY_JS");
  const std::string keep = saved ? saved : "";
  ::setenv("METABEAM_PLOTLY_JS", "/nonexistent/plotly.min.js", 1);
  try {
    const std::string js = LoadPlotlyJs();  // falls back to the build's copy
    EXPECT_NE(js.find("plotly"), std::string::npos);
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("install-deps"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("/nonexistent/plotly.min.js"), std::string::npos);
  }
  if (saved) {
    ::setenv("METABEAM_PLOTLY_JS", keep.c_str(), 1);
  } else {
    ::unsetenv("METABEAM_PLOTLY_JS");
  }
}

}  // namespace
}  // namespace metabeam::report
