// `metabeam calibrate` at the seed's size: examples/seed.toml calibrated against the example
// rig's measured 7×7 open-loop FRF (examples/rig/open_loop.uff, 3000 frequencies) with the
// default free set (17 parameters), reading the file included, as the command does. Beside it,
// measured in the same run, the baselines: one twin evaluation (the seed's twin built and its
// loop response computed on the measured grid, what one derivative column costs) and the
// reading of the measured file.
//
// Target (release build, 2 cores): the calibration under 10 s. After the run a summary prints
// the medians, the twin evaluations, the calibration's time in units of one twin evaluation,
// and exits 1 if the calibration takes more than twice the target.

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <string>

#include "bench_summary.h"
#include "metabeam/beam/twin.h"
#include "metabeam/io/frf_file.h"
#include "metabeam/io/project.h"
#include "metabeam/study/calibrate.h"

namespace {

using namespace metabeam;

constexpr double kTargetSeconds = 10.0;

std::string Source(const std::string& relative) {
  return std::string(METABEAM_SOURCE_DIR) + "/" + relative;
}

void BM_CalibrateSeedToRig(benchmark::State& state) {
  const io::Project project = io::ReadProject(Source("examples/seed.toml"));
  study::CalibrateRequest request;
  request.measured = Source("examples/rig/open_loop.uff");
  request.out = Source("examples/bench-calibrated.toml");  // anchors paths; nothing is written
  request.date = "2026-12-24";
  sysid::CalibrationResult last;
  for (auto _ : state) {
    study::Calibration c = study::CalibrateProject(project, request);
    benchmark::DoNotOptimize(c.text.data());
    last = std::move(c.result);
  }
  state.counters["twin_evaluations"] = static_cast<double>(last.twin_evaluations);
  state.counters["parameters"] = static_cast<double>(last.parameters.size());
  state.counters["iterations"] = last.iterations_modal + last.iterations;
  state.counters["sigma"] = last.sigma;
}
BENCHMARK(BM_CalibrateSeedToRig)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1)
    ->Repetitions(3);

// One twin evaluation: the seed's twin built and G(jω) on the measured grid.
void BM_TwinEvaluation(benchmark::State& state) {
  const beam::BeamSpec seed = beam::BeamSpec::Seed();
  const auto measured = io::ReadFrfFile(Source("examples/rig/open_loop.uff"));
  const lti::FrequencyGrid grid = measured.response.grid();
  for (auto _ : state) {
    const beam::Twin twin = beam::BuildTwin(seed);
    const lti::FrequencyResponse G = twin.plant.LoopResponse(grid);
    benchmark::DoNotOptimize(G(0, 0, 0));
  }
}
BENCHMARK(BM_TwinEvaluation)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ReadMeasured(benchmark::State& state) {
  for (auto _ : state) {
    const auto measured = io::ReadFrfFile(Source("examples/rig/open_loop.uff"));
    benchmark::DoNotOptimize(measured.response.num_frequencies());
  }
}
BENCHMARK(BM_ReadMeasured)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

}  // namespace

int main(int argc, char** argv) {
  bench::RecordingReporter reporter;
  if (!bench::RunBenchmarks(&argc, argv, reporter)) return 2;
  const auto& t = reporter.times;
  auto timing = [&](const std::string& name) {
    auto it = t.find(name);
    return it == t.end() ? bench::Timing{} : it->second;
  };
  const bench::Timing cal = timing("BM_CalibrateSeedToRig");
  const double twin = timing("BM_TwinEvaluation").real, read = timing("BM_ReadMeasured").real;
  fmt::print("\nSummary (median wall time):\n");
  if (cal.real > 0.0) {
    fmt::print("  calibrate seed → rig (default set)  {:8.3f} s   target {:.0f} s   {}\n", cal.real,
               kTargetSeconds, cal.real <= kTargetSeconds ? "ok" : "over");
    fmt::print("    {:.0f} parameters, {:.0f} iterations, {:.0f} twin evaluations, σ {:.4g}\n",
               cal.Counter("parameters"), cal.Counter("iterations"),
               cal.Counter("twin_evaluations"), cal.Counter("sigma"));
  }
  if (twin > 0.0) fmt::print("  one twin evaluation (baseline)      {:8.2f} ms\n", 1e3 * twin);
  if (read > 0.0) fmt::print("  reading open_loop.uff               {:8.2f} ms\n", 1e3 * read);
  if (cal.real > 0.0 && twin > 0.0) {
    fmt::print("  calibration / twin evaluation       {:8.0f}×  (it builds {:.0f} twins)\n",
               cal.real / twin, cal.Counter("twin_evaluations"));
  }
  if (cal.real > bench::kTargetSlack * kTargetSeconds) {
    fmt::print(stderr, "calibration_bench: the calibration is more than {}x over its target\n",
               bench::kTargetSlack);
    return 1;
  }
  return 0;
}
