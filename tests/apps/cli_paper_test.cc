// End-to-end tests of the analyses of the paper's mechanism and of graded arrays: the α/β/D
// decomposition, per-cell laws in project files and on the command line.

#include <gtest/gtest.h>

#include <algorithm>
#include <complex>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/cli_fixture.h"
#include "apps/cli_projects.h"

namespace {

namespace fs = std::filesystem;
using metabeam::testing::CliTest;
using metabeam::testing::Result;
using metabeam::testing::Slurp;

TEST_F(CliTest, DecomposeInvertsToTheFullSolve) {
  const std::string law = " --gain 4.66 --zeta 0.1 --fc-hz 500";
  const Result d = Run("decompose --plant " + Plant() + law +
                       " --ratio 5 --f-hz 1:2000:300 --log --out " + Path("d.csv"));
  ASSERT_EQ(d.code, 0) << d.err;
  EXPECT_NE(d.out.find("verdict: stable"), std::string::npos) << d.out;
  const Result t = Run("transmissibility --plant " + Plant() + law +
                       " --ratio 5 --f-hz 1:2000:300 --log --out " + Path("t.csv"));
  ASSERT_EQ(t.code, 0) << t.err;
  const Csv dc = ReadCsv("d.csv"), tc = ReadCsv("t.csv");
  EXPECT_EQ(dc.header, "f_hz,alpha_re,alpha_im,beta_re,beta_im,d_re,d_im");
  ASSERT_EQ(dc.rows.size(), 300u);
  ASSERT_EQ(tc.rows.size(), 300u);
  double worst = 0.0;
  for (size_t r = 0; r < dc.rows.size(); ++r) {
    ASSERT_EQ(dc.rows[r].size(), 7u);
    EXPECT_EQ(dc.rows[r][0], tc.rows[r][0]);
    const std::complex<double> D(std::stod(dc.rows[r][5]), std::stod(dc.rows[r][6]));
    const std::complex<double> T(std::stod(tc.rows[r][3]), std::stod(tc.rows[r][4]));
    worst = std::max(worst, std::abs(1.0 / D - T) / std::abs(T));
    // c = −g/((jω/ω_c)² + 2ζ jω/ω_c + 1) with the sign rule's σ = −1 on the seed.
    const double f = std::stod(dc.rows[r][0]);
    const std::complex<double> s(0.0, f / 500.0);
    const std::complex<double> c = -4.66 / (s * s + 0.2 * s + 1.0);
    const std::complex<double> a(std::stod(dc.rows[r][1]), std::stod(dc.rows[r][2]));
    const std::complex<double> b(std::stod(dc.rows[r][3]), std::stod(dc.rows[r][4]));
    EXPECT_LT(std::abs(a - c * b - D), 1e-12 * std::abs(D) + 1e-12 * std::abs(a)) << f;
  }
  EXPECT_LT(worst, 1e-10);

  // The project form, on its own analysis grid; the last cell by default.
  const Result p = Run("decompose " + std::string(METABEAM_SOURCE_DIR) + "/examples/seed.toml" +
                       law + " --out " + Path("p.csv"));
  ASSERT_EQ(p.code, 0) << p.err;
  EXPECT_NE(p.out.find("x7/x1 at 4000 frequencies"), std::string::npos) << p.out;
}

TEST_F(CliTest, DecomposeOfDifferentControllersWritesTheControllersTerm) {
  // A graded bank (one f_c per cell): β_k does not exist, (Cβ)_k = α_k − D_k takes its columns,
  // and 1/D_k is still the full solve.
  const std::string law = " --gain 4.66 --zeta 0.1 --fc-hz 300,350,400,450,500,550,600";
  const Result d =
      Run("decompose --plant " + Plant() + law + " --f-hz 1:2000:200 --log --out " + Path("d.csv"));
  ASSERT_EQ(d.code, 0) << d.err;
  EXPECT_NE(d.out.find("β_k is not defined"), std::string::npos) << d.out;
  const Result t = Run("transmissibility --plant " + Plant() + law +
                       " --f-hz 1:2000:200 --log --out " + Path("t.csv"));
  ASSERT_EQ(t.code, 0) << t.err;
  const Csv dc = ReadCsv("d.csv"), tc = ReadCsv("t.csv");
  EXPECT_EQ(dc.header, "f_hz,alpha_re,alpha_im,cbeta_re,cbeta_im,d_re,d_im");
  ASSERT_EQ(dc.rows.size(), tc.rows.size());
  double worst = 0.0, identity = 0.0;
  for (size_t r = 0; r < dc.rows.size(); ++r) {
    const std::complex<double> a(std::stod(dc.rows[r][1]), std::stod(dc.rows[r][2]));
    const std::complex<double> cb(std::stod(dc.rows[r][3]), std::stod(dc.rows[r][4]));
    const std::complex<double> D(std::stod(dc.rows[r][5]), std::stod(dc.rows[r][6]));
    const std::complex<double> T(std::stod(tc.rows[r][3]), std::stod(tc.rows[r][4]));
    worst = std::max(worst, std::abs(1.0 / D - T) / std::abs(T));
    identity = std::max(identity, std::abs(a - cb - D) / (std::abs(a) + std::abs(D)));
  }
  EXPECT_LT(worst, 1e-10);
  EXPECT_LT(identity, 1e-14);
}

TEST_F(CliTest, DecomposeRefusesBadInputAndWritesNothing) {
  const std::string law = " --gain 4.66 --zeta 0.1 --fc-hz 500";
  const std::string seed = std::string(METABEAM_SOURCE_DIR) + "/examples/seed.toml";
  ExpectBadInput(
      "decompose --plant " + Plant() + law + " --f-hz 1:2000:30 --ratio 1 --out " + Path("d.csv"),
      "--ratio must be a cell in 2…7; got 1.");
  ExpectBadInput("decompose --plant " + Plant() + law + " --out " + Path("d.csv"),
                 "--f-hz is required with --plant.");
  ExpectBadInput("decompose " + seed + " --plant " + Plant() + law + " --out " + Path("d.csv"),
                 "excludes --plant");
  ExpectBadInput("decompose " + seed + law + " --sensors Vs1 --out " + Path("d.csv"),
                 "--sensors needs --frf");
  ExpectBadInput("decompose " + seed + law + " --log --out " + Path("d.csv"),
                 "--log needs --f-hz.");
  const Result unstable =
      Run("decompose --plant " + Plant() +
          " --gain 50 --zeta 0.1 --fc-hz 500 --f-hz 1:2000:30 --out " + Path("d.csv"));
  EXPECT_EQ(unstable.code, 4) << unstable.err;
  EXPECT_NE(unstable.err.find("steady-state ratio only for a stable loop"), std::string::npos)
      << unstable.err;
  EXPECT_FALSE(fs::exists(Path("d.csv")));
}

// The seed project with its [controller] table's f_c and ζ replaced by `fc` and `zeta` (TOML
// values: a number or a list).
std::string SeedWithLaw(const std::string& fc, const std::string& zeta) {
  std::string toml = Slurp(METABEAM_SOURCE_DIR "/examples/seed.toml");
  auto replace = [&](const std::string& key, const std::string& value) {
    const size_t table = toml.find("\n[controller]\n");
    const size_t at = toml.find("\n" + key + " = ", table);
    if (table == std::string::npos || at == std::string::npos)
      throw std::logic_error("the seed has no controller." + key);
    const size_t end = toml.find('\n', at + 1);
    toml = toml.substr(0, at + 1) + key + " = " + value + toml.substr(end);
  };
  replace("fc_hz", fc);
  replace("zeta", zeta);
  return toml;
}

TEST_F(CliTest, PerCellCornerFrequenciesReachTheExport) {
  const std::string fcs = "[300.0, 300.0, 300.0, 600.0, 600.0, 600.0, 600.0]";
  std::ofstream(Path("graded.toml")) << SeedWithLaw(fcs, "[0.1, 0.1, 0.1, 0.2, 0.2, 0.2, 0.2]");
  std::ofstream(Path("low.toml")) << SeedWithLaw("300.0", "0.1");
  std::ofstream(Path("high.toml")) << SeedWithLaw("600.0", "0.2");
  for (const char* name : {"graded", "low", "high"}) {
    const Result r = Run(std::string("export ") + Path(std::string(name) + ".toml") +
                         " --format json --out " + Path(std::string(name) + ".json"));
    ASSERT_EQ(r.code, 0) << name << ": " << r.err;
  }
  const auto graded = nlohmann::json::parse(Slurp(Path("graded.json")));
  const auto low = nlohmann::json::parse(Slurp(Path("low.json")));
  const auto high = nlohmann::json::parse(Slurp(Path("high.json")));
  ASSERT_EQ(graded["cells"].size(), 7u);
  // Cells 1–3 are the 300 Hz, ζ = 0.1 law and cells 4–7 the 600 Hz, ζ = 0.2 law, exactly as
  // the uniform projects discretize them (same gain fraction and sign rule per cell).
  for (int i = 0; i < 7; ++i) {
    const auto& want = (i < 3 ? low : high)["cells"][i];
    EXPECT_EQ(graded["cells"][i]["double"], want["double"]) << "cell " << i + 1;
    EXPECT_EQ(graded["cells"][i]["fixed"], want["fixed"]) << "cell " << i + 1;
  }
  EXPECT_NE(graded["cells"][0]["double"], graded["cells"][3]["double"]);
}

TEST_F(CliTest, PerCellLawsOnTheCommandLineMatchTheProjectFile) {
  // Per-cell f_c given as a list on the command line and as the same law written as one value.
  const std::string plant = Plant();
  const Result a =
      Run("transmissibility --plant " + plant +
          " --gain 4.66 --zeta 0.1 --fc-hz 500,500,500,500,500,500,500 --f-hz 1:2000:400 --out " +
          Path("a.csv"));
  const Result b =
      Run("transmissibility --plant " + plant +
          " --gain 4.66 --zeta 0.1 --fc-hz 500 --f-hz 1:2000:400 --out " + Path("b.csv"));
  ASSERT_EQ(a.code, 0) << a.err;
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_EQ(Slurp(Path("a.csv")), Slurp(Path("b.csv")));
  ExpectBadInput("transmissibility --plant " + plant + " --gain 4.66 --zeta 0.1 --fc-hz 500,300 " +
                     "--f-hz 1:2000:400 --out " + Path("c.csv"),
                 "--fc-hz must give one value or one per cell (7); got 2.");
  ExpectBadInput("transmissibility --plant " + plant + " --gain 4.66 --zeta 0.1 --fc-hz 500,0,1," +
                     "1,1,1,1 --f-hz 1:2000:400 --out " + Path("c.csv"),
                 "--fc-hz must be > 0; got 0.");
  EXPECT_FALSE(fs::exists(Path("c.csv")));
}

TEST_F(CliTest, APerCellListOfTheWrongLengthNamesTheKey) {
  std::ofstream(Path("bad.toml")) << SeedWithLaw("[300.0, 600.0]", "0.1");
  const Result r = Run("run " + Path("bad.toml") + " --out " + Path("out"));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("controller.fc_hz must have one entry per cell (7); got 2."),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(Path("out")));
}

}  // namespace

namespace {

TEST_F(CliTest, CellsRanksTheCellsByEachMetric) {
  const std::string seed = METABEAM_SOURCE_DIR "/examples/seed.toml";
  const Result r = Run("cells " + seed + " --fc-hz 40 --metric rms --json " + Path("c.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("ranked by rms"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(Slurp(Path("c.json")));
  EXPECT_EQ(j["metric"], "rms");
  for (const char* m : {"ratio", "response", "tip", "rms"})
    EXPECT_TRUE(j["metric_mean_db"].contains(m)) << m;
  // The excited cell's controller cancels from x_n/x_1 (docs/theory.md §5): switching it off
  // changes the ratio by nothing but round-off, while the response and RMS metrics, where it
  // acts, lose decibels.
  const auto& cell1 = j["cells"][0]["lost_db_by_metric"];
  EXPECT_LT(std::abs(cell1["ratio"].get<double>()), 1e-9);
  EXPECT_GT(cell1["response"].get<double>(), 1.0);
  EXPECT_GT(cell1["rms"].get<double>(), 1.0);
  // The ranking is the cells by their rms loss, largest first.
  const auto ranking = j["ranking"].get<std::vector<int>>();
  ASSERT_EQ(ranking.size(), 7u);
  EXPECT_EQ(ranking[0], 1);
  for (size_t k = 1; k < ranking.size(); ++k) {
    EXPECT_GE(j["cells"][ranking[k - 1] - 1]["lost_db_by_metric"]["rms"].get<double>(),
              j["cells"][ranking[k] - 1]["lost_db_by_metric"]["rms"].get<double>());
  }
  // The legacy fields are the ratio and tip metrics.
  EXPECT_EQ(j["cells"][3]["lost_db"], j["cells"][3]["lost_db_by_metric"]["ratio"]);
  EXPECT_EQ(j["cells"][3]["tip_lost_db"], j["cells"][3]["lost_db_by_metric"]["tip"]);
}

TEST_F(CliTest, CellsRefusesAnUnknownMetricAndATipWithoutABeam) {
  const std::string seed = METABEAM_SOURCE_DIR "/examples/seed.toml";
  ExpectBadInput("cells " + seed + " --fc-hz 40 --metric strain --json " + Path("c.json"),
                 "--metric: the metric must be ratio, response, tip or rms; got 'strain'.");
  EXPECT_FALSE(fs::exists(Path("c.json")));
  const std::string plant_file = METABEAM_SOURCE_DIR "/examples/ideal_plant_file.toml";
  ExpectBadInput("cells " + plant_file + " --fc-hz 500 --metric tip --json " + Path("c.json"),
                 "--metric tip: the plant has no base input and tip output");
  EXPECT_FALSE(fs::exists(Path("c.json")));
  const Result ok =
      Run("cells " + plant_file + " --fc-hz 500 --metric response --json " + Path("c.json"));
  ASSERT_EQ(ok.code, 0) << ok.err;
  EXPECT_FALSE(nlohmann::json::parse(Slurp(Path("c.json")))["metric_mean_db"].contains("tip"));
}

}  // namespace

namespace {

TEST_F(CliTest, DesignHonoursTheSpilloverLimitFromTheProjectAndTheCommandLine) {
  const std::string seed = METABEAM_SOURCE_DIR "/examples/seed.toml";
  const Result strict = Run("design " + seed + " --fc-hz 500 --json " + Path("strict.json"));
  ASSERT_EQ(strict.code, 0) << strict.err;
  EXPECT_NE(strict.out.find("spillover   "), std::string::npos) << strict.out;
  EXPECT_NE(strict.out.find("(limit +6 dB)"), std::string::npos) << strict.out;
  const Result none =
      Run("design " + seed + " --fc-hz 500 --max-spillover-db none --json " + Path("none.json"));
  ASSERT_EQ(none.code, 0) << none.err;
  const auto s = nlohmann::json::parse(Slurp(Path("strict.json")));
  const auto n = nlohmann::json::parse(Slurp(Path("none.json")));
  EXPECT_LE(s["spillover_db"].get<double>(), 6.0);
  EXPECT_EQ(s["max_spillover_db"], 6.0);
  EXPECT_TRUE(n["max_spillover_db"].is_null());
  EXPECT_LE(n["objective_mean_db"].get<double>(), s["objective_mean_db"].get<double>());
  EXPECT_GT(n["spillover_db"].get<double>(), 6.0);  // the seed's unlimited design spills over
  // The project's [design] table sets the default; the command line overrides it.
  std::ofstream(Path("loose.toml")) << Slurp(seed) << "\n[design]\nmax_spillover_db = \"none\"\n";
  const Result loose =
      Run("design " + Path("loose.toml") + " --fc-hz 500 --json " + Path("l.json"));
  ASSERT_EQ(loose.code, 0) << loose.err;
  EXPECT_EQ(nlohmann::json::parse(Slurp(Path("l.json")))["objective_mean_db"],
            n["objective_mean_db"]);
  const Result back = Run("design " + Path("loose.toml") +
                          " --fc-hz 500 --max-spillover-db 6 --json " + Path("b.json"));
  ASSERT_EQ(back.code, 0) << back.err;
  EXPECT_EQ(nlohmann::json::parse(Slurp(Path("b.json")))["objective_mean_db"],
            s["objective_mean_db"]);
  ExpectBadInput("design " + seed + " --fc-hz 500 --max-spillover-db -2 --json " + Path("x.json"),
                 "--max-spillover-db must be > 0 dB or none; got -2.");
  ExpectBadInput("design " + seed + " --fc-hz 500 --max-spillover-db lots --json " + Path("x.json"),
                 "--max-spillover-db");
  EXPECT_FALSE(fs::exists(Path("x.json")));
}

TEST_F(CliTest, SimulateExcitesTheBaseAndEstimatesTipOverBase) {
  const std::string seed = std::string(METABEAM_SOURCE_DIR) + "/examples/seed.toml";
  const Result r = Run("simulate " + seed + " --excitation base_chirp --duration 5 --out " +
                       Path("out") + " --json " + Path("s.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("at the base, 2 m/s²"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("tip/base    estimated vs digital prediction"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(Slurp(Path("s.json")));
  EXPECT_EQ(j["excitation"]["kind"], "base_log_chirp");
  EXPECT_EQ(j["excitation"]["input"], "base");
  EXPECT_EQ(j["excitation"]["amplitude_ms2"], 2.0);
  EXPECT_EQ(j["tip"]["accelerometer_fs_hz"], 50000.0);
  EXPECT_EQ(j["tip"]["accelerometer_samples"], 250000);
  EXPECT_LT(j["tip"]["rms_db_error"].get<double>(), 0.5);
  EXPECT_GT(j["tip"]["coherent_fraction"].get<double>(), 0.5);
  const std::string tip = Slurp(Path("out/tip.csv"));
  EXPECT_EQ(tip.substr(0, tip.find('\n')),
            "f_hz,re,im,coherence,digital_re,digital_im,continuous_re,continuous_im,open_re,"
            "open_im");
  // A kind outside the list names the option and the accepted values; a plant without the base
  // and tip channels is refused by name.
  const Result bad = Run("simulate " + seed + " --excitation base_sweep --out " + Path("bad") +
                         " --json " + Path("bad.json"));
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--excitation"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("\"base_sweep\""), std::string::npos) << bad.err;
  EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
  EXPECT_FALSE(fs::exists(Path("bad")));
  EXPECT_FALSE(fs::exists(Path("bad.json")));
  // A base excitation of a plant file without the base and tip channels is refused by name.
  const Result plant =
      Run("simulate " + std::string(METABEAM_SOURCE_DIR) +
          "/examples/ideal_plant_file.toml --excitation base_chirp --json " + Path("p.json"));
  EXPECT_NE(plant.code, 0);
  EXPECT_NE(plant.err.find("a_tip"), std::string::npos) << plant.err;
  EXPECT_FALSE(fs::exists(Path("p.json")));
}

}  // namespace

namespace {

TEST_F(CliTest, DesignGradedComparesAGradedArrayWithTheBestUniformDesign) {
  const std::string seed = METABEAM_SOURCE_DIR "/examples/seed.toml";
  const Result r = Run("design " + seed + " --graded --band 350:700 --json " + Path("g.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("uniform     f_c"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("graded      f_c"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(Slurp(Path("g.json")));
  EXPECT_EQ(j["band_hz"][0], 350.0);
  EXPECT_EQ(j["band_hz"][1], 700.0);
  // Never worse on its band than the uniform design it starts from.
  EXPECT_LE(j["graded"]["mean_db"].get<double>(), j["uniform"]["mean_db"].get<double>());
  ASSERT_EQ(j["graded"]["fc_hz"].size(), 7u);
  ASSERT_EQ(j["uniform"]["fc_hz"].size(), 7u);
  for (const auto& f : j["uniform"]["fc_hz"]) EXPECT_EQ(f, j["uniform"]["fc_hz"][0]);
  for (const char* bad : {"--graded --json ", "--graded --band 700:350 --json ",
                          "--graded --band 350:700 --per-cell --json ",
                          "--graded --band 350:700 --fc-hz 500 --json "}) {
    const Result b = Run("design " + seed + " " + bad + Path("x.json"));
    EXPECT_EQ(b.code, 2) << bad << b.err;
    EXPECT_EQ(std::count(b.err.begin(), b.err.end(), '\n'), 1) << b.err;
    EXPECT_NE(b.err.find("--"), std::string::npos) << b.err;
  }
  EXPECT_FALSE(fs::exists(Path("x.json")));
}

}  // namespace
