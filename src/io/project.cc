#include "metabeam/io/project.h"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <tuple>
#include <vector>

#include "io/internal/project_toml.h"
#include "metabeam/digital/biquad.h"
#include "metabeam/io/atomic_file.h"

namespace metabeam::io {
namespace {

using internal::NodeFor;
using internal::ReadBeamSpec;
using internal::ReadExperiment;
using internal::TomlReader;

// The beam model's tables other than [beam]; they are allowed only with [beam].
const std::vector<std::string> kBeamTables = {"cells", "patch", "damping",    "electrical",
                                              "mesh",  "modes", "calibration"};

// Records the line of every key under `table` (full names such as "analysis.points"); array
// elements are not keys of their own.
void RecordKeyLines(const toml::table& table, const std::string& prefix,
                    std::map<std::string, int>& lines) {
  for (const auto& [key, node] : table) {
    const std::string name = prefix + std::string(key.str());
    if (node.source().begin.line > 0) lines[name] = static_cast<int>(node.source().begin.line);
    if (const toml::table* sub = node.as_table()) RecordKeyLines(*sub, name + ".", lines);
  }
}

}  // namespace

std::string KeyPlace(const Project& project, const std::string& key) {
  const auto it = project.key_lines.find(key);
  if (it == project.key_lines.end()) return project.path;
  return fmt::format("{}:{}", project.path, it->second);
}

Project ParseProject(const std::string& text, const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw std::invalid_argument(
        fmt::format("{}:{}: not valid TOML: {}", source, e.source().begin.line, e.description()));
  }
  TomlReader read(source);
  read.CheckKeys(root, "",
                 {"plant", "beam", "cells", "patch", "damping", "electrical", "mesh", "modes",
                  "controller", "analysis", "design", "digital", "excitation", "accelerometers",
                  "estimation", "measured", "calibration"});
  Project project;
  project.path = source;
  RecordKeyLines(root, "", project.key_lines);

  // Exactly one of the two ways to give the plant.
  const toml::node* plant_node = root.get("plant");
  const toml::node* beam_node = root.get("beam");
  if (plant_node && beam_node) {
    read.Fail(beam_node,
              fmt::format("[plant] (line {}) and [beam] are both given: a project takes either "
                          "[plant] file = \"...\" (a plant file) or a [beam] table (a beam "
                          "model), not both.",
                          plant_node->source().begin.line));
  }
  if (!plant_node && !beam_node) {
    read.Fail(nullptr,
              "a project needs [plant] file = \"...\" (a plant file), [plant] frf = \"...\" (a "
              "measured FRF) or a [beam] table (a beam model); found none.");
  }

  bool centers_derived = true;
  if (plant_node) {
    for (const std::string& name : kBeamTables) {
      if (const toml::node* node = root.get(name)) {
        read.Fail(node, fmt::format("[{}] is allowed only with a [beam] table (a beam model); "
                                    "this project names its plant in [plant].",
                                    name));
      }
    }
    const toml::table* plant = plant_node->as_table();
    if (!plant) read.Fail(plant_node, "the table [plant] with key 'file' or 'frf' is required.");
    read.CheckKeys(*plant, "plant.",
                   {"file", "frf", "sensors", "actuators", "model", "unstable_poles"});
    auto resolve = [&](const std::string& name) {
      std::filesystem::path path(name);
      if (path.is_relative()) path = std::filesystem::path(source).parent_path() / path;
      return path.lexically_normal().string();
    };
    const toml::node* file = plant->get("file");
    const toml::node* frf = plant->get("frf");
    if (file && frf) {
      read.Fail(frf, fmt::format("plant.file (line {}) and plant.frf are both given: a plant is "
                                 "a plant file or a measured FRF, not both.",
                                 file->source().begin.line));
    }
    if (frf) {
      if (!frf->is_string() || frf->value<std::string>().value().empty()) {
        read.Fail(frf, fmt::format("plant.frf must name an FRF file (UFF58, MAT or CSV); got {}.",
                                   TomlReader::Describe(*frf)));
      }
      MeasuredPlantConfig m;
      m.frf = resolve(frf->value<std::string>().value());
      auto names = [&](const char* key, std::vector<std::string>& out) {
        const toml::node* node = plant->get(key);
        if (!node) return;
        const toml::array* list = node->as_array();
        if (!list || list->empty()) {
          read.Fail(node, fmt::format("plant.{} must be a non-empty list of channel names; got {}.",
                                      key, TomlReader::Describe(*node)));
        }
        for (size_t k = 0; k < list->size(); ++k) {
          const toml::node& item = *list->get(k);
          if (!item.is_string() || item.value<std::string>().value().empty()) {
            read.Fail(&item, fmt::format("plant.{}[{}] must be a channel name; got {}.", key, k,
                                         TomlReader::Describe(item)));
          }
          const std::string name = item.value<std::string>().value();
          if (std::find(out.begin(), out.end(), name) != out.end())
            read.Fail(&item, fmt::format("plant.{}[{}] = \"{}\" repeats a channel.", key, k, name));
          out.push_back(name);
        }
      };
      names("sensors", m.sensors);
      names("actuators", m.actuators);
      if (!m.sensors.empty() && !m.actuators.empty() && m.sensors.size() != m.actuators.size()) {
        read.Fail(plant->get("actuators"),
                  fmt::format("plant.actuators must name one actuator per sensor (one pair per "
                              "cell): {} sensors, {} actuators.",
                              m.sensors.size(), m.actuators.size()));
      }
      if (const toml::node* n = plant->get("model")) {
        const auto v = n->value<std::string>();
        if (!n->is_string() || (*v != "none" && *v != "fit")) {
          read.Fail(n, fmt::format("plant.model must be \"none\" or \"fit\"; got {}.",
                                   TomlReader::Describe(*n)));
        }
        m.model = *v;
      }
      if (const toml::node* n = plant->get("unstable_poles")) {
        const auto v = n->value<int64_t>();
        if (!n->is_integer() || *v < 0 || *v > 1000) {
          read.Fail(n,
                    fmt::format("plant.unstable_poles must be an integer count in 0…1000; got {}.",
                                TomlReader::Describe(*n)));
        }
        m.unstable_poles = static_cast<int>(*v);
      }
      project.measured_plant = std::move(m);
    } else {
      for (const char* key : {"sensors", "actuators", "model", "unstable_poles"}) {
        if (const toml::node* n = plant->get(key))
          read.Fail(n, fmt::format("plant.{} belongs to a measured plant (plant.frf).", key));
      }
      if (!file || !file->is_string()) {
        read.Fail(file ? file : plant_node,
                  "plant.file must be a string naming a plant JSON file (or give plant.frf).");
      }
      if (file->value<std::string>().value().empty()) {
        read.Fail(file,
                  "plant.file must name a plant JSON file (metabeam.statespace/1); got \"\".");
      }
      project.plant_file = resolve(file->value<std::string>().value());
    }
  } else {
    project.beam = ReadBeamSpec(read, root, centers_derived);
  }

  if (const toml::table* t =
          read.Table(root, "calibration", {"measured", "date", "free", "sigma"})) {
    CalibrationSource c;
    auto read_string = [&](const char* key, std::string& out) {
      const toml::node* n = t->get(key);
      if (!n) return;
      if (!n->is_string() || n->value<std::string>().value().empty()) {
        read.Fail(n, fmt::format("calibration.{} must be a non-empty string; got {}.", key,
                                 TomlReader::Describe(*n)));
      }
      out = n->value<std::string>().value();
    };
    read_string("measured", c.measured);
    read_string("date", c.date);
    if (!c.date.empty() && !IsIsoDate(c.date)) {
      read.Fail(t->get("date"),
                fmt::format("calibration.date must be a date YYYY-MM-DD; got \"{}\".", c.date));
    }
    if (const toml::node* n = t->get("free")) {
      const toml::array* arr = n->as_array();
      if (!arr) {
        read.Fail(n, fmt::format("calibration.free must be an array of keys; got {}.",
                                 TomlReader::Describe(*n)));
      }
      for (size_t k = 0; k < arr->size(); ++k) {
        const toml::node& item = *arr->get(k);
        if (!item.is_string()) {
          read.Fail(&item, fmt::format("calibration.free[{}] must be a key; got {}.", k,
                                       TomlReader::Describe(item)));
        }
        c.free.push_back(item.value<std::string>().value());
      }
    }
    if (const toml::node* n = t->get("sigma")) c.sigma = read.Number(*n, "calibration.sigma");
    if (c.measured.empty()) {
      read.Fail(t->get("date") ? t->get("date") : root.get("calibration"),
                "calibration.measured must name the file the model was calibrated against.");
    }
    std::filesystem::path path(c.measured);
    if (path.is_relative()) path = std::filesystem::path(source).parent_path() / path;
    c.measured = path.lexically_normal().string();
    project.calibration = std::move(c);
  }

  if (const toml::node* node = root.get("measured")) {
    const toml::table* t = node->as_table();
    if (!t) read.Fail(node, "measured must be a table.");
    read.CheckKeys(*t, "measured.", {"closed_loop"});
    if (const toml::node* n = t->get("closed_loop")) {
      if (!n->is_string() || n->value<std::string>().value().empty()) {
        read.Fail(n, fmt::format("measured.closed_loop must name an FRF file (UFF58, MAT or CSV); "
                                 "got {}.",
                                 TomlReader::Describe(*n)));
      }
      std::filesystem::path path(n->value<std::string>().value());
      if (path.is_relative()) path = std::filesystem::path(source).parent_path() / path;
      project.measured.closed_loop = path.lexically_normal().string();
    }
  }

  if (const toml::node* node = root.get("controller")) {
    const toml::table* t = node->as_table();
    if (!t) read.Fail(node, "controller must be a table.");
    read.CheckKeys(*t, "controller.",
                   {"law", "fc_hz", "zeta", "gain", "gain_fraction", "gains", "sign"});
    auto& c = project.controller.bank;
    if (const toml::node* n = t->get("law")) {
      if (!n->is_string() || n->value<std::string>().value() != "resonant_low_pass") {
        read.Fail(n,
                  fmt::format(
                      "controller.law must be \"resonant_low_pass\" (the only law so far); got {}.",
                      TomlReader::Describe(*n)));
      }
    }
    // One value for every cell, or one per cell (the paper's f_c,i and ζ_ci).
    auto scalar_or_list = [&](const char* key, double* one, std::vector<double>* per_cell) {
      const toml::node* n = t->get(key);
      if (!n) return;
      const std::string name = std::string("controller.") + key;
      if (!n->is_array()) {
        read.Positive(*n, name, *one = read.Number(*n, name));
        return;
      }
      *per_cell = read.NumberList(*n, name);
      if (per_cell->empty()) read.Fail(n, fmt::format("{} must not be an empty list.", name));
      for (size_t k = 0; k < per_cell->size(); ++k) {
        const double v = (*per_cell)[k];
        if (!(v > 0.0) || !std::isfinite(v))
          read.Fail(n, fmt::format("{}[{}] must be > 0; got {}.", name, k, v));
      }
    };
    scalar_or_list("fc_hz", &c.fc_hz, &c.fcs_hz);
    scalar_or_list("zeta", &c.zeta, &c.zetas);

    if (const toml::node* n = t->get("gain_fraction")) {
      read.Positive(*n, "controller.gain_fraction",
                    c.gain_fraction = read.Number(*n, "controller.gain_fraction"));
    }
    if (const toml::node* n = t->get("gain")) {
      c.gain = read.Number(*n, "controller.gain");
      if (*c.gain < 0.0)
        read.Fail(n, fmt::format("controller.gain must be >= 0; got {}.", *c.gain));
      if (t->get("gain_fraction"))
        read.Fail(n, "give controller.gain or controller.gain_fraction, not both.");
    }
    if (const toml::node* n = t->get("gains")) {
      c.gains = read.NumberList(*n, "controller.gains");
      for (size_t k = 0; k < c.gains.size(); ++k) {
        if (c.gains[k] < 0.0) {
          read.Fail(n, fmt::format("controller.gains[{}] must be >= 0; got {}.", k, c.gains[k]));
        }
      }
      if (t->get("gain") || t->get("gain_fraction")) {
        read.Fail(n, "give one of controller.gains, controller.gain and controller.gain_fraction.");
      }
    }
    if (const toml::node* n = t->get("sign"); n && n->is_array()) {
      c.signs = read.NumberList(*n, "controller.sign");
      for (size_t k = 0; k < c.signs.size(); ++k) {
        if (c.signs[k] != 1.0 && c.signs[k] != -1.0) {
          read.Fail(n, fmt::format("controller.sign[{}] must be 1 or -1; got {}.", k, c.signs[k]));
        }
      }
    } else if (n) {
      if (n->is_string()) {
        if (n->value<std::string>().value() != "auto") {
          read.Fail(n, fmt::format("controller.sign must be \"auto\", 1 or -1; got \"{}\".",
                                   n->value<std::string>().value()));
        }
      } else {
        const double s = read.Number(*n, "controller.sign");
        if (s != 1.0 && s != -1.0)
          read.Fail(n, fmt::format("controller.sign must be \"auto\", 1 or -1; got {}.", s));
        c.sign = s;
      }
    }
  }

  if (const toml::node* node = root.get("analysis")) {
    const toml::table* t = node->as_table();
    if (!t) read.Fail(node, "analysis must be a table.");
    read.CheckKeys(*t, "analysis.",
                   {"f_start_hz", "f_stop_hz", "points", "spacing", "excitation", "window", "band",
                    "targets_hz", "thresholds_db", "light_damping"});
    auto& a = project.analysis;
    if (const toml::node* n = t->get("f_start_hz"))
      read.Positive(*n, "analysis.f_start_hz",
                    a.f_start_hz = read.Number(*n, "analysis.f_start_hz"));
    if (const toml::node* n = t->get("f_stop_hz"))
      a.f_stop_hz = read.Number(*n, "analysis.f_stop_hz");
    if (!(a.f_stop_hz > a.f_start_hz)) {
      read.Fail(t->get("f_stop_hz") ? t->get("f_stop_hz") : node,
                fmt::format("analysis.f_stop_hz must be > analysis.f_start_hz ({}); got {}.",
                            a.f_start_hz, a.f_stop_hz));
    }
    if (const toml::node* n = t->get("points")) {
      if (!n->is_integer()) {
        read.Fail(
            n, fmt::format("analysis.points must be an integer; got {}.", TomlReader::TypeOf(*n)));
      }
      const int64_t points = n->value<int64_t>().value();
      if (points < 2 || points > 10'000'000) {
        read.Fail(n, fmt::format("analysis.points must be in [2, 10000000]; got {}.", points));
      }
      a.points = static_cast<int>(n->value<int64_t>().value());
    }
    if (const toml::node* n = t->get("spacing")) {
      const auto v = n->value<std::string>();
      if (!v || (*v != "log" && *v != "linear")) {
        read.Fail(n, fmt::format("analysis.spacing must be \"log\" or \"linear\"; got {}.",
                                 TomlReader::Describe(*n)));
      }
      a.log_spacing = *v == "log";
    }
    if (const toml::node* n = t->get("excitation")) {
      if (!n->is_integer()) {
        read.Fail(n, fmt::format("analysis.excitation must be an integer cell number >= 1; got {}.",
                                 TomlReader::TypeOf(*n)));
      }
      const int64_t cell = n->value<int64_t>().value();
      if (cell < 1 || cell > 100000) {
        read.Fail(n, fmt::format("analysis.excitation must be a cell number >= 1; got {}.", cell));
      }
      a.excitation = static_cast<int>(cell);
    }
    if (const toml::node* n = t->get("window"))
      std::tie(a.window_lo, a.window_hi) = read.Range(*n, "analysis.window");
    if (const toml::node* n = t->get("band"))
      std::tie(a.band_lo, a.band_hi) = read.Range(*n, "analysis.band");
    if (const toml::node* n = t->get("targets_hz")) {
      a.targets_hz = read.NumberList(*n, "analysis.targets_hz", true);
      for (size_t k = 0; k < a.targets_hz.size(); ++k) {
        if (!(a.targets_hz[k] > 0.0)) {
          read.Fail(
              n, fmt::format("analysis.targets_hz[{}] must be > 0; got {}.", k, a.targets_hz[k]));
        }
      }
    }
    if (const toml::node* n = t->get("thresholds_db")) {
      a.thresholds_db = read.NumberList(*n, "analysis.thresholds_db", true);
      for (size_t k = 0; k < a.thresholds_db.size(); ++k) {
        if (!(a.thresholds_db[k] > 0.0)) {
          read.Fail(n, fmt::format("analysis.thresholds_db[{}] must be > 0 dB; got {}.", k,
                                   a.thresholds_db[k]));
        }
      }
    }
    if (const toml::node* n = t->get("light_damping")) {
      a.light_damping = read.Number(*n, "analysis.light_damping");
      if (!(a.light_damping >= 0.0 && a.light_damping < 1.0)) {
        read.Fail(
            n, fmt::format("analysis.light_damping must be in [0, 1); got {}.", a.light_damping));
      }
    }
  }

  // The beam model is validated before [digital] and [excitation] are read: their defaults
  // come from it (the amplifier limits), so an error in it is reported at its own key.
  if (project.beam) {
    beam::BeamSpec& spec = *project.beam;
    spec.modes.frequency_of_interest_hz = project.analysis.f_stop_hz;
    try {
      spec.Validate();
    } catch (const beam::SpecError& e) {
      std::string message = e.what();
      if (centers_derived && e.field().rfind("cells.centers_mm[", 0) == 0) {
        message +=
            " The centres are cells.first_center_mm + i × cells.pitch_mm, i = 0 … cells.count − 1.";
      }
      read.Fail(NodeFor(root, e.field(), centers_derived), message);
    }
    if (project.analysis.excitation > spec.num_cells()) {
      const toml::node* n = root.at_path("analysis.excitation").node();
      read.Fail(n, fmt::format("analysis.excitation must be a cell in 1…{}; got {}.",
                               spec.num_cells(), project.analysis.excitation));
    }
  }

  if (const toml::node* node = root.get("design")) {
    const toml::table* t = node->as_table();
    if (!t) read.Fail(node, "design must be a table.");
    read.CheckKeys(*t, "design.", {"margin", "zeta_range", "max_spillover_db", "spillover_range"});
    DesignConfig& d = project.design;
    if (const toml::node* n = t->get("margin")) {
      d.margin = read.Number(*n, "design.margin");
      if (!(*d.margin > 0.0 && *d.margin < 1.0))
        read.Fail(n, fmt::format("design.margin must be in (0, 1); got {}.", *d.margin));
    }
    if (const toml::node* n = t->get("zeta_range")) {
      d.zeta_range = read.Range(*n, "design.zeta_range");
      if (!(d.zeta_range->first > 0.0))
        read.Fail(n, fmt::format("design.zeta_range[0] must be > 0; got {}.", d.zeta_range->first));
    }
    if (const toml::node* n = t->get("max_spillover_db")) {
      // A number of dB, or "none" for no limit.
      if (n->is_string()) {
        if (n->value<std::string>().value() != "none") {
          read.Fail(n, fmt::format("design.max_spillover_db must be a number (dB) or \"none\"; "
                                   "got \"{}\".",
                                   n->value<std::string>().value()));
        }
        d.max_spillover_db = std::numeric_limits<double>::infinity();
      } else {
        d.max_spillover_db = read.Number(*n, "design.max_spillover_db");
        if (!(*d.max_spillover_db > 0.0)) {
          read.Fail(n, fmt::format("design.max_spillover_db must be > 0 dB (or \"none\"); got {}.",
                                   *d.max_spillover_db));
        }
      }
    }
    if (const toml::node* n = t->get("spillover_range")) {
      const toml::array* arr = n->as_array();
      if (arr && arr->size() == 2 && arr->get(0) && arr->get(1)) {
        // [lo, hi] × f_c; hi may be "inf" for the top of the grid.
        const double lo = read.Number(*arr->get(0), "design.spillover_range[0]");
        const double hi =
            arr->get(1)->is_string() && arr->get(1)->value<std::string>().value() == "inf"
                ? std::numeric_limits<double>::infinity()
                : read.Number(*arr->get(1), "design.spillover_range[1]");
        if (!(lo >= 0.0 && hi > lo)) {
          read.Fail(n, fmt::format("design.spillover_range must satisfy 0 <= lo < hi (× f_c); "
                                   "got [{}, {}].",
                                   lo, hi));
        }
        d.spillover_range = std::pair{lo, hi};
      } else {
        read.Fail(n, fmt::format("design.spillover_range must be [lo, hi] (× f_c); got {}.",
                                 TomlReader::Describe(*n)));
      }
    }
  }

  ReadExperiment(read, root, project);
  return project;
}

analysis::DesignGoal ApplyDesignConfig(const DesignConfig& d, analysis::DesignGoal base) {
  if (d.margin) base.margin = *d.margin;
  if (d.zeta_range) std::tie(base.zeta_min, base.zeta_max) = *d.zeta_range;
  if (d.max_spillover_db) base.max_spillover_db = *d.max_spillover_db;
  if (d.spillover_range) std::tie(base.spillover_lo, base.spillover_hi) = *d.spillover_range;
  return base;
}

bool IsIsoDate(const std::string& text) {
  if (text.size() != 10 || text[4] != '-' || text[7] != '-') return false;
  for (size_t k : {0, 1, 2, 3, 5, 6, 8, 9})
    if (text[k] < '0' || text[k] > '9') return false;
  const int year = std::stoi(text.substr(0, 4)), month = std::stoi(text.substr(5, 2)),
            day = std::stoi(text.substr(8, 2));
  if (month < 1 || month > 12 || day < 1) return false;
  const bool leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
  const int days[12] = {31, leap ? 29 : 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  return day <= days[month - 1];
}

Project ReadProject(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw std::invalid_argument(
        fmt::format("{}: is a folder; give the project file (TOML) in it.", path));
  }
  return ParseProject(ReadFile(path, kMaxProjectFileBytes), path);
}

lti::FrequencyGrid AnalysisGrid(const AnalysisConfig& a) {
  return a.log_spacing ? lti::FrequencyGrid::LogarithmicHz(a.f_start_hz, a.f_stop_hz, a.points)
                       : lti::FrequencyGrid::LinearHz(a.f_start_hz, a.f_stop_hz, a.points);
}

analysis::BandgapOptions BandgapOptionsFor(const AnalysisConfig& a, double fc_hz) {
  analysis::BandgapOptions b;
  b.fc_hz = fc_hz;
  b.window_lo = a.window_lo;
  b.window_hi = a.window_hi;
  b.thresholds_db = a.thresholds_db;
  b.light_damping = a.light_damping;
  return b;
}

analysis::DesignGoal DesignGoalFor(const AnalysisConfig& a, analysis::DesignGoal base,
                                   const Eigen::VectorXd& signs, double fc_hz) {
  base.fc_hz = fc_hz;
  base.signs = signs;
  base.bandgap = BandgapOptionsFor(a, fc_hz);
  base.band_lo_hz = a.band_lo * fc_hz;
  base.band_hi_hz = a.band_hi * fc_hz;
  return base;
}

}  // namespace metabeam::io
