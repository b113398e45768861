#include "metabeam/digital/excitation.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string_view>
#include <type_traits>

#include "internal/fftw.h"

namespace metabeam::digital {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

bool Finite(double v) { return std::isfinite(v); }

// round(T fs), the record length before a multisine is rounded up to whole periods.
std::size_t RawSamples(const ExcitationSpec& spec, double fs) {
  return static_cast<std::size_t>(std::llround(spec.duration_s * fs));
}

// The first and last DFT bin of an n-point transform inside [f_lo, f_hi]; first > last if none.
// The last stays strictly below Nyquist even if f_hi n / fs rounds up to n/2.
std::pair<long long, long long> BinsInBand(const ExcitationSpec& spec, double fs, double n) {
  const long long below_nyquist = static_cast<long long>(std::ceil(n / 2)) - 1;
  return {static_cast<long long>(std::ceil(spec.f_lo_hz * n / fs)),
          std::min(below_nyquist, static_cast<long long>(std::floor(spec.f_hi_hz * n / fs)))};
}

using internal::FftwArray;
using internal::Plan;

double Fade(const ExcitationSpec& spec, std::size_t k, std::size_t n, double fs) {
  if (!(spec.fade_s > 0.0)) return 1.0;
  const double tau = static_cast<double>(std::min(k, n - 1 - k)) / fs;
  if (tau >= spec.fade_s) return 1.0;
  return 0.5 * (1.0 - std::cos(std::numbers::pi * tau / spec.fade_s));
}

std::vector<double> Chirp(const ExcitationSpec& spec, double fs, std::size_t n) {
  std::vector<double> d(n);
  const double T = spec.duration_s, f0 = spec.f_lo_hz, f1 = spec.f_hi_hz;
  const double rate = std::log(f1 / f0) / T;  // ln(f_hi/f_lo)/T
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) / fs;
    // expm1 keeps the log sweep's phase accurate near t = 0 as well.
    const double phase = spec.kind == ExcitationKind::kLogChirp
                             ? kTwoPi * f0 / rate * std::expm1(rate * t)
                             : kTwoPi * (f0 * t + (f1 - f0) * t * t / (2.0 * T));
    d[k] = spec.amplitude_v * Fade(spec, k, n, fs) * std::sin(phase);
  }
  return d;
}

std::vector<double> Multisine(const ExcitationSpec& spec, double fs, std::size_t n) {
  const int P = spec.multisine_period;
  const std::vector<int> lines = MultisineLines(spec, fs);
  const double K = static_cast<double>(lines.size());
  auto spectrum = FftwArray<fftw_complex>(static_cast<std::size_t>(P / 2 + 1));
  auto period = FftwArray<double>(static_cast<std::size_t>(P));
  Plan plan;
  {
    std::lock_guard<std::mutex> lock(internal::FftwPlannerLock());
    plan.reset(fftw_plan_dft_c2r_1d(P, spectrum.get(), period.get(), FFTW_ESTIMATE));
  }
  if (!plan) throw std::runtime_error("GenerateExcitation(): FFTW could not plan a multisine.");
  for (int k = 0; k <= P / 2; ++k) spectrum[k][0] = spectrum[k][1] = 0.0;
  // The unnormalized c2r sums X_k e^{j2πkn/P} over all P bins; X_k = ½ e^{jφ} on a line below
  // Nyquist gives cos(2πkn/P + φ).
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const double ii = static_cast<double>(i + 1);
    const double phi = -std::numbers::pi * ii * (ii - 1.0) / K;
    spectrum[lines[i]][0] = 0.5 * std::cos(phi);
    spectrum[lines[i]][1] = 0.5 * std::sin(phi);
  }
  fftw_execute(plan.get());
  double peak = 0.0;
  for (int k = 0; k < P; ++k) peak = std::max(peak, std::abs(period[k]));
  const double scale = spec.amplitude_v / peak;
  std::vector<double> d(n);
  for (std::size_t k = 0; k < n; ++k) d[k] = scale * period[k % static_cast<std::size_t>(P)];
  return d;
}

std::vector<double> Noise(const ExcitationSpec& spec, double fs, std::size_t n) {
  const int N = static_cast<int>(n);
  auto x = FftwArray<double>(n);
  auto X = FftwArray<fftw_complex>(n / 2 + 1);
  Plan forward, backward;
  {
    std::lock_guard<std::mutex> lock(internal::FftwPlannerLock());
    forward.reset(fftw_plan_dft_r2c_1d(N, x.get(), X.get(), FFTW_ESTIMATE));
    backward.reset(fftw_plan_dft_c2r_1d(N, X.get(), x.get(), FFTW_ESTIMATE));
  }
  if (!forward || !backward)
    throw std::runtime_error("GenerateExcitation(): FFTW could not plan the noise record.");
  GaussianNoise white(spec.seed);
  for (std::size_t k = 0; k < n; ++k) x[k] = white.Next();
  fftw_execute(forward.get());
  const auto [lo, hi] = BinsInBand(spec, fs, static_cast<double>(n));
  for (long long k = 0; k <= static_cast<long long>(n / 2); ++k) {
    if (k < lo || k > hi) X[k][0] = X[k][1] = 0.0;
  }
  fftw_execute(backward.get());
  std::vector<double> d(n);
  double sum_sq = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    d[k] = Fade(spec, k, n, fs) * x[k];
    sum_sq += d[k] * d[k];
  }
  // The scale is applied last so that the RMS of the faded record is the requested one.
  const double scale = spec.amplitude_v / std::sqrt(sum_sq / static_cast<double>(n));
  for (double& v : d) v *= scale;
  return d;
}

}  // namespace

std::mutex& FftwPlannerMutex() { return internal::FftwPlannerLock(); }

const char* ToString(ExcitationKind kind) {
  switch (kind) {
    case ExcitationKind::kLogChirp:
      return "log_chirp";
    case ExcitationKind::kLinearChirp:
      return "linear_chirp";
    case ExcitationKind::kMultisine:
      return "multisine";
    case ExcitationKind::kNoise:
      return "noise";
  }
  return "?";
}

ExcitationKind ExcitationKindFromString(const std::string& name) {
  if (name == "chirp") return ExcitationKind::kLogChirp;
  for (ExcitationKind k : {ExcitationKind::kLogChirp, ExcitationKind::kLinearChirp,
                           ExcitationKind::kMultisine, ExcitationKind::kNoise}) {
    if (name == ToString(k)) return k;
  }
  throw std::invalid_argument(fmt::format(
      "an excitation kind must be \"log_chirp\" (or \"chirp\"), \"linear_chirp\", \"multisine\" "
      "or \"noise\"; got \"{}\".",
      name));
}

std::string KindName(ExcitationKind kind, ExcitationInput input) {
  return (input == ExcitationInput::kBase ? std::string("base_") : std::string()) + ToString(kind);
}

std::pair<ExcitationKind, ExcitationInput> ParseKindName(const std::string& name) {
  constexpr std::string_view kBase = "base_";
  const bool base = name.starts_with(kBase);
  try {
    return {ExcitationKindFromString(base ? name.substr(kBase.size()) : name),
            base ? ExcitationInput::kBase : ExcitationInput::kActuator};
  } catch (const std::invalid_argument&) {
    throw std::invalid_argument(fmt::format(
        "an excitation kind must be \"log_chirp\" (or \"chirp\"), \"linear_chirp\", "
        "\"multisine\" or \"noise\" at an actuator, or one of these with \"base_\" in front at "
        "the base; got \"{}\".",
        name));
  }
}

ExcitationSpec ExcitationSpec::AtInput(ExcitationInput to) const {
  ExcitationSpec out = *this;
  if (to == input) return out;
  out.input = to;
  out.amplitude_v =
      to == ExcitationInput::kBase ? kDefaultBaseAmplitude : ExcitationSpec{}.amplitude_v;
  return out;
}

void ExcitationSpec::Validate(double fs_hz) const {
  constexpr const char* kWhere = "ExcitationSpec::Validate()";
  if (!(fs_hz > 0.0) || !Finite(fs_hz))
    throw std::invalid_argument(fmt::format("{}: fs_hz must be > 0; got {}.", kWhere, fs_hz));
  if (!(f_lo_hz > 0.0) || !Finite(f_lo_hz))
    throw std::invalid_argument(fmt::format("{}: f_lo_hz must be > 0; got {}.", kWhere, f_lo_hz));
  if (!(f_hi_hz > f_lo_hz) || !(f_hi_hz < fs_hz / 2)) {
    throw std::invalid_argument(
        fmt::format("{}: f_hi_hz must lie in (f_lo_hz, fs/2) = ({}, {}) Hz; got {}.", kWhere,
                    f_lo_hz, fs_hz / 2, f_hi_hz));
  }
  if (!(amplitude_v > 0.0) || !Finite(amplitude_v)) {
    throw std::invalid_argument(
        fmt::format("{}: amplitude_v must be > 0; got {}.", kWhere, amplitude_v));
  }
  // FFTW takes int lengths; 2³¹ samples are also far beyond any measurement.
  constexpr double kMaxSamples = std::numeric_limits<int>::max() / 2;
  if (!(duration_s > 0.0) || !(duration_s * fs_hz >= 1.5) || !(duration_s * fs_hz <= kMaxSamples)) {
    throw std::invalid_argument(
        fmt::format("{}: duration_s must hold at least 2 and at most {} samples at {} Hz; got {}.",
                    kWhere, kMaxSamples, fs_hz, duration_s));
  }
  if (!(fade_s >= 0.0) || !(2.0 * fade_s < duration_s)) {
    throw std::invalid_argument(
        fmt::format("{}: fade_s must be >= 0 and less than duration_s / 2 = {}; got {}.", kWhere,
                    duration_s / 2, fade_s));
  }
  if (multisine_period < 16) {
    throw std::invalid_argument(
        fmt::format("{}: multisine_period must be >= 16; got {}.", kWhere, multisine_period));
  }
  if (!(sensor_noise_rms_v >= 0.0) || !Finite(sensor_noise_rms_v)) {
    throw std::invalid_argument(
        fmt::format("{}: sensor_noise_rms_v must be >= 0; got {}.", kWhere, sensor_noise_rms_v));
  }
  const double raw = static_cast<double>(RawSamples(*this, fs_hz));
  if (kind == ExcitationKind::kMultisine) {
    if (raw < multisine_period) {
      throw std::invalid_argument(fmt::format(
          "{}: duration_s must hold at least one multisine period ({} samples = {} s); got {}.",
          kWhere, multisine_period, multisine_period / fs_hz, duration_s));
    }
    const auto [lo, hi] = BinsInBand(*this, fs_hz, multisine_period);
    if (lo > hi) {
      throw std::invalid_argument(fmt::format(
          "{}: multisine_period {} puts no line (spacing {} Hz) in [f_lo_hz, f_hi_hz] = [{}, {}] "
          "Hz; use a longer period.",
          kWhere, multisine_period, fs_hz / multisine_period, f_lo_hz, f_hi_hz));
    }
  }
  if (kind == ExcitationKind::kNoise) {
    const auto [lo, hi] = BinsInBand(*this, fs_hz, raw);
    if (lo > hi) {
      throw std::invalid_argument(fmt::format(
          "{}: duration_s {} s gives a bin spacing of {} Hz with no bin in [f_lo_hz, f_hi_hz] = "
          "[{}, {}] Hz; use a longer record.",
          kWhere, duration_s, fs_hz / raw, f_lo_hz, f_hi_hz));
    }
  }
}

std::size_t ExcitationSamples(const ExcitationSpec& spec, double fs_hz) {
  spec.Validate(fs_hz);
  const std::size_t raw = RawSamples(spec, fs_hz);
  if (spec.kind != ExcitationKind::kMultisine) return raw;
  const std::size_t P = static_cast<std::size_t>(spec.multisine_period);
  return P * ((raw + P - 1) / P);
}

std::vector<int> MultisineLines(const ExcitationSpec& spec, double fs_hz) {
  spec.Validate(fs_hz);
  const auto [lo, hi] = BinsInBand(spec, fs_hz, spec.multisine_period);
  std::vector<int> lines;
  for (long long k = lo; k <= hi; ++k) lines.push_back(static_cast<int>(k));
  return lines;
}

std::vector<double> GenerateExcitation(const ExcitationSpec& spec, double fs_hz) {
  const std::size_t n = ExcitationSamples(spec, fs_hz);
  switch (spec.kind) {
    case ExcitationKind::kLogChirp:
    case ExcitationKind::kLinearChirp:
      return Chirp(spec, fs_hz, n);
    case ExcitationKind::kMultisine:
      return Multisine(spec, fs_hz, n);
    case ExcitationKind::kNoise:
      return Noise(spec, fs_hz, n);
  }
  return {};
}

}  // namespace metabeam::digital
