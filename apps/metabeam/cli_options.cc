#include "cli_options.h"

#include <fmt/format.h>

#include <cmath>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

namespace metabeam::cli {
namespace {

std::vector<std::string> Split(const std::string& text, char separator) {
  std::vector<std::string> parts;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, separator);) parts.push_back(item);
  return parts;
}

// The text of --max-memory (empty: not given).
std::string& MaxMemoryText() {
  static std::string text;
  return text;
}

}  // namespace

CLI::Option* AddNumberOption(CLI::App* cmd, const std::string& name, double& value,
                             const std::string& description) {
  CLI::Option* option = cmd->add_option(name, value, description);
  option->check(CLI::Validator(
      [](std::string& text) -> std::string {
        size_t used = 0;
        double v = 0.0;
        try {
          v = std::stod(text, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used == 0 || used != text.size()) return {};  // not a number: CLI11 says so
        if (!std::isfinite(v)) return fmt::format("must be a finite number; got '{}'", text);
        return {};
      },
      ""));
  return option;
}

void AddBudgetOption(CLI::App& app) {
  app.add_option("--max-memory", MaxMemoryText(),
                 "memory budget of the command, e.g. 8G or 500M (default: METABEAM_MAX_MEMORY, "
                 "else half of the physical memory)");
}

study::ResourceBudget CurrentBudget() {
  if (!MaxMemoryText().empty()) {
    return {study::ParseByteSize(MaxMemoryText(), "--max-memory"),
            fmt::format("--max-memory {}", MaxMemoryText())};
  }
  return study::EnvironmentBudget();
}

void CheckResources(const study::ResourceEstimate& estimate) {
  study::CheckBudget(estimate, CurrentBudget());
  if (const auto note = study::TimeNote(estimate)) fmt::print(stderr, "note: {}\n", *note);
}

study::ModelSize ProjectSize(const io::Project& project) {
  const study::ResourceBudget budget = CurrentBudget();
  return study::SizeOfProjectPlant(project, &budget);
}

double ParseNumber(const std::string& text, const std::string& option) {
  size_t used = 0;
  double value = 0.0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || !std::isfinite(value)) {
    throw std::invalid_argument(fmt::format("{} must be a finite number; got '{}'.", option, text));
  }
  return value;
}

std::vector<double> ParseList(const std::string& text, const std::string& option) {
  if (text.empty() || text.back() == ',') {
    throw std::invalid_argument(fmt::format(
        "{} must be a number or a comma-separated list of numbers; got '{}'.", option, text));
  }
  std::vector<double> values;
  for (const std::string& item : Split(text, ',')) values.push_back(ParseNumber(item, option));
  return values;
}

std::vector<double> PerCell(const std::vector<double>& values, int n, const std::string& option) {
  if (values.size() == 1) return std::vector<double>(n, values[0]);
  if (static_cast<int>(values.size()) != n) {
    throw std::invalid_argument(fmt::format("{} must give one value or one per cell ({}); got {}.",
                                            option, n, values.size()));
  }
  return values;
}

std::vector<double> ParseValues(const std::string& text, const std::string& option) {
  if (text.find(':') == std::string::npos) return ParseList(text, option);
  const std::vector<std::string> parts = Split(text, ':');
  if (parts.size() != 3) {
    throw std::invalid_argument(
        fmt::format("{} must be A:B:N or a comma-separated list; got '{}'.", option, text));
  }
  const double a = ParseNumber(parts[0], option + " A"), b = ParseNumber(parts[1], option + " B");
  const double count = ParseNumber(parts[2], option + " N");
  if (count != std::floor(count) || count < 1 || count > 1e6) {
    throw std::invalid_argument(
        fmt::format("{} N must be an integer in [1, 1000000]; got '{}'.", option, parts[2]));
  }
  const int N = static_cast<int>(count);
  std::vector<double> values;
  for (int k = 0; k < N; ++k) values.push_back(N == 1 ? a : a + (b - a) * k / (N - 1));
  return values;
}

lti::FrequencyGrid ParseGridHz(const std::string& text, bool log) {
  const std::vector<std::string> parts = Split(text, ':');
  if (parts.size() != 3) {
    throw std::invalid_argument(
        fmt::format("--f-hz must be START:STOP:COUNT (e.g. 1:2000:4000); got '{}'.", text));
  }
  const double start = ParseNumber(parts[0], "--f-hz START");
  const double stop = ParseNumber(parts[1], "--f-hz STOP");
  const double count = ParseNumber(parts[2], "--f-hz COUNT");
  if (count != std::floor(count) || count < 2 || count > 1e7) {
    throw std::invalid_argument(
        fmt::format("--f-hz COUNT must be an integer in [2, 10000000]; got '{}'.", parts[2]));
  }
  if (!(start >= 0.0) || !(stop > start) || (log && !(start > 0.0))) {
    throw std::invalid_argument(
        fmt::format("--f-hz must satisfy {} START < STOP; got START = {}, STOP = {}.",
                    log ? "0 <" : "0 <=", start, stop));
  }
  return log ? lti::FrequencyGrid::LogarithmicHz(start, stop, static_cast<int>(count))
             : lti::FrequencyGrid::LinearHz(start, stop, static_cast<int>(count));
}

std::pair<double, double> ParseBandHz(const std::string& text, const std::string& option) {
  const size_t colon = text.find(':');
  if (colon == std::string::npos || text.find(':', colon + 1) != std::string::npos) {
    throw std::invalid_argument(fmt::format("{} must be LO:HI in Hz; got '{}'.", option, text));
  }
  return {ParseNumber(text.substr(0, colon), option + " LO"),
          ParseNumber(text.substr(colon + 1), option + " HI")};
}

std::vector<std::string> ParseNames(const std::string& text) {
  std::vector<std::string> names;
  for (const std::string& item : Split(text, ','))
    if (!item.empty()) names.push_back(item);
  return names;
}

void ControllerOptions::Add(CLI::App* cmd) {
  cmd->add_option("--gain", gain, "controller gain g (V/V): one value, or one per cell a,b,c")
      ->required();
  cmd->add_option("--zeta", zeta, "controller damping ζ: one value, or one per cell")->required();
  cmd->add_option("--fc-hz", fc_hz, "targeted frequency f_c (Hz): one value, or one per cell")
      ->required();
  cmd->add_option("--sign", sign,
                  "loop sign σ: auto (σ_i = −sign G_ii^qs), +1, −1, or one per cell")
      ->capture_default_str();
}

std::string ControllerOptions::Describe() const {
  return fmt::format("--gain {} --zeta {} --fc-hz {}{}", gain, zeta, fc_hz,
                     sign == "auto" ? std::string() : " --sign " + sign);
}

control::ResonantBankSpec ControllerOptions::Spec(int n) const {
  control::ResonantBankSpec spec;
  const std::vector<double> fcs = ParseList(fc_hz, "--fc-hz");
  for (double f : fcs) {
    if (!(f > 0.0) || !std::isfinite(f))
      throw std::invalid_argument(fmt::format("--fc-hz must be > 0; got {}.", f));
  }
  if (fcs.size() == 1) {
    spec.fc_hz = fcs[0];
  } else {
    spec.fcs_hz = PerCell(fcs, n, "--fc-hz");
    spec.fc_hz = spec.ReferenceFcHz();
  }
  spec.gains = PerCell(ParseList(gain, "--gain"), n, "--gain");
  spec.zetas = PerCell(ParseList(zeta, "--zeta"), n, "--zeta");
  if (sign != "auto") spec.signs = PerCell(ParseList(sign, "--sign"), n, "--sign");
  for (int i = 0; i < n; ++i) {
    if (spec.gains[i] < 0.0)
      throw std::invalid_argument(fmt::format("--gain must be >= 0; got {}.", spec.gains[i]));
    if (!(spec.zetas[i] > 0.0))
      throw std::invalid_argument(fmt::format("--zeta must be > 0; got {}.", spec.zetas[i]));
    if (!spec.signs.empty() && spec.signs[i] != 1.0 && spec.signs[i] != -1.0) {
      throw std::invalid_argument(
          fmt::format("--sign must be auto, 1 or -1; got {}.", spec.signs[i]));
    }
  }
  return spec;
}

}  // namespace metabeam::cli
