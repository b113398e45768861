#pragma once
// Printing and writing shared by the commands: pole lines, gain limits, bandgaps, the
// quasi-static gain table, the model and digital summaries, a progress bar, and JSON files.

#include <chrono>
#include <complex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "metabeam/analysis/bandgap.h"
#include "metabeam/beam/twin.h"
#include "metabeam/control/stability.h"
#include "metabeam/digital/sampled_loop.h"
#include "metabeam/io/project.h"
#include "metabeam/lti/plant.h"
#include "metabeam/study/modes.h"

namespace metabeam::cli {

/// "Re Im frequency damping" of one pole, aligned for a table.
std::string FormatPole(const std::complex<double>& p);
/// "gain limit: …; quasi-static limit …", one line.
std::string GainLimitLine(const control::GainLimit& limit);
/// The depth and each threshold's band of one metric, labelled.
void PrintBandgap(const char* label, const analysis::BandgapMetrics& m);
/// The n×n quasi-static loop gain as a table with its collocated range and largest cross-gain.
void PrintQuasiStaticGain(const study::QuasiStaticSummary& qs);
/// The "model" and "electrical" lines of a twin.
void PrintModelLine(const beam::Twin& twin);
/// A plant file's size, its poles as modes and its G^qs.
void PrintPlantModes(const lti::Plant& plant, const std::string& path);
/// One line per part of the digital implementation, for `simulate` and `export`.
void PrintDigital(const digital::DigitalSpec& d);
/// The input files of a project: the project file and, without a beam model, its plant file.
std::vector<std::string> ProjectInputs(const std::string& project_path, const io::Project& project);
/// Checks, before any work, every output file of a command (empty paths are skipped): each can
/// be written and is none of `inputs` (io::CheckOutputPath), and no two name the same file.
/// With an output folder `out_dir`, it also checks that the folder can be written or created,
/// and the files `out_files` inside it as outputs too (io::CheckOutputFolder).
/// @throws std::invalid_argument naming the path.
void CheckOutputs(const std::vector<std::string>& outputs, const std::vector<std::string>& inputs,
                  const std::string& out_dir = "", const std::vector<std::string>& out_files = {});
/// Writes `j` to `path` atomically, indented by `indent`, with a final newline.
void WriteJsonFile(const std::string& path, const nlohmann::json& j, int indent = 2);
/// Prints "metabeam: <message>" on stderr and returns kExitUnstable.
int ReportUnstable(const std::string& message);

/// A progress bar on stderr, shown once the work has taken more than a second.
class Progress {
 public:
  explicit Progress(std::string label);
  void operator()(int done, int total);

 private:
  std::string label_;
  std::chrono::steady_clock::time_point start_;
  double drawn_ = -1.0;
  bool shown_ = false;
};

/// Seconds since `start`.
double SecondsSince(std::chrono::steady_clock::time_point start);

}  // namespace metabeam::cli
