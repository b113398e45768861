#pragma once
/// @file
/// What `metabeam serve` computes (docs/tuner.md): the project's plant loaded once, and for each
/// setting of the controllers the verdict, the gain limit, x_n/x_j open and closed, the tip
/// response, the collocated G_ii and the closed-loop poles, in the layout of its JSON API.
/// The HTTP front end only parses requests, calls this and writes the answers.

#include <Eigen/Dense>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "metabeam/analysis/sweep.h"
#include "metabeam/control/controller_bank.h"
#include "metabeam/control/stability.h"
#include "metabeam/io/project.h"
#include "metabeam/lti/frequency_grid.h"
#include "metabeam/study/design.h"

namespace metabeam::study {

/// A request that cannot be served now (another custom grid is being prepared); HTTP 503.
class TunerBusy : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One setting of the controllers, as POST /api/evaluate gives it.
struct TunerSetting {
  Eigen::VectorXd fc_hz;  ///< f_c,i, Hz, one per cell
  Eigen::VectorXd zeta;   ///< ζ_i, one per cell
  Eigen::VectorXd gains;  ///< g_i, V/V, one per cell
  Eigen::VectorXd signs;  ///< σ_i, one per cell
  std::vector<char> on;   ///< whether cell i's controller is on, one per cell
  /// A grid of its own (start Hz, stop Hz, count; log-spaced); unset: the project's.
  std::optional<lti::FrequencyGrid> grid;
  /// The f_c the band metrics are centred on: the geometric mean of the cells that are on (of
  /// every cell if none is), which is f_c itself when the cells share it.
  double ReferenceFcHz() const;
};

/// JSON as the tuner writes it: compact, invalid UTF-8 replaced.
std::string JsonText(const nlohmann::json& j);

/// The largest grid a request may ask for (a request of 10⁹ points is refused, not allocated):
/// 20000 points of a 7-cell plant keep about 140 MB and take about 1 s to prepare.
inline constexpr int kTunerMaxPoints = 20000;
/// The values a request may give (assumption: far beyond any physical controller or rig, and
/// inside what double arithmetic resolves, so that no setting is refused for being physical and
/// no answer is built from overflowed or underflowed numbers): f_c and a grid's ends, Hz; ζ;
/// a gain other than 0, V/V.
inline constexpr double kTunerFcRangeHz[2] = {1e-3, 1e7};
inline constexpr double kTunerZetaRange[2] = {1e-6, 1e3};
inline constexpr double kTunerGainRange[2] = {1e-12, 1e12};

/// The tuner's state: the project's plant and its cached evaluation on the project's grid.
/// Thread-safe: Evaluate may run on several threads at once.
class Tuner {
 public:
  /// Loads the project's plant and evaluates it on the [analysis] grid.
  /// @throws std::invalid_argument as DesignSetup does.
  explicit Tuner(io::Project project);

  /// GET /api/project: the plant (description, cells, states or measured points), the grid,
  /// the excitation, the project's controller (fc_hz, zeta, gains, signs), the gain limit of
  /// the project's controller direction, [analysis] targets_hz and the number of cells.
  const nlohmann::json& ProjectJson() const { return project_json_; }

  /// The setting of a JSON body: {"fc_hz": F or [f1..fn], "zeta": Z or [..], "gain": G or
  /// [g1..gn], "sign": S or [..] or "auto", "cells_on": [..] (optional), "f_hz": [start, stop,
  /// count] (optional)}.
  /// @throws std::invalid_argument naming the field and the value: a missing or wrong-typed
  ///         field, a value that is not finite or out of range, a list of the wrong length, an
  ///         unknown field, a grid of more than kTunerMaxPoints points.
  TunerSetting Parse(const nlohmann::json& body) const;

  /// POST /api/evaluate: {"stable", "gain_limit" (the scale of the given gains at the limit,
  /// null if none), "gain_limit_status", "f_hz", "open_db", "closed_db" (null if unstable),
  /// "tip_db" (null if unstable or the plant has no tip), "tip_open_db", "collocated_db"
  /// (n arrays, |G_ii| in dB), "metrics" (BandgapJson of x_n/x_j, null if unstable), "poles"
  /// ([re, im] pairs, all closed-loop poles), "unstable_poles", "message"}.
  nlohmann::json Evaluate(const TunerSetting& setting) const;
  /// The same answer as JSON text (JsonText), faster: what does not depend on the setting (f_hz,
  /// open_db, tip_open_db, collocated_db) is written once per grid. Equal to Evaluate's once
  /// parsed (the keys may come in another order); tested.
  std::string EvaluateText(const TunerSetting& setting) const;

  /// POST /api/export: the bank of `setting` as the controller export of [digital] ("json" or
  /// "c-header"), what `metabeam export` writes for the same controllers.
  /// @throws std::invalid_argument for another format or a law that cannot be exported.
  std::string Export(const TunerSetting& setting, const std::string& format) const;

  /// The bank of a setting (cells off have gain 0).
  control::ControllerBank Bank(const TunerSetting& setting) const;

  int num_cells() const { return n_; }
  const DesignSetup& setup() const { return setup_; }

 private:
  // A grid with what every request on it reuses: the plant's response G, the open-loop
  // x_n/x_j, |G_ii| in dB, and the evaluator of the tip response.
  struct GridData {
    std::shared_ptr<const analysis::DesignEvaluator> evaluator;
    lti::FrequencyResponse G;
    Eigen::VectorXcd open;          // x_n/x_j without control
    Eigen::MatrixXd collocated_db;  // F×n
    nlohmann::json constant;        // the answers' fields that do not depend on the setting
    std::string constant_text;      // their text, without the braces
  };
  // The answer's fields that depend on the setting.
  nlohmann::json VariablePart(const TunerSetting& s, const GridData& data) const;
  GridData MakeGridData(std::shared_ptr<const analysis::DesignEvaluator> evaluator) const;
  std::shared_ptr<const GridData> DataFor(const std::optional<lti::FrequencyGrid>& grid) const;

  // The gain limit of `bank`. The limit scale of κ·g is that of g over κ, so a limit found by
  // the search is reused for later banks along the same gain direction with the same laws (a
  // drag of the gain slider): scale = L / ‖d‖∞, L the found scale times the gains' ‖d‖∞ then.
  // Found limits only (status kFound); the most recent few are kept.
  control::GainLimit LimitOf(const control::ControllerBank& bank) const;
  struct KnownLimit {
    std::vector<double> direction;  // ControllerBank::GainDirection
    Eigen::VectorXd zeta, omega_c;  // the laws
    double largest = 0.0;           // ‖d‖∞ of the bank searched
    control::GainLimit limit;
  };

  DesignSetup setup_;
  int n_ = 0;
  nlohmann::json project_json_;
  std::shared_ptr<const GridData> project_grid_;
  // The last request's own grid (a slider drag repeats the same grid).
  mutable std::mutex custom_mutex_, build_mutex_;
  mutable std::shared_ptr<const GridData> custom_;
  mutable std::mutex limits_mutex_;
  mutable std::vector<KnownLimit> limits_;  // the most recently used first
};

}  // namespace metabeam::study
