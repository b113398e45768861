// The digital-twin build: BuildTwin end to end on the seed (7 cells) and on a 100-cell beam, and
// the seed's stages apart.
//
//   twin_bench [google-benchmark flags]    e.g. --benchmark_repetitions=5
//
// After the run a table gives each benchmark's median wall-clock time (the single run's without
// --benchmark_repetitions) beside its target. The exit status is 1 if a time exceeds twice its
// target: a regression, not the noise of a shared VM.
//
// The model build is single-threaded (the library defines EIGEN_DONT_PARALLELIZE: Eigen's own
// OpenMP products slowed these small dense products down). Wall and CPU time are both shown.

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <map>
#include <string>
#include <vector>

#include "bench_summary.h"
#include "metabeam/beam/beam_spec.h"
#include "metabeam/beam/fe_model.h"
#include "metabeam/beam/mesh.h"
#include "metabeam/beam/twin.h"

namespace {

using namespace metabeam;

// The seed keeps 21 modes: three per cell (ModeSelection::min_per_cell) outnumber the modes
// below 5 × 2 kHz.
constexpr int kSeedModes = 21;
constexpr int kHundredCells = 100;
constexpr int kHundredCellModes = 200;

// Wall-clock targets, s, of the end-to-end builds.
const std::map<std::string, double> kTargets = {
    {"BM_BuildSeedTwin", 20e-3},
    {"BM_BuildHundredCellTwin", 2.0},
};

// The seed's patch and pitch repeated 100 times: cells at 30 + 50 (i − 1) mm, and 30 mm of bare
// beam past the last cell centre as before the first, so the last laminate ends inside the beam.
beam::BeamSpec HundredCellSpec() {
  beam::BeamSpec spec = beam::BeamSpec::Seed();
  spec.cell_centers = beam::BeamSpec::UniformCenters(kHundredCells, 0.030, 0.050);
  spec.beam.length = 0.030 + 0.050 * (kHundredCells - 1) + 0.030;
  spec.modes.count = kHundredCellModes;
  spec.Validate();
  return spec;
}

struct SeedFixture {
  beam::BeamSpec spec;
  beam::FeModel fe;
  Eigen::MatrixXd loads;  // the twin's F = [Θ_a, −M r]

  static const SeedFixture& Get() {
    static const SeedFixture f = Make();
    return f;
  }

  static SeedFixture Make() {
    beam::BeamSpec spec = beam::BeamSpec::Seed();
    beam::FeModel fe = beam::AssembleFeModel(spec);
    Eigen::MatrixXd loads(fe.num_dofs(), fe.actuator_loads.cols() + 1);
    loads << fe.actuator_loads, fe.base_load;
    return {std::move(spec), std::move(fe), std::move(loads)};
  }
};

// The benchmark loop of the end-to-end builds, with the model's size as counters.
void BuildTwins(benchmark::State& state, const beam::BeamSpec& spec) {
  int dofs = 0;
  Eigen::Index modes = 0;
  for (auto _ : state) {
    const beam::Twin twin = beam::BuildTwin(spec);
    benchmark::DoNotOptimize(twin.frequencies_hz.data());
    dofs = twin.num_dofs;
    modes = twin.frequencies_hz.size();
  }
  state.counters["dofs"] = dofs;
  state.counters["modes"] = static_cast<double>(modes);
}

// End to end: mesh, assembly, Sturm count, eigen-solve, reduction and plant.
void BM_BuildSeedTwin(benchmark::State& state) {
  const beam::BeamSpec spec = beam::BeamSpec::Seed();
  BuildTwins(state, spec);
}
BENCHMARK(BM_BuildSeedTwin)->UseRealTime()->Unit(benchmark::kMillisecond);

// The seed's stages. BuildTwin less AssembleFeModel and SolveModes (the Sturm count, the static
// correction, the projections and the plant) has no entry point of its own; the summary quotes
// it as a difference, and the pieces below it that do have one are measured.
void BM_SeedBuildMesh(benchmark::State& state) {
  const SeedFixture& f = SeedFixture::Get();
  for (auto _ : state) {
    beam::Mesh mesh = beam::BuildMesh(f.spec);
    benchmark::DoNotOptimize(mesh.x.data());
  }
}
BENCHMARK(BM_SeedBuildMesh)->UseRealTime()->Unit(benchmark::kMicrosecond);

void BM_SeedAssembleFeModel(benchmark::State& state) {
  const SeedFixture& f = SeedFixture::Get();
  for (auto _ : state) {
    beam::FeModel fe = beam::AssembleFeModel(f.spec);
    benchmark::DoNotOptimize(fe.K.valuePtr());
  }
  state.counters["dofs"] = f.fe.num_dofs();
}
BENCHMARK(BM_SeedAssembleFeModel)->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_SeedSolveModes(benchmark::State& state) {
  const SeedFixture& f = SeedFixture::Get();
  for (auto _ : state) {
    beam::ModalBasis basis = beam::SolveModes(f.fe, kSeedModes);
    benchmark::DoNotOptimize(basis.shapes.data());
  }
  state.counters["modes"] = kSeedModes;
}
BENCHMARK(BM_SeedSolveModes)->UseRealTime()->Unit(benchmark::kMillisecond);

// SelectedModeCount assembles the model again before its Sturm count; subtract
// BM_SeedAssembleFeModel for the count alone.
void BM_SeedSelectedModeCount(benchmark::State& state) {
  const SeedFixture& f = SeedFixture::Get();
  for (auto _ : state) benchmark::DoNotOptimize(beam::SelectedModeCount(f.spec));
}
BENCHMARK(BM_SeedSelectedModeCount)->UseRealTime()->Unit(benchmark::kMillisecond);

// The static correction's K⁻¹ F: extended-precision LDLᵀ of K and n + 1 right-hand sides.
void BM_SeedStaticSolve(benchmark::State& state) {
  const SeedFixture& f = SeedFixture::Get();
  for (auto _ : state) {
    const beam::StaticSolver statics(f.fe);
    Eigen::MatrixXd x = statics.Solve(f.loads);
    benchmark::DoNotOptimize(x.data());
  }
}
BENCHMARK(BM_SeedStaticSolve)->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_BuildHundredCellTwin(benchmark::State& state) {
  static const beam::BeamSpec spec = HundredCellSpec();
  BuildTwins(state, spec);
}
BENCHMARK(BM_BuildHundredCellTwin)->UseRealTime()->Unit(benchmark::kMillisecond);

std::string Milliseconds(double seconds) { return fmt::format("{:.3f} ms", 1e3 * seconds); }

}  // namespace

int main(int argc, char** argv) {
  bench::RecordingReporter reporter;
  if (!RunBenchmarks(&argc, argv, reporter)) return 2;

  const auto& t = reporter.times;
  auto time = [&](const std::string& name) {
    auto it = t.find(name);
    return it == t.end() ? 0.0 : it->second.real;
  };
  fmt::print(
      "\nSummary (per build, median of the repetitions where there were any; targets are on "
      "wall clock):\n");
  fmt::print("  {:<26} {:>13} {:>13} {:>13} {:>7}\n", "benchmark", "wall", "cpu", "target",
             "status");
  int missed = 0;
  for (const auto& [name, timing] : t) {
    const std::string kind = reporter.medians.count(name) ? "" : " (1 run)";
    const bench::TargetCheck check = bench::CheckTarget(kTargets, name, timing.real);
    missed += check.missed ? 1 : 0;
    fmt::print("  {:<26} {:>13} {:>13} {:>13} {:>7}{}\n", name, Milliseconds(timing.real),
               Milliseconds(timing.cpu), check.has_target ? Milliseconds(check.limit) : "-",
               check.status, kind);
  }
  const double whole = time("BM_BuildSeedTwin"), assemble = time("BM_SeedAssembleFeModel"),
               modes = time("BM_SeedSolveModes");
  if (whole > 0 && assemble > 0 && modes > 0) {
    const double rest = whole - assemble - modes;
    if (rest > 0.02 * whole) {
      fmt::print("  seed rest (BuildTwin - AssembleFeModel - SolveModes, wall): {}\n",
                 Milliseconds(rest));
    } else {
      fmt::print("  seed rest (BuildTwin - AssembleFeModel - SolveModes): within timing noise\n");
    }
    const int seed_modes = static_cast<int>(t.at("BM_BuildSeedTwin").Counter("modes"));
    if (seed_modes != kSeedModes)
      fmt::print("  note: the seed twin keeps {} modes, BM_SeedSolveModes solves {}\n", seed_modes,
                 kSeedModes);
  }
  if (missed > 0) {
    fmt::print(stderr, "twin_bench: {} benchmark(s) more than {}x over their target\n", missed,
               bench::kTargetSlack);
    return 1;
  }
  return 0;
}
