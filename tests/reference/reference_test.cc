// metabeam against committed reference data computed by numpy and scipy (the scripts beside the
// data; see README.md). Each test prints the worst error it measured.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/analysis/closed_loop_engine.h"
#include "metabeam/control/controller_bank.h"
#include "metabeam/control/stability.h"
#include "metabeam/digital/biquad.h"
#include "metabeam/digital/discrete_plant.h"
#include "metabeam/lti/frequency_evaluation.h"
#include "metabeam/lti/plant.h"
#include "metabeam/sysid/welch.h"
#include "testing/test_plants.h"
#include "testing/tolerances.h"

namespace metabeam {
namespace {

using Json = nlohmann::json;

// Measured worst errors (numpy 1.24.2, scipy 1.10.1; each test prints its own) are quoted in
// brackets; every bound is an a-priori estimate that sits well above them.
//
// G(jω) of the reference plant by metabeam's evaluations against numpy's dense solve: both are
// backward stable, and near the 1–2 % damped modes (jωI − A) has a condition of ~1/(2ζ) ≈ 50,
// so they agree to ε·50 times the 6 states [≤ 5e-15].
constexpr double kPlantResponseTol = 1e-13;
// The closed loop (I + G C)⁻¹ G on top of that: a 3×3 solve of condition below ~1e2 on this
// stable loop, relative to the largest entry per frequency [≤ 3e-15].
constexpr double kClosedLoopTol = 1e-13;
// x_k/x_1 entry by entry: a quotient of two closed-loop values, each with the error above
// relative to the largest entry, so an attenuated ratio carries it amplified by its depth
// [≤ 4e-15].
constexpr double kRatioTol = 1e-12;
// The engine's eigen route errs like cond(V)·ε relative to the largest entry, cond(V) ≤ 1e3
// (ClosedLoopEngineOptions) [≤ 6e-15].
constexpr double kEngineTol = 1e-12;
// Closed-loop poles: QR eigenvalues, accurate to ~ε‖A_cl‖, with ‖A_cl‖ up to ω_c² ≈ 4e6 before
// balancing against poles of ~3e3 rad/s [≤ 3e-15].
constexpr double kPoleTol = testing::kEigenSolve;
// Prewarped Tustin coefficients: a few roundings of k = K/ω_c, k² and their sums, with no
// cancellation (k ≥ 1 below Nyquist/2); scipy's polynomial route rounds differently [≤ 3e-16].
constexpr double kCoefficientTol = 1e-14;
// H(e^{jωT}) against scipy.signal.freqz: the coefficients' rounding amplified by
// 1/|A(e^{jωT})|, up to ~1e2 near the 40 Hz poles that crowd z = 1 [≤ 7e-14].
constexpr double kFrequencyResponseTol = 1e-12;
// TDF-II outputs over 400 samples against lfilter's: round-off amplified by the recursion's
// ℓ1 gain, ~1/(1 − |p|) ≈ 1e2 for the 40 Hz, ζ = 0.1 case, relative to the largest output
// [≤ 2e-13].
constexpr double kFilterOutputTol = 1e-12;
// Welch densities, H1 and coherence bin by bin: FFTW and numpy's pocketfft each round to
// ~ε log₂ L per bin, the averages over ≤ 22 segments add a few ulps, and the quotients of H1 and
// γ² double that [≤ 6e-14].
constexpr double kWelchTol = testing::kRoundOff;
// ZOH Φ and Γ relative to their largest entries: metabeam's per-mode closed form or Padé
// exponential against scipy's expm of the augmented matrix, both within a few hundred ulps
// [≤ 4e-16].
constexpr double kZohTol = 1e-13;

std::string ReferencePath(const std::string& name) {
  return std::string(METABEAM_SOURCE_DIR) + "/tests/reference/" + name;
}

Json Load(const std::string& name) {
  std::ifstream in(ReferencePath(name));
  if (!in) throw std::runtime_error("cannot open " + ReferencePath(name));
  return Json::parse(in);
}

Eigen::VectorXd Vector(const Json& j) {
  Eigen::VectorXd v(j.size());
  for (size_t i = 0; i < j.size(); ++i) v[i] = j[i].get<double>();
  return v;
}

Eigen::MatrixXd Matrix(const Json& j) {
  const size_t rows = j.size(), cols = rows ? j[0].size() : 0;
  Eigen::MatrixXd m(rows, cols);
  for (size_t r = 0; r < rows; ++r)
    for (size_t c = 0; c < cols; ++c) m(r, c) = j[r][c].get<double>();
  return m;
}

Eigen::VectorXcd ComplexVector(const Json& j) {
  return Vector(j["re"]) + std::complex<double>(0.0, 1.0) * Vector(j["im"]);
}

Eigen::MatrixXcd ComplexMatrix(const Json& j) {
  return Matrix(j["re"]) + std::complex<double>(0.0, 1.0) * Matrix(j["im"]);
}

// A cube stored as F nested p×m lists, entry k as a matrix.
Eigen::MatrixXcd CubeEntry(const Json& j, size_t k) {
  return ComplexMatrix({{"re", j["re"][k]}, {"im", j["im"][k]}});
}

void Report(const std::string& what, double worst) {
  std::cout << "[reference] " << what << ": worst relative error " << worst << "\n";
}

// ---------------------------------------------------------------------------------------------
// Closed loop

struct ReferencePlant {
  lti::ModalStateSpace modal;
  lti::StateSpace ss;
};

ReferencePlant LoadPlant(const Json& j) {
  const Json& m = j["modal"];
  const Json& s = j["state_space"];
  return {lti::ModalStateSpace(Vector(m["omega_rad_s"]), Vector(m["zeta"]), Matrix(m["b"]),
                               Matrix(m["c"]), Matrix(m["D"])),
          lti::StateSpace(Matrix(s["A"]), Matrix(s["B"]), Matrix(s["C"]), Matrix(s["D"]))};
}

control::ControllerBank LoadBank(const Json& j, const Json& gains, const Json& zetas) {
  const double omega_c = j["bank"]["omega_c_rad_s"].get<double>();
  std::vector<control::ResonantLowPass> laws;
  for (size_t i = 0; i < gains.size(); ++i)
    laws.push_back({j["bank"]["sign"][i].get<double>(), gains[i].get<double>(),
                    zetas[i].get<double>(), omega_c});
  return control::ControllerBank::PerCell(laws);
}

double WorstOverGrid(const lti::FrequencyResponse& a, const Json& cube) {
  double worst = 0.0;
  for (int k = 0; k < a.num_frequencies(); ++k)
    worst = std::max(worst, testing::RelativeToLargest(a.Matrix(k), CubeEntry(cube, k)));
  return worst;
}

TEST(ReferenceTest, PlantFrequencyResponseMatchesNumpy) {
  const Json j = Load("closed_loop.json");
  const ReferencePlant p = LoadPlant(j);
  const lti::FrequencyGrid grid(Vector(j["omega_rad_s"]));
  for (lti::EvaluationMethod method :
       {lti::EvaluationMethod::kHessenberg, lti::EvaluationMethod::kEigen,
        lti::EvaluationMethod::kDirect}) {
    const double worst = WorstOverGrid(lti::EvaluateFrequencyResponse(p.ss, grid, method), j["G"]);
    Report(std::string("G(jω), state space, ") + lti::ToString(method), worst);
    EXPECT_LT(worst, kPlantResponseTol) << lti::ToString(method);
  }
  const double modal = WorstOverGrid(lti::EvaluateFrequencyResponse(p.modal, grid), j["G"]);
  Report("G(jω), modal sum", modal);
  EXPECT_LT(modal, kPlantResponseTol);
  const lti::Plant plant(p.modal, testing::SquareRoles(3));
  EXPECT_LT(WorstOverGrid(plant.LoopResponse(grid), j["G"]), kPlantResponseTol);
}

TEST(ReferenceTest, ClosedLoopTransmissibilityMatchesNumpyFullAndBlock) {
  const Json j = Load("closed_loop.json");
  const ReferencePlant p = LoadPlant(j);
  const lti::FrequencyGrid grid(Vector(j["omega_rad_s"]));
  const lti::FrequencyResponse G = lti::EvaluateFrequencyResponse(p.modal, grid);
  for (const char* name : {"per_cell", "identical"}) {
    const Json& ref = j["closed_loop"][name];
    const control::ControllerBank bank = LoadBank(j, ref["gain"], ref["zeta"]);
    for (analysis::ClosedLoopMethod method :
         {analysis::ClosedLoopMethod::kFullSolve, analysis::ClosedLoopMethod::kBlockElimination}) {
      double worst_response = 0.0, worst_ratio = 0.0;
      // Excitation at every cell: column e of Y is the response to d_e.
      for (int e = 0; e < 3; ++e) {
        const analysis::Transmissibility t =
            analysis::ClosedLoopTransmissibility(G, bank, e, method);
        for (int k = 0; k < grid.size(); ++k) {
          const Eigen::VectorXcd expected = CubeEntry(ref["Y"], k).col(e);
          worst_response = std::max(
              worst_response, testing::RelativeToLargest(t.response.row(k).transpose(), expected));
        }
        if (e == 0) {
          const Eigen::MatrixXcd ratio = ComplexMatrix(ref["ratio"]);
          worst_ratio = testing::EntrywiseRelative(t.ratio, ratio);
        }
      }
      const std::string what = std::string(name) + ", " + analysis::ToString(method);
      Report("(I + G C)⁻¹ G, " + what, worst_response);
      Report("x_k/x_1, " + what, worst_ratio);
      EXPECT_LT(worst_response, kClosedLoopTol) << what;
      EXPECT_LT(worst_ratio, kRatioTol) << what;
    }
  }
}

TEST(ReferenceTest, ClosedLoopEngineMatchesNumpy) {
  const Json j = Load("closed_loop.json");
  const ReferencePlant p = LoadPlant(j);
  const lti::FrequencyGrid grid(Vector(j["omega_rad_s"]));
  const lti::FrequencyResponse G = lti::EvaluateFrequencyResponse(p.modal, grid);
  const analysis::ClosedLoopEngine engine(G, 0);
  // The reference plant is not reciprocal, so per-cell banks take the general elimination.
  EXPECT_FALSE(engine.symmetric());
  for (const char* name : {"per_cell", "identical"}) {
    const Json& ref = j["closed_loop"][name];
    const control::ControllerBank bank = LoadBank(j, ref["gain"], ref["zeta"]);
    EXPECT_EQ(bank.IsIdentical(), std::string(name) == "identical");
    analysis::Transmissibility t;
    engine.Evaluate(bank, &t);
    double worst = 0.0;
    for (int k = 0; k < grid.size(); ++k) {
      const Eigen::VectorXcd expected = CubeEntry(ref["Y"], k).col(0);
      worst = std::max(worst, testing::RelativeToLargest(t.response.row(k).transpose(), expected));
    }
    const double ratio = testing::EntrywiseRelative(t.ratio, ComplexMatrix(ref["ratio"]));
    Report(std::string("engine (I + G C)⁻¹ G e_1, ") + name, worst);
    Report(std::string("engine x_k/x_1, ") + name, ratio);
    EXPECT_LT(worst, kEngineTol) << name;
    EXPECT_LT(ratio, kRatioTol) << name;
  }
}

// ---------------------------------------------------------------------------------------------
// Gain limit

// The worst distance from a reference pole to its nearest metabeam pole, matched one to one,
// relative to the largest reference pole.
double PoleDistance(const Eigen::VectorXcd& poles, const Eigen::VectorXcd& reference) {
  std::vector<bool> used(poles.size(), false);
  double worst = 0.0;
  for (Eigen::Index r = 0; r < reference.size(); ++r) {
    Eigen::Index best = -1;
    for (Eigen::Index i = 0; i < poles.size(); ++i)
      if (!used[i] &&
          (best < 0 || std::abs(poles[i] - reference[r]) < std::abs(poles[best] - reference[r])))
        best = i;
    used[best] = true;
    worst = std::max(worst, std::abs(poles[best] - reference[r]));
  }
  return worst / reference.cwiseAbs().maxCoeff();
}

TEST(ReferenceTest, ClosedLoopPolesMatchNumpyAtEveryGainScale) {
  const Json j = Load("gain_limit.json");
  const lti::Plant plant(LoadPlant(j).modal, testing::SquareRoles(3));
  const control::ControllerBank bank = LoadBank(j, j["bank"]["gain"], j["bank"]["zeta"]);
  const double limit = j["scale_limit"].get<double>();
  double worst = 0.0;
  for (const Json& scale : j["scales"]) {
    const double kappa = scale.get<double>();
    const Eigen::VectorXcd reference = ComplexVector(j["poles"][scale.dump()]);
    const control::StabilityReport report =
        control::AnalyzeStability(plant, bank.WithGainScaled(kappa));
    ASSERT_EQ(report.poles.size(), reference.size()) << kappa;
    const double distance = PoleDistance(report.poles, reference);
    worst = std::max(worst, distance);
    EXPECT_LT(distance, kPoleTol) << "κ = " << kappa;
    EXPECT_EQ(report.stable, kappa < limit) << "κ = " << kappa;
  }
  Report("closed-loop poles", worst);
}

TEST(ReferenceTest, GainLimitMatchesNumpyBisection) {
  const Json j = Load("gain_limit.json");
  const lti::Plant plant(LoadPlant(j).modal, testing::SquareRoles(3));
  const control::ControllerBank bank = LoadBank(j, j["bank"]["gain"], j["bank"]["zeta"]);
  const double reference = j["scale_limit"].get<double>();
  const control::GainLimit limit = control::FindGainLimit(plant, bank);
  ASSERT_EQ(limit.status, control::GainLimitStatus::kFound) << limit.message;
  // metabeam calls a pole stable only when Re λ < −margin (StabilityReport::margin), numpy when
  // Re λ < 0; the critical pole crosses at `crossing_slope` 1/s per unit of κ, so the two limits
  // differ by margin/slope on top of the two bisection brackets.
  const double margin = control::AnalyzeStability(plant, bank.WithGainScaled(reference)).margin;
  const double shift = margin / j["crossing_slope"].get<double>();
  const double relative = std::abs(limit.scale_limit - reference) / reference;
  Report("gain limit κ*", relative);
  EXPECT_LT(relative, testing::kBisection + shift / reference)
      << "metabeam " << limit.scale_limit << ", numpy " << reference;
  EXPECT_FALSE(limit.identical_gains);
}

// ---------------------------------------------------------------------------------------------
// Biquads

TEST(ReferenceTest, PrewarpedTustinBiquadsMatchScipyBilinear) {
  const Json j = Load("biquads.json");
  const double fs = j["fs_hz"].get<double>();
  const Eigen::VectorXd f_eval = Vector(j["f_eval_hz"]);
  const Eigen::VectorXd x = Vector(j["input"]);
  double worst_coefficient = 0.0, worst_response = 0.0, worst_output = 0.0;
  for (const Json& c : j["cases"]) {
    const control::ResonantLowPass law{c["sign"].get<double>(), c["gain"].get<double>(),
                                       c["zeta"].get<double>(),
                                       lti::kTwoPi * c["fc_hz"].get<double>()};
    const digital::Biquad q = digital::Discretize(law, fs);
    const std::string what = "f_c = " + c["fc_hz"].dump() + " Hz";
    const double ours[5] = {q.b0, q.b1, q.b2, q.a1, q.a2};
    const double theirs[5] = {c["b"][0].get<double>(), c["b"][1].get<double>(),
                              c["b"][2].get<double>(), c["a"][0].get<double>(),
                              c["a"][1].get<double>()};
    for (int i = 0; i < 5; ++i) {
      const double err = std::abs(ours[i] - theirs[i]) / std::abs(theirs[i]);
      worst_coefficient = std::max(worst_coefficient, err);
      EXPECT_LT(err, kCoefficientTol) << what << ", coefficient " << i;
    }
    const Eigen::VectorXcd h = ComplexVector(c["response"]);
    for (Eigen::Index k = 0; k < f_eval.size(); ++k) {
      const double err = std::abs(q.Response(lti::kTwoPi * f_eval[k], fs) - h[k]) / std::abs(h[k]);
      worst_response = std::max(worst_response, err);
      EXPECT_LT(err, kFrequencyResponseTol) << what << ", " << f_eval[k] << " Hz";
    }
    const Eigen::VectorXd expected = Vector(c["output"]);
    digital::BiquadDouble filter(q);
    Eigen::VectorXd y(x.size());
    for (Eigen::Index n = 0; n < x.size(); ++n) y[n] = filter.Step(x[n]);
    const double err = testing::RelativeToLargest(y, expected);
    worst_output = std::max(worst_output, err);
    EXPECT_LT(err, kFilterOutputTol) << what;
  }
  Report("biquad coefficients", worst_coefficient);
  Report("biquad H(e^{jωT}) against freqz", worst_response);
  Report("TDF-II output against lfilter", worst_output);
}

// ---------------------------------------------------------------------------------------------
// Welch

std::vector<std::vector<double>> ReadColumns(const std::string& name, int columns) {
  std::ifstream in(ReferencePath(name));
  if (!in) throw std::runtime_error("cannot open " + ReferencePath(name));
  std::string line;
  std::getline(in, line);  // header
  std::vector<std::vector<double>> out(columns);
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string cell;
    for (int c = 0; c < columns && std::getline(row, cell, ','); ++c)
      out[c].push_back(std::stod(cell));
  }
  return out;
}

// The conventions agree one for one, so nothing is mapped: scipy.signal.csd(d, y) conjugates
// its first argument as metabeam conjugates the reference (H = S_dy/S_dd = Y/D); both scale the
// densities by 1/(f_s Σw²) and double every bin but DC and (even L) Nyquist; scipy's "hann"
// window is the periodic one (fftbins=True), as metabeam's; the scripts pass detrend=False
// since metabeam removes nothing; scipy's segments (no padding, no boundary extension) are
// metabeam's M = 1 + ⌊(N − L)/hop⌋.
TEST(ReferenceTest, WelchH1AndCoherenceMatchScipyCsd) {
  const Json j = Load("welch.json");
  const double fs = j["fs_hz"].get<double>();
  const auto columns = ReadColumns(j["signals"].get<std::string>(), 3);
  ASSERT_EQ(columns[0].size(), 3000u);
  double worst_psd = 0.0, worst_h = 0.0, worst_coherence = 0.0;
  for (const Json& c : j["cases"]) {
    sysid::WelchOptions options;
    options.segment_length = c["segment_length"].get<int>();
    options.overlap = c["overlap"].get<double>();
    options.window = sysid::WindowFromString(c["window"].get<std::string>());
    const std::string what = c["window"].get<std::string>() + ", L = " + c["segment_length"].dump();
    const sysid::FrfEstimate e =
        sysid::EstimateH1(columns[0], {&columns[1], &columns[2]}, fs, options);
    EXPECT_EQ(e.segments, c["segments"].get<int>()) << what;
    const Eigen::VectorXd f = Vector(c["f_hz"]);
    ASSERT_EQ(e.f_hz.size(), f.size()) << what;
    EXPECT_LT(testing::RelativeToLargest(e.f_hz, f), testing::kReordered) << what;
    const double psd = testing::EntrywiseRelative(e.reference_psd, Vector(c["S_dd"]));
    worst_psd = std::max(worst_psd, psd);
    EXPECT_LT(psd, kWelchTol) << what;
    for (int o = 0; o < 2; ++o) {
      const Json& ref = c["outputs"][o];
      const double s_yy = testing::EntrywiseRelative(e.output_psd.col(o), Vector(ref["S_yy"]));
      const double h = testing::EntrywiseRelative(e.H.col(o), ComplexVector(ref["H"]));
      const double coh = testing::EntrywiseRelative(e.coherence.col(o), Vector(ref["coherence"]));
      worst_psd = std::max(worst_psd, s_yy);
      worst_h = std::max(worst_h, h);
      worst_coherence = std::max(worst_coherence, coh);
      EXPECT_LT(s_yy, kWelchTol) << what << ", output " << o;
      EXPECT_LT(h, kWelchTol) << what << ", output " << o;
      EXPECT_LT(coh, kWelchTol) << what << ", output " << o;
    }
  }
  Report("Welch densities", worst_psd);
  Report("Welch H1", worst_h);
  Report("Welch coherence", worst_coherence);
}

// ---------------------------------------------------------------------------------------------
// ZOH

double WorstZoh(const digital::DiscreteStateSpace& d, const Json& ref, const std::string& what) {
  const double phi = testing::RelativeToLargest(d.Phi, Matrix(ref["Phi"]));
  const double gamma = testing::RelativeToLargest(d.Gamma, Matrix(ref["Gamma"]));
  EXPECT_LT(phi, kZohTol) << what << ", Φ";
  EXPECT_LT(gamma, kZohTol) << what << ", Γ";
  // The output equation is carried over unchanged.
  EXPECT_EQ(d.C, Matrix(ref["Cd"])) << what;
  EXPECT_EQ(d.D, Matrix(ref["Dd"])) << what;
  return std::max(phi, gamma);
}

TEST(ReferenceTest, ZeroOrderHoldMatchesScipyContToDiscrete) {
  const Json j = Load("zoh.json");
  const double fs = j["fs_hz"].get<double>();
  double worst = 0.0;
  for (const char* name : {"single_mode", "modal"}) {
    const Json& m = j[name];
    const lti::ModalStateSpace modal(Vector(m["omega_rad_s"]), Vector(m["zeta"]), Matrix(m["b"]),
                                     Matrix(m["c"]), Matrix(m["v"]), Matrix(m["D"]));
    // The realization the modal route discretizes is the one the script wrote.
    const lti::StateSpace ss = modal.ToStateSpace();
    ASSERT_EQ(ss.A(), Matrix(m["A"])) << name;
    ASSERT_EQ(ss.B(), Matrix(m["B"])) << name;
    worst = std::max(
        worst, WorstZoh(digital::DiscretizeZoh(modal, fs), m, std::string(name) + ", modal route"));
    worst = std::max(
        worst, WorstZoh(digital::DiscretizeZoh(ss, fs), m, std::string(name) + ", general route"));
  }
  const Json& g = j["general"];
  const lti::StateSpace general(Matrix(g["A"]), Matrix(g["B"]), Matrix(g["C"]), Matrix(g["D"]));
  worst = std::max(worst, WorstZoh(digital::DiscretizeZoh(general, fs), g, "general"));
  Report("ZOH Φ and Γ", worst);
}

}  // namespace
}  // namespace metabeam
