#pragma once
// The run of the benchmark programs and the summary table they print after Google Benchmark's own
// output: each benchmark's median wall-clock time (the single run's without
// --benchmark_repetitions) beside its target.

#include <benchmark/benchmark.h>

#include <map>
#include <set>
#include <string>
#include <vector>

namespace metabeam::bench {

// A time counts as a regression only beyond this multiple of its target: a shared VM's noise
// stays below it.
constexpr double kTargetSlack = 2.0;

// Wall-clock and CPU time per iteration, s, and the run's user counters.
struct Timing {
  double real = 0.0, cpu = 0.0;
  std::map<std::string, double> counters;
  double Counter(const std::string& key) const {
    auto it = counters.find(key);
    return it == counters.end() ? 0.0 : it->second;
  }
};

// Keeps each benchmark's times for the summary: the median with --benchmark_repetitions,
// otherwise the single run.
class RecordingReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& run : runs) {
      if (run.error_occurred) continue;
      const std::string& name = run.run_name.function_name;
      const double unit = benchmark::GetTimeUnitMultiplier(run.time_unit);
      Timing timing{run.GetAdjustedRealTime() / unit, run.GetAdjustedCPUTime() / unit, {}};
      for (const auto& [key, counter] : run.counters) timing.counters[key] = counter.value;
      if (run.run_type == Run::RT_Aggregate && run.aggregate_name == "median") {
        times[name] = timing;
        medians.insert(name);
      } else if (run.run_type == Run::RT_Iteration && !medians.count(name)) {
        times[name] = timing;
      }
    }
    ConsoleReporter::ReportRuns(runs);
  }
  std::map<std::string, Timing> times;
  std::set<std::string> medians;
};

// A benchmark's time against its target: "ok" within it, "over" within kTargetSlack times it,
// else "MISSED"; no status without a target.
struct TargetCheck {
  bool has_target = false;
  double limit = 0.0;
  std::string status;
  bool missed = false;
};

inline TargetCheck CheckTarget(const std::map<std::string, double>& targets,
                               const std::string& name, double real_seconds) {
  TargetCheck c;
  auto it = targets.find(name);
  if (it == targets.end()) return c;
  c.has_target = true;
  c.limit = it->second;
  c.missed = real_seconds > kTargetSlack * c.limit;
  c.status = real_seconds <= c.limit ? "ok" : c.missed ? "MISSED" : "over";
  return c;
}

// Parses Google Benchmark's flags from the command line, runs the benchmarks they select with
// their results going to `reporter`, and shuts the library down. False, having run nothing, when
// an argument is not one of its flags (the caller exits with 2).
inline bool RunBenchmarks(int* argc, char** argv, benchmark::BenchmarkReporter& reporter) {
  benchmark::Initialize(argc, argv);
  if (benchmark::ReportUnrecognizedArguments(*argc, argv)) return false;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return true;
}

}  // namespace metabeam::bench
