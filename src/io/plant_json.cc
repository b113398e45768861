#include "metabeam/io/plant_json.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <stdexcept>

#include "io/internal/text.h"
#include "metabeam/io/atomic_file.h"

namespace metabeam::io {
namespace {

using nlohmann::json;

// The largest magnitude of a plant file's entries. Physical plants in SI units stay many
// decades below it (ω² of a 100 kHz mode is 4e11); above it, the closed loop's products of
// plant entries with controller gains and ω_c² can overflow.
constexpr double kMaxPlantEntry = 1e100;

std::string TypeName(const json& j) { return j.type_name(); }

class Parser {
 public:
  Parser(const json& root, std::string source) : root_(root), source_(std::move(source)) {}

  // Names in the file may hold anything JSON can escape; messages show them escaped.
  [[noreturn]] void Fail(const std::string& what) const {
    throw std::invalid_argument(internal::Printable(fmt::format("{}: {}", source_, what)));
  }

  const json& Field(const char* name, bool required = true) const {
    static const json kNull;
    auto it = root_.find(name);
    if (it == root_.end()) {
      if (required) Fail(fmt::format("missing field '{}'.", name));
      return kNull;
    }
    return *it;
  }

  std::vector<std::string> Names(const char* name) const {
    const json& j = Field(name);
    if (!j.is_array())
      Fail(fmt::format("field '{}' must be an array of names; got {}.", name, TypeName(j)));
    std::vector<std::string> out;
    std::set<std::string> seen;
    for (size_t k = 0; k < j.size(); ++k) {
      if (!j[k].is_string()) {
        Fail(fmt::format("field '{}' entry {} must be a string; got {}.", name, k, TypeName(j[k])));
      }
      out.push_back(j[k].get<std::string>());
      if (!seen.insert(out.back()).second) {
        Fail(fmt::format("field '{}' must not repeat a name; '{}' appears twice.", name,
                         out.back()));
      }
    }
    return out;
  }

  std::vector<int> Indices(const char* name, int limit, const char* kind, bool required) const {
    const json& j = Field(name, required);
    if (j.is_null() && !required) return {};
    if (!j.is_array())
      Fail(fmt::format("field '{}' must be an array of {} indices; got {}.", name, kind,
                       TypeName(j)));
    std::vector<int> out;
    for (size_t k = 0; k < j.size(); ++k) {
      if (!j[k].is_number_integer()) {
        Fail(fmt::format("field '{}' entry {} must be an integer {} index; got {}.", name, k, kind,
                         j[k].dump()));
      }
      const auto v = j[k].get<long long>();
      if (v < 0 || v >= limit) {
        Fail(fmt::format("field '{}' entry {} must be an {} index in [0, {}); got {}.", name, k,
                         kind, limit, v));
      }
      out.push_back(static_cast<int>(v));
    }
    return out;
  }

  Eigen::MatrixXd Matrix(const char* name, Eigen::Index rows, Eigen::Index cols,
                         const char* shape) const {
    const json& j = Field(name);
    if (!j.is_array()) {
      Fail(fmt::format("field '{}' must be a {} array of rows ({}×{}); got {}.", name, shape, rows,
                       cols, TypeName(j)));
    }
    if (static_cast<Eigen::Index>(j.size()) != rows) {
      Fail(fmt::format("field '{}' must have {} rows ({}); got {}.", name, rows, shape, j.size()));
    }
    Eigen::MatrixXd M(rows, cols);
    for (Eigen::Index i = 0; i < rows; ++i) {
      const json& row = j[i];
      if (!row.is_array() || static_cast<Eigen::Index>(row.size()) != cols) {
        Fail(fmt::format("field '{}' row {} must be an array of {} numbers ({}); got {}.", name, i,
                         cols, shape,
                         row.is_array() ? std::to_string(row.size()) + " entries" : TypeName(row)));
      }
      for (Eigen::Index k = 0; k < cols; ++k) {
        if (!row[k].is_number()) {
          Fail(fmt::format("field '{}' entry ({}, {}) must be a finite number; got {}.", name, i, k,
                           row[k].dump()));
        }
        M(i, k) = row[k].get<double>();
        if (!std::isfinite(M(i, k))) {
          Fail(fmt::format("field '{}' entry ({}, {}) must be finite; got {}.", name, i, k,
                           M(i, k)));
        }
        if (std::abs(M(i, k)) > kMaxPlantEntry) {
          Fail(fmt::format(
              "field '{}' entry ({}, {}) must be at most {:g} in magnitude (larger entries "
              "overflow in products with the controllers); got {}.",
              name, i, k, kMaxPlantEntry, M(i, k)));
        }
        if (M(i, k) != 0.0 && std::abs(M(i, k)) < std::numeric_limits<double>::min()) {
          Fail(fmt::format(
              "field '{}' entry ({}, {}) is subnormal (0 < |x| < {:g}): it has lost its "
              "precision and its reciprocal overflows; write 0 or a normal number; got {}.",
              name, i, k, std::numeric_limits<double>::min(), M(i, k)));
        }
      }
    }
    return M;
  }

 private:
  const json& root_;
  std::string source_;
};

json MatrixJson(const Eigen::MatrixXd& M) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    json row = json::array();
    for (Eigen::Index k = 0; k < M.cols(); ++k) row.push_back(M(i, k));
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace

lti::Plant ParsePlantJson(const std::string& text, const std::string& source) {
  json root;
  try {
    root = json::parse(text);
  } catch (const json::parse_error& e) {
    throw std::invalid_argument(internal::Printable(
        fmt::format("{}: not valid JSON at byte {}: {}", source, e.byte, e.what())));
  } catch (const json::exception& e) {
    // For example a number too large for a double ("number overflow parsing '1e999'").
    throw std::invalid_argument(
        internal::Printable(fmt::format("{}: not valid JSON: {}", source, e.what())));
  }
  Parser parse(root, source);
  if (!root.is_object())
    parse.Fail(fmt::format("the top level must be an object; got {}.", TypeName(root)));
  const json& format = parse.Field("format");
  if (!format.is_string() || format.get<std::string>() != kPlantFormat) {
    parse.Fail(fmt::format("field 'format' must be \"{}\"; got {}.", kPlantFormat, format.dump()));
  }
  const std::vector<std::string> inputs = parse.Names("inputs");
  const std::vector<std::string> outputs = parse.Names("outputs");
  const json& A_json = parse.Field("A");
  if (!A_json.is_array())
    parse.Fail(fmt::format("field 'A' must be an n×n array of rows; got {}.", TypeName(A_json)));
  const auto n = static_cast<Eigen::Index>(A_json.size());
  const auto m = static_cast<Eigen::Index>(inputs.size());
  const auto p = static_cast<Eigen::Index>(outputs.size());
  Eigen::MatrixXd A = parse.Matrix("A", n, n, "n×n, n = number of rows of A");
  Eigen::MatrixXd B = parse.Matrix("B", n, m, "n×m, m = number of inputs");
  Eigen::MatrixXd C = parse.Matrix("C", p, n, "p×n, p = number of outputs");
  Eigen::MatrixXd D = parse.Matrix("D", p, m, "p×m");
  lti::ChannelRoles roles;
  roles.actuators = parse.Indices("actuators", static_cast<int>(m), "input", true);
  roles.sensors = parse.Indices("sensors", static_cast<int>(p), "output", true);
  roles.disturbances = parse.Indices("disturbances", static_cast<int>(m), "input", false);
  roles.performance = parse.Indices("performance", static_cast<int>(p), "output", false);
  if (roles.actuators.empty()) parse.Fail("field 'actuators' must list at least one input index.");
  if (roles.actuators.size() != roles.sensors.size()) {
    parse.Fail(fmt::format(
        "fields 'actuators' and 'sensors' must have the same length (actuator i pairs with "
        "sensor i); got {} and {}.",
        roles.actuators.size(), roles.sensors.size()));
  }
  const int cells = static_cast<int>(roles.actuators.size());
  std::optional<Eigen::MatrixXd> qs;
  if (root.contains("quasi_static_gain")) {
    qs = parse.Matrix("quasi_static_gain", cells, cells,
                      "n_cells×n_cells, n_cells = number of actuators");
  }
  try {
    lti::Plant plant(
        lti::StateSpace(std::move(A), std::move(B), std::move(C), std::move(D), inputs, outputs),
        std::move(roles));
    if (qs) return plant.WithQuasiStaticGain(std::move(*qs));
    return plant;
  } catch (const std::invalid_argument& e) {
    parse.Fail(e.what());
  }
}

lti::Plant ReadPlantJson(const std::string& path) {
  return ParsePlantJson(ReadFile(path, kMaxPlantFileBytes), path);
}

std::string FormatPlantJson(const lti::Plant& plant) {
  const lti::StateSpace& ss = plant.state_space();
  json root;
  root["format"] = kPlantFormat;
  root["A"] = MatrixJson(ss.A());
  root["B"] = MatrixJson(ss.B());
  root["C"] = MatrixJson(ss.C());
  root["D"] = MatrixJson(ss.D());
  root["inputs"] = ss.input_names();
  root["outputs"] = ss.output_names();
  root["actuators"] = plant.roles().actuators;
  root["sensors"] = plant.roles().sensors;
  if (!plant.roles().disturbances.empty()) root["disturbances"] = plant.roles().disturbances;
  if (!plant.roles().performance.empty()) root["performance"] = plant.roles().performance;
  if (plant.declared_quasi_static_gain())
    root["quasi_static_gain"] = MatrixJson(*plant.declared_quasi_static_gain());
  return root.dump(1) + "\n";
}

void WritePlantJson(const lti::Plant& plant, const std::string& path) {
  WriteFileAtomically(path, FormatPlantJson(plant));
}

}  // namespace metabeam::io
