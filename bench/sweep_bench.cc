// Sweep throughput: 100 gains × 10 dampings on the seed twin at 2000 frequencies, with the
// stability verdict, the gain limit per damping and the strain and tip bandgap metrics of every
// point (analysis::RunSweep), on 1 and 2 threads.
//
// Target (release build): under 0.5 s on 2 threads. After the run a summary prints the medians,
// the 2-thread scaling, and exits 1 if the 2-thread median exceeds twice the target.

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "bench_summary.h"
#include "metabeam/analysis/sweep.h"
#include "metabeam/beam/twin.h"

namespace {

using namespace metabeam;

constexpr double kTargetSeconds = 0.5;

const analysis::DesignEvaluator& Evaluator() {
  static const beam::Twin twin = beam::BuildTwin(beam::BeamSpec::Seed());
  static const analysis::DesignEvaluator evaluator(
      twin.plant, lti::FrequencyGrid::LogarithmicHz(1.0, 2000.0, 2000));
  return evaluator;
}

analysis::SweepSpec Spec() {
  analysis::SweepSpec spec;
  for (int k = 0; k < 100; ++k) spec.gains.push_back(0.1 + 11.9 * k / 99.0);  // across the limit
  for (int k = 0; k < 10; ++k) spec.zetas.push_back(0.02 + 0.48 * k / 9.0);
  spec.fcs_hz = {500.0};
  spec.signs = -Eigen::VectorXd::Ones(7);
  return spec;
}

void BM_Sweep100x10(benchmark::State& state) {
  const analysis::DesignEvaluator& ev = Evaluator();
  const analysis::SweepSpec spec = Spec();
  const int threads = static_cast<int>(state.range(0));
  int stable = 0;
  for (auto _ : state) {
    const auto points = analysis::RunSweep(ev, spec, threads);
    stable = static_cast<int>(
        std::count_if(points.begin(), points.end(), [](const auto& p) { return p.result.stable; }));
    benchmark::DoNotOptimize(points.data());
  }
  state.counters["points"] = 1000;
  state.counters["stable"] = stable;
  state.counters["frequencies"] = 2000;
}
BENCHMARK(BM_Sweep100x10)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// Keeps the median wall time (or the single run's) of each benchmark.
class MedianReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      const std::string name = r.benchmark_name();
      const bool median = r.aggregate_name == "median";
      if (r.run_type == Run::RT_Iteration && !seconds.count(name)) {
        seconds[name] = r.GetAdjustedRealTime() / 1e3;
      } else if (median) {
        seconds[name.substr(0, name.rfind('_'))] = r.GetAdjustedRealTime() / 1e3;
      }
    }
    ConsoleReporter::ReportRuns(runs);
  }
  std::map<std::string, double> seconds;
};

}  // namespace

int main(int argc, char** argv) {
  MedianReporter reporter;
  if (!bench::RunBenchmarks(&argc, argv, reporter)) return 2;
  const double one = reporter.seconds["BM_Sweep100x10/1/real_time"];
  const double two = reporter.seconds["BM_Sweep100x10/2/real_time"];
  fmt::print("\nSummary (median wall time of 1000 sweep points at 2000 frequencies):\n");
  fmt::print("  1 thread   {:8.3f} s\n", one);
  fmt::print("  2 threads  {:8.3f} s   target {:.1f} s   {}\n", two, kTargetSeconds,
             two <= kTargetSeconds ? "ok" : "over");
  if (one > 0 && two > 0) fmt::print("  scaling    {:8.2f}x\n", one / two);
  if (two > 2 * kTargetSeconds) {
    fmt::print(stderr, "sweep_bench: the 2-thread sweep is more than 2x over its target\n");
    return 1;
  }
  return 0;
}
