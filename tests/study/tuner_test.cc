#include "metabeam/study/tuner.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "metabeam/control/stability.h"
#include "metabeam/io/project.h"
#include "metabeam/study/loop.h"
#include "metabeam/study/simulate.h"

namespace metabeam::study {
namespace tuner_test {

const char* kIdealProject = R"([plant]
file = ")" METABEAM_SOURCE_DIR R"(/examples/ideal_plant.json"
[analysis]
points = 800
)";

const Tuner& Ideal() {
  static const Tuner t(io::ParseProject(kIdealProject, "ideal.toml"));
  return t;
}

nlohmann::json Body(double gain) { return {{"fc_hz", 500.0}, {"zeta", 0.1}, {"gain", gain}}; }

std::string ErrorOf(const nlohmann::json& body) {
  try {
    Ideal().Parse(body);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(TunerTest, TheCurveAndVerdictAreTheCommandsOwn) {
  const Tuner& t = Ideal();
  const TunerSetting s = t.Parse(Body(4.0));
  const nlohmann::json j = t.Evaluate(s);
  const control::ControllerBank bank = t.Bank(s);
  const control::LoopPlant& plant = t.setup().loaded.plant;
  const lti::FrequencyGrid& grid = t.setup().evaluator->grid();
  const int n = t.num_cells();
  const TransmissibilityResult ref = ComputeTransmissibility(
      plant, bank, grid, t.setup().evaluator->excitation(), analysis::ClosedLoopMethod::kFullSolve);
  ASSERT_EQ(ref.status, TransmissibilityStatus::kComputed);
  ASSERT_TRUE(j["stable"].get<bool>());
  ASSERT_EQ(j["closed_db"].size(), static_cast<size_t>(grid.size()));
  for (int k = 0; k < grid.size(); ++k) {
    const double closed = 20.0 * std::log10(std::abs(ref.closed_loop.ratio(k, n - 1)));
    const double open = 20.0 * std::log10(std::abs(ref.open_loop.ratio(k, n - 1)));
    // The command's own route on the same G: the same numbers, bit for bit.
    EXPECT_EQ(j["closed_db"][k].get<double>(), closed) << k;
    EXPECT_EQ(j["open_db"][k].get<double>(), open) << k;
  }
  const LoopStability loop = AnalyzeLoop(plant, bank);
  EXPECT_EQ(j["stable"].get<bool>(), loop.stability.stable);
  // Exactly the search's when this direction is searched first; another test on the shared
  // tuner may have found it first at another scale, which is reused (to the search's 1e-10).
  EXPECT_NEAR(j["gain_limit"].get<double>(), loop.limit.scale_limit,
              2e-10 * loop.limit.scale_limit);
  EXPECT_EQ(j["poles"].size(), static_cast<size_t>(loop.stability.poles.size()));
  EXPECT_EQ(j["collocated_db"].size(), static_cast<size_t>(n));
  EXPECT_FALSE(j["metrics"].is_null());
}

TEST(TunerTest, PastTheLimitTheLoopIsUnstableAndHasNoCurve) {
  const Tuner& t = Ideal();
  const double limit = t.Evaluate(t.Parse(Body(4.0)))["gain_limit"].get<double>();
  const nlohmann::json j = t.Evaluate(t.Parse(Body(4.0 * limit * 1.01)));
  EXPECT_FALSE(j["stable"].get<bool>());
  EXPECT_TRUE(j["closed_db"].is_null());
  EXPECT_TRUE(j["metrics"].is_null());
  EXPECT_GT(j["unstable_poles"].size(), 0u);
  // Just below it, stable.
  EXPECT_TRUE(t.Evaluate(t.Parse(Body(4.0 * limit * 0.99)))["stable"].get<bool>());
}

TEST(TunerTest, CellsOffSignsAndTheGridHaveTheirEffect) {
  const Tuner& t = Ideal();
  const int n = t.num_cells();
  nlohmann::json body = Body(4.0);
  body["cells_on"] = std::vector<bool>(static_cast<size_t>(n), false);
  const nlohmann::json off = t.Evaluate(t.Parse(body));
  // Every controller off: the closed loop is the open loop.
  for (size_t k = 0; k < off["open_db"].size(); ++k)
    EXPECT_NEAR(off["closed_db"][k].get<double>(), off["open_db"][k].get<double>(), 1e-11);
  body = Body(4.0);
  body["f_hz"] = {100.0, 1000.0, 321};
  const nlohmann::json own = t.Evaluate(t.Parse(body));
  ASSERT_EQ(own["f_hz"].size(), 321u);
  EXPECT_NEAR(own["f_hz"][0].get<double>(), 100.0, 1e-9);
  EXPECT_NEAR(own["f_hz"][320].get<double>(), 1000.0, 1e-9);
  body = Body(4.0);
  body["sign"] = std::vector<double>(static_cast<size_t>(n), 1.0);  // against the sign rule
  const TunerSetting flipped = t.Parse(body);
  EXPECT_EQ(flipped.signs(0), 1.0);
  EXPECT_NE(t.Parse(Body(4.0)).signs(0), 1.0);
}

TEST(TunerTest, TheExportIsTheCommandsForTheSameControllers) {
  const Tuner& t = Ideal();
  const TunerSetting s = t.Parse(Body(4.0));
  const std::string json = t.Export(s, "json");
  EXPECT_EQ(json, digital::ControllerExportJson(ExportBank(t.setup().project, t.Bank(s))));
  EXPECT_NE(t.Export(s, "c-header").find("#define"), std::string::npos);
  EXPECT_THROW(t.Export(s, "xml"), std::invalid_argument);
}

TEST(TunerTest, BadRequestsNameTheFieldAndValue) {
  EXPECT_EQ(ErrorOf(nlohmann::json::array()),
            "the request must be a JSON object; got a list of 0.");
  EXPECT_EQ(ErrorOf({{"zeta", 0.1}, {"gain", 1.0}}), "fc_hz is missing.");
  EXPECT_EQ(ErrorOf({{"fc_hz", "500"}, {"zeta", 0.1}, {"gain", 1.0}}),
            "fc_hz must be a number or a list of one per cell (7); got \"500\".");
  EXPECT_EQ(ErrorOf({{"fc_hz", -5.0}, {"zeta", 0.1}, {"gain", 1.0}}),
            "fc_hz must be in [0.001, 1e+07] Hz; got -5.");
  nlohmann::json body = Body(1.0);
  body["gain"] = {1.0, 2.0};
  EXPECT_EQ(ErrorOf(body), "gain must be a number or a list of one per cell (7); got a list of 2.");
  body = Body(1.0);
  body["f_hz"] = {1.0, 2000.0, 1e9};
  EXPECT_EQ(ErrorOf(body),
            "f_hz[2], the number of points, must be an integer in 2…20000; got 1000000000.");
  body = Body(1.0);
  body["sign"] = 0.5;
  EXPECT_NE(ErrorOf(body).find("sign must be 1, -1 or \"auto\""), std::string::npos);
  body = Body(1.0);
  body["cells_on"] = {true};
  EXPECT_NE(ErrorOf(body).find("cells_on must be a list"), std::string::npos);
  body = Body(1.0);
  body["extra"] = 1;
  EXPECT_EQ(ErrorOf(body),
            "unknown field 'extra' (expected fc_hz, zeta, gain, sign, cells_on, f_hz).");
  body = Body(-1.0);
  EXPECT_EQ(ErrorOf(body), "gain must be 0 or in [1e-12, 1e+12] V/V; got -1.");
  body = Body(1.0);
  body["zeta"] = {0.1, 0.1, 0.1, 0.0, 0.1, 0.1, 0.1};
  EXPECT_EQ(ErrorOf(body), "zeta[3] must be in [1e-06, 1000]; got 0.");
  // Values beyond what any controller or double arithmetic needs are refused by name.
  body = Body(1.0);
  body["zeta"] = 1e-300;
  EXPECT_EQ(ErrorOf(body), "zeta must be in [1e-06, 1000]; got 1e-300.");
  body = Body(1e-320);
  EXPECT_EQ(ErrorOf(body), "gain must be 0 or in [1e-12, 1e+12] V/V; got 1e-320.");
  body = Body(1.0);
  body["f_hz"] = {1.0, 1.0000000000000002, 10};
  EXPECT_NE(ErrorOf(body).find("stop at least start × (1 + 1e-6)"), std::string::npos);
  // A list or an object in an error is shown by its size, never written out.
  nlohmann::json deep = 1.0;
  for (int k = 0; k < 100; ++k) deep = nlohmann::json::array({deep});
  body = Body(1.0);
  body["f_hz"] = deep;
  EXPECT_EQ(ErrorOf(body), "f_hz must be [start, stop, count]; got a list of 1.");
}

TEST(TunerTest, AnFcOffTheGridIsAnsweredWithoutABand) {
  // f_c = 3 kHz on a grid that ends at 2 kHz: the loop is evaluated, the band is not.
  const Tuner& t = Ideal();
  nlohmann::json body = Body(2.0);
  body["fc_hz"] = 3000.0;
  const nlohmann::json j = t.Evaluate(t.Parse(body));
  EXPECT_TRUE(j["stable"].get<bool>());
  EXPECT_TRUE(j["metrics"].is_null());
  EXPECT_NE(j["metrics_note"].get<std::string>().find("holds no point of the grid"),
            std::string::npos);
  EXPECT_EQ(j["closed_db"].size(), 800u);
}

TEST(TunerTest, PerCellLawsAreTheCellsOwn) {
  // ζ and f_c per cell give each cell its own law, and the curve is the full solve's.
  const Tuner& t = Ideal();
  nlohmann::json body = Body(2.0);
  body["zeta"] = {0.1, 0.12, 0.14, 0.16, 0.18, 0.2, 0.22};
  body["fc_hz"] = {400, 420, 440, 460, 480, 500, 520};
  body["cells_on"] = {true, true, false, true, true, true, true};
  const TunerSetting s = t.Parse(body);
  const control::ControllerBank bank = t.Bank(s);
  EXPECT_DOUBLE_EQ(bank[1].zeta, 0.12);
  EXPECT_DOUBLE_EQ(bank[6].omega_c, lti::kTwoPi * 520.0);
  EXPECT_EQ(bank[2].gain, 0.0);
  // The metrics are centred on the geometric mean of the f_c of the cells that are on.
  double log_sum = 0.0;
  for (double f : {400.0, 420.0, 460.0, 480.0, 500.0, 520.0}) log_sum += std::log(f);
  EXPECT_NEAR(s.ReferenceFcHz(), std::exp(log_sum / 6.0), 1e-12 * 460.0);
  const nlohmann::json j = t.Evaluate(s);
  ASSERT_TRUE(j["stable"].get<bool>());
  const TransmissibilityResult ref = ComputeTransmissibility(
      t.setup().loaded.plant, bank, t.setup().evaluator->grid(), t.setup().evaluator->excitation(),
      analysis::ClosedLoopMethod::kFullSolve);
  ASSERT_EQ(ref.status, TransmissibilityStatus::kComputed);
  for (int k = 0; k < t.setup().evaluator->grid().size(); k += 97)
    EXPECT_EQ(j["closed_db"][static_cast<size_t>(k)].get<double>(),
              20.0 * std::log10(std::abs(ref.closed_loop.ratio(k, t.num_cells() - 1))));
}

TEST(TunerTest, TheAnswersTextIsTheAnswer) {
  const Tuner& t = Ideal();
  for (double gain : {2.0, 40.0}) {  // stable, and past the limit
    const TunerSetting s = t.Parse(Body(gain));
    EXPECT_EQ(nlohmann::json::parse(t.EvaluateText(s)), t.Evaluate(s)) << gain;
  }
}

TEST(TunerTest, ALimitFoundIsReusedAlongTheSameGainDirection) {
  // A drag of the gain: the limit of κ·g is the limit of g over κ, within the search's own
  // tolerance (relative 1e-10 at each end) of a search from scratch.
  const io::Project project = io::ParseProject(kIdealProject, "ideal.toml");
  const Tuner t(project);
  const control::LoopPlant& plant = t.setup().loaded.plant;
  nlohmann::json body = Body(2.0);
  body["gain"] = {2.0, 2.1, 2.2, 2.3, 2.4, 2.5, 2.6};
  const double first = t.Evaluate(t.Parse(body))["gain_limit"].get<double>();
  EXPECT_EQ(first, control::FindGainLimit(plant, t.Bank(t.Parse(body))).scale_limit);
  for (double scale : {0.5, 1.7, 3.1}) {
    nlohmann::json scaled = body;
    for (auto& g : scaled["gain"]) g = g.get<double>() * scale;
    const TunerSetting s = t.Parse(scaled);
    const double reused = t.Evaluate(s)["gain_limit"].get<double>();
    const double fresh = control::FindGainLimit(plant, t.Bank(s)).scale_limit;
    EXPECT_NEAR(reused, first / scale, 1e-15 * first / scale) << scale;
    EXPECT_NEAR(reused, fresh, 2e-10 * fresh) << scale;
  }
  // Another ζ is another limit, searched again: equal to the search's own.
  body["zeta"] = 0.2;
  const TunerSetting other = t.Parse(body);
  EXPECT_EQ(t.Evaluate(other)["gain_limit"].get<double>(),
            control::FindGainLimit(plant, t.Bank(other)).scale_limit);
}

TEST(TunerTest, TheProjectSummaryHoldsTheProjectsController) {
  const nlohmann::json& p = Ideal().ProjectJson();
  EXPECT_EQ(p["plant"]["cells"].get<int>(), 7);
  EXPECT_EQ(p["grid"]["points"].get<int>(), 800);
  EXPECT_EQ(p["controller"]["gains"].size(), 7u);
  EXPECT_GT(p["controller"]["gain_limit"].get<double>(), 1.0);
  EXPECT_EQ(p["targets_hz"].size(), 4u);
}

}  // namespace tuner_test
}  // namespace metabeam::study
