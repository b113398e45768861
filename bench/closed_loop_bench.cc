// Closed-loop throughput on the seed plant (7 cells, 20 modes) at 2000 frequencies, and the same
// computation by GNU Octave's control package in the same run (bench/peers/).
//
//   closed_loop_bench [--peer-settings=N] [google-benchmark flags]
//
// One evaluation is one frequency × one controller setting, giving T = (I + G C)⁻¹ G e_1 for
// all sensors and the ratios x_k/x_1.

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <cstdio>
#include <cstring>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/analysis/closed_loop_engine.h"
#include "metabeam/io/plant_json.h"

namespace {

using namespace metabeam;

constexpr int kFrequencies = 2000;
constexpr int kSweepSettings = 64;
const char* kPlantPath = METABEAM_SOURCE_DIR "/examples/ideal_plant.json";

struct Fixture {
  lti::FrequencyResponse G;
  analysis::ClosedLoopEngine engine;
  // identical: one controller; common_law: per-cell gains, one ζ and f_c (the common-law eigen
  // route); per_cell: per-cell gains and ζ (the LU route).
  std::vector<control::ControllerBank> identical, common_law, per_cell;

  static const Fixture& Get() {
    static const Fixture f = Make();
    return f;
  }

  static Fixture Make() {
    const lti::Plant plant = io::ReadPlantJson(kPlantPath);
    lti::FrequencyResponse G =
        plant.LoopResponse(lti::FrequencyGrid::LogarithmicHz(1.0, 2000.0, kFrequencies));
    analysis::ClosedLoopEngine engine(G);
    std::vector<control::ControllerBank> identical, common_law, per_cell;
    const double wc = 2.0 * M_PI * 500.0;
    for (int s = 0; s < kSweepSettings; ++s) {
      const double g = 0.5 + 7.5 * s / (kSweepSettings - 1);
      identical.push_back(control::ControllerBank::Identical(7, {-1.0, g, 0.1, wc}));
      std::vector<control::ResonantLowPass> laws, own;
      for (int i = 0; i < 7; ++i) {
        laws.push_back({-1.0, g * (1.0 + 0.02 * i), 0.1, wc});
        own.push_back({-1.0, g * (1.0 + 0.02 * i), 0.1 * (1.0 + 0.02 * i), wc});
      }
      common_law.push_back(control::ControllerBank::PerCell(laws));
      per_cell.push_back(control::ControllerBank::PerCell(own));
    }
    // The common-law direction is cached on its 64th use: here, before any timing.
    analysis::Transmissibility warm;
    for (const control::ControllerBank& bank : common_law) engine.Evaluate(bank, &warm);
    return {std::move(G), std::move(engine), std::move(identical), std::move(common_law),
            std::move(per_cell)};
  }
};

void SetRate(benchmark::State& state, double evaluations_per_iteration) {
  state.counters["evals_per_s"] =
      benchmark::Counter(evaluations_per_iteration * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate);
}

// Evaluates the banks in turn on `engine`, one per iteration.
void RunEvaluate(benchmark::State& state, const analysis::ClosedLoopEngine& engine,
                 const std::vector<control::ControllerBank>& banks) {
  analysis::Transmissibility out;
  size_t s = 0;
  for (auto _ : state) {
    engine.Evaluate(banks[s++ % banks.size()], &out);
    benchmark::DoNotOptimize(out.ratio.data());
  }
  SetRate(state, kFrequencies);
}

// One curve x_7/x_1 of each bank in turn (EvaluateRatio), one per iteration.
void RunOneRatio(benchmark::State& state, const std::vector<control::ControllerBank>& banks) {
  const Fixture& f = Fixture::Get();
  Eigen::VectorXcd out;
  size_t s = 0;
  for (auto _ : state) {
    f.engine.EvaluateRatio(banks[s++ % banks.size()], 6, &out);
    benchmark::DoNotOptimize(out.data());
  }
  SetRate(state, kFrequencies);
}

// Every bank at once by EvaluateMany with state.range(0) threads, one sweep per iteration.
void RunSweep(benchmark::State& state, const std::vector<control::ControllerBank>& banks) {
  const Fixture& f = Fixture::Get();
  std::vector<analysis::Transmissibility> all;
  for (auto _ : state) {
    f.engine.EvaluateMany(banks, &all, static_cast<int>(state.range(0)));
    benchmark::DoNotOptimize(all.data());
  }
  SetRate(state, double(kFrequencies) * static_cast<double>(banks.size()));
}

// An engine with the common-law and symmetric routes on or off as given.
analysis::ClosedLoopEngine EngineWith(bool common_law, bool symmetric) {
  analysis::ClosedLoopEngineOptions options;
  options.use_common_law_route = common_law;
  options.use_symmetric_route = symmetric;
  return analysis::ClosedLoopEngine(Fixture::Get().G, 0, options);
}

void BM_ReferenceFullSolve(benchmark::State& state) {
  const Fixture& f = Fixture::Get();
  size_t s = 0;
  for (auto _ : state) {
    auto t = analysis::ClosedLoopTransmissibility(f.G, f.identical[s++ % kSweepSettings]);
    benchmark::DoNotOptimize(t.ratio.data());
  }
  SetRate(state, kFrequencies);
}
BENCHMARK(BM_ReferenceFullSolve)->Unit(benchmark::kMillisecond);

void BM_ReferenceBlockElimination(benchmark::State& state) {
  const Fixture& f = Fixture::Get();
  size_t s = 0;
  for (auto _ : state) {
    auto t = analysis::ClosedLoopTransmissibility(f.G, f.identical[s++ % kSweepSettings], 0,
                                                  analysis::ClosedLoopMethod::kBlockElimination);
    benchmark::DoNotOptimize(t.ratio.data());
  }
  SetRate(state, kFrequencies);
}
BENCHMARK(BM_ReferenceBlockElimination)->Unit(benchmark::kMillisecond);

void BM_EngineIdentical(benchmark::State& state) {
  const Fixture& f = Fixture::Get();
  RunEvaluate(state, f.engine, f.identical);
}
BENCHMARK(BM_EngineIdentical)->Unit(benchmark::kMicrosecond);

// One curve x_7/x_1 only (EvaluateRatio): two rows of the eigen-structure instead of seven.
void BM_EngineIdenticalOneRatio(benchmark::State& state) {
  RunOneRatio(state, Fixture::Get().identical);
}
BENCHMARK(BM_EngineIdenticalOneRatio)->Unit(benchmark::kMicrosecond);

// Per-cell gains with one law: the eigen route of the gains' direction (cached by the engine
// on its 64th use, in the fixture before any timing).
void BM_EngineCommonLaw(benchmark::State& state) {
  const Fixture& f = Fixture::Get();
  RunEvaluate(state, f.engine, f.common_law);
}
BENCHMARK(BM_EngineCommonLaw)->Unit(benchmark::kMicrosecond);

void BM_EngineCommonLawOneRatio(benchmark::State& state) {
  RunOneRatio(state, Fixture::Get().common_law);
}
BENCHMARK(BM_EngineCommonLawOneRatio)->Unit(benchmark::kMicrosecond);

// The same banks by the per-cell route (the common-law route switched off): its baseline.
void BM_EngineCommonLawByLu(benchmark::State& state) {
  RunEvaluate(state, EngineWith(false, true), Fixture::Get().common_law);
}
BENCHMARK(BM_EngineCommonLawByLu)->Unit(benchmark::kMicrosecond);

// The eigendecomposition of one new direction (paid once per direction), with one evaluation.
void BM_EngineCommonLawBuild(benchmark::State& state) {
  const Fixture& f = Fixture::Get();
  analysis::ClosedLoopEngineOptions options;
  options.common_law_after = 1;
  analysis::Transmissibility out;
  for (auto _ : state) {
    state.PauseTiming();
    const analysis::ClosedLoopEngine engine(f.G, 0, options);
    state.ResumeTiming();
    engine.Evaluate(f.common_law[0], &out);
    benchmark::DoNotOptimize(out.ratio.data());
  }
}
BENCHMARK(BM_EngineCommonLawBuild)->Unit(benchmark::kMillisecond);

void BM_EnginePerCell(benchmark::State& state) {
  const Fixture& f = Fixture::Get();
  RunEvaluate(state, f.engine, f.per_cell);
}
BENCHMARK(BM_EnginePerCell)->Unit(benchmark::kMicrosecond);

// The per-cell route without the symmetric shortcut, as a plant whose G is not symmetric gets.
void BM_EnginePerCellGeneral(benchmark::State& state) {
  RunEvaluate(state, EngineWith(true, false), Fixture::Get().per_cell);
}
BENCHMARK(BM_EnginePerCellGeneral)->Unit(benchmark::kMicrosecond);

// A sweep of 64 settings, parallel over settings; Arg = threads. Wall-clock time, so that the
// rate shows the scaling.
void BM_EngineSweepIdentical(benchmark::State& state) { RunSweep(state, Fixture::Get().identical); }
BENCHMARK(BM_EngineSweepIdentical)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_EngineSweepCommonLaw(benchmark::State& state) {
  RunSweep(state, Fixture::Get().common_law);
}
BENCHMARK(BM_EngineSweepCommonLaw)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_EngineSweepPerCell(benchmark::State& state) { RunSweep(state, Fixture::Get().per_cell); }
BENCHMARK(BM_EngineSweepPerCell)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);

// Keeps each run's evals_per_s so that the peer comparison can quote ratios from this run.
class RecordingReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    // With --benchmark_repetitions the median is kept; otherwise the single run.
    for (const Run& run : runs) {
      auto it = run.counters.find("evals_per_s");
      if (it == run.counters.end()) continue;
      const std::string name = run.run_name.str();
      if (run.run_type == Run::RT_Aggregate && run.aggregate_name == "median") {
        rates[name] = it->second.value;
        medians.insert(name);
      } else if (run.run_type == Run::RT_Iteration && !medians.count(name)) {
        rates[name] = it->second.value;
      }
    }
    ConsoleReporter::ReportRuns(runs);
  }
  std::map<std::string, double> rates;
  std::set<std::string> medians;
};

struct PeerResult {
  double rate = 0.0;
  double re = 0.0, im = 0.0, f_hz = 0.0, gain = 0.0;
};

bool RunOctavePeer(int settings, PeerResult* out) {
  const std::string cmd = fmt::format(
      "octave-cli --no-gui --norc {}/bench/peers/octave_closed_loop.m {} {} {} 2>/dev/null",
      METABEAM_SOURCE_DIR, kPlantPath, settings, kFrequencies);
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return false;
  char line[512];
  bool have_rate = false;
  while (std::fgets(line, sizeof line, pipe)) {
    if (std::sscanf(line, "evaluations_per_second: %lf", &out->rate) == 1) have_rate = true;
    std::sscanf(line, "check_ratio: %lf %lf at %lf Hz, gain %lf", &out->re, &out->im, &out->f_hz,
                &out->gain);
  }
  pclose(pipe);
  return have_rate;
}

}  // namespace

int main(int argc, char** argv) {
  int peer_settings = 20;
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    if (std::strncmp(argv[i], "--peer-settings=", 16) == 0) {
      peer_settings = std::atoi(argv[i] + 16);
    } else {
      args.push_back(argv[i]);
    }
  }
  int count = static_cast<int>(args.size());
  benchmark::Initialize(&count, args.data());
  RecordingReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();

  const auto& r = reporter.rates;
  auto rate = [&](const std::string& name) {
    auto it = r.find(name);
    return it == r.end() ? 0.0 : it->second;
  };
  fmt::print("\nSummary (evaluations per second, 7 cells, {} frequencies):\n", kFrequencies);
  for (const auto& [name, value] : r) fmt::print("  {:<42} {:>12.4g}\n", name, value);
  const double one = rate("BM_EngineSweepIdentical/1/real_time"),
               two = rate("BM_EngineSweepIdentical/2/real_time");
  if (one > 0 && two > 0)
    fmt::print("  sweep scaling 2 threads / 1 thread (identical): {:.2f}x\n", two / one);
  const double pone = rate("BM_EngineSweepPerCell/1/real_time"),
               ptwo = rate("BM_EngineSweepPerCell/2/real_time");
  if (pone > 0 && ptwo > 0)
    fmt::print("  sweep scaling 2 threads / 1 thread (per-cell):  {:.2f}x\n", ptwo / pone);

  const double common = rate("BM_EngineCommonLaw"), by_lu = rate("BM_EngineCommonLawByLu");
  if (common > 0 && by_lu > 0)
    fmt::print("  common law, eigen route / per-cell route: {:.2f}x\n", common / by_lu);

  if (peer_settings <= 0) return 0;
  PeerResult peer;
  if (!RunOctavePeer(peer_settings, &peer)) {
    fmt::print(
        "\nOctave peer: not run (octave-cli with the control package not found; "
        "scripts/install-deps.sh --bench installs it)\n");
    return 0;
  }
  fmt::print("\nOctave control feedback + freqresp ({} settings): {:.4g} evaluations/s\n",
             peer_settings, peer.rate);
  for (const char* name : {"BM_EngineIdentical", "BM_EngineCommonLaw", "BM_EnginePerCell",
                           "BM_EnginePerCellGeneral", "BM_ReferenceFullSolve"}) {
    if (rate(name) > 0)
      fmt::print("  metabeam {} / Octave: {:.0f}x\n", name, rate(name) / peer.rate);
  }
  // The peer must compute the same thing: compare x_n/x_1 at its check point.
  const control::ControllerBank bank =
      control::ControllerBank::Identical(7, {-1.0, peer.gain, 0.1, 2.0 * M_PI * 500.0});
  const lti::Plant plant = io::ReadPlantJson(kPlantPath);
  const lti::FrequencyResponse G1 =
      plant.LoopResponse(lti::FrequencyGrid::FromHz(Eigen::VectorXd::Constant(1, peer.f_hz)));
  const auto t = analysis::ClosedLoopTransmissibility(G1, bank);
  const std::complex<double> ours = t.EndToEnd()[0], theirs(peer.re, peer.im);
  const double difference = std::abs(ours - theirs) / std::abs(ours);
  fmt::print(
      "  check x7/x1 at {:.6g} Hz, g = {}: metabeam {:.12g}{:+.12g}j, Octave {:.12g}{:+.12g}j, "
      "relative difference {:.2e}\n",
      peer.f_hz, peer.gain, ours.real(), ours.imag(), theirs.real(), theirs.imag(), difference);
  // Two double-precision solutions of a well-conditioned 7×7 system; beyond this they differ.
  constexpr double kPeerAgreement = 1e-8;
  if (!(difference < kPeerAgreement)) {
    fmt::print(stderr, "closed_loop_bench: metabeam and Octave disagree (relative {:.2e})\n",
               difference);
    return 1;
  }
  return 0;
}
