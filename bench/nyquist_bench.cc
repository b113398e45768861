// The gain limit of a loop known only by its frequency response (control::FindNyquistGainLimit)
// on the seed twin's 7×7 loop FRF at 3000 logarithmic frequencies from 0.01 Hz to 20 kHz, f_c =
// 500 Hz, ζ = 0.1; beside it, as the baseline measured in the same run, the eigenvalue route on
// the twin's state space (control::FindGainLimit), and the verdict alone (NyquistStability).
//
// Target (release build): the data route's limit under 50 ms. After the run a summary prints
// the medians, the ratio to the baseline, and exits 1 if the limit takes more than twice the
// target.

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <string>
#include <vector>

#include "bench_summary.h"
#include "metabeam/beam/twin.h"
#include "metabeam/control/loop_plant.h"
#include "metabeam/control/nyquist.h"
#include "metabeam/control/resonant_bank.h"
#include "metabeam/control/stability.h"

namespace {

using namespace metabeam;

constexpr double kTargetSeconds = 0.050;

const beam::Twin& Twin() {
  static const beam::Twin twin = beam::BuildTwin(beam::BeamSpec::Seed());
  return twin;
}

const lti::FrequencyResponse& Loop() {
  static const lti::FrequencyResponse loop =
      Twin().plant.LoopResponse(lti::FrequencyGrid::LogarithmicHz(0.01, 2e4, 3000));
  return loop;
}

control::ControllerBank Bank() {
  control::ResonantBankSpec spec;
  spec.fc_hz = 500.0;
  spec.zeta = 0.1;
  return control::MakeResonantBank(Twin().plant, spec);
}

void BM_NyquistGainLimit(benchmark::State& state) {
  const control::ControllerBank bank = Bank();
  double scale = 0.0;
  for (auto _ : state) {
    scale = control::FindNyquistGainLimit(Loop(), bank).scale_limit;
    benchmark::DoNotOptimize(scale);
  }
  state.counters["scale_limit"] = scale;
  state.counters["frequencies"] = Loop().num_frequencies();
}
BENCHMARK(BM_NyquistGainLimit)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_NyquistVerdict(benchmark::State& state) {
  const control::ControllerBank bank = Bank();
  bool stable = false;
  for (auto _ : state) {
    stable = control::NyquistStability(Loop(), bank).stable;
    benchmark::DoNotOptimize(stable);
  }
  state.counters["stable"] = stable;
}
BENCHMARK(BM_NyquistVerdict)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same limit through a measured plant (control::LoopPlant), as `run` and `stability --frf`
// compute it: the eigenvalues of G diag(σ g) are kept per gain direction, so after the first
// call a bank of identical laws costs the loci's tracking only.
void BM_MeasuredPlantGainLimit(benchmark::State& state) {
  const control::ControllerBank bank = Bank();
  const control::LoopPlant plant =
      control::LoopPlant::Measured(Loop(), Twin().plant.QuasiStaticLoopGain(), {}, "seed twin");
  double scale = 0.0;
  for (auto _ : state) {
    scale = control::FindGainLimit(plant, bank).scale_limit;
    benchmark::DoNotOptimize(scale);
  }
  state.counters["scale_limit"] = scale;
}
BENCHMARK(BM_MeasuredPlantGainLimit)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_EigenvalueGainLimit(benchmark::State& state) {
  const control::ControllerBank bank = Bank();
  double scale = 0.0;
  for (auto _ : state) {
    scale = control::FindGainLimit(Twin().plant, bank).scale_limit;
    benchmark::DoNotOptimize(scale);
  }
  state.counters["scale_limit"] = scale;
}
BENCHMARK(BM_EigenvalueGainLimit)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  bench::RecordingReporter reporter;
  if (!bench::RunBenchmarks(&argc, argv, reporter)) return 2;
  const auto& t = reporter.times;
  auto real = [&](const std::string& name) {
    auto it = t.find(name);
    return it == t.end() ? 0.0 : it->second.real;
  };
  const double data = real("BM_NyquistGainLimit"), verdict = real("BM_NyquistVerdict");
  const double eigen = real("BM_EigenvalueGainLimit");
  fmt::print("\nSummary (median wall time; seed twin, 7×7 loop FRF at 3000 frequencies):\n");
  if (data > 0.0) {
    fmt::print("  gain limit from the FRF (Nyquist)  {:8.2f} ms   target {:.0f} ms   {}\n",
               1e3 * data, 1e3 * kTargetSeconds, data <= kTargetSeconds ? "ok" : "over");
  }
  if (verdict > 0.0) fmt::print("  verdict from the FRF (Nyquist)     {:8.2f} ms\n", 1e3 * verdict);
  if (const double kept = real("BM_MeasuredPlantGainLimit"); kept > 0.0)
    fmt::print("  gain limit, measured plant (kept)  {:8.2f} ms\n", 1e3 * kept);
  if (eigen > 0.0) {
    fmt::print("  gain limit from the eigenvalues    {:8.2f} ms   (baseline)\n", 1e3 * eigen);
    if (data > 0.0) fmt::print("  baseline / data route              {:8.2f}×\n", eigen / data);
  }
  if (data > bench::kTargetSlack * kTargetSeconds) {
    fmt::print(stderr,
               "nyquist_bench: the gain limit from the FRF is more than {}x over its "
               "target\n",
               bench::kTargetSlack);
    return 1;
  }
  return 0;
}
