#pragma once
/// @file
/// The controller bank as the FPGA runs it around the plant (docs/theory.md §7): converters,
/// biquads in double or fixed point, a computation delay, the actuator amplifier's limits, and
/// the plant under a zero-order hold, simulated sample by sample.

#include <Eigen/Dense>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/control/controller_bank.h"
#include "metabeam/control/stability.h"
#include "metabeam/digital/biquad.h"
#include "metabeam/digital/loop_kernel.h"
#include "metabeam/lti/frequency_grid.h"
#include "metabeam/lti/plant.h"

namespace metabeam::digital {

/// An ADC or DAC: `bits` over [min_v, max_v]. A value is saturated to the range and rounded to
/// the nearest of the 2^bits codes min_v + k·lsb, lsb = (max_v − min_v)/2^bits (so 0 V is a
/// code of a symmetric range). Seed: NI 9215 / NI 9264, ±10 V, 16 bit (docs/theory.md §10).
struct ConverterSpec {
  double min_v = -10.0;
  double max_v = 10.0;
  int bits = 16;
  double lsb() const;
  /// @throws std::invalid_argument naming `what` and the field: min_v < max_v, 1 <= bits <= 32.
  void Validate(const std::string& what) const;

  /// Field-by-field equality.
  bool operator==(const ConverterSpec&) const = default;
};

/// The actuator amplifier's output limits, seen through its gain (docs/theory.md §3). The amplifier
/// drives the patch with v = gain·u + bias_v, clipped to [min_v, max_v]; the linear plant sees
/// the deviation (v − bias_v)/gain in command volts. Seed: BD300 (101 V/V, 0…300 V) with a
/// 150 V bias, the middle of its range (A), and the P-876.SP1 patch limits −100…400 V.
struct AmplifierLimits {
  double gain = 101.0;
  double bias_v = 150.0;
  double min_v = 0.0;
  double max_v = 300.0;
  /// @throws std::invalid_argument naming the field: gain > 0, min_v < bias_v < max_v.
  void Validate() const;

  /// Field-by-field equality.
  bool operator==(const AmplifierLimits&) const = default;
};

/// Everything about the digital implementation (project section `[digital]`).
///
// clang-format off
/// | field           | meaning                                              | default (source)        |
/// |-----------------|------------------------------------------------------|-------------------------|
/// | fs_hz           | sample rate                                          | 10 000 (paper §2.1)     |
/// | delay_samples   | computation delay k: u[n] = c[n − k], 0…20           | 1 (docs/theory.md §10, A)    |
/// | method          | controller discretization                            | Tustin, prewarp (§7)    |
/// | fixed_point     | run the biquads in fixed point (else double)         | true                    |
/// | fixed           | fixed-point formats and rounding                     | Q3.29 / Q5.27, nearest  |
/// | adc, dac        | converters                                           | ±10 V, 16 bit (§10)     |
/// | quantize        | model the converters' quantization and saturation    | true                    |
/// | amplifier       | actuator amplifier limits (unset: unlimited)         | unset                   |
// clang-format on
struct DigitalSpec {
  /// The longest computation delay: 2 ms at 10 kHz. The stability analysis takes the
  /// eigenvalues of a matrix that grows by one state per cell and sample of delay.
  static constexpr int kMaxDelaySamples = 20;
  /// The widest signal word the loop simulates: signals pass through doubles, exact to 2^52.
  static constexpr int kMaxSignalWord = 52;
  double fs_hz = 10000.0;
  int delay_samples = 1;
  Discretization method = Discretization::kTustinPrewarp;
  bool fixed_point = true;
  FixedPointSpec fixed;
  ConverterSpec adc;
  ConverterSpec dac;
  bool quantize = true;
  std::optional<AmplifierLimits> amplifier;
  /// @throws std::invalid_argument naming the field: fs_hz > 0, 0 <= delay_samples <=
  ///         kMaxDelaySamples, signal word <= kMaxSignalWord, and the converters, formats and
  ///         amplifier as above.
  void Validate() const;

  /// Field-by-field equality.
  bool operator==(const DigitalSpec&) const = default;
};

/// How often each stage clipped, summed over cells and samples.
struct SaturationCounts {
  int64_t adc = 0;            ///< sensor voltage outside the ADC range
  int64_t controller = 0;     ///< a fixed-point input, state or output clipped
  int64_t dac = 0;            ///< command outside the DAC range
  int64_t amplifier = 0;      ///< amplifier output clipped
  int64_t accelerometer = 0;  ///< an accelerometer's voltage outside its input's range
  int64_t total() const { return adc + controller + dac + amplifier + accelerometer; }
};

/// Per-run options.
struct SimulationOptions {
  int excitation_cell = 0;          ///< where the injected signal enters (0-based)
  double sensor_noise_rms_v = 0.0;  ///< white noise added to each sensor before the ADC
  uint64_t noise_seed = 1;
  bool record_commands = true;
};

/// The time series of one run (all at fs_hz; sample k is t = k/fs_hz).
struct SimulationRecord {
  double fs_hz = 0.0;
  int excitation_cell = 0;
  std::vector<double> injected;  ///< d[k], V; with the base excited, a_b at the samples, m/s²
  std::vector<std::vector<double>> sensors;   ///< per cell, the ADC readings y_i[k], V
  std::vector<std::vector<double>> commands;  ///< per cell, the DAC commands u_i[k], V
  SaturationCounts saturation;
  double wall_seconds = 0.0;
  /// Simulated time over wall time (how much faster than real time the loop ran).
  double real_time_factor = 0.0;
};

/// The accelerometers of a base-excitation run (project section `[accelerometers]`,
/// docs/theory.md §8): one on the clamp (the base) and one at the tip, read by their own input
/// module at their own rate f_a = rate_multiple × f_s, synchronous with the loop's clock.
///
// clang-format off
/// | field                 | meaning                                         | default (source)              |
/// |-----------------------|-------------------------------------------------|-------------------------------|
/// | rate_multiple         | f_a / f_s, an integer                           | 5: 50 kS/s (NI 9234: ≤ 51.2 kS/s; A) |
/// | oversample            | simulation steps per module sample (1: no filter) | 2                           |
/// | sensitivity_v_per_ms2 | accelerometer sensitivity                       | 0.0102 V/(m/s²), 100 mV/g (A) |
/// | adc                   | the input module's converter                    | ±5 V, 24 bit (NI 9234)        |
/// | noise_rms_v           | white noise at each input, before the converter | 0 V                           |
// clang-format on
///
/// The plant is stepped at oversample × f_a. With oversample > 1 the module's anti-aliasing
/// filter is simulated (linear phase, flat to 0.45 f_a, stopped by about 100 dB from 0.55 f_a,
/// the NI 9234's specification) before it keeps every oversample-th value; it is the same on both
/// channels and cancels from the tip/base ratio, but removes what lies above f_a/2 (the beam's
/// modes up to 49 kHz, which sampling at 50 kS/s would fold onto the band). The converters
/// quantize and saturate when DigitalSpec::quantize is set.
struct AccelerometerSpec {
  static constexpr int kMaxRateMultiple = 64;
  static constexpr int kMaxOversample = 8;
  int rate_multiple = 5;
  int oversample = 2;
  double sensitivity_v_per_ms2 = 0.0102;
  ConverterSpec adc{-5.0, 5.0, 24};
  double noise_rms_v = 0.0;
  /// The accelerometers' sample rate for a loop at loop_fs_hz.
  double fs_hz(double loop_fs_hz) const { return rate_multiple * loop_fs_hz; }
  /// The plant's steps per loop sample: rate_multiple × oversample.
  int steps_per_loop_sample() const { return rate_multiple * oversample; }
  /// @throws std::invalid_argument naming the field: 1 <= rate_multiple <= kMaxRateMultiple,
  ///         1 <= oversample <= kMaxOversample, sensitivity > 0, noise >= 0, the converter as
  ///         ConverterSpec::Validate.
  void Validate() const;

  /// Field-by-field equality.
  bool operator==(const AccelerometerSpec&) const = default;
};

/// The input module's anti-aliasing filter at the simulation's rate, `oversample` × the
/// module's (docs/theory.md §8.6): a linear-phase FIR low-pass, sinc windowed by Kaiser
/// (β = 10, about 100 dB), flat to 0.45 and stopped from 0.55 of the module's rate (the NI 9234's
/// specification), of odd length 2⌈92 q / (2.285 · 2π · 0.1) / 2⌉ + 1 (Kaiser's estimate for that
/// attenuation and transition; 131 taps for q = 2). Its taps sum to 1. Oversample 1: {1}.
/// @throws std::invalid_argument if oversample is outside 1…AccelerometerSpec::kMaxOversample.
std::vector<double> AntiAliasingTaps(int oversample);

/// The accelerometers' readings of one base-excitation run, at fs_hz = rate_multiple × f_s.
/// Without the filter (oversample 1) sample j is the acceleration at t_j = j / fs_hz, just
/// before the inputs of step j are applied (as the loop's sensors read); with it, the filter's
/// output there (delayed by its half length, the same on both channels).
struct AccelerometerRecord {
  double fs_hz = 0.0;
  std::vector<double> base;  ///< the clamp's acceleration, m/s², as read
  std::vector<double> tip;   ///< the tip's absolute acceleration, m/s², as read
};

/// The base-acceleration input and the tip-acceleration output of a plant: its first
/// disturbance input and its performance output named `a_tip` (the twin's, docs/theory.md §1).
struct BaseChannels {
  int base_input = -1;
  int tip_output = -1;
};
/// @throws std::invalid_argument if the plant has no disturbance input or no performance output
///         named a_tip (a plant measured or read from a file without them cannot be base-excited).
BaseChannels FindBaseChannels(const lti::Plant& plant);
/// Whether FindBaseChannels finds them.
bool HasBaseChannels(const lti::Plant& plant);
/// The plant with its loop widened by the base and the tip: actuators then a_base, sensors then
/// a_tip (the layout of analysis::ClosedLoopBaseResponse). @throws as FindBaseChannels.
lti::Plant WidenedBasePlant(const lti::Plant& plant);

/// The sampled-data loop. At each sample k:
///
/// 1. the ADC reads y[k] = C x[k] + D u[k−1] (+ sensor noise), before the DAC updates;
/// 2. each cell's biquad computes v_i = C_d,i(y_i) and the command c_i = d_i − v_i
///    (u = d − C y, docs/theory.md §4; d is nonzero at the excitation cell only);
/// 3. after the delay, the DAC writes u[k] = c[k − delay]; the amplifier clips it;
/// 4. the plant advances over the hold interval: x[k+1] = Φ x[k] + Γ u[k].
///
/// The inner loop allocates nothing; buffers are sized before it starts.
class SampledLoop {
 public:
  /// @throws std::invalid_argument if the spec is invalid, the bank does not have one law per
  ///         cell, a law cannot be discretized at fs_hz, or a coefficient does not fit the
  ///         fixed-point format.
  SampledLoop(const lti::Plant& plant, const control::ControllerBank& bank, DigitalSpec spec);
  /// The loop able to run base excitation too: besides the loop block it steps the widened
  /// plant (WidenedBasePlant) at base_rate_multiple × f_s (AccelerometerSpec::
  /// steps_per_loop_sample()).
  /// @throws std::invalid_argument as above, as FindBaseChannels, or if the multiple is out of
  ///         1…kMaxRateMultiple × kMaxOversample.
  SampledLoop(const lti::Plant& plant, const control::ControllerBank& bank, DigitalSpec spec,
              int base_rate_multiple);

  /// Runs the loop from rest on the injected signal `d`.
  /// @throws std::invalid_argument if the excitation cell is out of range or the noise < 0.
  SimulationRecord Run(const std::vector<double>& d, const SimulationOptions& options = {}) const;
  /// The same into `record`, reusing its buffers (no allocation when it already holds a run of
  /// the same length and cell count).
  void Run(const std::vector<double>& d, const SimulationOptions& options,
           SimulationRecord* record) const;

  /// Runs the loop from rest with the base driven by the acceleration `a` (m/s²), given at
  /// M f_s: a.size() = M K for K loop samples, M = base_rate_multiple(). Within each loop
  /// interval the plant advances in M steps with the commands held and a[j] held over step j
  /// (docs/theory.md §8); the accelerometers read as AccelerometerSpec says. The record's
  /// `injected` holds the base acceleration at the loop's samples (the value held over the
  /// step before); no signal is injected at the actuators.
  /// @throws std::invalid_argument if the loop was built without base excitation, the
  ///         accelerometer spec differs in rate_multiple or is invalid, a.size() is not a
  ///         multiple of M, or the options are invalid (as Run).
  void RunBase(const std::vector<double>& a, const AccelerometerSpec& accelerometers,
               const SimulationOptions& options, SimulationRecord* record,
               AccelerometerRecord* readings) const;

  const DigitalSpec& spec() const { return spec_; }
  const LoopKernel& kernel() const { return kernel_; }
  /// Whether the loop can run base excitation, and at which multiple of f_s.
  bool has_base() const { return base_multiple_ > 0; }
  int base_rate_multiple() const { return base_multiple_; }
  /// The widened plant stepped at the accelerometers' rate (inputs: actuators then a_base;
  /// outputs: sensors then a_tip). @throws std::logic_error without base excitation.
  const LoopKernel& base_kernel() const;
  int num_cells() const { return kernel_.num_cells(); }
  /// The double-precision biquads, one per cell.
  const std::vector<Biquad>& biquads() const { return biquads_; }
  /// The coefficients the loop runs: quantized in fixed point, else the double ones.
  std::vector<Biquad> implemented_biquads() const;
  /// One report per cell (fixed point only; empty otherwise).
  const std::vector<QuantizationReport>& quantization() const { return quantization_; }

 private:
  // Run and RunBase: `signal` is d at f_s, or with `base` the base acceleration at M f_s.
  void Simulate(const std::vector<double>& signal, const AccelerometerSpec* base,
                const SimulationOptions& options, SimulationRecord* record,
                AccelerometerRecord* readings) const;
  DigitalSpec spec_;
  LoopKernel kernel_;
  LoopKernel base_kernel_;
  int base_multiple_ = 0;
  std::vector<Biquad> biquads_;
  std::vector<QuantizationReport> quantization_;
};

/// The digital loop's prediction in the frequency domain (docs/theory.md §7): the closed loop of
/// G_d(e^{jωT}) (LoopKernel::Response, with the hold) and the controllers
/// C_d,i(e^{jωT}) e^{−jωT·delay}, x_k/x_1 with the excitation at `excitation`.
/// @throws std::invalid_argument if a grid frequency is at or above the Nyquist frequency or
///         the biquad count differs from the cells.
analysis::Transmissibility PredictDigitalTransmissibility(const LoopKernel& kernel,
                                                          const std::vector<Biquad>& biquads,
                                                          int delay_samples,
                                                          const lti::FrequencyGrid& grid,
                                                          int excitation = 0);

/// The loop gains the digital loop applies, per bin and cell: C_d,i(e^{jωT}) e^{−jωT·delay}
/// (F×n), with u = −(gains) y at the loop's samples.
Eigen::MatrixXcd DigitalLoopGains(const std::vector<Biquad>& biquads, double fs_hz,
                                  int delay_samples, const lti::FrequencyGrid& grid);

/// The digital loop's response to base excitation (docs/theory.md §8), per unit base
/// acceleration as the base accelerometer reads it: the sensors at the loop's samples and the
/// tip as its accelerometer reads it, for the loop gains `gains` (F×n; DigitalLoopGains for the
/// loop as built, zeros for the open loop, C(jω) for the continuous laws on the sampled plant).
/// Exact for a base signal without content above f_s/2: with h = T/M,
///
///     W_d = [ G_d(e^{jωT})              F_yb(e^{jωh}) ]     F = the widened plant at rate M f_s,
///           [ F_zu(e^{jωh}) H_M(ω)      F_zb(e^{jωh}) ]     H_M = (1/M) Σ_{s<M} e^{−jωhs},
///
/// closed as analysis::ClosedLoopBaseResponse, then multiplied by e^{jωh} (the base reading lags
/// the applied acceleration by one step). @throws std::invalid_argument if the loop has no base
/// excitation, gains is not F×n, or a frequency is at or above the loop's Nyquist frequency.
analysis::BaseResponse PredictDigitalBaseResponse(const SampledLoop& loop,
                                                  const lti::FrequencyGrid& grid,
                                                  const Eigen::MatrixXcd& gains);
/// The same for several sets of loop gains at once (the widened loop W_d is built once).
std::vector<analysis::BaseResponse> PredictDigitalBaseResponses(
    const SampledLoop& loop, const lti::FrequencyGrid& grid,
    const std::vector<Eigen::MatrixXcd>& gains);

/// The linear discrete closed loop of a sampled-data loop (converters and saturation left
/// out), w[k+1] = A w[k] + B d[k], y[k] = C w[k]; states: plant (kernel order), two per
/// biquad, `delay` per cell for the delay line, and the held commands u[k−1].
struct DiscreteClosedLoop {
  Eigen::MatrixXd A, B, C;
};
DiscreteClosedLoop CloseDigitalLoop(const LoopKernel& kernel, const std::vector<Biquad>& biquads,
                                    int delay_samples, int excitation = 0);

/// Stability of the digital loop: every eigenvalue of the closed-loop A inside the unit circle.
struct DigitalStability {
  bool stable = false;
  double spectral_radius = 0.0;
  /// How the gain limit came out, as for the continuous loop (control::GainLimit):
  /// kFound, kUnstableAtZero (the loop without controllers is unstable; the limit is 0) or
  /// kUnbounded (stable up to `max_scale`; the limit is the largest scale found stable, a lower
  /// bound).
  control::GainLimitStatus limit_status = control::GainLimitStatus::kFound;
  /// Largest multiplier κ of every controller gain that keeps the loop stable (bisection on the
  /// spectral radius, to 1e-6 relative); see `limit_status`.
  double gain_scale_limit = 0.0;
};
/// @param max_scale the largest κ tried.
DigitalStability AnalyzeDigitalStability(const LoopKernel& kernel,
                                         const std::vector<Biquad>& biquads, int delay_samples,
                                         double max_scale = 1e3);

}  // namespace metabeam::digital
