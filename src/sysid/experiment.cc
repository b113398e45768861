#include "metabeam/sysid/experiment.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "metabeam/analysis/attenuation.h"
#include "metabeam/control/stability.h"

namespace metabeam::sysid {
namespace {

double Db(std::complex<double> ratio) { return 20.0 * std::log10(std::abs(ratio)); }

// The largest |dB difference| of column `k` of two ratio matrices.
double MaxDbDifference(const Eigen::MatrixXcd& a, const Eigen::MatrixXcd& b, int k) {
  double worst = 0.0;
  for (Eigen::Index f = 0; f < a.rows(); ++f)
    worst = std::max(worst, std::abs(Db(a(f, k) / b(f, k))));
  return worst;
}

}  // namespace

void ExperimentSpec::Validate() const {
  digital.Validate();
  excitation.Validate(digital.fs_hz);
  if (excitation.input == digital::ExcitationInput::kBase) accelerometers.Validate();
  welch.Validate();
  if (excitation_cell < 0) {
    throw std::invalid_argument(
        fmt::format("excitation.cell must be >= 1; got {}.", excitation_cell + 1));
  }
  if (!(coherence_threshold >= 0.0 && coherence_threshold < 1.0)) {
    throw std::invalid_argument(fmt::format(
        "experiment.coherence_threshold must be in [0, 1); got {}.", coherence_threshold));
  }
  const size_t samples = digital::ExcitationSamples(excitation, digital.fs_hz);
  if (samples < static_cast<size_t>(welch.segment_length)) {
    throw std::invalid_argument(
        fmt::format("the record ({} samples) is shorter than one Welch segment ({}); raise "
                    "excitation.duration_s or lower estimation.segment_length.",
                    samples, welch.segment_length));
  }
  if (!(fc_hz > 0.0) || !(fc_hz < digital.fs_hz / 2)) {
    throw std::invalid_argument(
        fmt::format("experiment.fc_hz must be in (0, {}) Hz (below Nyquist); got {}.",
                    digital.fs_hz / 2, fc_hz));
  }
}

beam::BeamSpec ExperimentBeamSpec(beam::BeamSpec spec, double fs_hz) {
  if (!spec.modes.count) {
    spec.modes.frequency_of_interest_hz = std::max(spec.modes.frequency_of_interest_hz, fs_hz);
  }
  return spec;
}

FrfComparison CompareFrf(const Eigen::MatrixXcd& estimated, const Eigen::MatrixXcd& predicted,
                         const Eigen::MatrixXd& coherence, int column, double threshold) {
  FrfComparison c;
  c.band_bins = static_cast<int>(estimated.rows());
  double sum = 0.0;
  for (Eigen::Index f = 0; f < estimated.rows(); ++f) {
    if (!(coherence(f, column) > threshold)) continue;
    const double e = Db(estimated(f, column) / predicted(f, column));
    if (!std::isfinite(e)) continue;
    ++c.coherent_bins;
    sum += e * e;
    c.max_db_error = std::max(c.max_db_error, std::abs(e));
  }
  c.rms_db_error = c.coherent_bins > 0 ? std::sqrt(sum / c.coherent_bins) : 0.0;
  return c;
}

namespace {

// Column k of `r` over column e.
Eigen::MatrixXcd Ratios(const Eigen::MatrixXcd& r, int e) {
  Eigen::MatrixXcd out(r.rows(), r.cols());
  for (Eigen::Index k = 0; k < r.cols(); ++k) out.col(k) = r.col(k).cwiseQuotient(r.col(e));
  return out;
}

// Attenuation metrics of `closed` against `open` at fc when the window fits the band.
analysis::BandgapMetrics BandMetrics(const Eigen::VectorXd& f_hz, const Eigen::VectorXcd& open,
                                     const Eigen::VectorXcd& closed, double fc_hz) {
  analysis::BandgapOptions bo;
  bo.fc_hz = fc_hz;
  if (!(fc_hz * bo.window_lo >= f_hz(0) && fc_hz * bo.window_hi <= f_hz(f_hz.size() - 1)))
    return {};
  return analysis::ComputeBandgapMetrics(f_hz, analysis::AttenuationDb(open, closed), bo);
}

// The predictions with the actuator excited: x_k/x_e of the digital loop, the continuous loop
// and the sampled plant with the continuous laws (without and with the delay).
struct Predictions {
  Eigen::MatrixXcd digital, continuous, open_loop, open_loop_digital, held, lagged;
};

Predictions PredictActuator(const lti::Plant& plant, const control::ControllerBank& bank,
                            const digital::SampledLoop& loop,
                            const std::vector<digital::Biquad>& implemented, int delay,
                            const lti::FrequencyGrid& grid, int e) {
  const int n = plant.num_cells(), B = grid.size();
  const double fs = loop.spec().fs_hz;
  Predictions p;
  p.digital =
      digital::PredictDigitalTransmissibility(loop.kernel(), implemented, delay, grid, e).ratio;
  const lti::FrequencyResponse G = plant.LoopResponse(grid);
  p.continuous = analysis::ClosedLoopTransmissibility(G, bank, e).ratio;
  p.open_loop = analysis::OpenLoopTransmissibility(G, e).ratio;
  lti::FrequencyResponse Gd(grid, n, n);
  for (int f = 0; f < B; ++f) Gd.Matrix(f) = loop.kernel().Response(grid.omega()(f));
  const Eigen::MatrixXcd c = bank.Evaluate(grid);
  Eigen::MatrixXcd lagged = c;
  for (int f = 0; f < B; ++f) lagged.row(f) *= std::polar(1.0, -grid.omega()(f) * delay / fs);
  p.held = analysis::ClosedLoopTransmissibility(Gd, c, e).ratio;
  p.lagged = analysis::ClosedLoopTransmissibility(Gd, lagged, e).ratio;
  p.open_loop_digital = analysis::OpenLoopTransmissibility(Gd, e).ratio;
  return p;
}

// The same with the base excited (sensors over sensor e), and the tip/base predictions.
Predictions PredictBase(const lti::Plant& plant, const control::ControllerBank& bank,
                        const digital::SampledLoop& loop,
                        const std::vector<digital::Biquad>& implemented, int delay,
                        const lti::FrequencyGrid& grid, int e, TipResult* tip) {
  const int n = plant.num_cells(), B = grid.size();
  const double fs = loop.spec().fs_hz;
  const Eigen::MatrixXcd zero = Eigen::MatrixXcd::Zero(B, n);
  const Eigen::MatrixXcd c = bank.Evaluate(grid);
  Eigen::MatrixXcd lagged = c;
  for (int f = 0; f < B; ++f) lagged.row(f) *= std::polar(1.0, -grid.omega()(f) * delay / fs);
  const std::vector<analysis::BaseResponse> d = digital::PredictDigitalBaseResponses(
      loop, grid, {digital::DigitalLoopGains(implemented, fs, delay, grid), zero, c, lagged});
  const analysis::BaseResponse &digital = d[0], &open_digital = d[1], &held = d[2], &late = d[3];
  const lti::FrequencyResponse W = digital::WidenedBasePlant(plant).LoopResponse(grid);
  const analysis::BaseResponse continuous = analysis::ClosedLoopBaseResponse(W, c);
  const analysis::BaseResponse open = analysis::ClosedLoopBaseResponse(W, zero);
  tip->digital = digital.tip;
  tip->open_loop_digital = open_digital.tip;
  tip->continuous = continuous.tip;
  tip->open_loop = open.tip;
  Predictions p;
  p.digital = Ratios(digital.sensors, e);
  p.continuous = Ratios(continuous.sensors, e);
  p.open_loop = Ratios(open.sensors, e);
  p.open_loop_digital = Ratios(open_digital.sensors, e);
  p.held = Ratios(held.sensors, e);
  p.lagged = Ratios(late.sensors, e);
  return p;
}

}  // namespace

ExperimentResult RunExperiment(const lti::Plant& plant, const control::ControllerBank& bank,
                               const ExperimentSpec& spec) {
  spec.Validate();
  const int n = plant.num_cells(), e = spec.excitation_cell;
  if (e >= n) {
    throw std::invalid_argument(fmt::format("excitation.cell must be in 1…{}; got {}.", n, e + 1));
  }
  const bool base = spec.excitation.input == digital::ExcitationInput::kBase;
  const int M = spec.accelerometers.steps_per_loop_sample();
  const double fs = spec.digital.fs_hz;
  const digital::SampledLoop loop = base ? digital::SampledLoop(plant, bank, spec.digital, M)
                                         : digital::SampledLoop(plant, bank, spec.digital);
  ExperimentResult r;
  r.quantization = loop.quantization();
  const std::vector<digital::Biquad> implemented = loop.implemented_biquads();
  const int delay = spec.digital.delay_samples;
  r.stability = digital::AnalyzeDigitalStability(loop.kernel(), implemented, delay);
  if (!r.stable()) return r;

  // The experiment.
  digital::SimulationOptions options;
  options.excitation_cell = e;
  options.sensor_noise_rms_v = spec.excitation.sensor_noise_rms_v;
  options.noise_seed = spec.excitation.seed + 1;
  options.record_commands = spec.record_commands;
  if (base) {
    // The shaker's acceleration at the plant's step, whole loop samples.
    std::vector<double> a = digital::GenerateExcitation(spec.excitation, M * fs);
    a.resize(a.size() / M * M);
    r.tip.emplace();
    loop.RunBase(a, spec.accelerometers, options, &r.record, &r.tip->readings);
  } else {
    r.record = loop.Run(digital::GenerateExcitation(spec.excitation, fs), options);
  }
  if (static_cast<int>(r.record.injected.size()) < spec.welch.segment_length) {
    throw std::invalid_argument(
        fmt::format("the record ({} samples) is shorter than one Welch segment ({}); raise "
                    "excitation.duration_s or lower the segment length.",
                    r.record.injected.size(), spec.welch.segment_length));
  }
  std::vector<std::span<const double>> outputs;
  for (const std::vector<double>& y : r.record.sensors) outputs.emplace_back(y);
  r.estimate = EstimateH1(r.record.injected, outputs, fs, spec.welch);

  // The band's bins.
  std::vector<int> bins;
  for (Eigen::Index k = 0; k < r.estimate.f_hz.size(); ++k) {
    const double f = r.estimate.f_hz(k);
    if (f >= spec.excitation.f_lo_hz && f <= spec.excitation.f_hi_hz) bins.push_back(int(k));
  }
  if (bins.empty()) {
    throw std::invalid_argument(fmt::format(
        "no estimate bin lies in the excitation band {}–{} Hz (bin spacing {} Hz).",
        spec.excitation.f_lo_hz, spec.excitation.f_hi_hz, fs / spec.welch.segment_length));
  }
  const int B = static_cast<int>(bins.size());
  r.f_hz.resize(B);
  r.estimated.resize(B, n);
  r.coherence.resize(B, n);
  for (int b = 0; b < B; ++b) {
    const int k = bins[b];
    r.f_hz(b) = r.estimate.f_hz(k);
    for (int i = 0; i < n; ++i) {
      r.estimated(b, i) = r.estimate.H(k, i) / r.estimate.H(k, e);
      r.coherence(b, i) = std::min(r.estimate.coherence(k, i), r.estimate.coherence(k, e));
    }
  }

  // The predictions on the same bins.
  const lti::FrequencyGrid grid = lti::FrequencyGrid::FromHz(r.f_hz);
  const Predictions p = base ? PredictBase(plant, bank, loop, implemented, delay, grid, e, &*r.tip)
                             : PredictActuator(plant, bank, loop, implemented, delay, grid, e);
  r.digital = p.digital;
  r.continuous = p.continuous;
  r.open_loop = p.open_loop;
  r.open_loop_digital = p.open_loop_digital;

  // Comparisons on the last cell (the end-to-end ratio), or the first if cell n is the
  // reference.
  const int last = e == n - 1 ? 0 : n - 1;
  r.end_to_end = CompareFrf(r.estimated, r.digital, r.coherence, last, spec.coherence_threshold);
  r.against_continuous =
      CompareFrf(r.estimated, r.continuous, r.coherence, last, spec.coherence_threshold);

  // What the implementation costs.
  DigitalCost& cost = r.cost;
  cost.digital_vs_continuous_db = MaxDbDifference(r.digital, r.continuous, last);
  cost.plant_sampling_db = MaxDbDifference(r.open_loop_digital, r.open_loop, last);
  cost.delay_effect_db = MaxDbDifference(p.lagged, p.held, last);
  cost.digital_vs_delayed_db = MaxDbDifference(r.digital, p.lagged, last);
  cost.digital_bandgap =
      BandMetrics(r.f_hz, r.open_loop_digital.col(last), r.digital.col(last), spec.fc_hz);
  cost.continuous_bandgap =
      BandMetrics(r.f_hz, r.open_loop.col(last), r.continuous.col(last), spec.fc_hz);
  cost.digital_gain_scale_limit = r.stability.gain_scale_limit;
  cost.digital_limit_status = r.stability.limit_status;
  const control::GainLimit continuous = control::FindGainLimit(plant, bank);
  cost.continuous_gain_scale_limit = continuous.scale_limit;
  cost.continuous_limit_status = continuous.status;

  if (base) {
    // The tip/base transmissibility from the two accelerometers, on the same bins.
    TipResult& t = *r.tip;
    WelchOptions welch = spec.welch;
    welch.segment_length *= spec.accelerometers.rate_multiple;
    const std::vector<const std::vector<double>*> tip_out = {&t.readings.tip};
    t.estimate = EstimateH1(t.readings.base, tip_out, t.readings.fs_hz, welch);
    t.estimated.resize(B);
    t.coherence.resize(B);
    for (int b = 0; b < B; ++b) {
      t.estimated(b) = t.estimate.H(bins[b], 0);
      t.coherence(b) = t.estimate.coherence(bins[b], 0);
    }
    t.end_to_end = CompareFrf(t.estimated, t.digital, t.coherence, 0, spec.coherence_threshold);
    t.against_continuous =
        CompareFrf(t.estimated, t.continuous, t.coherence, 0, spec.coherence_threshold);
    t.digital_vs_continuous_db = MaxDbDifference(t.digital, t.continuous, 0);
    t.digital_bandgap = BandMetrics(r.f_hz, t.open_loop_digital, t.digital, spec.fc_hz);
    t.continuous_bandgap = BandMetrics(r.f_hz, t.open_loop, t.continuous, spec.fc_hz);
  }
  return r;
}

}  // namespace metabeam::sysid
