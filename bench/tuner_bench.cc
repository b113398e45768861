// The tuner's work per request (study::Tuner, what `metabeam serve` answers POST /api/evaluate
// with) on the seed project: 4000 frequencies, 7 cells, the verdict, the gain limit, the curves,
// the metrics and the JSON text. The baseline in the same run is the curve alone by the
// command's full solve on the kept response. Then `metabeam serve` itself over loopback: 1000
// requests of a gain drag one after the other, and 1000 from 4 clients at once, with each
// request's latency (p50, p99, max) against the in-process evaluation.
//
//   tuner_bench [google-benchmark flags]

#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/control/stability.h"
#include "metabeam/io/project.h"
#include "metabeam/study/tuner.h"

// After Eigen: cpp-httplib brings in <resolv.h>, whose macro _res would rename Eigen's
// parameters of that name.
#include <httplib.h>

namespace {

using namespace metabeam;

const study::Tuner& Seed() {
  static const study::Tuner t(io::ReadProject(METABEAM_SOURCE_DIR "/examples/seed.toml"));
  return t;
}

nlohmann::json Request(double gain) { return {{"fc_hz", 500.0}, {"zeta", 0.1}, {"gain", gain}}; }

// A drag of the gain slider: each request a slightly different gain, the answer's text as the
// server sends it (the limit found for the first is reused along the direction).
void BM_TunerEvaluate(benchmark::State& state) {
  const study::Tuner& t = Seed();
  int i = 0;
  for (auto _ : state) {
    const std::string body = t.EvaluateText(t.Parse(Request(2.0 + 0.001 * (i++ % 1000))));
    benchmark::DoNotOptimize(body.data());
  }
}
BENCHMARK(BM_TunerEvaluate)->Unit(benchmark::kMillisecond);

// A drag of the f_c slider: each request a new law, so the gain limit is searched every time.
void BM_TunerEvaluateFcDrag(benchmark::State& state) {
  const study::Tuner& t = Seed();
  int i = 0;
  for (auto _ : state) {
    nlohmann::json request = Request(2.0);
    request["fc_hz"] = 450.0 + 0.1 * (i++ % 1000);
    benchmark::DoNotOptimize(t.EvaluateText(t.Parse(request)).data());
  }
}
BENCHMARK(BM_TunerEvaluateFcDrag)->Unit(benchmark::kMillisecond);

// The JSON text of an answer alone.
void BM_TunerJsonText(benchmark::State& state) {
  const study::Tuner& t = Seed();
  const nlohmann::json answer = t.Evaluate(t.Parse(Request(2.0)));
  for (auto _ : state) benchmark::DoNotOptimize(answer.dump().data());
}
BENCHMARK(BM_TunerJsonText)->Unit(benchmark::kMillisecond);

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

// A `metabeam serve` of the seed on a free loopback port, for the whole run; it is stopped by
// SIGTERM at exit and bounds itself anyway (10 minutes, 20000 requests).
class ServerProcess {
 public:
  static ServerProcess& Get() {
    static ServerProcess s;
    return s;
  }
  int port() const { return port_; }
  ~ServerProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      ::waitpid(pid_, nullptr, 0);
    }
  }

 private:
  ServerProcess() {
    int out[2];
    if (::pipe(out) != 0) throw std::runtime_error("pipe failed");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, out[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, out[0]);
    std::string cli = METABEAM_CLI_PATH, project = METABEAM_SOURCE_DIR "/examples/seed.toml";
    std::vector<std::string> args = {
        cli, "serve", project, "--port", "0", "--max-seconds", "600", "--max-requests", "20000"};
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, cli.c_str(), &actions, nullptr, argv.data(), nullptr) != 0)
      throw std::runtime_error("cannot start " + cli);
    posix_spawn_file_actions_destroy(&actions);
    ::close(out[1]);
    FILE* in = ::fdopen(out[0], "r");
    char line[512] = {};
    if (!in || !std::fgets(line, sizeof line, in) ||
        std::sscanf(line, "serving http://127.0.0.1:%d/", &port_) != 1) {
      throw std::runtime_error(fmt::format("no URL from metabeam serve: '{}'", line));
    }
    std::fclose(in);
  }
  pid_t pid_ = 0;
  int port_ = 0;
};

// One POST /api/evaluate of a gain drag (or of an f_c drag), its latency in ms.
double TimedRequest(httplib::Client& client, int i, bool fc_drag = false) {
  nlohmann::json request = Request(2.0 + 0.001 * (i % 1000));
  if (fc_drag) request = {{"fc_hz", 450.0 + 0.1 * (i % 1000)}, {"zeta", 0.1}, {"gain", 2.0}};
  const std::string body = request.dump();
  const auto start = std::chrono::steady_clock::now();
  const httplib::Result r = client.Post("/api/evaluate", body, "application/json");
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  if (!r || r->status != 200 || r->body.find("\"stable\"") == std::string::npos)
    throw std::runtime_error(fmt::format("request {} failed", i));
  return ms;
}

void SetLatencies(benchmark::State& state, std::vector<double> ms) {
  std::sort(ms.begin(), ms.end());
  const double last = static_cast<double>(ms.size() - 1);
  const auto at = [&](double q) { return ms[static_cast<size_t>(q * last + 0.5)]; };
  state.counters["p50_ms"] = at(0.50);
  state.counters["p99_ms"] = at(0.99);
  state.counters["max_ms"] = ms.back();
  state.counters["requests"] = static_cast<double>(ms.size());
}

constexpr int kRequests = 1000;

// 1000 requests one after the other, on one kept connection (as a page's fetches are): a gain
// drag, or an f_c drag (the gain limit is then searched for each).
void RunSequential(benchmark::State& state, bool fc_drag) {
  const int port = ServerProcess::Get().port();
  std::vector<double> ms;
  for (auto _ : state) {
    httplib::Client client("127.0.0.1", port);
    client.set_keep_alive(true);
    client.set_tcp_nodelay(true);  // as browsers do
    for (int i = 0; i < kRequests; ++i) ms.push_back(TimedRequest(client, i, fc_drag));
  }
  SetLatencies(state, std::move(ms));
}

void BM_ServeSequential(benchmark::State& state) { RunSequential(state, false); }
BENCHMARK(BM_ServeSequential)->Iterations(1)->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_ServeSequentialFcDrag(benchmark::State& state) { RunSequential(state, true); }
BENCHMARK(BM_ServeSequentialFcDrag)->Iterations(1)->UseRealTime()->Unit(benchmark::kMillisecond);

// 1000 requests from 4 clients at once, 250 each.
void BM_ServeFourClients(benchmark::State& state) {
  const int port = ServerProcess::Get().port();
  constexpr int kClients = 4;
  std::vector<double> ms;
  for (auto _ : state) {
    std::vector<std::vector<double>> each(kClients);
    std::vector<std::thread> threads;
    for (int c = 0; c < kClients; ++c) {
      threads.emplace_back([&, c] {
        httplib::Client client("127.0.0.1", port);
        client.set_keep_alive(true);
        client.set_tcp_nodelay(true);
        for (int i = 0; i < kRequests / kClients; ++i)
          each[c].push_back(TimedRequest(client, c * 1000 + i));
      });
    }
    for (std::thread& t : threads) t.join();
    for (const auto& e : each) ms.insert(ms.end(), e.begin(), e.end());
  }
  SetLatencies(state, std::move(ms));
}
BENCHMARK(BM_ServeFourClients)->Iterations(1)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
