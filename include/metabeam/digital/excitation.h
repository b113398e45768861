#pragma once
/// @file
/// The excitation of the sampled-data loop (docs/theory.md §8), injected at an actuator or
/// imposed on the base by a shaker: swept sines, a periodic multisine and band-limited noise,
/// generated at a given sample rate, and the deterministic Gaussian generator the loop
/// simulation uses for sensor noise.
///
/// Every signal is sampled at t_k = k / f_s, k = 0 … N − 1. All generators are deterministic:
/// the same spec and sample rate give the same samples on every platform (up to the last bits
/// of libm's exp, sin, cos and log).

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <numbers>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace metabeam::digital {

/// The shape of the excitation.
enum class ExcitationKind {
  kLogChirp,     ///< swept sine, f(t) = f_lo (f_hi/f_lo)^{t/T} (default)
  kLinearChirp,  ///< swept sine, f(t) = f_lo + (f_hi − f_lo) t/T
  kMultisine,    ///< periodic sum of cosines on the DFT lines in the band, Schroeder phases
  kNoise,        ///< Gaussian white noise with the DFT bins outside the band set to zero
};
/// Where the excitation enters.
enum class ExcitationInput {
  kActuator,  ///< a voltage added to one actuator's command (paper §3, default)
  kBase,      ///< the clamp's acceleration, imposed by a shaker
};

/// "log_chirp", "linear_chirp", "multisine", "noise".
const char* ToString(ExcitationKind kind);
/// A project's `kind`: the shape's name, with "base_" in front for the base.
std::string KindName(ExcitationKind kind, ExcitationInput input);
/// The inverse of KindName; also accepts "chirp" and "base_chirp" for the log chirps.
/// @throws std::invalid_argument naming the accepted values.
std::pair<ExcitationKind, ExcitationInput> ParseKindName(const std::string& name);
/// The inverse of ToString; also accepts "chirp" for "log_chirp".
/// @throws std::invalid_argument naming the accepted values.
ExcitationKind ExcitationKindFromString(const std::string& name);

/// What to inject (docs/theory.md §8). Defaults: a 10 s logarithmic sweep from 20 Hz to 2 kHz of
/// 0.5 V peak with 50 ms fades.
///
// clang-format off
/// | field              | meaning                                                | unit | constraint        |
/// |--------------------|--------------------------------------------------------|------|-------------------|
/// | kind               | the shape                                              |      |                   |
/// | input              | the actuator, or the base (a shaker)                   |      |                   |
/// | amplitude_v        | chirp, multisine: the peak; noise: the RMS value       | V; m/s² at the base | > 0 |
/// | f_lo_hz, f_hi_hz   | the band [f_lo, f_hi]                                  | Hz   | 0 < f_lo < f_hi < f_s/2 |
/// | duration_s         | T; N = round(T f_s) samples (multisine: see below)     | s    | 2 ≤ T f_s ≤ 2³⁰   |
/// | fade_s             | raised-cosine fade in and out (chirp, noise); 0 = none | s    | ≥ 0, 2 fade < T   |
/// | multisine_period   | P, samples per multisine period                        | 1    | ≥ 16              |
/// | seed               | the noise generator's seed                             |      |                   |
/// | sensor_noise_rms_v | sensor noise for the loop simulation (not used here)   | V    | ≥ 0               |
// clang-format on
///
/// Amplitude. A chirp is a_v w(t) sin φ(t), so its peak is amplitude_v away from the fades. The
/// multisine is scaled after its phases are chosen so that the largest sample of a period is
/// exactly amplitude_v (crest-factor aware: its RMS is amplitude_v / crest factor). The noise is
/// scaled so that the RMS over the whole record, fades included, is exactly amplitude_v; Gaussian
/// samples then reach about 4 amplitude_v.
///
/// Fades. w(t) = ½ (1 − cos(π τ / fade)) with τ = min(t_k, t_{N−1} − t_k) when τ < fade, else 1:
/// the first and the last sample are zero. The multisine is never faded (it would no longer be
/// periodic).
///
/// Multisine. The lines are the DFT bins k of one period with k f_s / P in [f_lo, f_hi]
/// (MultisineLines), all of equal amplitude, with Schroeder phases φ_i = −π i (i − 1) / K for the
/// i-th of the K lines. The record is whole periods: N = P ⌈round(T f_s) / P⌉.
struct ExcitationSpec {
  /// The default amplitude of a base excitation, m/s² (about 0.2 g; assumption, chosen so that
  /// on the seed the amplifier and the tip accelerometer stay linear, docs/theory.md §10).
  static constexpr double kDefaultBaseAmplitude = 2.0;
  ExcitationKind kind = ExcitationKind::kLogChirp;
  ExcitationInput input = ExcitationInput::kActuator;
  double amplitude_v = 0.5;
  double f_lo_hz = 20.0;
  double f_hi_hz = 2000.0;
  double duration_s = 10.0;
  double fade_s = 0.05;
  int multisine_period = 8192;
  uint64_t seed = 1;
  double sensor_noise_rms_v = 0.0;

  /// Checks fs_hz > 0 and the constraints of the table at the sample rate fs_hz; for a multisine
  /// also that the record holds at least one period and the period has a line in the band, for
  /// noise that the record's DFT has a bin in the band. The other kinds ignore multisine_period
  /// beyond its own constraint.
  /// @throws std::invalid_argument naming the field and its value.
  void Validate(double fs_hz) const;

  /// This excitation entering at `input`. A change of input takes that input's default
  /// amplitude (0.5 V at an actuator, kDefaultBaseAmplitude at the base), since the amplitude's
  /// unit changes with it; the same input keeps everything.
  ExcitationSpec AtInput(ExcitationInput to) const;

  /// Field-by-field equality.
  bool operator==(const ExcitationSpec&) const = default;
};

/// The number of samples GenerateExcitation returns: round(T f_s), or for a multisine that
/// rounded up to whole periods. @throws std::invalid_argument as ExcitationSpec::Validate.
std::size_t ExcitationSamples(const ExcitationSpec& spec, double fs_hz);

/// The DFT bins k (of one period of P samples, ascending) that the multisine excites: those with
/// f_lo ≤ k f_s / P ≤ f_hi. @throws std::invalid_argument as ExcitationSpec::Validate.
std::vector<int> MultisineLines(const ExcitationSpec& spec, double fs_hz);

/// The samples d[k] = d(k / f_s), k = 0 … N − 1 (N = ExcitationSamples), in V:
///
// clang-format off
/// | kind          | d(t)                                                                 |
/// |---------------|----------------------------------------------------------------------|
/// | log chirp     | a w(t) sin φ(t), φ(t) = 2π f_lo T / ln(f_hi/f_lo) (e^{t ln(f_hi/f_lo)/T} − 1) |
/// | linear chirp  | a w(t) sin φ(t), φ(t) = 2π (f_lo t + (f_hi − f_lo) t² / (2T))        |
/// | multisine     | c Σ_i cos(2π k_i n / P + φ_i), n = k mod P, c so that max abs(d) = a |
/// | noise         | c w(t) F⁻¹[1_band F[e]], e white N(0, 1) from GaussianNoise(seed)    |
// clang-format on
///
/// with a = amplitude_v, T = duration_s and w the fade. The chirp phase is evaluated in closed
/// form at every sample (never accumulated), so long records keep the exact frequency law; the
/// instantaneous frequency φ'(t)/2π runs from f_lo at t = 0 to f_hi at t = T. For the noise the
/// band-limiting zeroes every bin of the whole-record DFT with k f_s / N outside [f_lo, f_hi]
/// (DC included); with fade_s = 0 the record has no energy outside the band (to rounding), while
/// a fade leaks a little around the band edges (the fade's own spectrum, about 1 / fade_s wide).
/// @throws std::invalid_argument as ExcitationSpec::Validate.
std::vector<double> GenerateExcitation(const ExcitationSpec& spec, double fs_hz);

/// Deterministic standard Gaussian samples N(0, 1): std::mt19937_64 (whose output the C++
/// standard fixes) and the Box–Muller transform, so the same seed gives the same sequence with
/// every standard library (std::normal_distribution does not). Each pair of uniforms u₁ ∈ (0, 1],
/// u₂ ∈ [0, 1) (53 bits each) gives two samples √(−2 ln u₁) (cos 2πu₂, sin 2πu₂). Cheap per call
/// and allocation-free after construction: meant for per-sample sensor noise.
class GaussianNoise {
 public:
  explicit GaussianNoise(uint64_t seed) : engine_(seed) {}

  /// The next sample.
  double Next() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    constexpr double kUnit = 0x1p-53;  // 2⁻⁵³: 53 random bits make a double in [0, 1)
    const double u1 = static_cast<double>((engine_() >> 11) + 1) * kUnit;
    const double u2 = static_cast<double>(engine_() >> 11) * kUnit;
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double theta = 2.0 * std::numbers::pi * u2;
    spare_ = r * std::sin(theta);
    has_spare_ = true;
    return r * std::cos(theta);
  }

 private:
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

/// The process-wide lock that metabeam holds around every FFTW planner call (plan creation and
/// destruction), in this module and in sysid: FFTW's planner is not thread-safe, executing a
/// plan is. Code outside metabeam that plans with FFTW in parallel with metabeam should hold it
/// too.
std::mutex& FftwPlannerMutex();

}  // namespace metabeam::digital
