#include "metabeam/digital/sampled_loop.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "digital/internal/check_biquads.h"
#include "internal/crossing.h"
#include "metabeam/digital/excitation.h"

namespace metabeam::digital {

using internal::CheckBiquads;

namespace {

// Round to nearest (ties to even) by the 1.5·2^52 trick: exact for |x| < 2^51, and a plain
// add and subtract where the baseline x86-64 target has no rounding instruction.
inline double RoundNearest(double x) {
  constexpr double kMagic = 6755399441055744.0;
  return (x + kMagic) - kMagic;
}

// A converter reduced to what the inner loop needs.
struct ConverterLanes {
  double min_v = 0.0, inv_lsb = 0.0, lsb = 0.0, top = 0.0;
};

ConverterLanes Lanes(const ConverterSpec& s) {
  return {s.min_v, 1.0 / s.lsb(), s.lsb(), std::ldexp(1.0, s.bits) - 1.0};
}

// Quantizes lanes [0, P) in place: saturated to the range, rounded to the nearest code. Written
// without branches so that it vectorizes; a NaN becomes the lowest code. Returns the number of
// lanes that were outside the codes.
inline int64_t Convert(const ConverterLanes& c, double* v, int P) {
  int64_t saturated = 0;
  for (int i = 0; i < P; ++i) {
    const double raw = RoundNearest((v[i] - c.min_v) * c.inv_lsb);
    double code = raw >= 0.0 ? raw : 0.0;
    code = code <= c.top ? code : c.top;
    saturated += code != raw;
    v[i] = c.min_v + code * c.lsb;
  }
  return saturated;
}

// Everything the sample loop reads, gathered before it starts.
struct LoopContext {
  const LoopKernel* kernel = nullptr;
  int n = 0, P = 0, e = 0, delay = 0;
  size_t K = 0;
  const double* d = nullptr;
  ConverterLanes adc, dac;
  double amp_lo = 0.0, amp_hi = 0.0;
  double to_fixed = 1.0, from_fixed = 1.0, fixed_hi = 0.0, fixed_lo = 0.0;
  double noise = 0.0;
  GaussianNoise* gauss = nullptr;
  std::vector<BiquadFixed> fix;
  std::vector<BiquadDouble> dbl;
  std::vector<double*> sensors, commands;
  // Base excitation: the widened kernel steps M times per loop sample with a[j] held over step j;
  // lane `tip` of its output is the tip acceleration. The accelerations are stored as they are,
  // before the input module.
  int M = 1, tip = 0;
  const double* a = nullptr;
  double* base_raw = nullptr;
  double* tip_raw = nullptr;
  double* injected = nullptr;
};

// The sample loop, specialized on what the implementation models so that its body has no
// tests of the configuration. Lanes n…P−1 are padding that stays at zero volts; with base
// excitation (kBase) the kernel is the widened one and lane n carries the tip acceleration out
// and the base acceleration in.
template <bool kFixed, bool kQuantize, bool kAmp, bool kBase>
void RunLoop(LoopContext& ctx, SaturationCounts* sat) {
  const LoopKernel& kernel = *ctx.kernel;
  const int n = ctx.n, P = ctx.P, delay = ctx.delay;
  std::vector<double> x(kernel.state_size(), 0.0), work(kernel.scratch_size() + 1), held(P, 0.0),
      y(P, 0.0), u(P, 0.0), line(static_cast<size_t>(P) * std::max(delay, 1), 0.0);
  int head = 0;
  int64_t fixed_input = 0;
  double a_prev = 0.0, tip_now = 0.0;
  for (size_t k = 0; k < ctx.K; ++k) {
    kernel.Output(x.data(), held.data(), y.data());
    if constexpr (kBase) {
      // The tip lane stays out of the loop's converters.
      tip_now = y[ctx.tip];
      y[ctx.tip] = 0.0;
    }
    if (ctx.noise > 0.0) {
      for (int i = 0; i < n; ++i) y[i] += ctx.noise * ctx.gauss->Next();
    }
    if constexpr (kQuantize) sat->adc += Convert(ctx.adc, y.data(), P);
    for (int i = 0; i < n; ++i) {
      ctx.sensors[i][k] = y[i];
      double out;
      if constexpr (kFixed) {
        double q = RoundNearest(y[i] * ctx.to_fixed);
        if (q > ctx.fixed_hi) {
          q = ctx.fixed_hi;
          ++fixed_input;
        } else if (q < ctx.fixed_lo) {
          q = ctx.fixed_lo;
          ++fixed_input;
        }
        out = static_cast<double>(ctx.fix[i].StepInteger(static_cast<int64_t>(q))) * ctx.from_fixed;
      } else {
        out = ctx.dbl[i].Step(y[i]);
      }
      u[i] = -out;
    }
    if constexpr (!kBase) u[ctx.e] += ctx.d[k];
    if (delay > 0) {
      double* slot = &line[static_cast<size_t>(head) * P];
      for (int i = 0; i < P; ++i) std::swap(u[i], slot[i]);
      if (++head == delay) head = 0;
    }
    if constexpr (kQuantize) sat->dac += Convert(ctx.dac, u.data(), P);
    for (size_t i = 0; i < ctx.commands.size(); ++i) ctx.commands[i][k] = u[i];
    if constexpr (kAmp) {
      int64_t clipped = 0;
      for (int i = 0; i < P; ++i) {
        const double v = u[i] < ctx.amp_lo ? ctx.amp_lo : (u[i] > ctx.amp_hi ? ctx.amp_hi : u[i]);
        clipped += v != u[i];
        held[i] = v;
      }
      sat->amplifier += clipped;
    } else {
      for (int i = 0; i < P; ++i) held[i] = u[i];
    }
    if constexpr (kBase) {
      // M steps of 1/(M f_s): the commands held, a[j] held over step j; the accelerations
      // are taken before each step's input is applied.
      const size_t j0 = k * static_cast<size_t>(ctx.M);
      for (int s = 0; s < ctx.M; ++s) {
        const size_t j = j0 + static_cast<size_t>(s);
        if (s > 0) {
          kernel.Output(x.data(), held.data(), y.data());
          tip_now = y[ctx.tip];
        }
        ctx.base_raw[j] = a_prev;
        ctx.tip_raw[j] = tip_now;
        if (s == 0) ctx.injected[k] = a_prev;
        held[ctx.tip] = a_prev = ctx.a[j];
        kernel.Advance(x.data(), held.data(), work.data());
      }
    } else {
      kernel.Advance(x.data(), held.data(), work.data());
    }
  }
  sat->controller += fixed_input;
}

// The eight specializations of the configuration flags, for one value of kBase.
template <bool kBase>
void Dispatch(const DigitalSpec& spec, LoopContext& ctx, SaturationCounts* sat) {
  const bool q = spec.quantize, a = spec.amplifier.has_value();
  if (spec.fixed_point) {
    if (q)
      a ? RunLoop<true, true, true, kBase>(ctx, sat) : RunLoop<true, true, false, kBase>(ctx, sat);
    else
      a ? RunLoop<true, false, true, kBase>(ctx, sat)
        : RunLoop<true, false, false, kBase>(ctx, sat);
  } else {
    if (q)
      a ? RunLoop<false, true, true, kBase>(ctx, sat)
        : RunLoop<false, true, false, kBase>(ctx, sat);
    else
      a ? RunLoop<false, false, true, kBase>(ctx, sat)
        : RunLoop<false, false, false, kBase>(ctx, sat);
  }
}

// One accelerometer channel read by the input module: through the sensitivity to volts, the
// anti-aliasing filter `taps` (AntiAliasingTaps) and the decimation to the module's rate, the
// module's noise and its converter, back to m/s². Returns the saturated samples.
int64_t ReadAccelerometer(const AccelerometerSpec& acc, const std::vector<double>& taps,
                          bool quantize, const std::vector<double>& raw, GaussianNoise* noise,
                          std::vector<double>* out) {
  const int q = acc.oversample;
  const size_t count = raw.size() / static_cast<size_t>(q);
  out->resize(count);
  const ConverterLanes lanes = Lanes(acc.adc);
  int64_t saturated = 0;
  for (size_t i = 0; i < count; ++i) {
    const size_t j = i * static_cast<size_t>(q);
    double v = 0.0;
    for (size_t k = 0; k < taps.size() && k <= j; ++k) v += taps[k] * raw[j - k];
    v *= acc.sensitivity_v_per_ms2;
    if (acc.noise_rms_v > 0.0) v += acc.noise_rms_v * noise->Next();
    if (quantize) saturated += Convert(lanes, &v, 1);
    (*out)[i] = v / acc.sensitivity_v_per_ms2;
  }
  return saturated;
}

}  // namespace

double ConverterSpec::lsb() const { return (max_v - min_v) / std::ldexp(1.0, bits); }

void ConverterSpec::Validate(const std::string& what) const {
  if (!(min_v < max_v) || !std::isfinite(min_v) || !std::isfinite(max_v)) {
    throw std::invalid_argument(
        fmt::format("{}: min_v must be < max_v; got {} and {}.", what, min_v, max_v));
  }
  if (bits < 1 || bits > 32) {
    throw std::invalid_argument(fmt::format("{}.bits must be in 1…32; got {}.", what, bits));
  }
}

void AmplifierLimits::Validate() const {
  if (!(gain > 0.0) || !std::isfinite(gain))
    throw std::invalid_argument(fmt::format("amplifier.gain must be > 0; got {}.", gain));
  if (!(min_v < bias_v && bias_v < max_v)) {
    throw std::invalid_argument(fmt::format(
        "amplifier: bias_v must lie strictly between min_v and max_v; got min_v {}, bias_v {}, "
        "max_v {}.",
        min_v, bias_v, max_v));
  }
}

void DigitalSpec::Validate() const {
  if (!(fs_hz > 0.0) || !std::isfinite(fs_hz))
    throw std::invalid_argument(fmt::format("digital.fs_hz must be > 0; got {}.", fs_hz));
  if (delay_samples < 0 || delay_samples > kMaxDelaySamples) {
    throw std::invalid_argument(fmt::format("digital.delay_samples must be in 0…{}; got {}.",
                                            kMaxDelaySamples, delay_samples));
  }
  fixed.coefficients.Validate("digital.coefficient_bits/coefficient_fraction");
  fixed.signals.Validate("digital.signal_bits/signal_fraction");
  if (fixed.signals.word > kMaxSignalWord) {
    throw std::invalid_argument(
        fmt::format("digital.signal_bits must be <= {} (the loop passes signals through "
                    "doubles); got {}.",
                    kMaxSignalWord, fixed.signals.word));
  }
  adc.Validate("digital.adc");
  dac.Validate("digital.dac");
  if (amplifier) amplifier->Validate();
}

SampledLoop::SampledLoop(const lti::Plant& plant, const control::ControllerBank& bank,
                         DigitalSpec spec)
    : spec_(std::move(spec)) {
  spec_.Validate();
  if (bank.size() != plant.num_cells()) {
    throw std::invalid_argument(
        fmt::format("SampledLoop: the bank has {} controllers for a plant with {} cells.",
                    bank.size(), plant.num_cells()));
  }
  for (int i = 0; i < bank.size(); ++i) {
    try {
      biquads_.push_back(Discretize(bank[i], spec_.fs_hz, spec_.method));
      if (spec_.fixed_point)
        quantization_.push_back(AnalyzeQuantization(biquads_.back(), spec_.fixed));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(fmt::format(
          "controller of cell {} (digital.coefficient_bits {}, coefficient_fraction {}): {}", i + 1,
          spec_.fixed.coefficients.word, spec_.fixed.coefficients.fraction, e.what()));
    }
  }
  kernel_ = LoopKernel::Build(plant, spec_.fs_hz);
}

SampledLoop::SampledLoop(const lti::Plant& plant, const control::ControllerBank& bank,
                         DigitalSpec spec, int base_rate_multiple)
    : SampledLoop(plant, bank, std::move(spec)) {
  constexpr int kMaxSteps = AccelerometerSpec::kMaxRateMultiple * AccelerometerSpec::kMaxOversample;
  if (base_rate_multiple < 1 || base_rate_multiple > kMaxSteps) {
    throw std::invalid_argument(
        fmt::format("SampledLoop: the base's steps per loop sample must be in 1…{}; got {}.",
                    kMaxSteps, base_rate_multiple));
  }
  base_kernel_ = LoopKernel::Build(WidenedBasePlant(plant), base_rate_multiple * spec_.fs_hz);
  base_multiple_ = base_rate_multiple;
}

std::vector<Biquad> SampledLoop::implemented_biquads() const {
  if (!spec_.fixed_point) return biquads_;
  std::vector<Biquad> q;
  for (const QuantizationReport& r : quantization_) q.push_back(r.quantized);
  return q;
}

SimulationRecord SampledLoop::Run(const std::vector<double>& d,
                                  const SimulationOptions& options) const {
  SimulationRecord rec;
  Run(d, options, &rec);
  return rec;
}

void SampledLoop::Run(const std::vector<double>& d, const SimulationOptions& options,
                      SimulationRecord* record) const {
  Simulate(d, nullptr, options, record, nullptr);
}

void SampledLoop::RunBase(const std::vector<double>& a, const AccelerometerSpec& accelerometers,
                          const SimulationOptions& options, SimulationRecord* record,
                          AccelerometerRecord* readings) const {
  if (!has_base()) {
    throw std::invalid_argument(
        "SampledLoop::RunBase(): the loop was built without base excitation (construct it with "
        "the accelerometers' rate multiple).");
  }
  accelerometers.Validate();
  if (accelerometers.steps_per_loop_sample() != base_multiple_) {
    throw std::invalid_argument(
        fmt::format("SampledLoop::RunBase(): the accelerometers need {} steps per loop sample "
                    "(rate_multiple {} × oversample {}); the loop was built for {}.",
                    accelerometers.steps_per_loop_sample(), accelerometers.rate_multiple,
                    accelerometers.oversample, base_multiple_));
  }
  if (a.size() % static_cast<size_t>(base_multiple_) != 0) {
    throw std::invalid_argument(
        fmt::format("SampledLoop::RunBase(): the base signal has {} samples, not a multiple of {}.",
                    a.size(), base_multiple_));
  }
  Simulate(a, &accelerometers, options, record, readings);
}

void SampledLoop::Simulate(const std::vector<double>& signal, const AccelerometerSpec* base,
                           const SimulationOptions& options, SimulationRecord* record,
                           AccelerometerRecord* readings) const {
  const int n = num_cells();
  if (options.excitation_cell < 0 || options.excitation_cell >= n) {
    throw std::invalid_argument(
        fmt::format("excitation cell must be in 1…{}; got {}.", n, options.excitation_cell + 1));
  }
  if (!(options.sensor_noise_rms_v >= 0.0) || !std::isfinite(options.sensor_noise_rms_v)) {
    throw std::invalid_argument(
        fmt::format("sensor noise RMS must be >= 0 V; got {}.", options.sensor_noise_rms_v));
  }
  const int M = base ? base_multiple_ : 1;
  const size_t K = signal.size() / static_cast<size_t>(M);
  SimulationRecord& rec = *record;
  rec.fs_hz = spec_.fs_hz;
  rec.excitation_cell = options.excitation_cell;
  if (base)
    rec.injected.resize(K);
  else
    rec.injected.assign(signal.begin(), signal.end());
  // Every entry below is written by the loop; resize keeps the buffers of an earlier run.
  rec.sensors.resize(n);
  for (std::vector<double>& v : rec.sensors) v.resize(K);
  rec.commands.resize(options.record_commands ? n : 0);
  for (std::vector<double>& v : rec.commands) v.resize(K);

  LoopContext ctx;
  ctx.kernel = base ? &base_kernel_ : &kernel_;
  ctx.n = n;
  ctx.P = ctx.kernel->output_size();
  ctx.K = K;
  ctx.d = signal.data();
  ctx.e = options.excitation_cell;
  ctx.delay = spec_.delay_samples;
  ctx.adc = Lanes(spec_.adc);
  ctx.dac = Lanes(spec_.dac);
  // The amplifier's limits in command volts: clipping gain·u + bias to [min_v, max_v] is
  // clipping u to these (and keeps an unclipped command's bits).
  if (spec_.amplifier) {
    ctx.amp_lo = (spec_.amplifier->min_v - spec_.amplifier->bias_v) / spec_.amplifier->gain;
    ctx.amp_hi = (spec_.amplifier->max_v - spec_.amplifier->bias_v) / spec_.amplifier->gain;
  }
  ctx.to_fixed = std::ldexp(1.0, spec_.fixed.signals.fraction);
  ctx.from_fixed = 1.0 / ctx.to_fixed;
  ctx.fixed_hi = std::ldexp(1.0, spec_.fixed.signals.word - 1) - 1;
  ctx.fixed_lo = -std::ldexp(1.0, spec_.fixed.signals.word - 1);
  ctx.noise = options.sensor_noise_rms_v;
  GaussianNoise gauss(options.noise_seed);
  ctx.gauss = &gauss;
  for (int i = 0; i < n; ++i) {
    if (spec_.fixed_point)
      ctx.fix.emplace_back(biquads_[i], spec_.fixed);
    else
      ctx.dbl.emplace_back(biquads_[i]);
    ctx.sensors.push_back(rec.sensors[i].data());
    if (options.record_commands) ctx.commands.push_back(rec.commands[i].data());
  }
  std::vector<double> base_raw, tip_raw;
  if (base) {
    base_raw.resize(signal.size());
    tip_raw.resize(signal.size());
    ctx.M = M;
    ctx.tip = n;
    ctx.a = signal.data();
    ctx.base_raw = base_raw.data();
    ctx.tip_raw = tip_raw.data();
    ctx.injected = rec.injected.data();
  }
  SaturationCounts sat;

  const auto start = std::chrono::steady_clock::now();
  if (base)
    Dispatch<true>(spec_, ctx, &sat);
  else
    Dispatch<false>(spec_, ctx, &sat);
  if (base) {
    // The accelerometers' inputs read the accelerations at their own rate. The module's own
    // noise stream leaves the sensors' noise as it is.
    GaussianNoise module_noise(options.noise_seed ^ 0x9e3779b97f4a7c15ULL);
    readings->fs_hz = base->fs_hz(spec_.fs_hz);
    const std::vector<double> taps = AntiAliasingTaps(base->oversample);
    sat.accelerometer +=
        ReadAccelerometer(*base, taps, spec_.quantize, base_raw, &module_noise, &readings->base);
    sat.accelerometer +=
        ReadAccelerometer(*base, taps, spec_.quantize, tip_raw, &module_noise, &readings->tip);
  }
  const auto stop = std::chrono::steady_clock::now();
  for (const BiquadFixed& f : ctx.fix) sat.controller += f.saturations();
  rec.saturation = sat;
  rec.wall_seconds = std::chrono::duration<double>(stop - start).count();
  const double simulated = static_cast<double>(K) / spec_.fs_hz;
  rec.real_time_factor = rec.wall_seconds > 0.0 ? simulated / rec.wall_seconds
                                                : std::numeric_limits<double>::infinity();
}

const LoopKernel& SampledLoop::base_kernel() const {
  if (!has_base())
    throw std::logic_error("SampledLoop::base_kernel(): the loop has no base excitation.");
  return base_kernel_;
}

void AccelerometerSpec::Validate() const {
  if (rate_multiple < 1 || rate_multiple > kMaxRateMultiple) {
    throw std::invalid_argument(fmt::format("accelerometers.rate_multiple must be in 1…{}; got {}.",
                                            kMaxRateMultiple, rate_multiple));
  }
  if (!(sensitivity_v_per_ms2 > 0.0) || !std::isfinite(sensitivity_v_per_ms2)) {
    throw std::invalid_argument(fmt::format(
        "accelerometers.sensitivity_v_per_ms2 must be > 0; got {}.", sensitivity_v_per_ms2));
  }
  if (!(noise_rms_v >= 0.0) || !std::isfinite(noise_rms_v)) {
    throw std::invalid_argument(
        fmt::format("accelerometers.noise_rms_v must be >= 0; got {}.", noise_rms_v));
  }
  if (oversample < 1 || oversample > kMaxOversample) {
    throw std::invalid_argument(fmt::format("accelerometers.oversample must be in 1…{}; got {}.",
                                            kMaxOversample, oversample));
  }
  adc.Validate("accelerometers.adc");
}

std::vector<double> AntiAliasingTaps(int oversample) {
  if (oversample < 1 || oversample > AccelerometerSpec::kMaxOversample) {
    throw std::invalid_argument(fmt::format("accelerometers.oversample must be in 1…{}; got {}.",
                                            AccelerometerSpec::kMaxOversample, oversample));
  }
  if (oversample == 1) return {1.0};
  // Transition 0.1 f_a = 0.1/oversample of the simulation's rate; Kaiser's estimate of the
  // length for 100 dB, N ≈ (100 − 8) / (2.285 · 2π · 0.1/oversample), made odd.
  const int half =
      static_cast<int>(std::ceil(92.0 * oversample / (2.285 * 2 * std::numbers::pi * 0.1) / 2.0));
  const int N = 2 * half + 1;
  constexpr double kBeta = 10.0;
  const double cutoff = 0.5 / oversample;  // of the simulation's rate: f_a / 2
  std::vector<double> h(N);
  double sum = 0.0;
  for (int k = 0; k < N; ++k) {
    const double t = k - half;
    const double sinc =
        t == 0 ? 2 * cutoff : std::sin(2 * std::numbers::pi * cutoff * t) / (std::numbers::pi * t);
    const double r = t / half;
    const double w = std::cyl_bessel_i(0.0, kBeta * std::sqrt(std::max(0.0, 1.0 - r * r))) /
                     std::cyl_bessel_i(0.0, kBeta);
    h[k] = sinc * w;
    sum += h[k];
  }
  for (double& v : h) v /= sum;
  return h;
}

namespace {

// The first disturbance input and the performance output named a_tip, -1 where missing.
BaseChannels LookUpBaseChannels(const lti::Plant& plant) {
  const lti::ChannelRoles& roles = plant.roles();
  BaseChannels c;
  if (!roles.disturbances.empty()) c.base_input = roles.disturbances.front();
  for (int o : roles.performance)
    if (plant.state_space().output_names()[o] == "a_tip") c.tip_output = o;
  return c;
}

}  // namespace

BaseChannels FindBaseChannels(const lti::Plant& plant) {
  const BaseChannels c = LookUpBaseChannels(plant);
  if (c.base_input < 0 || c.tip_output < 0) {
    throw std::invalid_argument(
        "base excitation needs a plant with a base-acceleration input (a disturbance channel) "
        "and a tip-acceleration output (a performance channel named a_tip), as the beam model "
        "has; this plant has " +
        std::string(c.base_input < 0 ? "no disturbance input" : "no a_tip output") + ".");
  }
  return c;
}

bool HasBaseChannels(const lti::Plant& plant) {
  const BaseChannels c = LookUpBaseChannels(plant);
  return c.base_input >= 0 && c.tip_output >= 0;
}

lti::Plant WidenedBasePlant(const lti::Plant& plant) {
  const BaseChannels c = FindBaseChannels(plant);
  lti::ChannelRoles roles;
  roles.actuators = plant.roles().actuators;
  roles.actuators.push_back(c.base_input);
  roles.sensors = plant.roles().sensors;
  roles.sensors.push_back(c.tip_output);
  return plant.WithRoles(std::move(roles));
}

}  // namespace metabeam::digital
