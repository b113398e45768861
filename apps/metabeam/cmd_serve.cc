// `serve`: the live tuner's HTTP server (docs/tuner.md). It parses requests, calls study::Tuner
// and writes its answers; HTTP itself is cpp-httplib's.

#include <fmt/format.h>
#include <httplib.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <thread>

#include "cli_options.h"
#include "cli_output.h"
#include "commands.h"
#include "metabeam/io/project.h"
#include "metabeam/report/report.h"
#include "metabeam/study/budget.h"
#include "metabeam/study/tuner.h"

extern char** environ;

namespace metabeam::cli {

extern const char* const kTunerPage;  // tuner_page.cc, generated from apps/metabeam/tuner/

namespace {

// The largest request body (a setting is a few hundred bytes).
constexpr size_t kMaxBodyBytes = 1 << 20;
// How often the signal waiter looks whether the server has stopped by itself.
constexpr auto kSignalPoll = std::chrono::milliseconds(200);

// SIGINT and SIGTERM blocked in this thread and in every thread it starts afterwards (they
// inherit the mask), so that they stay pending until WaitForSignal takes them: the server then
// stops cleanly instead of the process ending at once.
sigset_t BlockInterrupts() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  return set;
}

// Opens `url` in the desktop's browser (xdg-open), without waiting for it; false if it cannot.
bool OpenInBrowser(const std::string& url) {
  pid_t pid = 0;
  std::string program = "xdg-open";
  char* argv[] = {program.data(), const_cast<char*>(url.c_str()), nullptr};
  if (posix_spawnp(&pid, "xdg-open", nullptr, nullptr, argv, environ) != 0) return false;
  std::thread([pid] { waitpid(pid, nullptr, 0); }).detach();
  return true;
}

bool IsLoopback(const std::string& host) {
  return host == "127.0.0.1" || host == "::1" || host == "localhost";
}

void SendJson(httplib::Response& res, int status, const nlohmann::json& body) {
  res.status = status;
  res.set_content(study::JsonText(body), "application/json");
}

void SendError(httplib::Response& res, const std::string& message) {
  SendJson(res, 400, {{"error", message}});
}

// The deepest nesting a request may have (a setting is two levels deep).
constexpr int kMaxDepth = 16;

// The request's JSON body, or throws std::invalid_argument saying what is wrong with it: not
// JSON, a number beyond double, or nested deeper than kMaxDepth (refused while parsing, so that
// nothing recursive ever walks it).
nlohmann::json BodyOf(const httplib::Request& req) {
  const nlohmann::json::parser_callback_t depth = [](int level, nlohmann::json::parse_event_t,
                                                     nlohmann::json&) {
    if (level > kMaxDepth) {
      throw std::invalid_argument(
          fmt::format("the body nests deeper than {} levels; a setting needs 2.", kMaxDepth));
    }
    return true;
  };
  try {
    return nlohmann::json::parse(req.body, depth);
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(fmt::format("the body is not valid JSON: {}", e.what()));
  }
}

// Runs a handler's work: bad input answers 400, a busy server 503, a failed computation 500,
// each with {"error": ...}.
template <typename Work>
void Answer(httplib::Response& res, Work work) {
  try {
    work();
  } catch (const std::invalid_argument& e) {
    SendError(res, e.what());
  } catch (const study::TunerBusy& e) {
    res.set_header("Retry-After", "1");
    SendJson(res, 503, {{"error", e.what()}});
  } catch (const std::exception& e) {
    SendJson(res, 500, {{"error", fmt::format("the computation failed: {}", e.what())}});
  }
}

struct ServeCommand {
  std::string project_path, host = "127.0.0.1";
  int port = 8080, max_requests = 0;
  double max_seconds = 0.0;
  bool verbose = false, open = false;

  void Add(CLI::App& app, Action& run) {
    CLI::App* cmd = app.add_subcommand(
        "serve", "a live tuner in the browser: the project's plant served with a JSON API");
    cmd->add_option("project", project_path, "project file (TOML)")->required();
    cmd->add_option("--host", host, "address to listen on (another than loopback only if asked)")
        ->capture_default_str();
    cmd->add_option("--port", port, "port to listen on (0: any free port)")->capture_default_str();
    cmd->add_flag("--verbose", verbose, "log one line per request on stderr");
    cmd->add_flag("--open", open, "open the page in the desktop's browser (xdg-open)");
    cmd->add_option("--max-requests", max_requests,
                    "stop after answering this many requests (0: no limit)")
        ->capture_default_str();
    cmd->add_option("--max-seconds", max_seconds, "stop after this long (0: no limit)")
        ->capture_default_str();
    cmd->callback([this, &run] { run = [this] { return Run(); }; });
  }

  int Run() const {
    if (port < 0 || port > 65535)
      throw std::invalid_argument(fmt::format("--port must be in 0…65535; got {}.", port));
    if (max_requests < 0)
      throw std::invalid_argument(
          fmt::format("--max-requests must be >= 0; got {}.", max_requests));
    if (!(max_seconds >= 0.0))
      throw std::invalid_argument(fmt::format("--max-seconds must be >= 0; got {}.", max_seconds));
    const sigset_t interrupts = BlockInterrupts();
    const io::Project project = io::ReadProject(project_path);
    const study::ModelSize size = ProjectSize(project);
    CheckResources(study::EstimateModel(size));
    // The response kept on the project's grid, with what every request reuses.
    const int points = size.grid_points > 0 ? size.grid_points : project.analysis.points;
    CheckResources(study::EstimateKeptLoop(
        size, points, fmt::format("analysis.points = {} (the kept response)", points)));
    fmt::print(stderr, "loading {} …\n", project_path);
    const study::Tuner tuner(project);
    // The page draws with Plotly.js, served from the same file the report inlines.
    std::string plotly;
    try {
      plotly = report::LoadPlotlyJs();
    } catch (const std::runtime_error& e) {
      fmt::print(stderr, "warning: the page cannot draw: {}\n", e.what());
    }

    httplib::Server server;
    server.set_payload_max_length(kMaxBodyBytes);
    // Answers go out at once: with Nagle's algorithm a kept-alive connection waits for the
    // client's delayed ACK (40 ms on Linux) between a response's header and body.
    server.set_tcp_nodelay(true);
    std::atomic<int> answered{0};
    std::mutex stop_mutex;
    std::condition_variable stop_cv;
    bool stopping = false;
    auto count = [&] {
      if (++answered >= max_requests && max_requests > 0) {
        std::lock_guard<std::mutex> lock(stop_mutex);
        stopping = true;
        stop_cv.notify_all();
      }
    };

    server.Get("/", [&](const httplib::Request&, httplib::Response& res) {
      res.set_content(kTunerPage, "text/html; charset=utf-8");
    });
    server.Get("/plotly.min.js", [&](const httplib::Request&, httplib::Response& res) {
      if (plotly.empty()) {
        SendJson(res, 404, {{"error", "Plotly.js was not found when the server started."}});
        return;
      }
      res.set_header("Cache-Control", "max-age=3600");
      res.set_content(plotly, "text/javascript");
    });
    server.Get("/api/project", [&](const httplib::Request&, httplib::Response& res) {
      SendJson(res, 200, tuner.ProjectJson());
    });
    server.Post("/api/evaluate", [&](const httplib::Request& req, httplib::Response& res) {
      Answer(res, [&] {
        const std::string text = tuner.EvaluateText(tuner.Parse(BodyOf(req)));
        res.status = 200;
        res.set_content(text, "application/json");
      });
    });
    server.Post("/api/export", [&](const httplib::Request& req, httplib::Response& res) {
      Answer(res, [&] {
        nlohmann::json body = BodyOf(req);
        std::string format = "json";
        if (body.is_object() && body.contains("format")) {
          if (!body["format"].is_string()) {
            throw std::invalid_argument(
                fmt::format("format must be \"json\" or \"c-header\"; got {}.",
                            body["format"].is_structured() ? "a list or an object"
                                                           : study::JsonText(body["format"])));
          }
          format = body["format"].get<std::string>();
          body.erase("format");
        }
        const std::string text = tuner.Export(tuner.Parse(body), format);
        res.status = 200;
        res.set_content(text, format == "json" ? "application/json" : "text/x-c");
      });
    });
    // What cpp-httplib refuses itself (a body over the limit, a bad request line) and any path
    // the server does not have also answer in JSON, a body over the limit with 400.
    server.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (!res.body.empty()) return;  // a handler's own answer, e.g. a 400 naming the field
      if (res.status == 413) {
        // cpp-httplib also caps a body sent as a form (x-www-form-urlencoded, the default of
        // curl -d and urllib), which it parses, at 8 kB.
        SendError(res, fmt::format("the body is too large: at most {} bytes as application/json "
                                   "(8192 as application/x-www-form-urlencoded).",
                                   kMaxBodyBytes));
      } else if (res.status == 404 &&
                 (req.path == "/" || req.path == "/plotly.min.js" || req.path == "/api/project")) {
        res.set_header("Allow", "GET");
        SendJson(res, 405, {{"error", fmt::format("{} takes GET; got {}.", req.path, req.method)}});
      } else if (res.status == 404 && (req.path == "/api/evaluate" || req.path == "/api/export")) {
        res.set_header("Allow", "POST");
        SendJson(res, 405,
                 {{"error", fmt::format("{} takes POST; got {}.", req.path, req.method)}});
      } else if (res.status == 404) {
        SendJson(res, 404, {{"error", fmt::format("no such path: {}", req.path)}});
      } else {
        SendJson(res, res.status, {{"error", fmt::format("HTTP {}", res.status)}});
      }
    });
    server.set_logger([&](const httplib::Request& req, const httplib::Response& res) {
      if (verbose) fmt::print(stderr, "{} {} {}\n", req.method, req.path, res.status);
      count();
    });

    if (!IsLoopback(host)) {
      fmt::print(stderr,
                 "warning: listening on {}, reachable from other machines; the tuner has no "
                 "authentication.\n",
                 host);
    }
    const int bound = port == 0 ? server.bind_to_any_port(host) : port;
    if (port != 0 && !server.bind_to_port(host, port))
      throw std::runtime_error(fmt::format("cannot listen on {}:{} (in use?).", host, port));
    if (bound <= 0) throw std::runtime_error(fmt::format("cannot listen on {}.", host));
    const std::string shown = host.find(':') != std::string::npos ? "[" + host + "]" : host;
    const std::string url = fmt::format("http://{}:{}/", shown, bound);
    fmt::print("serving     {} ({})\n", url, project_path);
    std::fflush(stdout);
    if (open && !OpenInBrowser(url))
      fmt::print(stderr, "warning: could not start xdg-open; open {} yourself.\n", url);

    std::thread stopper([&] {
      std::unique_lock<std::mutex> lock(stop_mutex);
      if (max_seconds > 0.0) {
        stop_cv.wait_for(lock, std::chrono::duration<double>(max_seconds),
                         [&] { return stopping; });
      } else {
        stop_cv.wait(lock, [&] { return stopping; });
      }
      stopping = true;
      server.stop();
    });
    // SIGINT or SIGTERM stops the server as the bounds do.
    int signal_taken = 0;
    std::thread waiter([&] {
      const timespec poll{0, std::chrono::nanoseconds(kSignalPoll).count()};
      while (true) {
        {
          std::lock_guard<std::mutex> lock(stop_mutex);
          if (stopping) return;
        }
        const int sig = sigtimedwait(&interrupts, nullptr, &poll);
        if (sig == SIGINT || sig == SIGTERM) {
          std::lock_guard<std::mutex> lock(stop_mutex);
          signal_taken = sig;
          stopping = true;
          stop_cv.notify_all();
          return;
        }
      }
    });
    server.listen_after_bind();
    {
      std::lock_guard<std::mutex> lock(stop_mutex);
      stopping = true;
      stop_cv.notify_all();
    }
    stopper.join();
    waiter.join();
    fmt::print("stopped     after {} requests{}\n", answered.load(),
               signal_taken == SIGINT    ? " (SIGINT)"
               : signal_taken == SIGTERM ? " (SIGTERM)"
                                         : "");
    return kExitOk;
  }
};

}  // namespace

void AddServeCommand(CLI::App& app, Action& run) {
  static ServeCommand serve;
  serve.Add(app, run);
}

}  // namespace metabeam::cli
