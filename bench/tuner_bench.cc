// The tuner's work per request (study::Tuner, what `metabeam serve` answers POST /api/evaluate
// with) on the seed project: 4000 frequencies, 7 cells, the verdict, the gain limit, the curves,
// the metrics and the JSON text. The baseline in the same run is the curve alone by the
// command's full solve on the kept response.
//
//   tuner_bench [google-benchmark flags]

#include <benchmark/benchmark.h>

#include <string>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/control/stability.h"
#include "metabeam/io/project.h"
#include "metabeam/study/tuner.h"

namespace {

using namespace metabeam;

const study::Tuner& Seed() {
  static const study::Tuner t(io::ReadProject(METABEAM_SOURCE_DIR "/examples/seed.toml"));
  return t;
}

nlohmann::json Request(double gain) { return {{"fc_hz", 500.0}, {"zeta", 0.1}, {"gain", gain}}; }

// A drag of the gain slider: each request a slightly different gain.
void BM_TunerEvaluate(benchmark::State& state) {
  const study::Tuner& t = Seed();
  int i = 0;
  for (auto _ : state) {
    const std::string body = t.Evaluate(t.Parse(Request(2.0 + 0.001 * (i++ % 1000)))).dump();
    benchmark::DoNotOptimize(body.data());
  }
}
BENCHMARK(BM_TunerEvaluate)->Unit(benchmark::kMillisecond);

// Its parts: the verdict (closed-loop eigenvalues), the gain limit, the curve by the full solve.
void BM_TunerStability(benchmark::State& state) {
  const study::Tuner& t = Seed();
  const control::ControllerBank bank = t.Bank(t.Parse(Request(2.0)));
  for (auto _ : state)
    benchmark::DoNotOptimize(control::AnalyzeStability(t.setup().loaded.plant, bank).stable);
}
BENCHMARK(BM_TunerStability)->Unit(benchmark::kMillisecond);

void BM_TunerGainLimit(benchmark::State& state) {
  const study::Tuner& t = Seed();
  const control::ControllerBank bank = t.Bank(t.Parse(Request(2.0)));
  for (auto _ : state)
    benchmark::DoNotOptimize(control::FindGainLimit(t.setup().loaded.plant, bank).scale_limit);
}
BENCHMARK(BM_TunerGainLimit)->Unit(benchmark::kMillisecond);

void BM_TunerCurveFullSolve(benchmark::State& state) {
  const study::Tuner& t = Seed();
  const control::ControllerBank bank = t.Bank(t.Parse(Request(2.0)));
  const lti::FrequencyResponse G = t.setup().loaded.plant.LoopResponse(t.setup().evaluator->grid());
  for (auto _ : state) {
    benchmark::DoNotOptimize(analysis::ClosedLoopTransmissibility(G, bank).ratio.data());
  }
}
BENCHMARK(BM_TunerCurveFullSolve)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
