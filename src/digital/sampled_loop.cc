#include "metabeam/digital/sampled_loop.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "internal/crossing.h"
#include "metabeam/digital/excitation.h"

namespace metabeam::digital {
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
};

// The sample loop, specialized on what the implementation models so that its body has no
// tests of the configuration. Lanes n…P−1 are padding that stays at zero volts.
template <bool kFixed, bool kQuantize, bool kAmp>
void RunLoop(LoopContext& ctx, SaturationCounts* sat) {
  const LoopKernel& kernel = *ctx.kernel;
  const int n = ctx.n, P = ctx.P, delay = ctx.delay;
  std::vector<double> x(kernel.state_size(), 0.0), work(kernel.scratch_size() + 1), held(P, 0.0),
      y(P, 0.0), u(P, 0.0), line(static_cast<size_t>(P) * std::max(delay, 1), 0.0);
  int head = 0;
  int64_t fixed_input = 0;
  for (size_t k = 0; k < ctx.K; ++k) {
    kernel.Output(x.data(), held.data(), y.data());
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
    u[ctx.e] += ctx.d[k];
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
    kernel.Advance(x.data(), held.data(), work.data());
  }
  sat->controller += fixed_input;
}

void CheckBiquads(const LoopKernel& kernel, const std::vector<Biquad>& biquads) {
  if (static_cast<int>(biquads.size()) != kernel.num_cells()) {
    throw std::invalid_argument(
        fmt::format("{} biquads for a plant with {} cells.", biquads.size(), kernel.num_cells()));
  }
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
  const int n = num_cells();
  if (options.excitation_cell < 0 || options.excitation_cell >= n) {
    throw std::invalid_argument(
        fmt::format("excitation cell must be in 1…{}; got {}.", n, options.excitation_cell + 1));
  }
  if (!(options.sensor_noise_rms_v >= 0.0) || !std::isfinite(options.sensor_noise_rms_v)) {
    throw std::invalid_argument(
        fmt::format("sensor noise RMS must be >= 0 V; got {}.", options.sensor_noise_rms_v));
  }
  const size_t K = d.size();
  SimulationRecord& rec = *record;
  rec.fs_hz = spec_.fs_hz;
  rec.excitation_cell = options.excitation_cell;
  rec.injected.assign(d.begin(), d.end());
  // Every entry below is written by the loop; resize keeps the buffers of an earlier run.
  rec.sensors.resize(n);
  for (std::vector<double>& v : rec.sensors) v.resize(K);
  rec.commands.resize(options.record_commands ? n : 0);
  for (std::vector<double>& v : rec.commands) v.resize(K);

  std::vector<BiquadDouble> dbl;
  std::vector<BiquadFixed> fix;
  for (int i = 0; i < n; ++i) {
    if (spec_.fixed_point)
      fix.emplace_back(biquads_[i], spec_.fixed);
    else
      dbl.emplace_back(biquads_[i]);
  }
  LoopContext ctx;
  ctx.kernel = &kernel_;
  ctx.n = n;
  ctx.P = kernel_.output_size();
  ctx.K = K;
  ctx.d = d.data();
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
  SaturationCounts sat;

  const auto start = std::chrono::steady_clock::now();
  const bool q = spec_.quantize, a = spec_.amplifier.has_value();
  if (spec_.fixed_point) {
    if (q)
      a ? RunLoop<true, true, true>(ctx, &sat) : RunLoop<true, true, false>(ctx, &sat);
    else
      a ? RunLoop<true, false, true>(ctx, &sat) : RunLoop<true, false, false>(ctx, &sat);
  } else {
    if (q)
      a ? RunLoop<false, true, true>(ctx, &sat) : RunLoop<false, true, false>(ctx, &sat);
    else
      a ? RunLoop<false, false, true>(ctx, &sat) : RunLoop<false, false, false>(ctx, &sat);
  }
  const auto stop = std::chrono::steady_clock::now();
  for (const BiquadFixed& f : ctx.fix) sat.controller += f.saturations();
  rec.saturation = sat;
  rec.wall_seconds = std::chrono::duration<double>(stop - start).count();
  const double simulated = static_cast<double>(K) / spec_.fs_hz;
  rec.real_time_factor = rec.wall_seconds > 0.0 ? simulated / rec.wall_seconds
                                                : std::numeric_limits<double>::infinity();
}

analysis::Transmissibility PredictDigitalTransmissibility(const LoopKernel& kernel,
                                                          const std::vector<Biquad>& biquads,
                                                          int delay_samples,
                                                          const lti::FrequencyGrid& grid,
                                                          int excitation) {
  CheckBiquads(kernel, biquads);
  const int n = kernel.num_cells(), F = grid.size();
  const double nyquist = std::numbers::pi * kernel.fs_hz();
  for (int f = 0; f < F; ++f) {
    if (!(std::abs(grid.omega()(f)) < nyquist)) {
      throw std::invalid_argument(fmt::format(
          "the digital prediction needs frequencies below the Nyquist frequency {} Hz; the grid "
          "has {} Hz.",
          kernel.fs_hz() / 2, grid.omega()(f) / (2 * std::numbers::pi)));
    }
  }
  lti::FrequencyResponse G(grid, n, n);
  Eigen::MatrixXcd c(F, n);
#pragma omp parallel for schedule(static)
  for (int f = 0; f < F; ++f) {
    const double w = grid.omega()(f);
    G.Matrix(f) = kernel.Response(w);
    const std::complex<double> lag = std::polar(1.0, -w * delay_samples / kernel.fs_hz());
    for (int i = 0; i < n; ++i) c(f, i) = biquads[i].Response(w, kernel.fs_hz()) * lag;
  }
  return analysis::ClosedLoopTransmissibility(G, c, excitation);
}

DiscreteClosedLoop CloseDigitalLoop(const LoopKernel& kernel, const std::vector<Biquad>& biquads,
                                    int delay_samples, int excitation) {
  CheckBiquads(kernel, biquads);
  const int n = kernel.num_cells(), N = kernel.num_states(), L = delay_samples;
  // States: x (N), biquad (s1, s2) per cell (2n), delay line q_1…q_L per cell (nL; q_1 the
  // newest), held command p = u[k−1] (n).
  const int ox = 0, os = N, oq = N + 2 * n, op = oq + n * L, M = op + n;
  const Eigen::MatrixXd& Gam = kernel.Gamma();
  // y = C x + D p, as rows over w.
  Eigen::MatrixXd Y = Eigen::MatrixXd::Zero(n, M);
  Y.middleCols(ox, N) = kernel.C();
  Y.middleCols(op, n) = kernel.D();
  // v_i = b0 y_i + s1_i; command c = e_exc d − v.
  Eigen::MatrixXd V = Eigen::MatrixXd::Zero(n, M);
  for (int i = 0; i < n; ++i) {
    V.row(i) = biquads[i].b0 * Y.row(i);
    V(i, os + 2 * i) += 1.0;
  }
  Eigen::MatrixXd Cc = -V;  // c = Cc w + Bc d
  Eigen::VectorXd Bc = Eigen::VectorXd::Zero(n);
  Bc(excitation) = 1.0;
  // The applied command u = q_L (the oldest) or, without delay, c.
  Eigen::MatrixXd U = Eigen::MatrixXd::Zero(n, M);
  Eigen::VectorXd Bu = Eigen::VectorXd::Zero(n);
  if (L == 0) {
    U = Cc;
    Bu = Bc;
  } else {
    for (int i = 0; i < n; ++i) U(i, oq + i * L + (L - 1)) = 1.0;
  }
  DiscreteClosedLoop cl;
  cl.A = Eigen::MatrixXd::Zero(M, M);
  cl.B = Eigen::MatrixXd::Zero(M, 1);
  cl.A.block(ox, ox, N, N) = kernel.Phi();
  cl.A.middleRows(ox, N) += Gam * U;
  cl.B.middleRows(ox, N) += Gam * Bu;
  for (int i = 0; i < n; ++i) {
    const Biquad& b = biquads[i];
    // s1' = b1 y − a1 v + s2;  s2' = b2 y − a2 v.
    cl.A.row(os + 2 * i) = b.b1 * Y.row(i) - b.a1 * V.row(i);
    cl.A(os + 2 * i, os + 2 * i + 1) += 1.0;
    cl.A.row(os + 2 * i + 1) = b.b2 * Y.row(i) - b.a2 * V.row(i);
    for (int j = 0; j < L; ++j) {
      const int r = oq + i * L + j;
      if (j == 0) {
        cl.A.row(r) = Cc.row(i);
        cl.B(r, 0) = Bc(i);
      } else {
        cl.A(r, r - 1) = 1.0;
      }
    }
    cl.A.row(op + i) = U.row(i);
    cl.B(op + i, 0) = Bu(i);
  }
  cl.C = Y;
  return cl;
}

DigitalStability AnalyzeDigitalStability(const LoopKernel& kernel,
                                         const std::vector<Biquad>& biquads, int delay_samples,
                                         double max_scale) {
  auto radius = [&](double kappa) {
    std::vector<Biquad> scaled = biquads;
    for (Biquad& b : scaled) {
      b.b0 *= kappa;
      b.b1 *= kappa;
      b.b2 *= kappa;
    }
    const DiscreteClosedLoop cl = CloseDigitalLoop(kernel, scaled, delay_samples);
    return cl.A.eigenvalues().cwiseAbs().maxCoeff();
  };
  DigitalStability s;
  s.spectral_radius = radius(1.0);
  s.stable = s.spectral_radius < 1.0;
  const double r_zero = radius(0.0);
  if (r_zero >= 1.0) {
    s.limit_status = control::GainLimitStatus::kUnstableAtZero;
    s.gain_scale_limit = 0.0;
    return s;
  }
  // Bracket by doubling from 1, then narrow the bracket on ρ − 1 (negative where stable).
  double lo = 0.0, hi = 1.0, r_lo = r_zero, r_hi = s.spectral_radius;
  if (s.stable) {
    lo = 1.0;
    r_lo = r_hi;
    hi = 2.0;
    while (hi <= max_scale && (r_hi = radius(hi)) < 1.0) {
      lo = hi;
      r_lo = r_hi;
      hi *= 2.0;
    }
    if (hi > max_scale) {
      s.limit_status = control::GainLimitStatus::kUnbounded;
      s.gain_scale_limit = lo;
      return s;
    }
  }
  lo = internal::RefineCrossing([&](double kappa) { return radius(kappa) - 1.0; }, lo, r_lo - 1.0,
                                hi, r_hi - 1.0, 1e-6);
  s.limit_status = control::GainLimitStatus::kFound;
  s.gain_scale_limit = lo;
  return s;
}

}  // namespace metabeam::digital
