#pragma once
// Parsing of the command-line values every command shares: numbers, lists, grids, and the
// controller options of `transmissibility` and `stability`. Errors are std::invalid_argument
// naming the option and the value, which main() turns into exit code 2.

#include <CLI/CLI.hpp>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "metabeam/control/resonant_bank.h"
#include "metabeam/io/project.h"
#include "metabeam/lti/frequency_grid.h"
#include "metabeam/study/budget.h"

namespace metabeam::cli {

/// Exit codes (README, "Exit codes").
enum ExitCode : int {
  kExitOk = 0,
  kExitBadInput = 2,  ///< the message names the option, field or file
  kExitFailed = 3,    ///< a computation that could not give a result
  kExitUnstable = 4,  ///< the loop is unstable, so the result asked for does not exist
};

/// What a command does once its options are parsed; returns the exit code.
using Action = std::function<int()>;

/// Adds `name` as an option bound to `value` that refuses NaN and ±inf (CLI11 would parse
/// "nan" into a double): every numeric command-line option goes through here.
CLI::Option* AddNumberOption(CLI::App* cmd, const std::string& name, double& value,
                             const std::string& description);

/// Adds the global --max-memory SIZE option (the memory budget of the command, e.g. 8G).
void AddBudgetOption(CLI::App& app);
/// The budget: --max-memory, else METABEAM_MAX_MEMORY, else study::DefaultResourceBudget().
/// @throws std::invalid_argument naming the option or variable for a size it cannot read.
study::ResourceBudget CurrentBudget();
/// Checks `estimate` against CurrentBudget() before the work starts (@throws
/// std::invalid_argument naming the key or option that drives it), and prints a note on stderr
/// when the work will take long.
void CheckResources(const study::ResourceEstimate& estimate);

/// study::SizeOfProjectPlant with CurrentBudget(): a beam model too large for the budget is
/// refused before it is assembled.
study::ModelSize ProjectSize(const io::Project& project);

/// A finite number. @throws std::invalid_argument naming `option`.
double ParseNumber(const std::string& text, const std::string& option);
/// "a" or "a,b,c": one value for every cell, or one per cell.
std::vector<double> ParseList(const std::string& text, const std::string& option);
/// One value repeated n times, or n values. @throws std::invalid_argument otherwise.
std::vector<double> PerCell(const std::vector<double>& values, int n, const std::string& option);
/// "A:B:N" (N points from A to B, linear) or "a,b,c".
std::vector<double> ParseValues(const std::string& text, const std::string& option);
/// START:STOP:COUNT in Hz as a grid (logarithmic or linear).
lti::FrequencyGrid ParseGridHz(const std::string& text, bool log);
/// "LO:HI" in Hz.
std::pair<double, double> ParseBandHz(const std::string& text, const std::string& option);
/// "a,b,c" as a list of names (empty text: no list).
std::vector<std::string> ParseNames(const std::string& text);

/// The controller options shared by `transmissibility` and `stability`.
struct ControllerOptions {
  std::string gain, zeta, fc_hz, sign = "auto";

  void Add(CLI::App* cmd);
  /// The bank spec for a plant of n cells: one value or one per cell for the gain, ζ, f_c and
  /// sign;
  /// sign "auto" leaves the sign rule to control::MakeResonantBank.
  control::ResonantBankSpec Spec(int n) const;
  /// Runs `work` (a loop analysis with these controllers) and prefixes a bad-input error with
  /// the options: "--gain 1e308 --zeta 0.1 --fc-hz 500: CloseLoop(): ...".
  template <class Work>
  auto Named(Work&& work) const -> decltype(work()) {
    try {
      return work();
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(Describe() + ": " + e.what());
    }
  }
  std::string Describe() const;
};

}  // namespace metabeam::cli
