// `metabeam run` on a measured plant: examples/rig.toml (a 7×7 open-loop FRF at 3000
// frequencies, no model, four design targets, the measured closed loop against its prediction)
// read, analysed and written as a report, as the command does. Beside it, as the baseline
// measured in the same run, the same on the seed beam model (examples/seed.toml, without the
// sampled-data experiment, which a measured plant without a model skips).
//
// Target (release build): the rig's run under 5 s. After the run a summary prints the medians,
// the ratio to the baseline, and exits 1 if the run takes more than twice the target.

#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "bench_summary.h"
#include "metabeam/io/project.h"
#include "metabeam/report/report.h"
#include "metabeam/study/run.h"

namespace {

using namespace metabeam;

constexpr double kTargetSeconds = 5.0;

// The whole job: project, study, report (into a folder of the system's temporary directory).
void RunProject(benchmark::State& state, const std::string& relative) {
  const std::string path = std::string(METABEAM_SOURCE_DIR) + "/" + relative;
  const std::string plotly = report::LoadPlotlyJs();
  const std::filesystem::path out =
      std::filesystem::temp_directory_path() /
      fmt::format("metabeam_rig_bench_{}_{}", std::filesystem::path(relative).stem().string(),
                  ::getpid());
  study::StudyOptions options;
  options.experiment = false;
  double seconds = 0.0;
  for (auto _ : state) {
    const io::Project project = io::ReadProject(path);
    const study::Study s = study::RunStudy(project, options);
    seconds = report::WriteReport(s, out.string(), plotly).seconds;
    benchmark::DoNotOptimize(seconds);
  }
  std::filesystem::remove_all(out);
  state.counters["report_s"] = seconds;
}

void BM_RunRig(benchmark::State& state) { RunProject(state, "examples/rig.toml"); }
BENCHMARK(BM_RunRig)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

void BM_RunSeedWithoutExperiment(benchmark::State& state) {
  RunProject(state, "examples/seed.toml");
}
BENCHMARK(BM_RunSeedWithoutExperiment)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

}  // namespace

int main(int argc, char** argv) {
  bench::RecordingReporter reporter;
  if (!bench::RunBenchmarks(&argc, argv, reporter)) return 2;
  const auto& t = reporter.times;
  auto real = [&](const std::string& name) {
    auto it = t.find(name);
    return it == t.end() ? 0.0 : it->second.real;
  };
  const double rig = real("BM_RunRig"), seed = real("BM_RunSeedWithoutExperiment");
  fmt::print("\nSummary (median wall time of project, study and report):\n");
  if (rig > 0.0) {
    fmt::print("  run examples/rig.toml (measured)   {:8.3f} s   target {:.0f} s   {}\n", rig,
               kTargetSeconds, rig <= kTargetSeconds ? "ok" : "over");
  }
  if (seed > 0.0) {
    fmt::print("  run examples/seed.toml (twin)      {:8.3f} s   (baseline)\n", seed);
    if (rig > 0.0) fmt::print("  rig / baseline                     {:8.2f}×\n", rig / seed);
  }
  if (rig > bench::kTargetSlack * kTargetSeconds) {
    fmt::print(stderr, "rig_bench: the rig's run is more than {}x over its target\n",
               bench::kTargetSlack);
    return 1;
  }
  return 0;
}
