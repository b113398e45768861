// The sampled-data experiment on the seed twin: 10 s of the 10 kHz loop (7 cells, 21 modes,
// 7 two-state charge amplifiers, fixed-point biquads, 16-bit converters, the amplifier's
// limits, one sample of delay) driven by a log chirp at actuator 1.
//
//   digital_bench [google-benchmark flags]    e.g. --benchmark_repetitions=5
//
// The counter `real_time_factor` is simulated time over wall time; the target is 1000 on one
// core (the loop is sequential in time and runs on one thread). The baseline
// BM_SeedLoopDenseStep steps the same loop with the dense ZOH matrices (Φ full 56×56), the
// textbook implementation, so the ratio of the two shows what the decoupled kernel gains.
// After the run a table gives the medians; the exit status is 1 if the real-time factor is
// below half its target.

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <map>
#include <string>
#include <vector>

#include "bench_summary.h"
#include "metabeam/beam/twin.h"
#include "metabeam/control/resonant_bank.h"
#include "metabeam/digital/discrete_plant.h"
#include "metabeam/digital/excitation.h"
#include "metabeam/digital/sampled_loop.h"
#include "metabeam/sysid/experiment.h"

namespace {

using namespace metabeam;

constexpr double kTargetRealTimeFactor = 1000.0;

struct Fixture {
  beam::Twin twin;             // the seed twin as the continuous analysis keeps it: 21 modes
  beam::Twin experiment_twin;  // with the modes up to 5 × f_s, as `simulate` runs it: 42
  control::ControllerBank bank;
  std::vector<double> chirp;

  static const Fixture& Get() {
    static const Fixture f = Make();
    return f;
  }
  static Fixture Make() {
    beam::Twin twin = beam::BuildTwin(beam::BeamSpec::Seed());
    beam::Twin experiment_twin =
        beam::BuildTwin(sysid::ExperimentBeamSpec(beam::BeamSpec::Seed(), 10000.0));
    control::ControllerBank bank = control::MakeResonantBank(twin.plant, {});
    digital::ExcitationSpec e;  // log chirp 20 Hz … 2 kHz, 0.5 V, 10 s
    std::vector<double> chirp = digital::GenerateExcitation(e, 10000.0);
    return {std::move(twin), std::move(experiment_twin), std::move(bank), std::move(chirp)};
  }
};

digital::DigitalSpec SeedSpec() {
  digital::DigitalSpec s;
  s.amplifier = digital::AmplifierLimits{};
  return s;
}

// 10 s of the loop around `plant`, each run into a fresh record.
void RunTenSeconds(benchmark::State& state, const lti::Plant& plant) {
  const Fixture& f = Fixture::Get();
  const digital::SampledLoop loop(plant, f.bank, SeedSpec());
  double simulated = 0.0;
  for (auto _ : state) {
    const digital::SimulationRecord r = loop.Run(f.chirp);
    benchmark::DoNotOptimize(r.sensors[6].data());
    simulated += static_cast<double>(f.chirp.size()) / 10000.0;
  }
  state.counters["states"] = loop.kernel().num_states();
  state.counters["real_time_factor"] = benchmark::Counter(simulated, benchmark::Counter::kIsRate);
}

void BM_SeedLoopTenSeconds(benchmark::State& state) {
  RunTenSeconds(state, Fixture::Get().twin.plant);
}
BENCHMARK(BM_SeedLoopTenSeconds)->UseRealTime()->Unit(benchmark::kMillisecond);

// The same loop into a record whose buffers an earlier run already holds: the loop's own cost,
// without the first touch of 11 MB of fresh memory (sensors and commands, 7 × 10⁵ each).
void BM_SeedLoopTenSecondsReusedRecord(benchmark::State& state) {
  const Fixture& f = Fixture::Get();
  const digital::SampledLoop loop(f.twin.plant, f.bank, SeedSpec());
  digital::SimulationRecord r;
  loop.Run(f.chirp, {}, &r);
  double simulated = 0.0;
  for (auto _ : state) {
    loop.Run(f.chirp, {}, &r);
    benchmark::DoNotOptimize(r.sensors[6].data());
    simulated += static_cast<double>(f.chirp.size()) / 10000.0;
  }
  state.counters["real_time_factor"] = benchmark::Counter(simulated, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SeedLoopTenSecondsReusedRecord)->UseRealTime()->Unit(benchmark::kMillisecond);

// The experiment's model: the modes kept up to 5 × f_s (42 modes, 98 states).
void BM_ExperimentLoopTenSeconds(benchmark::State& state) {
  RunTenSeconds(state, Fixture::Get().experiment_twin.plant);
}
BENCHMARK(BM_ExperimentLoopTenSeconds)->UseRealTime()->Unit(benchmark::kMillisecond);

// The same loop with the dense ZOH: y = C x, x ← Φ x + Γ u by Eigen's dense products, with
// double biquads and no converters or limits (the comparison is about the plant update, which
// dominates).
void BM_SeedLoopDenseStep(benchmark::State& state) {
  const Fixture& f = Fixture::Get();
  const digital::DiscreteStateSpace d = digital::DiscretizeZoh(f.twin.plant.LoopModel(), 10000.0);
  const digital::SampledLoop loop(f.twin.plant, f.bank, SeedSpec());
  double simulated = 0.0;
  for (auto _ : state) {
    std::vector<digital::BiquadDouble> c;
    for (const digital::Biquad& b : loop.biquads()) c.emplace_back(b);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(d.num_states()), xn(d.num_states());
    Eigen::VectorXd u = Eigen::VectorXd::Zero(7), cmd(7), y(7);
    std::vector<double> out(f.chirp.size());
    for (size_t k = 0; k < f.chirp.size(); ++k) {
      y.noalias() = d.C * x;
      for (int i = 0; i < 7; ++i) {
        const double v = c[i].Step(y(i));
        cmd(i) = (i == 0 ? f.chirp[k] : 0.0) - v;
      }
      out[k] = y(6);
      xn.noalias() = d.Phi * x;
      xn.noalias() += d.Gamma * u;
      x.swap(xn);
      u = cmd;  // one sample of delay
    }
    benchmark::DoNotOptimize(out.data());
    simulated += static_cast<double>(f.chirp.size()) / 10000.0;
  }
  state.counters["real_time_factor"] = benchmark::Counter(simulated, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SeedLoopDenseStep)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  bench::RecordingReporter reporter;
  if (!bench::RunBenchmarks(&argc, argv, reporter)) return 2;
  // Each benchmark's real-time factor (0 where it did not run).
  const auto factor = [&](const std::string& name) {
    return reporter.times[name].Counter("real_time_factor");
  };
  const double fast = factor("BM_SeedLoopTenSeconds");
  const double reused = factor("BM_SeedLoopTenSecondsReusedRecord");
  const double dense = factor("BM_SeedLoopDenseStep");
  const double experiment = factor("BM_ExperimentLoopTenSeconds");
  fmt::print("\nseed loop, 10 s at 10 kHz, one thread\n");
  fmt::print("  decoupled kernel (library) : {:8.0f}x real time (target {:.0f}x)\n", fast,
             kTargetRealTimeFactor);
  fmt::print("  the same, buffers reused   : {:8.0f}x real time\n", reused);
  fmt::print("  42 modes (the experiment)  : {:8.0f}x real time\n", experiment);
  if (dense > 0) {
    fmt::print("  dense Phi baseline         : {:8.0f}x real time\n", dense);
    fmt::print("  ratio                      : {:8.2f}\n", fast / dense);
  }
  return fast > 0 && fast < kTargetRealTimeFactor / 2 ? 1 : 0;
}
