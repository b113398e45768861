#include <fcntl.h>
#include <fmt/format.h>
#include <stdio.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstring>
#include <filesystem>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include "metabeam/analysis/closed_loop.h"
#include "metabeam/digital/export.h"
#include "metabeam/io/atomic_file.h"
#include "metabeam/io/frf_csv.h"
#include "metabeam/io/input.h"
#include "metabeam/io/mat_arrays.h"
#include "metabeam/io/plant_json.h"
#include "metabeam/io/temporary_paths.h"
#include "metabeam/io/transmissibility_csv.h"
#include "metabeam/report/report.h"
#include "metabeam/study/json.h"
#include "report/internal/figure_kit.h"
#include "report/internal/figures_paper.h"
#include "report/internal/tip.h"

namespace metabeam::report {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

using internal::Columns;
using internal::DbOf;
using study::BandgapJson;

using internal::Complex;
using internal::Real;

// A cube F×p×m as MATLAB's p×m×F (FrequencyResponse::data() is already in that order).
io::MatArray Cube(const std::string& name, const lti::FrequencyResponse& G) {
  io::MatArray a;
  a.name = name;
  a.dims = {static_cast<size_t>(G.num_outputs()), static_cast<size_t>(G.num_inputs()),
            static_cast<size_t>(G.num_frequencies())};
  for (const auto& z : G.data()) {
    a.re.push_back(z.real());
    a.im.push_back(z.imag());
  }
  return a;
}

// The file that marks a folder as a report, which a later run may replace.
constexpr const char* kMarker = ".metabeam-report";

// Folders "<stem>.tmp-<pid>" and "<stem>.old-<pid>" left beside the report by runs that were
// killed (their process is gone).
void RemoveStaleSiblings(const fs::path& parent, const std::string& stem) {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(parent, ec)) {
    const std::string name = entry.path().filename().string();
    for (const char* tag : {".tmp-", ".old-"}) {
      const std::string prefix = stem + tag;
      if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) continue;
      const std::string pid = name.substr(prefix.size());
      if (pid.find_first_not_of("0123456789") != std::string::npos) continue;
      if (pid == std::to_string(::getpid()) || fs::exists("/proc/" + pid)) continue;
      std::error_code ignored;
      fs::remove_all(entry.path(), ignored);
    }
  }
}

// The first line of the marker, and the prefix of each line of its manifest.
constexpr const char* kMarkerText =
    "This folder is a report of metabeam run; the next run into it replaces it, if it holds "
    "only the files listed here.\n";
constexpr const char* kManifestPrefix = "file: ";

// The names a report wrote before the marker listed them: a folder with an old marker is
// replaced only if it holds nothing else.
const std::set<std::string>& NamesAReportWrites() {
  static const std::set<std::string> names = {"report.html",
                                              "summary.json",
                                              "plant.json",
                                              "controllers.json",
                                              "controllers.h",
                                              "data.mat",
                                              "plant_open.csv",
                                              "plant_closed.csv",
                                              "bandgaps.csv",
                                              "sweep_gain.csv",
                                              "sweep_damping.csv",
                                              "experiment.csv",
                                              "cells.csv",
                                              "poles.csv",
                                              "modes.csv",
                                              "transmissibility.csv",
                                              "measured_closed_loop.csv",
                                              "mechanism.csv",
                                              "gain_study.csv",
                                              "highpass_dip.csv",
                                              "trend.csv",
                                              "graded.csv",
                                              "two_bands.csv",
                                              "tip.csv",
                                              "base_experiment.csv",
                                              kMarker};
  return names;
}

// The files the marker lists, or nullopt for a marker written before it held a manifest.
std::optional<std::set<std::string>> ReadManifest(const fs::path& marker) {
  std::istringstream in(io::ReadFile(marker.string(), io::kMaxProjectFileBytes));
  std::set<std::string> files;
  bool any = false;
  const std::string prefix = kManifestPrefix;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(prefix, 0) != 0) continue;
    files.insert(line.substr(prefix.size()));
    any = true;
  }
  if (!any) return std::nullopt;
  return files;
}

// The marker's text: what it is and the manifest of `files`.
std::string MarkerText(const std::vector<std::string>& files) {
  std::string text = kMarkerText;
  for (const std::string& f : files) text += kManifestPrefix + f + "\n";
  return text;
}

// Syncs the folder `dir`, so that a rename or exchange inside it is on disk.
void SyncFolder(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) {
    throw std::runtime_error(
        fmt::format("cannot sync the folder '{}': {}.", dir.string(), std::strerror(errno)));
  }
  int err = 0;
  while (::fsync(fd) != 0) {
    if (errno == EINTR) continue;
    err = errno;
    break;
  }
  ::close(fd);
  // Some file systems cannot sync a folder (EINVAL).
  if (err != 0 && err != EINVAL) {
    throw std::runtime_error(
        fmt::format("cannot sync the folder '{}': {}.", dir.string(), std::strerror(err)));
  }
}

// The report folder `dir` with a symbolic link followed, so that the link's target is
// replaced and the link stays a link. @throws std::invalid_argument for a dangling link.
fs::path ResolveReportFolder(const std::string& dir) {
  const fs::path target = fs::absolute(dir).lexically_normal();
  std::error_code ec;
  if (!fs::is_symlink(target, ec)) return target;
  const fs::path resolved = fs::canonical(target, ec);
  if (ec) {
    throw std::invalid_argument(
        fmt::format("cannot write the report into '{}': it is a symbolic link to a folder that "
                    "does not exist ({}).",
                    dir, ec.message()));
  }
  return resolved;
}

}  // namespace

json SummaryJson(const Study& s, const Figures& figures) {
  const int n = s.plant.num_cells();
  json j;
  j["project"] = s.project.path;
  j["plant"] = s.twin                     ? json("beam model")
               : s.project.measured_plant ? json(s.project.measured_plant->frf)
                                          : json(s.project.plant_file);
  j["plant_description"] = s.plant_description;
  if (s.project.calibration) {
    const io::CalibrationSource& c = *s.project.calibration;
    j["calibration"] = {{"measured", c.measured},
                        {"date", c.date},
                        {"free", c.free},
                        {"sigma", c.sigma > 0.0 ? json(c.sigma) : json(nullptr)}};
  }
  j["cells"] = n;
  j["states"] =
      s.plant.has_state_space() ? json(s.plant.model().state_space().num_states()) : json(nullptr);
  j["notes"] = s.notes;
  j["frequencies_hz"] = study::VectorJson(s.mode_hz);
  j["damping"] = study::VectorJson(s.mode_zeta);
  const auto& spec = s.project.controller.bank;
  j["fc_hz"] = spec.ReferenceFcHz();
  j["zeta"] = spec.ReferenceZeta();
  if (!spec.fcs_hz.empty()) j["fc_hz_per_cell"] = spec.fcs_hz;
  if (!spec.zetas.empty()) j["zeta_per_cell"] = spec.zetas;
  std::vector<double> gains;
  for (const auto& law : s.bank.laws()) gains.push_back(law.gain);
  j["gain"] = gains;
  j["stable"] = s.baseline.stability.stable;
  j["status"] = !s.baseline.stability.decided ? "insufficient_data"
                : s.baseline.stability.stable ? "stable"
                                              : "unstable";
  if (!s.baseline.stability.reason.empty()) j["reason"] = s.baseline.stability.reason;
  j["verdict"] = s.baseline.stability.message;
  const control::GainLimit& L = s.baseline.limit;
  j["gain_limit_status"] = control::ToString(L.status);
  j["gain_scale_limit"] = study::GainScaleJson(L);
  j["method"] = L.method;
  j["crossing_hz"] =
      L.status == control::GainLimitStatus::kFound ? json(L.crossing_hz) : json(nullptr);
  if (!L.reason.empty()) j["gain_limit_reason"] = L.reason;
  j["qs_gain"] = study::VectorJson(L.qs_gain);
  j["qs_limit"] = study::VectorJson(L.qs_limit);
  j["poles"] = study::PolesJson(s.baseline.stability.poles);
  if (s.baseline.has_response) {
    j["depth_db"] = s.baseline.summary.depth_db;
    j["f_depth_hz"] = s.baseline.summary.f_depth_hz;
    j["mean_db"] = s.baseline.summary.mean_db;
    j["band_hz"] = {s.baseline.summary.band_lo_hz, s.baseline.summary.band_hi_hz};
  }
  j["targets"] = json::array();
  for (const TargetStudy& t : s.targets) {
    json e = {{"fc_hz", t.fc_hz}, {"stable", t.stable}};
    if (!t.stable) {
      e["message"] = t.message;
    } else {
      e["zeta"] = t.design.zeta;
      e["gains"] = study::VectorJson(t.design.gains);
      e["margin"] = t.design.margin;
      e["scale_limit"] = t.design.scale_limit;
      e["mean_db"] = t.design.mean_db;
      e["band_hz"] = {t.design.band_lo_hz, t.design.band_hi_hz};
      e["spillover_db"] = t.design.spillover_db;
      e["f_spillover_hz"] = t.design.f_spillover_hz;
      e["spillover_limited"] = t.design.spillover_limited;
      e["strain"] = BandgapJson(t.design.result.strain);
      e["slowest_pole"] =
          t.stability.poles.size() ? json(t.stability.poles.real().maxCoeff()) : json(nullptr);
      json lost = json::array();
      for (const auto& c : t.cells.cells)
        lost.push_back(c.stable ? json(c.lost_db) : json(nullptr));
      e["cell_lost_db"] = lost;
    }
    j["targets"].push_back(e);
  }
  if (s.experiment && s.experiment->stable()) {
    const auto& e = *s.experiment;
    j["experiment"] = {{"rms_db_error", e.end_to_end.rms_db_error},
                       {"max_db_error", e.end_to_end.max_db_error},
                       {"coherent_fraction", e.end_to_end.coherent_fraction()},
                       {"against_continuous_rms_db", e.against_continuous.rms_db_error},
                       {"digital_depth_db", e.cost.digital_bandgap.depth_db},
                       {"continuous_depth_db", e.cost.continuous_bandgap.depth_db},
                       {"digital_gain_scale_limit",
                        e.cost.digital_limit_status == control::GainLimitStatus::kUnbounded
                            ? json(nullptr)
                            : json(e.cost.digital_gain_scale_limit)},
                       {"saturation_count", e.record.saturation.total()},
                       {"segments", e.estimate.segments}};
  } else {
    j["experiment"] = {{"status", s.experiment_message}};
  }
  if (s.measured_closed_loop) {
    const study::ClosedLoopComparison& c = *s.measured_closed_loop;
    json sensors = json::array();
    for (int i = 0; i < n; ++i)
      sensors.push_back({{"rms_db_error", c.rms_db_error(i)}, {"max_db_error", c.max_db_error(i)}});
    j["measured"]["closed_loop"] = {{"file", c.file},
                                    {"rms_db_error", c.rms_db_error(n)},
                                    {"max_db_error", c.max_db_error(n)},
                                    {"band_hz", {c.band_hz.first, c.band_hz.second}},
                                    {"points", c.f_hz.size()},
                                    {"sensors", sensors},
                                    {"note", c.note}};
  }
  if (s.graded) j["graded"] = study::GradedJson(*s.graded);
  internal::AddTipJson(s, j);
  j["paper"] = study::PaperStudyJson(
      s.paper, s.project, s.grid,
      analysis::OpenLoopTransmissibility(s.loop_open, s.project.analysis.excitation - 1)
          .EndToEnd());
  json figs = json::array();
  for (const Figure& f : figures.figures)
    figs.push_back({{"key", f.key}, {"title", f.title}, {"traces", f.traces()}});
  j["report"] = {{"figures", figs}};
  json timings = json::array();
  for (const StageTime& t : s.timings)
    timings.push_back({{"stage", t.stage}, {"seconds", t.seconds}});
  j["timings"] = timings;
  return j;
}

void CheckReportDestination(const std::string& dir, const std::vector<std::string>& inputs,
                            const std::vector<std::string>& outputs) {
  // Only a report (or an empty folder) is replaced: `--out ~` must not delete a home folder.
  const fs::path target = ResolveReportFolder(dir);
  std::error_code ec;
  // The folder beside which the temporary report is made must exist or be creatable.
  io::CheckOutputFolder(target.parent_path().string());
  const auto inside = [&](const std::string& path) {
    if (path.empty()) return false;
    const fs::path in = fs::weakly_canonical(path, ec);
    if (ec) return false;
    const fs::path out = fs::weakly_canonical(target, ec);
    if (ec) return false;
    const auto [o, i] = std::mismatch(out.begin(), out.end(), in.begin(), in.end());
    return o == out.end();
  };
  for (const std::string& input : inputs) {
    if (inside(input)) {
      throw std::invalid_argument(fmt::format(
          "cannot write the report into '{}': the input '{}' is inside it; choose another "
          "folder.",
          dir, input));
    }
  }
  for (const std::string& output : outputs) {
    if (inside(output)) {
      throw std::invalid_argument(fmt::format(
          "cannot write the report into '{}': the output '{}' would be inside it, and the report "
          "replaces the folder whole; write it elsewhere.",
          dir, output));
    }
  }
  if (!fs::exists(fs::symlink_status(target, ec))) return;
  if (!fs::is_directory(target, ec)) {
    throw std::invalid_argument(fmt::format(
        "'{}' exists and is not a metabeam report (it is not a folder); choose another folder.",
        dir));
  }
  if (fs::is_empty(target, ec)) return;
  if (!fs::exists(fs::symlink_status(target / kMarker, ec))) {
    throw std::invalid_argument(fmt::format(
        "'{}' exists and is not a metabeam report (it has no {}); choose another folder, or "
        "empty or remove this one.",
        dir, kMarker));
  }
  // Only what the report wrote is replaced: anything added since (notes, data) keeps the
  // folder, and is named.
  const std::optional<std::set<std::string>> manifest = ReadManifest(target / kMarker);
  const std::set<std::string>& written = manifest ? *manifest : NamesAReportWrites();
  std::vector<std::string> foreign;
  for (const auto& entry : fs::directory_iterator(target, ec)) {
    const std::string name = entry.path().filename().string();
    const bool regular = fs::is_regular_file(fs::symlink_status(entry.path(), ec));
    if (!regular || !written.count(name)) foreign.push_back(regular ? name : name + "/");
  }
  if (ec) {
    throw std::invalid_argument(
        fmt::format("cannot write the report into '{}': {}.", dir, ec.message()));
  }
  if (!foreign.empty()) {
    std::sort(foreign.begin(), foreign.end());
    std::string list;
    for (size_t k = 0; k < foreign.size(); ++k) list += (k ? ", " : "") + foreign[k];
    throw std::invalid_argument(fmt::format(
        "'{}' is an earlier report, but holds {} it did not write ({}); a new report would "
        "delete {}. Move {} elsewhere, or choose another folder.",
        dir, foreign.size() == 1 ? "an entry" : "entries", list,
        foreign.size() == 1 ? "it" : "them", foreign.size() == 1 ? "it" : "them"));
  }
}

void ReportFolder::Put(const std::string& name, const std::string& text) {
  io::WriteFileAtomically((dir_ / name).string(), text);
  files_.push_back(name);
}

std::string ReportFolder::Path(const std::string& name) const { return (dir_ / name).string(); }

void ReportFolder::Add(const std::string& name) { files_.push_back(name); }

WrittenReport WriteReportFolder(const std::string& dir, const std::vector<std::string>& inputs,
                                const std::function<void(ReportFolder&)>& fill) {
  const auto start = std::chrono::steady_clock::now();
  WrittenReport out;
  out.dir = dir;
  const fs::path target = ResolveReportFolder(dir);
  const fs::path parent = target.parent_path();
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) {
    throw std::invalid_argument(
        fmt::format("cannot create the folder '{}': {}.", parent.string(), ec.message()));
  }
  CheckReportDestination(dir, inputs);
  const std::string stem = target.filename().string();
  RemoveStaleSiblings(parent, stem);
  const fs::path tmp = parent / fmt::format("{}.tmp-{}", stem, ::getpid());
  // Removed if the run is interrupted (io/temporary_paths.h).
  const io::TemporaryPathGuard guard(tmp.string());
  fs::remove_all(tmp, ec);
  fs::create_directory(tmp, ec);
  if (ec) {
    throw std::invalid_argument(
        fmt::format("cannot create the folder '{}': {}.", tmp.string(), ec.message()));
  }
  try {
    ReportFolder folder(tmp);
    fill(folder);
    out.files = folder.files_;
    // Last: the marker and the manifest of every file written, itself included.
    std::vector<std::string> manifest = out.files;
    manifest.push_back(kMarker);
    io::WriteFileAtomically((tmp / kMarker).string(), MarkerText(manifest));
    out.files.push_back(kMarker);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  // Swap the finished folder in. With an earlier report there, the two are exchanged in one
  // step (renameat2 RENAME_EXCHANGE), so that `dir` is at every moment the old report or the new
  // one; the old one, now at the temporary name, is then removed.
  if (fs::exists(target)) {
    if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, target.c_str(), RENAME_EXCHANGE) == 0) {
      fs::remove_all(tmp, ec);
    } else {
      // A file system without the exchange: move the old report aside first.
      const fs::path old = parent / fmt::format("{}.old-{}", stem, ::getpid());
      const io::TemporaryPathGuard old_guard(old.string());
      fs::rename(target, old, ec);
      if (!ec) fs::rename(tmp, target, ec);
      if (ec) {
        if (!fs::exists(target) && fs::exists(old)) fs::rename(old, target);
        fs::remove_all(tmp);
        throw std::invalid_argument(
            fmt::format("cannot replace '{}': {}.", target.string(), ec.message()));
      }
      fs::remove_all(old, ec);
    }
    SyncFolder(parent);
  } else {
    fs::rename(tmp, target, ec);
    if (ec) {
      fs::remove_all(tmp);
      throw std::invalid_argument(
          fmt::format("cannot write '{}': {}.", target.string(), ec.message()));
    }
    SyncFolder(parent);
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

WrittenReport WriteReport(const Study& s, const std::string& dir, const std::string& plotly_js) {
  std::vector<std::string> inputs;
  for (const std::string& input :
       {s.project.path, s.project.plant_file,
        s.project.measured_plant ? s.project.measured_plant->frf : std::string(),
        s.project.measured.closed_loop})
    if (!input.empty()) inputs.push_back(input);
  json summary;
  WrittenReport out = WriteReportFolder(dir, inputs, [&](ReportFolder& folder) {
    const Figures figures = BuildFigures(s);
    const std::string project_text = io::ReadFile(s.project.path, io::kMaxProjectFileBytes);
    const std::vector<Table> tables = BuildTables(s, project_text);

    // The data behind each figure.
    const Eigen::VectorXd f = s.grid.hz();
    folder.Put("plant_open.csv", io::FormatFrfCsv(s.loop_open));
    if (s.loop_closed.num_frequencies() > 0)
      folder.Put("plant_closed.csv", io::FormatFrfCsv(s.loop_closed));
    const Eigen::VectorXcd open_ratio =
        analysis::OpenLoopTransmissibility(s.loop_open, s.project.analysis.excitation - 1)
            .EndToEnd();
    const Eigen::VectorXd open_db = DbOf(open_ratio);
    {
      std::vector<std::string> names = {"f_hz", "open_db"};
      std::vector<Eigen::VectorXd> keep;
      keep.reserve(s.targets.size());
      std::vector<const Eigen::VectorXd*> cols = {&f, &open_db};
      for (const TargetStudy& t : s.targets) {
        if (!t.stable) continue;
        keep.push_back(open_db + t.design.result.attenuation_db);
        names.push_back(fmt::format("closed_db_fc{:g}", t.fc_hz));
      }
      for (const auto& k : keep) cols.push_back(&k);
      folder.Put("bandgaps.csv", Columns(names, cols));
    }
    for (int side = 0; side < 2; ++side) {
      const auto& curves = side == 0 ? s.gain_sweep : s.damping_sweep;
      if (curves.empty()) continue;
      std::vector<std::string> names = {"f_hz", "open_db"};
      std::vector<Eigen::VectorXd> keep;
      keep.reserve(curves.size());
      std::vector<const Eigen::VectorXd*> cols = {&f, &open_db};
      for (const SweepCurve& c : curves) {
        if (!c.stable) continue;
        keep.push_back(open_db + c.attenuation_db);
        names.push_back(side == 0 ? fmt::format("closed_db_gain{:g}", c.gain)
                                  : fmt::format("closed_db_zeta{:g}", c.value));
      }
      for (const auto& k : keep) cols.push_back(&k);
      folder.Put(side == 0 ? "sweep_gain.csv" : "sweep_damping.csv", Columns(names, cols));
    }
    internal::PutPaperData(s, folder);
    internal::PutTipData(s, folder);
    if (s.measured_closed_loop) {
      const study::ClosedLoopComparison& c = *s.measured_closed_loop;
      std::string csv = "f_hz,measured_re,measured_im,predicted_re,predicted_im\n";
      for (Eigen::Index k = 0; k < c.f_hz.size(); ++k) {
        csv += fmt::format("{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}\n", c.f_hz(k),
                           c.measured_ratio(k).real(), c.measured_ratio(k).imag(),
                           c.predicted_ratio(k).real(), c.predicted_ratio(k).imag());
      }
      folder.Put("measured_closed_loop.csv", csv);
    }
    if (s.experiment && s.experiment->stable()) {
      const auto& e = *s.experiment;
      const int n = s.plant.num_cells();
      const int column = s.project.experiment.excitation_cell == n - 1 ? 0 : n - 1;
      const Eigen::VectorXd est = DbOf(e.estimated.col(column)), dig = DbOf(e.digital.col(column)),
                            con = DbOf(e.continuous.col(column)), coh = e.coherence.col(column);
      folder.Put("experiment.csv",
                 Columns({"f_hz", "estimated_db", "digital_db", "continuous_db", "coherence"},
                         {&e.f_hz, &est, &dig, &con, &coh}));
    }
    {
      std::string csv = "fc_hz,cell,lost_db\n";
      for (const TargetStudy& t : s.targets) {
        if (!t.stable) continue;
        for (const auto& c : t.cells.cells)
          csv += fmt::format("{:.17g},{},{}\n", t.fc_hz, c.cell,
                             c.stable ? fmt::format("{:.17g}", c.lost_db) : "nan");
      }
      folder.Put("cells.csv", csv);
    }
    if (s.plant.has_state_space()) {
      std::string csv = "set,re,im\n";
      for (const auto& p : s.open_loop_poles)
        csv += fmt::format("open,{:.17g},{:.17g}\n", p.real(), p.imag());
      for (const TargetStudy& t : s.targets) {
        if (!t.stable) continue;
        for (const auto& p : t.stability.poles)
          csv += fmt::format("fc{:g},{:.17g},{:.17g}\n", t.fc_hz, p.real(), p.imag());
      }
      folder.Put("poles.csv", csv);
    }
    folder.Put("modes.csv", Columns({"f_hz", "zeta"}, {&s.mode_hz, &s.mode_zeta}));
    if (s.baseline.has_response) {
      folder.Put("transmissibility.csv",
                 io::FormatTransmissibilityCsv(s.baseline.open_loop, s.baseline.closed_loop,
                                               s.plant.num_cells() - 1));
    }

    // Every array in one MAT file.
    std::vector<io::MatArray> arrays;
    arrays.push_back(Real("f_hz", f));
    arrays.push_back(Cube("G_open", s.loop_open));
    if (s.loop_closed.num_frequencies() > 0) arrays.push_back(Cube("G_closed", s.loop_closed));
    arrays.push_back(Complex("T_open", open_ratio));
    {
      std::vector<double> fcs;
      Eigen::MatrixXd attenuation(f.size(), 0);
      for (const TargetStudy& t : s.targets) {
        if (!t.stable) continue;
        fcs.push_back(t.fc_hz);
        attenuation.conservativeResize(Eigen::NoChange, attenuation.cols() + 1);
        attenuation.col(attenuation.cols() - 1) = t.design.result.attenuation_db;
      }
      arrays.push_back(Real(
          "target_fc_hz",
          Eigen::Map<const Eigen::VectorXd>(fcs.data(), static_cast<Eigen::Index>(fcs.size()))));
      arrays.push_back(Real("target_attenuation_db", attenuation));
    }
    for (int side = 0; side < 2; ++side) {
      const auto& curves = side == 0 ? s.gain_sweep : s.damping_sweep;
      std::vector<double> values, gains;
      Eigen::MatrixXd attenuation = Eigen::MatrixXd::Constant(
          f.size(), static_cast<Eigen::Index>(curves.size()), std::nan(""));
      for (size_t k = 0; k < curves.size(); ++k) {
        values.push_back(curves[k].value);
        gains.push_back(curves[k].gain);
        if (curves[k].stable)
          attenuation.col(static_cast<Eigen::Index>(k)) = curves[k].attenuation_db;
      }
      const std::string prefix = side == 0 ? "sweep_gain" : "sweep_damping";
      arrays.push_back(Real(prefix + (side == 0 ? "_fraction" : "_zeta"),
                            Eigen::Map<const Eigen::VectorXd>(
                                values.data(), static_cast<Eigen::Index>(values.size()))));
      arrays.push_back(
          Real(prefix + "_g", Eigen::Map<const Eigen::VectorXd>(
                                  gains.data(), static_cast<Eigen::Index>(gains.size()))));
      arrays.push_back(Real(prefix + "_attenuation_db", attenuation));
    }
    {
      // Cell importance: cells × targets (NaN where the design or the cell's removal is
      // unstable), and each target's closed-loop poles in one column per target.
      const Eigen::Index n = s.plant.num_cells(), T = static_cast<Eigen::Index>(s.targets.size());
      Eigen::MatrixXd lost = Eigen::MatrixXd::Constant(n, T, std::nan(""));
      Eigen::Index most = 0;
      for (const TargetStudy& t : s.targets) most = std::max(most, t.stability.poles.size());
      Eigen::MatrixXcd poles =
          Eigen::MatrixXcd::Constant(most, T, std::complex<double>(std::nan(""), std::nan("")));
      std::vector<double> all_fc;
      for (Eigen::Index k = 0; k < T; ++k) {
        const TargetStudy& t = s.targets[static_cast<size_t>(k)];
        all_fc.push_back(t.fc_hz);
        if (!t.stable) continue;
        for (const auto& c : t.cells.cells)
          if (c.stable) lost(c.cell - 1, k) = c.lost_db;
        poles.col(k).head(t.stability.poles.size()) = t.stability.poles;
      }
      arrays.push_back(Real("cells_fc_hz", Eigen::Map<const Eigen::VectorXd>(
                                               all_fc.data(), static_cast<Eigen::Index>(T))));
      arrays.push_back(Real("cells_lost_db", lost));
      arrays.push_back(Complex("closed_loop_poles", poles));
    }
    arrays.push_back(Real("mode_hz", s.mode_hz));
    arrays.push_back(Real("mode_zeta", s.mode_zeta));
    arrays.push_back(Complex("open_loop_poles", s.open_loop_poles));
    if (s.experiment && s.experiment->stable()) {
      const auto& e = *s.experiment;
      arrays.push_back(Real("experiment_f_hz", e.f_hz));
      arrays.push_back(Complex("experiment_estimated", e.estimated));
      arrays.push_back(Complex("experiment_digital", e.digital));
      arrays.push_back(Complex("experiment_continuous", e.continuous));
      arrays.push_back(Real("experiment_coherence", e.coherence));
    }
    internal::AppendTipArrays(s, &arrays);
    io::WriteMatArrays(arrays, folder.Path("data.mat"));
    folder.Add("data.mat");

    // The plant and the controller bank as the FPGA runs it.
    if (s.plant.has_state_space()) {
      io::WritePlantJson(s.plant.model(), folder.Path("plant.json"));
      folder.Add("plant.json");
    }
    const digital::DigitalSpec& d = s.project.experiment.digital;
    const digital::ControllerExport e = digital::MakeControllerExport(
        s.bank.laws(), d.fs_hz, d.method, d.delay_samples, d.fixed, s.project.path);
    folder.Put("controllers.json", digital::ControllerExportJson(e));
    folder.Put("controllers.h", digital::ControllerExportCHeader(e));

    summary = SummaryJson(s, figures);
    folder.Put("summary.json", summary.dump(2) + "\n");
    folder.Put("report.html", RenderHtml(s, figures, tables, plotly_js));
  });
  out.summary = std::move(summary);
  return out;
}

}  // namespace metabeam::report
