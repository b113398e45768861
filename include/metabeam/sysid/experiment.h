#pragma once
/// @file
/// The paper's experimental validation on the digital twin (paper §2.6, §3;
/// docs/theory.md §7–8): a signal injected at one actuator while every controller runs at the
/// sample rate, the transmissibility estimated from the recorded sensors, and compared with the
/// digital loop's prediction and with the ideal continuous one.

#include <Eigen/Dense>
#include <optional>
#include <string>

#include "metabeam/analysis/bandgap.h"
#include "metabeam/analysis/closed_loop.h"
#include "metabeam/beam/beam_spec.h"
#include "metabeam/control/controller_bank.h"
#include "metabeam/digital/excitation.h"
#include "metabeam/digital/sampled_loop.h"
#include "metabeam/lti/plant.h"
#include "metabeam/sysid/welch.h"

namespace metabeam::sysid {

/// Everything an experiment needs besides the plant and the bank.
///
// clang-format off
/// | field               | meaning                                                  | default              |
/// |---------------------|----------------------------------------------------------|----------------------|
/// | digital             | the implementation (rate, delay, converters, formats)    | DigitalSpec{}        |
/// | excitation          | the signal, at an actuator or at the base                | log chirp 20–2000 Hz |
/// | excitation_cell     | the actuator (0-based); the base: the reference sensor    | 0 (paper: actuator 1)|
/// | accelerometers      | the base's and the tip's (base excitation only)          | AccelerometerSpec{}  |
/// | welch               | the estimator's segment, overlap and window              | 8192, 50 %, Hann     |
/// | coherence_threshold | bins compared are those with γ² above this               | 0.98                 |
/// | fc_hz               | target of the bandgap metrics of both predictions        | 500                  |
// clang-format on
struct ExperimentSpec {
  digital::DigitalSpec digital;
  digital::ExcitationSpec excitation;
  int excitation_cell = 0;
  digital::AccelerometerSpec accelerometers;
  WelchOptions welch;
  double coherence_threshold = 0.98;
  double fc_hz = 500.0;
  /// Keep the actuator commands in the record (they are not needed for the estimate).
  bool record_commands = false;
  /// @throws std::invalid_argument naming the field.
  void Validate() const;

  /// Field-by-field equality.
  bool operator==(const ExperimentSpec&) const = default;
};

/// Estimated against predicted, over the coherent bins of the excitation band.
struct FrfComparison {
  double rms_db_error = 0.0;  ///< RMS of 20 log10|T_est/T_pred| over the coherent bins
  double max_db_error = 0.0;  ///< its largest magnitude
  int coherent_bins = 0;      ///< bins in the band with γ² > threshold
  int band_bins = 0;          ///< bins in the band
  double coherent_fraction() const {
    return band_bins > 0 ? static_cast<double>(coherent_bins) / band_bins : 0.0;
  }
};

/// What the 10 kHz implementation changes, from the predictions alone. Every figure is the
/// largest |20 log10| of a ratio of two x_n/x_e predictions over the excitation band; the
/// predictions are built on the sampled plant G_d(e^{jωT}) (hold and aliasing included) or on
/// G(jω), with the biquads C_d(e^{jωT}) or the continuous laws C(jω).
struct DigitalCost {
  /// The digital loop against the ideal continuous one: everything at once.
  double digital_vs_continuous_db = 0.0;
  /// The plant alone: open-loop x_n/x_e sampled against continuous (the hold and the aliasing
  /// of modes near and above f_s − f).
  double plant_sampling_db = 0.0;
  /// The computation delay alone: G_d with C(jω) e^{−jωT·delay} against G_d with C(jω).
  double delay_effect_db = 0.0;
  /// What the sampled plant and the delay leave: the digital loop against G_d with
  /// C(jω) e^{−jωT·delay} (the controllers' discretization and coefficient quantization).
  double digital_vs_delayed_db = 0.0;
  /// x_n/x_e attenuation metrics at fc_hz: the digital loop against its own sampled open loop,
  /// and the continuous loop against the continuous open loop.
  analysis::BandgapMetrics digital_bandgap;
  analysis::BandgapMetrics continuous_bandgap;
  double digital_gain_scale_limit = 0.0;     ///< from the discrete closed loop's eigenvalues
  double continuous_gain_scale_limit = 0.0;  ///< from the continuous closed loop
  /// How each limit came out (kUnbounded: the limit is a lower bound).
  control::GainLimitStatus digital_limit_status = control::GainLimitStatus::kFound;
  control::GainLimitStatus continuous_limit_status = control::GainLimitStatus::kFound;
};

/// The tip/base transmissibility of a base-excitation experiment, a_tip/a_base, on the bins
/// ExperimentResult::f_hz (docs/theory.md §8).
struct TipResult {
  digital::AccelerometerRecord readings;
  FrfEstimate estimate;         ///< H1 of the tip reading, the base reading as reference
  Eigen::VectorXcd estimated;   ///< a_tip/a_base estimated
  Eigen::VectorXd coherence;    ///< γ² of the estimate
  Eigen::VectorXcd digital;     ///< predicted for the digital loop as the accelerometers read it
  Eigen::VectorXcd continuous;  ///< of the ideal continuous loop
  Eigen::VectorXcd open_loop;   ///< without control (continuous)
  Eigen::VectorXcd open_loop_digital;     ///< without control, as the accelerometers read it
  FrfComparison end_to_end;               ///< estimated against the digital prediction
  FrfComparison against_continuous;       ///< estimated against the continuous one
  double digital_vs_continuous_db = 0.0;  ///< largest |dB| of digital over continuous
  /// Attenuation metrics of a_tip/a_base at fc_hz, each loop against its own open loop.
  analysis::BandgapMetrics digital_bandgap;
  analysis::BandgapMetrics continuous_bandgap;
};

/// The outcome of one experiment. Rows of the matrices are the estimate's bins inside the
/// excitation band (f_hz); columns are cells; x_k/x_e with e the excited cell, or with the base
/// excited the sensors' ratios to sensor e (ExperimentSpec::excitation_cell).
struct ExperimentResult {
  /// The digital loop's stability, with the coefficients it runs (quantized in fixed point).
  /// An unstable loop is reported with nothing else: no simulation, estimate or comparison.
  digital::DigitalStability stability;
  bool stable() const { return stability.stable; }
  digital::SimulationRecord record;
  FrfEstimate estimate;                ///< H_{k,d} on every bin, the injected signal as reference
  Eigen::VectorXd f_hz;                ///< the band's bins
  Eigen::MatrixXcd estimated;          ///< x_k/x_e estimated
  Eigen::MatrixXd coherence;           ///< min(γ²_k, γ²_e) per bin
  Eigen::MatrixXcd digital;            ///< x_k/x_e predicted for the digital loop
  Eigen::MatrixXcd continuous;         ///< x_k/x_e of the ideal continuous loop
  Eigen::MatrixXcd open_loop;          ///< x_k/x_e without control (continuous)
  Eigen::MatrixXcd open_loop_digital;  ///< x_k/x_e without control, sampled plant
  FrfComparison end_to_end;            ///< x_n/x_e estimated against the digital prediction
  FrfComparison against_continuous;    ///< x_n/x_e estimated against the continuous one
  DigitalCost cost;
  std::vector<digital::QuantizationReport> quantization;
  /// With the base excited: the tip/base transmissibility.
  std::optional<TipResult> tip;
  bool base_excited() const { return tip.has_value(); }
};

/// The beam model as the sampled-data experiment needs it. Under the zero-order hold the
/// images of the commands at k f_s ± f excite modes near and above the sample rate, whose
/// responses alias back into the band; a model truncated for the continuous analysis (modes to
/// 5 × 2 kHz for the seed) misses them. Unless `modes.count` fixes the modes, they are kept up
/// to modes.cutoff_factor × max(frequency of interest, f_s). For the seed: 42 modes to 49 kHz,
/// where the digital x_n/x_1 has converged to a few tenths of a dB (experiment_test).
beam::BeamSpec ExperimentBeamSpec(beam::BeamSpec spec, double fs_hz);

/// Runs the experiment: checks the digital loop's stability, generates the excitation,
/// simulates the sampled-data loop, estimates H1 with the injected signal as reference, forms
/// x_k/x_e, and compares. With the base excited (excitation.input kBase) the shaker's
/// acceleration is generated at the accelerometers' rate, the sensors' ratios take the base
/// reading as reference, and the tip/base transmissibility is estimated from the two
/// accelerometers with Welch segments of rate_multiple × segment_length samples (the same bins)
/// and compared with PredictDigitalBaseResponse. An unstable digital loop is a result (stable()
/// false), not an error.
/// @throws std::invalid_argument if the spec is invalid or does not fit the plant (base
///         excitation needs the plant's a_base input and a_tip output).
ExperimentResult RunExperiment(const lti::Plant& plant, const control::ControllerBank& bank,
                               const ExperimentSpec& spec);

/// The comparison of two transmissibilities (columns `column`) over the bins whose coherence
/// exceeds `threshold`; `band_bins` counts every row.
FrfComparison CompareFrf(const Eigen::MatrixXcd& estimated, const Eigen::MatrixXcd& predicted,
                         const Eigen::MatrixXd& coherence, int column, double threshold);

}  // namespace metabeam::sysid
