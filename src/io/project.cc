#include "metabeam/io/project.h"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>
#include <stdexcept>

#include "metabeam/io/atomic_file.h"

namespace metabeam::io {
namespace {

class TomlReader {
 public:
  explicit TomlReader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void Fail(const toml::node* node, const std::string& what) const {
    if (node && node->source().begin.line > 0) {
      throw std::invalid_argument(
          fmt::format("{}:{}: {}", source_, node->source().begin.line, what));
    }
    throw std::invalid_argument(fmt::format("{}: {}", source_, what));
  }

  void CheckKeys(const toml::table& table, const std::string& prefix,
                 const std::set<std::string>& known) const {
    for (const auto& [key, node] : table) {
      if (!known.count(std::string(key.str()))) {
        std::string list;
        for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
        Fail(&node,
             fmt::format("unknown key '{}{}' (expected one of: {}).", prefix, key.str(), list));
      }
    }
  }

  double Number(const toml::node& node, const std::string& key) const {
    if (auto v = node.value<double>(); v && (node.is_floating_point() || node.is_integer())) {
      if (!std::isfinite(*v)) Fail(&node, fmt::format("{} must be finite; got {}.", key, *v));
      return *v;
    }
    Fail(&node, fmt::format("{} must be a number; got {}.", key, TypeOf(node)));
  }

  void Positive(const toml::node& node, const std::string& key, double value) const {
    if (!(value > 0.0)) Fail(&node, fmt::format("{} must be > 0; got {}.", key, value));
  }

  std::pair<double, double> Range(const toml::node& node, const std::string& key) const {
    const toml::array* arr = node.as_array();
    if (!arr || arr->size() != 2) {
      Fail(&node,
           fmt::format("{} must be an array of two numbers [lo, hi]; got {}.", key, TypeOf(node)));
    }
    const double lo = Number(*arr->get(0), key + "[0]"), hi = Number(*arr->get(1), key + "[1]");
    if (!(lo > 0.0 && hi > lo)) {
      Fail(&node, fmt::format("{} must satisfy 0 < lo < hi; got [{}, {}].", key, lo, hi));
    }
    return {lo, hi};
  }

  // A string value in quotes, or the type of anything else, for "got …" in messages.
  static std::string Describe(const toml::node& node) {
    if (const auto v = node.value<std::string>(); v && node.is_string()) {
      return fmt::format("\"{}\"", *v);
    }
    return TypeOf(node);
  }

  static std::string TypeOf(const toml::node& node) {
    std::ostringstream ss;
    ss << node.type();
    return ss.str();
  }

 private:
  std::string source_;
};

}  // namespace

Project ParseProject(const std::string& text, const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw std::invalid_argument(
        fmt::format("{}:{}: not valid TOML: {}", source, e.source().begin.line, e.description()));
  }
  TomlReader read(source);
  read.CheckKeys(root, "", {"plant", "controller", "analysis"});
  Project project;
  project.path = source;

  const toml::table* plant = root["plant"].as_table();
  if (!plant) read.Fail(root.get("plant"), "the table [plant] with key 'file' is required.");
  read.CheckKeys(*plant, "plant.", {"file"});
  const toml::node* file = plant->get("file");
  if (!file || !file->is_string()) {
    read.Fail(file ? file : root.get("plant"),
              "plant.file must be a string naming a plant JSON file.");
  }
  std::filesystem::path plant_path(file->value<std::string>().value());
  if (plant_path.is_relative())
    plant_path = std::filesystem::path(source).parent_path() / plant_path;
  project.plant_file = plant_path.lexically_normal().string();

  if (const toml::node* node = root.get("controller")) {
    const toml::table* t = node->as_table();
    if (!t) read.Fail(node, "controller must be a table.");
    read.CheckKeys(*t, "controller.", {"law", "fc_hz", "zeta", "gain", "gain_fraction", "sign"});
    auto& c = project.controller.bank;
    if (const toml::node* n = t->get("law")) {
      if (!n->is_string() || n->value<std::string>().value() != "resonant_low_pass") {
        read.Fail(n,
                  fmt::format(
                      "controller.law must be \"resonant_low_pass\" (the only law so far); got {}.",
                      TomlReader::Describe(*n)));
      }
    }
    if (const toml::node* n = t->get("fc_hz"))
      read.Positive(*n, "controller.fc_hz", c.fc_hz = read.Number(*n, "controller.fc_hz"));
    if (const toml::node* n = t->get("zeta"))
      read.Positive(*n, "controller.zeta", c.zeta = read.Number(*n, "controller.zeta"));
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
    if (const toml::node* n = t->get("sign")) {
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
    read.CheckKeys(
        *t, "analysis.",
        {"f_start_hz", "f_stop_hz", "points", "spacing", "excitation", "window", "band"});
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
  }
  return project;
}

Project ReadProject(const std::string& path) { return ParseProject(ReadFile(path), path); }

}  // namespace metabeam::io
