#include "metabeam/report/report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/control/controller_bank.h"
#include "metabeam/io/frf_csv.h"
#include "metabeam/io/input.h"
#include "metabeam/io/project.h"
#include "study/quick_study.h"
#include "testing/temp_dir.h"
#include "testing/tolerances.h"

namespace metabeam::report {
namespace {

using study::RunStudy;
using study::StudyOptions;

namespace fs = std::filesystem;

using testing::NoExperiment;
using testing::QuickProject;
using testing::QuickStudy;

TEST(FiguresTest, TraceCountsFollowTheStudy) {
  const Study& s = QuickStudy();
  const Figures f = BuildFigures(s);
  std::vector<std::string> keys;
  for (const Figure& fig : f.figures) {
    keys.push_back(fig.key);
    EXPECT_FALSE(fig.caption.empty()) << fig.key;
  }
  // No experiment in this study: no experiment figure.
  // A plant file: no beam model, so no high-pass dip and no trend (they move the high-pass).
  EXPECT_EQ(keys, (std::vector<std::string>{"plant", "collocated", "bandgaps", "sweeps", "cells",
                                            "poles", "mechanism", "gain_study", "trade_off",
                                            "graded", "two_bands"}));
  const int n = 7;
  EXPECT_EQ(f.figures[0].traces(), 2 * n * n);  // open and closed per entry
  EXPECT_EQ(f.figures[1].traces(), 4 * n);      // magnitude and phase, open and closed
  EXPECT_EQ(f.figures[2].traces(), 1 + 2);      // open loop and one per target
  EXPECT_EQ(f.figures[3].traces(), 2 + 5 + 5);  // open loop per side and every stable curve
  EXPECT_EQ(f.figures[4].traces(), 2);          // lost attenuation per target (no slopes)
  EXPECT_EQ(f.figures[5].traces(), 1 + 2);      // open-loop poles and one set per target
  EXPECT_EQ(f.figures[6].traces(), 4 * 4 + 1);  // α, Cβ, D and 1/D per coupling; the open loop
  // Two targets (120 Hz below the project's 500 Hz) × three configurations × three metrics (no
  // tip without a beam model).
  EXPECT_EQ(f.figures[7].traces(), 2 * 3 * 3);
  // One line per ζ, and the design at the project's 500 Hz, one of the targets.
  EXPECT_EQ(f.figures[8].traces(), 7 + 1);
  EXPECT_EQ(f.figures[9].traces(), 3);       // the open loop, the uniform and the graded design
  EXPECT_EQ(f.figures[10].traces(), 5 + 2);  // one per pair of targets, each group alone
  EXPECT_EQ(f.arrays["f"].size(), static_cast<size_t>(s.grid.size()));
}

TEST(FiguresTest, AssumptionsTableQuotesTheProjectFileSources) {
  const Study& s = QuickStudy();
  const std::string text =
      "[controller]\nfc_hz = 500.0  # paper §3\nzeta = 0.1\n[analysis]  # docs/theory.md §10\n"
      "targets_hz = [500.0,\n  250.0]  # (A)\npoints = 4000\n";
  const std::vector<Table> tables = BuildTables(s, text);
  const Table& a = tables.back();
  ASSERT_EQ(a.key, "assumptions");
  ASSERT_EQ(a.rows.size(), 4u);
  EXPECT_EQ(a.rows[0], (std::vector<std::string>{"controller.fc_hz", "500.0", "paper §3"}));
  EXPECT_EQ(a.rows[1][2], "");
  // A key without a comment takes its table's.
  EXPECT_EQ(a.rows[3], (std::vector<std::string>{"analysis.points", "4000", "docs/theory.md §10"}));
  EXPECT_EQ(a.rows[2][1], "[500.0, …");
}

TEST(ReportTest, WritesEveryFileAndReplacesAnOldReportWhole) {
  testing::TempDir tmp("metabeam_report");
  const Study& s = QuickStudy();
  const std::string dir = tmp / "out";
  const std::string plotly = "/* plotly stand-in */ window.Plotly = {};";
  WriteReport(s, dir, plotly);
  // A file the report did not write keeps it from being replaced, and is named.
  std::ofstream(dir + "/notes.txt") << "added to the earlier report";
  try {
    WriteReport(s, dir, plotly);
    ADD_FAILURE() << "a report holding a file it did not write was replaced";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("notes.txt"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::exists(dir + "/notes.txt"));
  fs::remove(dir + "/notes.txt");
  // A file of the earlier report that the new one does not write is replaced with it.
  std::ofstream(dir + "/experiment.csv") << "from an earlier run with the experiment";
  const std::string marker = io::ReadFile(dir + "/.metabeam-report");
  std::ofstream(dir + "/.metabeam-report") << marker << "file: experiment.csv\n";
  const WrittenReport w = WriteReport(s, dir, plotly);
  // No experiment here: no experiment.csv; a plant file: no highpass_dip.csv, no trend.csv.
  EXPECT_EQ(w.files.size(), 20u);
  for (const char* name :
       {"report.html",    "summary.json",   "plant.json",           "controllers.json",
        "controllers.h",  "data.mat",       "plant_open.csv",       "plant_closed.csv",
        "bandgaps.csv",   "sweep_gain.csv", "sweep_damping.csv",    "cells.csv",
        "poles.csv",      "modes.csv",      "transmissibility.csv", "mechanism.csv",
        "gain_study.csv", "graded.csv",     "two_bands.csv",        ".metabeam-report"})
    EXPECT_TRUE(fs::exists(dir + "/" + name)) << name;
  EXPECT_FALSE(fs::exists(dir + "/experiment.csv"));  // the report was replaced, not merged
  EXPECT_EQ(tmp.Entries(), 1);                        // no temporary or old folder left beside it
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

TEST(ReportTest, ScipyReadsTheDataFileWithTheStudysValues) {
  if (std::system("/usr/bin/python3 -c 'import scipy.io' > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "python3 with scipy is not installed (Debian: python3-scipy); the check of "
                    "data.mat by an independent reader is skipped";
  }
  testing::TempDir tmp("metabeam_report");
  const Study& s = QuickStudy();
  WriteReport(s, tmp / "out", "Plotly");
  const std::string command = "/usr/bin/python3 '" METABEAM_SOURCE_DIR
                              "/tests/report/read_data_mat.py' '" +
                              tmp / "out/data.mat" + "' > '" + tmp / "vars.txt" + "'";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  std::ifstream in(tmp / "vars.txt");
  std::map<std::string, std::vector<double>> vars;
  for (std::string line; std::getline(in, line);) {
    std::istringstream row(line);
    std::string name;
    row >> name;
    for (double v; row >> v;) vars[name].push_back(v);
  }
  const auto n = static_cast<double>(s.plant.num_cells());
  EXPECT_EQ(vars["G_open"], (std::vector<double>{n, n, static_cast<double>(s.grid.size())}));
  EXPECT_EQ(vars["G_closed"], vars["G_open"]);
  EXPECT_EQ(vars["cells_lost_db"], (std::vector<double>{n, 2.0}));
  EXPECT_EQ(vars["sweep_gain_attenuation_db"],
            (std::vector<double>{static_cast<double>(s.grid.size()), 5.0}));
  // MATLAB's G_open(2, 3, 5) is the response of sensor 2 to actuator 3 at the fifth frequency.
  ASSERT_EQ(vars["G_open_2_3_5"].size(), 2u);
  EXPECT_EQ(vars["G_open_2_3_5"][0], s.loop_open(4, 1, 2).real());
  EXPECT_EQ(vars["G_open_2_3_5"][1], s.loop_open(4, 1, 2).imag());
  EXPECT_EQ(vars["f_hz_end"][0], s.grid.hz()(s.grid.size() - 1));
  EXPECT_EQ(vars["mode_hz_1"][0], s.mode_hz(0));
}

TEST(ReportTest, AFolderThatIsNotAReportIsNeverReplaced) {
  testing::TempDir tmp("metabeam_report");
  const std::string dir = tmp / "home";
  fs::create_directories(dir);
  std::ofstream(dir + "/thesis.tex") << "years of work";
  try {
    WriteReport(QuickStudy(), dir, "Plotly");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'" + dir + "' exists and is not a metabeam report"),
              std::string::npos)
        << e.what();
  }
  EXPECT_TRUE(fs::exists(dir + "/thesis.tex"));
  EXPECT_EQ(tmp.Entries(), 1);
  EXPECT_THROW(CheckReportDestination(dir), std::invalid_argument);
  EXPECT_NO_THROW(CheckReportDestination(tmp / "new"));
}

TEST(ReportTest, AFailureWhileWritingLeavesTheEarlierReportAsItWas) {
  testing::TempDir tmp("metabeam_report");
  const std::string dir = tmp / "out";
  WriteReport(QuickStudy(), dir, "Plotly");
  std::ifstream first(dir + "/summary.json");
  const std::string before((std::istreambuf_iterator<char>(first)), {});
  // A coefficient format the export refuses: the failure comes after the CSV and MAT files
  // are written into the temporary folder.
  Study broken = QuickStudy();
  broken.project.experiment.digital.fixed.coefficients.word = 1;
  EXPECT_THROW(WriteReport(broken, dir, "Plotly"), std::invalid_argument);
  std::ifstream after(dir + "/summary.json");
  EXPECT_EQ(std::string((std::istreambuf_iterator<char>(after)), {}), before);
  EXPECT_EQ(tmp.Entries(), 1);  // the temporary folder is gone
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

TEST(ReportTest, PlotlyComesFromTheEnvironmentAndIsChecked) {
  testing::TempDir tmp("metabeam_report");
  const char* saved = std::getenv("METABEAM_PLOTLY_JS");
  const std::string keep = saved ? saved : "";
  std::ofstream(tmp / "plotly.min.js") << "/* plotly.js stand-in */";
  ::setenv("METABEAM_PLOTLY_JS", (tmp / "plotly.min.js").c_str(), 1);
  EXPECT_EQ(LoadPlotlyJs(), "/* plotly.js stand-in */");
  std::ofstream(tmp / "other.js") << "console.log('hello');";
  ::setenv("METABEAM_PLOTLY_JS", (tmp / "other.js").c_str(), 1);
  try {
    LoadPlotlyJs();
    ADD_FAILURE() << "a file that is not Plotly.js was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("does not look like Plotly.js"), std::string::npos);
  }
  if (saved) {
    ::setenv("METABEAM_PLOTLY_JS", keep.c_str(), 1);
  } else {
    ::unsetenv("METABEAM_PLOTLY_JS");
  }
}

}  // namespace
}  // namespace metabeam::report
