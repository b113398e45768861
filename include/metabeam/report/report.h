#pragma once
/// @file
/// The report of a study: its figures (Plotly.js specifications), a self-contained HTML page,
/// the data behind every figure (CSV and one MAT file), the plant, the controller bank and a
/// summary, written into one folder at once.

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "metabeam/study/run.h"

namespace metabeam::report {

// The report shows a study (study/run.h).
using study::StageTime;
using study::Study;
using study::SweepCurve;
using study::TargetStudy;

/// One figure: Plotly traces and layout, and what it shows.
struct Figure {
  std::string key;      ///< HTML id suffix and file stem, e.g. "plant"
  std::string title;    ///< e.g. "The plant, open and closed loop"
  std::string caption;  ///< what the figure shows, one paragraph
  /// Plotly traces. An "x" (or "y") holding a string "@name" refers to the shared array
  /// `name` of Figures::arrays, which the page substitutes before plotting.
  nlohmann::json data = nlohmann::json::array();
  nlohmann::json layout = nlohmann::json::object();
  int traces() const { return static_cast<int>(data.size()); }
};

/// The figures and the arrays they share (e.g. the frequency grid).
struct Figures {
  std::vector<Figure> figures;
  nlohmann::json arrays = nlohmann::json::object();
};

/// The report's figures, in order: the plant grid, the collocated Bode plots, the bandgaps at
/// each target, the effect of gain and damping, the experiment against its prediction (if run
/// and stable), the cell importance, and the closed-loop poles. Figures whose data do not
/// exist (an unstable project controller, a plant file without mode shapes) are left out or
/// reduced, and the caption says so.
Figures BuildFigures(const Study& study);

/// One table of the report: a title, column headers and rows of text.
struct Table {
  std::string key, title, note;
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;
};

/// The tables: modes, gain limits, bandgap metrics per target, the experiment's errors, and
/// the assumptions (every key the project file sets, with its value and the source its comment
/// names).
std::vector<Table> BuildTables(const Study& study, const std::string& project_text);

/// A page's heading, its facts (label, text) under it, and its footer line.
struct Page {
  std::string title;
  std::vector<std::pair<std::string, std::string>> facts;
  std::string footer;
};
/// A self-contained HTML page of figures and tables, as RenderHtml's (same style, same
/// script, Plotly.js inlined; `document.body.dataset.rendered` is "true" once all are drawn).
std::string RenderPage(const Page& page, const Figures& figures, const std::vector<Table>& tables,
                       const std::string& plotly_js);

/// The page: one HTML file with Plotly.js (`plotly_js`, its minified source) and every figure's
/// data inlined, so that it works offline. Each figure is `<div class="mb-plot"
/// id="plot-<key>">`; when all are drawn the page sets `document.body.dataset.rendered` to
/// "true".
std::string RenderHtml(const Study& study, const Figures& figures, const std::vector<Table>& tables,
                       const std::string& plotly_js);

/// The minified Plotly.js to inline: the file named by the environment variable
/// METABEAM_PLOTLY_JS, else the one found at build time (node_modules/plotly.js-dist-min).
/// @throws std::runtime_error naming the paths tried and how to install it.
std::string LoadPlotlyJs();

/// The summary (what `run` prints, as JSON): project, plant, modes, verdict, gain limits,
/// per-target designs and metrics, the experiment's errors, the figures with their trace
/// counts, and the time per stage.
nlohmann::json SummaryJson(const Study& study, const Figures& figures);

/// Checks, before any work, that WriteReport may write into `dir`: it does not exist (and its
/// nearest existing ancestor is a writable folder), is empty, or is an earlier report holding
/// nothing but the files that report wrote (the manifest in its marker `.metabeam-report`; for
/// a marker without a manifest, nothing but names a report writes), and none of `inputs` (the
/// command's input files) or `outputs` (its other output files) is inside it. A symbolic link is
/// followed to its folder.
/// @throws std::invalid_argument naming `dir` otherwise, and listing the entries a new report
///         would delete.
void CheckReportDestination(const std::string& dir, const std::vector<std::string>& inputs = {},
                            const std::vector<std::string>& outputs = {});

/// What WriteReport wrote.
struct WrittenReport {
  std::string dir;
  std::vector<std::string> files;  ///< relative to dir, in the order written
  double seconds = 0.0;            ///< time spent writing
  nlohmann::json summary;          ///< what summary.json holds
};

/// The folder a report is being written into (WriteReportFolder), before it takes its place.
class ReportFolder {
 public:
  /// Writes the file `name` with `text` (atomically) and lists it in the manifest.
  void Put(const std::string& name, const std::string& text);
  /// The path of `name` for a writer that writes by path itself (e.g. a MAT file); call
  /// Add(name) once it is written.
  std::string Path(const std::string& name) const;
  void Add(const std::string& name);

 private:
  explicit ReportFolder(std::filesystem::path dir) : dir_(std::move(dir)) {}
  friend WrittenReport WriteReportFolder(const std::string&, const std::vector<std::string>&,
                                         const std::function<void(ReportFolder&)>&);
  std::filesystem::path dir_;
  std::vector<std::string> files_;
};

/// Writes a report folder the way WriteReport does, with the files `fill` puts into it: `dir`
/// checked by CheckReportDestination against `inputs`, the files written into a temporary
/// folder beside it, the marker with the manifest last, and the folder swapped in at once (a
/// failure, `fill`'s exceptions included, leaves `dir` as it was).
/// @throws std::invalid_argument naming the path, or what `fill` throws.
WrittenReport WriteReportFolder(const std::string& dir, const std::vector<std::string>& inputs,
                                const std::function<void(ReportFolder&)>& fill);

/// Writes the report into `dir`: report.html, summary.json, plant.json, the exported bank of the
/// project's controllers (controllers.json and controllers.h, at [digital]'s rate and formats),
/// the data of each figure as CSV, data.mat with every array, and a marker file
/// `.metabeam-report` listing every file written (its manifest). Everything goes to a temporary
/// folder beside `dir` first (registered for removal on an interrupt, io/temporary_paths.h),
/// which then takes the place of `dir` in one exchange, after which the parent folder is
/// `fsync`ed: a failure leaves `dir` as it was. Only what CheckReportDestination accepts is
/// replaced; temporary folders of killed runs beside it are removed.
/// @throws std::invalid_argument naming the path if CheckReportDestination refuses `dir`, or if
///         it cannot be written.
WrittenReport WriteReport(const Study& study, const std::string& dir, const std::string& plotly_js);

}  // namespace metabeam::report
