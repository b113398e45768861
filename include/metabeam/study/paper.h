#pragma once
/// @file
/// The analyses behind the seed paper's explanations, as a report shows them: the α/β/D
/// mechanism with the inter-cell coupling scaled (§4), the per-cell gain study (Fig. 8), the
/// high-pass dip of the collocated loop (§4) and the attenuation against the target frequency
/// (§3: "diminishes nonlinearly toward lower frequencies"). docs/theory.md §5.6.

#include <array>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "metabeam/analysis/design.h"
#include "metabeam/analysis/graded.h"
#include "metabeam/analysis/sweep.h"
#include "metabeam/beam/twin.h"
#include "metabeam/control/controller_bank.h"
#include "metabeam/control/loop_plant.h"
#include "metabeam/io/project.h"
#include "metabeam/lti/frequency_grid.h"

namespace metabeam::study {

/// D_n = α_n − (Cβ)_n of x_n/x_1 with the off-diagonal entries of G22 scaled by `factor`
/// (analysis::ScaleCellCoupling), on the analysis grid.
struct CouplingCase {
  double factor = 1.0;
  Eigen::VectorXcd alpha, c_beta, D;
};

/// The mechanism of the project's controller: α, Cβ and D of the end-to-end ratio, for the
/// coupling factors 0, 0.5, 1 and 2 (×1 is the plant itself, whose 1/D_n is x_n/x_1).
struct MechanismStudy {
  double fc_hz = 0.0;  ///< the project's (reference) f_c
  int sensor = 0;      ///< n, 1-based
  std::vector<CouplingCase> cases;
};

/// The coupling factors of MechanismStudy (assumption: none, half, the plant's, double).
inline constexpr std::array<double, 4> kCouplingFactors = {0.0, 0.5, 1.0, 2.0};

/// One configuration of the per-cell gain study: which controllers are on, at the study's
/// gains, and the attenuation each metric sees.
struct GainStudyCase {
  std::string label;       ///< e.g. "cell 1 only"
  std::vector<int> cells;  ///< the cells whose controllers are on, 1-based
  bool stable = false;
  /// A(ω) per analysis::Metric (index static_cast<int>(metric)); the tip is empty without a
  /// beam model.
  std::array<Eigen::VectorXd, analysis::kMetricCount> attenuation_db;
  /// The mean of each over the band, dB.
  std::array<double, analysis::kMetricCount> mean_db{};
};

/// The per-cell gain study at one target: the project's law shape and gain rule at f_c, scaled
/// to the design margin of the all-cells limit; then controllers on in (i) the excited cell
/// only, (ii) the other cells only, (iii) all cells.
struct GainStudyTarget {
  double fc_hz = 0.0;
  double band_lo_hz = 0.0, band_hi_hz = 0.0;
  bool found = false;  ///< a finite all-cells limit exists (else `message` says why)
  std::string message;
  double scale = 0.0;  ///< the margin × κ* applied to the gain rule's gains
  Eigen::VectorXd gains;
  std::vector<GainStudyCase> cases;
};

/// The collocated loop of the excited cell, L = G_ee C_e (C with its sign and gain), with the
/// sensor's high-pass and without it (study::WithoutSensorHighPass), at one f_c; the single
/// loop's collocated attenuation 1/(1 + L) is the dip.
struct HighPassDip {
  double fc_hz = 0.0;
  Eigen::VectorXcd loop, loop_ideal;  ///< L on the analysis grid, with and without the high-pass
  double high_pass_hz = 0.0;          ///< the sensor's corner
};

/// The designed band at one target of the trend: identical laws at the project's ζ along the
/// gain rule, at the design margin of the true limit.
struct TrendPoint {
  double fc_hz = 0.0;
  bool stable = false;
  double depth_db = 0.0, mean_db = 0.0;
  double width_hz = 0.0;  ///< the preferred band's width (0 if none was found)
};

/// Attenuation against the target frequency for one version of the beam.
struct TrendCurve {
  std::string label;  ///< e.g. "seed (high-pass at 0.398 Hz)"
  double high_pass_hz = 0.0;
  std::vector<TrendPoint> points;
};

/// One point of the design trade-off: identical laws at ζ with the gain rule's gains at
/// `fraction` of their true limit, and what they achieve.
struct TradeOffPoint {
  double zeta = 0.0, fraction = 0.0;
  bool stable = false;
  double mean_db = 0.0;       ///< mean A of the ratio over the design band
  double spillover_db = 0.0;  ///< over the design goal's spillover range (analysis::SpilloverDb)
};

/// The trade-off at the project's f_c: mean attenuation against spillover over ζ and gain.
struct TradeOff {
  double fc_hz = 0.0;
  double max_spillover_db = 0.0;  ///< the design goal's limit
  double spillover_lo_hz = 0.0, spillover_hi_hz = 0.0;
  std::vector<double> zetas, fractions;
  std::vector<TradeOffPoint> points;  ///< ζ-major: points[z · fractions.size() + g]
};

/// One configuration of the two-band study: cells 1 … split tuned to f_high, the tip side
/// split+1 … n to f_low, gains along the gain rule at each cell's own f_c scaled to the design
/// margin of their true limit together.
struct TwoBandCase {
  double f_low_hz = 0.0, f_high_hz = 0.0;
  bool stable = false;
  double scale = 0.0;              ///< the margin × κ* applied to the gain rule's gains
  Eigen::VectorXd attenuation_db;  ///< A(ω) of x_n/x_e
  /// The preferred threshold's band found in each target's depth window (BandgapOptions at
  /// f_low and at f_high).
  analysis::Band low, high;
};

/// Two bands at once (the paper's outlook: "damping overlap blurs distinct bandgaps"): cells
/// 1 … split at f_high (the project's f_c), split+1 … n at f_low, for f_low approaching f_high;
/// and, for the most separated pair, each group alone with the same gains (the others off).
/// (Assumption: the tip-side cells take the low target; on the seed the root-side cells 1–4
/// alone open no 6 dB band of x_7/x_1 at 125 Hz.)
struct TwoBandStudy {
  int split = 0;                   ///< the last cell of the high group, 1-based
  std::vector<TwoBandCase> cases;  ///< f_low ascending
  TwoBandCase low_alone, high_alone;
};

/// f_low / f_high of the two-band study (assumption: from two octaves apart to 0.85).
inline constexpr std::array<double, 5> kTwoBandRatios = {0.25, 0.4, 0.55, 0.7, 0.85};

/// Everything of this header a report shows; parts that cannot exist for the project (no beam
/// model, an unstable controller) are left empty and `notes` says why.
struct PaperStudy {
  std::optional<MechanismStudy> mechanism;
  std::vector<GainStudyTarget> gain_study;  ///< a low target and the project's
  std::vector<HighPassDip> dips;            ///< the same two targets (beam model only)
  std::vector<TrendCurve> trend;            ///< seed, high-pass raised, no high-pass
  std::optional<TradeOff> trade_off;
  std::optional<TwoBandStudy> two_bands;
  double threshold_db = 0.0;  ///< the band of the trend's widths
  std::vector<std::string> notes;
};

/// What PaperStudy needs from the run: the project, its plant and controller, the grid, the
/// design margin, and the twin for a beam model.
struct PaperStudyInputs {
  const io::Project* project = nullptr;
  const control::LoopPlant* plant = nullptr;
  const control::ControllerBank* bank = nullptr;
  bool bank_stable = false;
  const lti::FrequencyGrid* grid = nullptr;
  const std::optional<beam::Twin>* twin = nullptr;
  const analysis::DesignEvaluator* evaluator = nullptr;
  double margin = 0.5;
  /// The design goal (its spillover limit and range) the trade-off refers to.
  const analysis::DesignGoal* goal = nullptr;
  /// The trend's number of targets (log-spaced from 1.3 × the first mode to 1 kHz; assumption).
  int trend_points = 15;
};

/// The factor by which the trend raises the sensor's high-pass corner (R_f and R divided by
/// it; assumption: one decade, 0.4 Hz → 4 Hz on the seed).
inline constexpr double kRaisedHighPassFactor = 10.0;

/// Runs the analyses. @throws std::invalid_argument for inputs that cannot be analysed;
/// std::runtime_error for a failed computation.
PaperStudy RunPaperStudy(const PaperStudyInputs& in);

/// The attenuation of 1/D_n against the open loop's G_n1/G_11 (which coupling does not
/// change: g21 is kept), A(ω) in dB, for one case.
Eigen::VectorXd CouplingAttenuationDb(const CouplingCase& c, const Eigen::VectorXcd& open_ratio);

/// The study's numbers for summary.json: the mechanism's mean attenuation per coupling factor,
/// the gain study's means per configuration and metric, the trend's points. `open_ratio` is
/// x_n/x_1 of the open loop on `grid`.
nlohmann::json PaperStudyJson(const PaperStudy& paper, const io::Project& project,
                              const lti::FrequencyGrid& grid, const Eigen::VectorXcd& open_ratio);

/// The graded-against-uniform comparison for summary.json: the band, and per design its
/// spread, ζ, margin, mean, spillover and per-cell f_c.
nlohmann::json GradedJson(const analysis::GradedComparison& graded);

/// The low target of the gain study: the lowest of [analysis] targets_hz below the project's
/// f_c, else none (0).
double LowTarget(const io::Project& project);

}  // namespace metabeam::study
