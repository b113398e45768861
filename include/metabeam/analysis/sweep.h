#pragma once
/// @file
/// Design evaluation at many controller settings: metrics per point, in parallel, reusing the
/// plant's frequency response (docs/theory.md §6; seed paper §3: the effect of gain and damping).

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "metabeam/analysis/bandgap.h"
#include "metabeam/analysis/closed_loop_engine.h"
#include "metabeam/control/controller_bank.h"
#include "metabeam/control/loop_plant.h"
#include "metabeam/lti/plant.h"

namespace metabeam::analysis {

/// The quantity whose attenuation A(ω) = 20 log10 |closed/open| a design is judged by
/// (docs/theory.md §6.4). Only the ratio is blind to the excited cell's own controller, which
/// cancels from x_n/x_e.
enum class Metric {
  kRatio,     ///< the end-to-end sensor ratio x_n/x_e (the paper's transmissibility)
  kResponse,  ///< the end sensor's response x_n per disturbance d_e at the excited actuator
  kTip,       ///< the tip displacement per base acceleration, w_tip/a_base (a beam model)
  kRms,       ///< the RMS over all sensors of the response per d_e
};
inline constexpr int kMetricCount = 4;
/// "ratio", "response", "tip", "rms".
const char* ToString(Metric metric);
/// The metric named `name`. @throws std::invalid_argument naming the value and the choices.
Metric MetricFromString(const std::string& name);

/// The plant data every evaluation reuses: G(jω) of the loop block, the engine, the open-loop
/// end-to-end ratio, and, if the plant has a base input and a tip output, the tip channels.
class DesignEvaluator {
 public:
  /// @param excitation the excited cell (0-based, not the last one).
  /// @throws std::invalid_argument if the excitation is out of range or the last cell.
  DesignEvaluator(const control::LoopPlant& plant, lti::FrequencyGrid grid, int excitation = 0);

  /// The metrics of one design.
  struct Result {
    bool stable = false;
    Eigen::VectorXcd unstable_poles;
    /// Strain metric: A(ω) of the end-to-end sensor ratio x_n/x_j (only if stable).
    Eigen::VectorXd attenuation_db;
    BandgapMetrics strain;
    /// Tip metric: A(ω) of w_tip per a_base (only if stable and the plant has those channels).
    Eigen::VectorXd tip_attenuation_db;
    std::optional<BandgapMetrics> tip;
    /// RMS metric: A(ω) of the RMS over all sensors, sqrt(Σ_k |x_k|²/n), per excitation.
    Eigen::VectorXd rms_attenuation_db;
    BandgapMetrics rms;
    /// Response metric: A(ω) of x_n per d_e, the end sensor's response to the disturbance.
    Eigen::VectorXd response_attenuation_db;
    BandgapMetrics response;
    /// A(ω) of `metric` (empty for the tip metric of a plant without those channels, or an
    /// unstable design).
    const Eigen::VectorXd& AttenuationDb(Metric metric) const;
    /// The closed-loop end-to-end ratio and the attenuation of every x_k/x_j (F×n), kept if
    /// asked.
    Eigen::VectorXcd closed_loop_ratio;
    Eigen::MatrixXd ratio_attenuation_db;
  };

  /// Stability (the closed-loop eigenvalues, or the Nyquist criterion for a measured plant), then,
  /// if stable, both metrics around `options.fc_hz`. Thread-safe.
  Result Evaluate(const control::ControllerBank& bank, const BandgapOptions& options,
                  bool keep_curve = false) const;

  const lti::FrequencyGrid& grid() const { return grid_; }
  const Eigen::VectorXcd& open_loop_ratio() const { return open_loop_ratio_; }
  bool has_tip() const { return has_tip_; }
  /// The open-loop tip response w_tip/a_base on the grid (empty without those channels).
  const Eigen::VectorXcd& open_loop_tip() const { return P_zw_; }
  /// The closed-loop tip response w_tip/a_base of `bank` on the grid, without a stability
  /// check. @throws std::invalid_argument if the plant has no tip channels (has_tip()).
  Eigen::VectorXcd ClosedLoopTip(const control::ControllerBank& bank) const;
  int excitation() const { return excitation_; }
  const control::LoopPlant& plant() const { return plant_; }

 private:
  control::LoopPlant plant_;
  lti::FrequencyGrid grid_;
  int excitation_ = 0;
  lti::FrequencyResponse G_;
  ClosedLoopEngine engine_;
  Eigen::VectorXcd open_loop_ratio_;
  Eigen::MatrixXcd open_loop_ratios_;    // F×n: every x_k/x_j
  Eigen::VectorXd open_loop_rms_;        // F: RMS of the sensor responses
  Eigen::VectorXcd open_loop_response_;  // F: x_n per d_e
  bool has_tip_ = false;
  Eigen::VectorXcd P_zw_;  // w_tip / a_base (open loop)
  Eigen::MatrixXcd P_zu_;  // F×n: w_tip / Va_j
  Eigen::MatrixXcd P_yw_;  // F×n: Vs_i / a_base
  // For identical controllers C = c I the tip response is a sum over the eigenvalues λ_r of
  // G(jω): z/w = P_zw − c Σ_r w_r/(1 + c λ_r), w_r = (P_zu V)_r (V⁻¹ P_yw)_r. Frequencies where
  // V is ill-conditioned (tip_eigen_ok_ = 0) are solved by LU instead.
  Eigen::MatrixXcd tip_lambda_, tip_weight_;  // F×n
  std::vector<char> tip_eigen_ok_;
  // The closed-loop tip response of `bank` with controller response c (F×n).
  Eigen::VectorXcd TipClosedLoop(const control::ControllerBank& bank,
                                 const Eigen::MatrixXcd& c) const;
};

/// The settings of a sweep: every combination of gain × damping × target frequency, with one
/// sign per cell (identical controllers, as the seed paper's sweeps).
struct SweepSpec {
  std::vector<double> gains;   ///< g, V/V
  std::vector<double> zetas;   ///< ζ
  std::vector<double> fcs_hz;  ///< f_c, Hz
  Eigen::VectorXd signs;       ///< σ_i
  BandgapOptions bandgap;      ///< fc_hz is taken from each point
  bool keep_curves = false;    ///< keep each point's closed-loop x_n/x_j
  /// @throws std::invalid_argument naming the field.
  void Validate(int cells) const;
};

/// One sweep point.
struct SweepPoint {
  double gain = 0.0, zeta = 0.0, fc_hz = 0.0;
  /// The true gain limit at this (ζ, f_c): the largest stable g (0 if unstable at 0, +inf if
  /// unbounded), and gain/limit.
  double gain_limit = 0.0, margin = 0.0;
  DesignEvaluator::Result result;
};

/// Evaluates every point of `spec` (gain fastest, then ζ, then f_c), in parallel over points
/// with `threads` threads (0: the OpenMP default). `progress(done, total)` is called from one
/// thread at a time as points complete.
std::vector<SweepPoint> RunSweep(const DesignEvaluator& evaluator, const SweepSpec& spec,
                                 int threads = 0,
                                 const std::function<void(int, int)>& progress = {});

}  // namespace metabeam::analysis
