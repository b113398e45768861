// Identification: vector fitting of the seed twin's 7×7 loop response (docs/theory.md §9).
//
//   identify_bench [google-benchmark flags]    e.g. --benchmark_repetitions=5
//
// The data: the seed twin's loop response Va1..Va7 → Vs1..Vs7 on 2000 log-spaced points over the
// analysis band 1 Hz–2 kHz (49 entries × 2000 frequencies).
//
// - BM_VectorFitSeedTwin40: 40 poles, uniform weights, exact data: the target case (2 s). Every
//   entry shares the QR of the basis, and each relocation costs 49 projections and QRs of
//   4000 × 41 matrices.
// - BM_VectorFitSeedTwinNoisy24: the identification test's case, for information: 24 poles,
//   1 % complex noise, 1/|G| weights and symmetric residues (one QR of 4000 × 51 per entry and
//   relocation, and more relocations, as noisy data converge slowly).
//
// After the run a table gives each benchmark's median wall-clock time (the single run's without
// --benchmark_repetitions) beside its target. The exit status is 1 if a time exceeds twice its
// target: a regression, not the noise of a shared VM. The entries are split over OpenMP threads
// (OMP_NUM_THREADS); Eigen itself is single-threaded (EIGEN_DONT_PARALLELIZE).

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <complex>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "bench_summary.h"
#include "metabeam/beam/twin.h"
#include "metabeam/lti/frequency_grid.h"
#include "metabeam/sysid/vector_fit.h"

namespace {

using namespace metabeam;

constexpr int kFrequencies = 2000;
constexpr int kTargetOrder = 40;
constexpr int kNoisyOrder = 24;
constexpr double kNoiseLevel = 0.01;

// Wall-clock targets, s.
const std::map<std::string, double> kTargets = {
    {"BM_VectorFitSeedTwin40", 2.0},
};

struct SeedData {
  lti::FrequencyResponse exact, noisy;

  static const SeedData& Get() {
    static const SeedData d = Make();
    return d;
  }
  static SeedData Make() {
    const beam::Twin twin = beam::BuildTwin(beam::BeamSpec::Seed());
    SeedData d;
    d.exact = twin.plant.LoopResponse(lti::FrequencyGrid::LogarithmicHz(1.0, 2000.0, kFrequencies));
    d.noisy = d.exact;
    std::mt19937 rng(2024);
    std::normal_distribution<double> normal;
    const double sigma = kNoiseLevel / std::sqrt(2.0);
    for (int k = 0; k < d.noisy.num_frequencies(); ++k)
      for (int j = 0; j < d.noisy.num_inputs(); ++j)
        for (int i = 0; i < d.noisy.num_outputs(); ++i)
          d.noisy(k, i, j) *= std::complex<double>(1.0 + sigma * normal(rng), sigma * normal(rng));
    return d;
  }
};

// The benchmark loop, with the fit's outcome as counters.
void Fit(benchmark::State& state, const lti::FrequencyResponse& data,
         const sysid::VectorFitOptions& options) {
  sysid::VectorFitReport report;
  int states = 0;
  for (auto _ : state) {
    sysid::VectorFitResult fit = sysid::VectorFit(data, options);
    benchmark::DoNotOptimize(fit.model.poles.data());
    states = fit.plant.state_space().num_states();
    report = std::move(fit.report);
  }
  state.counters["order"] = report.order;
  state.counters["iterations"] = report.iterations;
  state.counters["states"] = states;
  state.counters["worst_rms_rel_error"] = report.worst_rms_rel_error;
  state.counters["converged"] = report.converged() ? 1 : 0;
}

void BM_VectorFitSeedTwin40(benchmark::State& state) {
  sysid::VectorFitOptions options;
  options.order = kTargetOrder;
  Fit(state, SeedData::Get().exact, options);
}
BENCHMARK(BM_VectorFitSeedTwin40)->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_VectorFitSeedTwinNoisy24(benchmark::State& state) {
  sysid::VectorFitOptions options;
  options.order = kNoisyOrder;
  options.weight = sysid::FitWeight::kInverseMagnitude;
  options.symmetric = true;
  Fit(state, SeedData::Get().noisy, options);
}
BENCHMARK(BM_VectorFitSeedTwinNoisy24)->UseRealTime()->Unit(benchmark::kMillisecond);

std::string Seconds(double seconds) { return fmt::format("{:.3f} s", seconds); }

}  // namespace

int main(int argc, char** argv) {
  bench::RecordingReporter reporter;
  if (!RunBenchmarks(&argc, argv, reporter)) return 2;

  fmt::print(
      "\nSummary (per fit of 7×7×{}, median of the repetitions where there were any; targets "
      "are on wall clock):\n",
      kFrequencies);
  fmt::print("  {:<28} {:>10} {:>10} {:>10} {:>7} {:>11} {:>7}\n", "benchmark", "wall", "cpu",
             "target", "status", "worst err", "relocs");
  int missed = 0;
  for (const auto& [name, timing] : reporter.times) {
    const std::string kind = reporter.medians.count(name) ? "" : " (1 run)";
    const bench::TargetCheck check = bench::CheckTarget(kTargets, name, timing.real);
    missed += check.missed ? 1 : 0;
    fmt::print("  {:<28} {:>10} {:>10} {:>10} {:>7} {:>11.2e} {:>7}{}\n", name,
               Seconds(timing.real), Seconds(timing.cpu),
               check.has_target ? Seconds(check.limit) : "-", check.status,
               timing.Counter("worst_rms_rel_error"),
               static_cast<int>(timing.Counter("iterations")), kind);
  }
  if (missed > 0) {
    fmt::print(stderr, "identify_bench: {} benchmark(s) more than {}x over their target\n", missed,
               bench::kTargetSlack);
    return 1;
  }
  return 0;
}
