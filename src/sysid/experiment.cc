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

ExperimentResult RunExperiment(const lti::Plant& plant, const control::ControllerBank& bank,
                               const ExperimentSpec& spec) {
  spec.Validate();
  const int n = plant.num_cells(), e = spec.excitation_cell;
  if (e >= n) {
    throw std::invalid_argument(fmt::format("excitation.cell must be in 1…{}; got {}.", n, e + 1));
  }
  const double fs = spec.digital.fs_hz;
  const digital::SampledLoop loop(plant, bank, spec.digital);
  ExperimentResult r;
  r.quantization = loop.quantization();
  const std::vector<digital::Biquad> implemented = loop.implemented_biquads();
  const int delay = spec.digital.delay_samples;
  r.stability = digital::AnalyzeDigitalStability(loop.kernel(), implemented, delay);
  if (!r.stable()) return r;

  // The experiment.
  const std::vector<double> d = digital::GenerateExcitation(spec.excitation, fs);
  if (static_cast<int>(d.size()) < spec.welch.segment_length) {
    throw std::invalid_argument(
        fmt::format("the record ({} samples) is shorter than one Welch segment ({}); raise "
                    "excitation.duration_s or lower the segment length.",
                    d.size(), spec.welch.segment_length));
  }
  digital::SimulationOptions options;
  options.excitation_cell = e;
  options.sensor_noise_rms_v = spec.excitation.sensor_noise_rms_v;
  options.noise_seed = spec.excitation.seed + 1;
  options.record_commands = spec.record_commands;
  r.record = loop.Run(d, options);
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
  const analysis::Transmissibility td =
      digital::PredictDigitalTransmissibility(loop.kernel(), implemented, delay, grid, e);
  const lti::FrequencyResponse G = plant.LoopResponse(grid);
  const analysis::Transmissibility tc = analysis::ClosedLoopTransmissibility(G, bank, e);
  const analysis::Transmissibility to = analysis::OpenLoopTransmissibility(G, e);
  // The sampled plant with the continuous laws, without and with the delay.
  lti::FrequencyResponse Gd(grid, n, n);
  for (int f = 0; f < B; ++f) Gd.Matrix(f) = loop.kernel().Response(grid.omega()(f));
  const Eigen::MatrixXcd c = bank.Evaluate(grid);
  Eigen::MatrixXcd lagged = c;
  for (int f = 0; f < B; ++f) lagged.row(f) *= std::polar(1.0, -grid.omega()(f) * delay / fs);
  const analysis::Transmissibility th = analysis::ClosedLoopTransmissibility(Gd, c, e);
  const analysis::Transmissibility tl = analysis::ClosedLoopTransmissibility(Gd, lagged, e);
  const analysis::Transmissibility tod = analysis::OpenLoopTransmissibility(Gd, e);
  r.digital = td.ratio;
  r.continuous = tc.ratio;
  r.open_loop = to.ratio;
  r.open_loop_digital = tod.ratio;

  // Comparisons on the last cell (the end-to-end ratio), or the first if cell n is excited.
  const int last = e == n - 1 ? 0 : n - 1;
  r.end_to_end = CompareFrf(r.estimated, r.digital, r.coherence, last, spec.coherence_threshold);
  r.against_continuous =
      CompareFrf(r.estimated, r.continuous, r.coherence, last, spec.coherence_threshold);

  // What the implementation costs.
  DigitalCost& cost = r.cost;
  cost.digital_vs_continuous_db = MaxDbDifference(r.digital, r.continuous, last);
  cost.plant_sampling_db = MaxDbDifference(r.open_loop_digital, r.open_loop, last);
  cost.delay_effect_db = MaxDbDifference(tl.ratio, th.ratio, last);
  cost.digital_vs_delayed_db = MaxDbDifference(r.digital, tl.ratio, last);
  analysis::BandgapOptions bo;
  bo.fc_hz = spec.fc_hz;
  if (spec.fc_hz * bo.window_lo >= r.f_hz(0) && spec.fc_hz * bo.window_hi <= r.f_hz(B - 1)) {
    cost.digital_bandgap = analysis::ComputeBandgapMetrics(
        r.f_hz, analysis::AttenuationDb(r.open_loop_digital.col(last), r.digital.col(last)), bo);
    cost.continuous_bandgap = analysis::ComputeBandgapMetrics(
        r.f_hz, analysis::AttenuationDb(r.open_loop.col(last), r.continuous.col(last)), bo);
  }
  cost.digital_gain_scale_limit = r.stability.gain_scale_limit;
  cost.digital_limit_status = r.stability.limit_status;
  const control::GainLimit continuous = control::FindGainLimit(plant, bank);
  cost.continuous_gain_scale_limit = continuous.scale_limit;
  cost.continuous_limit_status = continuous.status;
  return r;
}

}  // namespace metabeam::sysid
