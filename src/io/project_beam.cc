// The beam model's tables of a project file: [beam], [cells], [patch], [damping],
// [electrical], [mesh] and [modes] (docs/project-file.md).

#include <fmt/format.h>
#include <toml++/toml.h>

#include <map>
#include <string>
#include <vector>

#include "io/internal/project_toml.h"
#include "metabeam/beam/beam_spec.h"

namespace metabeam::io::internal {
namespace {

beam::Face ReadFace(const TomlReader& read, const toml::node& node, const std::string& key) {
  return read.Choice(node, key, {"top", "bottom"}) == 0 ? beam::Face::kTop : beam::Face::kBottom;
}

// The keys that, when `field` itself is not in the file, most likely set the value a
// SpecError is about, best first; the field's parent tables follow them.
std::vector<std::string> RelatedKeys(const std::string& field, bool centers_derived) {
  static const std::map<std::string, std::vector<std::string>> kRelated = {
      {"patch.laminate.width_mm", {"beam.width_mm"}},
      {"patch.ceramic.length_mm", {"patch.laminate.length_mm"}},
      {"patch.ceramic.width_mm", {"patch.laminate.width_mm"}},
      {"patch.ceramic.offset_mm", {"patch.ceramic.thickness_mm", "patch.laminate.thickness_mm"}},
      {"patch.sensor_face", {"patch.actuator_face"}},
      {"electrical.actuator_amplifier.output_max_v",
       {"electrical.actuator_amplifier.output_min_v"}},
      {"electrical.actuator_amplifier.patch_max_v", {"electrical.actuator_amplifier.patch_min_v"}},
      {"mesh.max_element_mm", {"beam.length_mm"}},
  };
  std::vector<std::string> keys;
  if (const auto it = kRelated.find(field); it != kRelated.end()) keys = it->second;
  if (field.rfind("cells.centers_mm[", 0) == 0) {
    // A uniform layout: the first centre comes from first_center_mm, the others from the pitch.
    if (centers_derived) {
      keys.push_back(field == "cells.centers_mm[0]" ? "cells.first_center_mm" : "cells.pitch_mm");
      keys.insert(keys.end(), {"cells.count", "cells.first_center_mm"});
    }
    keys.insert(keys.end(), {"patch.laminate.length_mm", "beam.length_mm"});
  }
  return keys;
}

// The keys of a uniform slab (the host beam, a patch's laminate): its length, width and
// thickness in mm, Young's modulus in GPa and density in kg/m³.
template <class Slab>
void ReadSlab(const TomlReader& read, const toml::table* table, const std::string& prefix,
              Slab& slab) {
  read.Read(table, prefix, "length_mm", slab.length, kMm);
  read.Read(table, prefix, "width_mm", slab.width, kMm);
  read.Read(table, prefix, "thickness_mm", slab.thickness, kMm);
  read.Read(table, prefix, "youngs_modulus_gpa", slab.youngs_modulus, kGpa);
  read.Read(table, prefix, "density_kg_m3", slab.density);
}

// The electrical parts' values in file units: a range wide enough for any circuit a beam like
// this is wired to, and narrow enough that the derived corner frequencies and filter
// coefficients (1/(R C), C_p/C_f) stay far from overflow. `zero_ok` allows 0 (no such part).
struct PartRange {
  const char* key;
  double lo, hi;
  bool zero_ok;
  const char* meaning;
};
constexpr PartRange kPartRanges[] = {
    {"electrical.patch_capacitance_nf", 1e-6, 1e9, false, "1 fF to 1 F"},
    {"electrical.charge_amplifier.feedback_capacitance_nf", 1e-6, 1e9, false, "1 fF to 1 F"},
    {"electrical.charge_amplifier.cable_capacitance_nf", 1e-6, 1e9, true, "0, or 1 fF to 1 F"},
    {"electrical.charge_amplifier.feedback_resistance_mohm", 1e-6, 1e12, false, "1 Ω to 1 EΩ"},
    {"electrical.charge_amplifier.input_resistance_kohm", 1e-3, 1e15, true, "0, or 1 Ω to 1 EΩ"},
    {"electrical.voltage_mode.input_resistance_mohm", 1e-6, 1e12, false, "1 Ω to 1 EΩ"},
};

// Refuses an electrical value outside its PartRange, at its key.
void CheckPartRanges(const TomlReader& read, const toml::table& root) {
  for (const PartRange& r : kPartRanges) {
    const toml::node* n = root.at_path(r.key).node();
    if (!n) continue;
    const double v = read.Number(*n, r.key);
    if (r.zero_ok && v == 0.0) continue;
    if (!(v >= r.lo && v <= r.hi)) {
      read.Fail(n, fmt::format("{} must be in [{:g}, {:g}] ({}){}; got {}.", r.key, r.lo, r.hi,
                               r.meaning, r.zero_ok ? " or 0" : "", TomlReader::Describe(*n)));
    }
  }
}

}  // namespace

beam::BeamSpec ReadBeamSpec(const TomlReader& read, const toml::table& root,
                            bool& centers_derived) {
  beam::BeamSpec spec = beam::BeamSpec::Seed();

  const toml::table* b =
      read.Table(root, "beam",
                 {"length_mm", "width_mm", "thickness_mm", "youngs_modulus_gpa", "density_kg_m3"});
  ReadSlab(read, b, "beam.", spec.beam);

  // Seed defaults for the uniform layout: 7 cells at 30 + 50 (i − 1) mm.
  centers_derived = true;
  if (const toml::table* c = read.Table(
          root, "cells", {"count", "pitch_mm", "first_center_mm", "centers_mm", "coupling"})) {
    if (const toml::node* n = c->get("coupling"))
      spec.cell_coupling = read.NumberList(*n, "cells.coupling");
    if (const toml::node* list = c->get("centers_mm")) {
      for (const char* other : {"count", "pitch_mm", "first_center_mm"}) {
        if (c->get(other)) {
          read.Fail(list, fmt::format("cells.centers_mm cannot be given with cells.{}: give "
                                      "either centers_mm or count, pitch_mm and first_center_mm.",
                                      other));
        }
      }
      const toml::array* arr = list->as_array();
      if (!arr || arr->empty()) {
        read.Fail(list,
                  fmt::format("cells.centers_mm must be a non-empty array of numbers; got {}.",
                              arr ? "[]" : TomlReader::Describe(*list)));
      }
      spec.cell_centers.clear();
      for (size_t i = 0; i < arr->size(); ++i) {
        spec.cell_centers.push_back(
            read.Quantity(*arr->get(i), fmt::format("cells.centers_mm[{}]", i), kMm));
      }
      centers_derived = false;
    } else {
      int count = 7;
      double pitch = 0.050, first = 0.030;
      if (const toml::node* n = c->get("count"))
        count = static_cast<int>(read.Integer(*n, "cells.count", 1, 10000));
      if (const toml::node* n = c->get("pitch_mm")) {
        read.Positive(*n, "cells.pitch_mm", read.Number(*n, "cells.pitch_mm"));
        pitch = read.Quantity(*n, "cells.pitch_mm", kMm);
      }
      read.Read(c, "cells.", "first_center_mm", first, kMm);
      spec.cell_centers = beam::BeamSpec::UniformCenters(count, first, pitch);
    }
  }

  beam::PatchSpec& patch = spec.patch;
  if (const toml::table* p = read.Table(
          root, "patch", {"actuator_face", "sensor_face", "laminate", "ceramic", "bond"})) {
    if (const toml::node* n = p->get("actuator_face"))
      patch.actuator_face = ReadFace(read, *n, "patch.actuator_face");
    if (const toml::node* n = p->get("sensor_face"))
      patch.sensor_face = ReadFace(read, *n, "patch.sensor_face");

    const toml::table* lam = read.Table(
        *p, "patch.laminate",
        {"length_mm", "width_mm", "thickness_mm", "youngs_modulus_gpa", "density_kg_m3"});
    ReadSlab(read, lam, "patch.laminate.", patch.laminate);

    const toml::table* cer =
        read.Table(*p, "patch.ceramic",
                   {"length_mm", "width_mm", "thickness_mm", "offset_mm", "d31_c_per_n",
                    "s11e_m2_per_n", "relative_permittivity", "density_kg_m3"});
    read.Read(cer, "patch.ceramic.", "length_mm", patch.ceramic.length, kMm);
    read.Read(cer, "patch.ceramic.", "width_mm", patch.ceramic.width, kMm);
    read.Read(cer, "patch.ceramic.", "thickness_mm", patch.ceramic.thickness, kMm);
    read.Read(cer, "patch.ceramic.", "offset_mm", patch.ceramic.offset, kMm);
    read.Read(cer, "patch.ceramic.", "d31_c_per_n", patch.ceramic.d31);
    read.Read(cer, "patch.ceramic.", "s11e_m2_per_n", patch.ceramic.s11e);
    read.Read(cer, "patch.ceramic.", "relative_permittivity", patch.ceramic.relative_permittivity);
    read.Read(cer, "patch.ceramic.", "density_kg_m3", patch.ceramic.density);

    const toml::table* bond =
        read.Table(*p, "patch.bond", {"thickness_mm", "youngs_modulus_gpa", "density_kg_m3"});
    read.Read(bond, "patch.bond.", "thickness_mm", patch.bond.thickness, kMm);
    read.Read(bond, "patch.bond.", "youngs_modulus_gpa", patch.bond.youngs_modulus, kGpa);
    read.Read(bond, "patch.bond.", "density_kg_m3", patch.bond.density);
  }

  if (const toml::table* d = read.Table(root, "damping", {"zeta", "modes"})) {
    read.Read(d, "damping.", "zeta", spec.damping.zeta);
    if (const toml::node* list = d->get("modes")) {
      const toml::array* arr = list->as_array();
      if (!arr) {
        read.Fail(list, fmt::format("damping.modes must be an array of {{ mode = N, zeta = Z }} "
                                    "tables; got {}.",
                                    TomlReader::Describe(*list)));
      }
      std::map<int64_t, const toml::node*> seen;
      for (size_t k = 0; k < arr->size(); ++k) {
        const std::string name = fmt::format("damping.modes[{}]", k);
        const toml::node& item = *arr->get(k);
        const toml::table* t = item.as_table();
        if (!t) {
          read.Fail(&item, fmt::format("{} must be a table {{ mode = N, zeta = Z }}; got {}.", name,
                                       TomlReader::Describe(item)));
        }
        read.CheckKeys(*t, name + ".", {"mode", "zeta"});
        const toml::node* mode = t->get("mode");
        const toml::node* zeta = t->get("zeta");
        if (!mode || !zeta) read.Fail(&item, fmt::format("{} must give both mode and zeta.", name));
        const int64_t m = read.Integer(*mode, name + ".mode", 1, 100000);
        if (const auto [it, fresh] = seen.emplace(m, mode); !fresh) {
          read.Fail(mode, fmt::format("{}.mode repeats mode {}, already given at line {}.", name, m,
                                      it->second->source().begin.line));
        }
        spec.damping.per_mode.emplace_back(static_cast<int>(m), read.Number(*zeta, name + ".zeta"));
      }
    }
  }

  beam::ElectricalSpec& el = spec.electrical;
  if (const toml::table* e = read.Table(root, "electrical",
                                        {"sensing", "patch_capacitance_nf", "charge_amplifier",
                                         "voltage_mode", "actuator_amplifier"})) {
    if (const toml::node* n = e->get("sensing")) {
      el.sensing = read.Choice(*n, "electrical.sensing", {"charge_amplifier", "voltage"}) == 0
                       ? beam::Sensing::kChargeAmplifier
                       : beam::Sensing::kVoltage;
    }
    if (const toml::node* n = e->get("patch_capacitance_nf"))
      el.patch_capacitance = read.Quantity(*n, "electrical.patch_capacitance_nf", kNf);

    const std::string ca_name = "electrical.charge_amplifier.";
    const toml::table* ca = read.Table(*e, "electrical.charge_amplifier",
                                       {"feedback_capacitance_nf", "feedback_resistance_mohm",
                                        "input_resistance_kohm", "cable_capacitance_nf"});
    read.Read(ca, ca_name, "feedback_capacitance_nf", el.charge_amplifier.feedback_capacitance,
              kNf);
    read.Read(ca, ca_name, "feedback_resistance_mohm", el.charge_amplifier.feedback_resistance,
              kMohm);
    read.Read(ca, ca_name, "input_resistance_kohm", el.charge_amplifier.input_resistance, kKohm);
    read.Read(ca, ca_name, "cable_capacitance_nf", el.charge_amplifier.cable_capacitance, kNf);

    const toml::table* vm = read.Table(*e, "electrical.voltage_mode", {"input_resistance_mohm"});
    read.Read(vm, "electrical.voltage_mode.", "input_resistance_mohm",
              el.voltage_mode.input_resistance, kMohm);

    const std::string amp_name = "electrical.actuator_amplifier.";
    const toml::table* amp =
        read.Table(*e, "electrical.actuator_amplifier",
                   {"gain", "output_min_v", "output_max_v", "patch_min_v", "patch_max_v"});
    read.Read(amp, amp_name, "gain", el.actuator_amplifier.gain);
    read.Read(amp, amp_name, "output_min_v", el.actuator_amplifier.output_min);
    read.Read(amp, amp_name, "output_max_v", el.actuator_amplifier.output_max);
    read.Read(amp, amp_name, "patch_min_v", el.actuator_amplifier.patch_min);
    read.Read(amp, amp_name, "patch_max_v", el.actuator_amplifier.patch_max);
  }

  CheckPartRanges(read, root);

  const toml::table* mesh = read.Table(root, "mesh", {"max_element_mm"});
  read.Read(mesh, "mesh.", "max_element_mm", spec.mesh.max_element_length, kMm);

  if (const toml::table* m =
          read.Table(root, "modes", {"count", "cutoff_factor", "min_per_cell"})) {
    if (const toml::node* n = m->get("count")) {
      if (n->is_string()) {
        read.Choice(*n, "modes.count", {"auto"});
      } else if (n->is_integer()) {
        spec.modes.count = static_cast<int>(read.Integer(*n, "modes.count", 1, 100000));
      } else {
        read.Fail(n, fmt::format("modes.count must be \"auto\" or an integer; got {}.",
                                 TomlReader::Describe(*n)));
      }
    }
    read.Read(m, "modes.", "cutoff_factor", spec.modes.cutoff_factor);
    if (const toml::node* n = m->get("min_per_cell"))
      spec.modes.min_per_cell = static_cast<int>(read.Integer(*n, "modes.min_per_cell", 0, 1000));
  }
  return spec;
}

// The node a SpecError about `field` is reported at: the key itself, a related key, the nearest
// enclosing table, or else the [beam] table. Nodes without a source line are skipped.
const toml::node* NodeFor(const toml::table& root, const std::string& field, bool centers_derived) {
  std::vector<std::string> candidates = {field};
  for (const std::string& key : RelatedKeys(field, centers_derived)) candidates.push_back(key);
  for (std::string path = field;;) {
    const size_t cut = path.find_last_of(".[");
    if (cut == std::string::npos || cut == 0) break;
    path.resize(cut);
    candidates.push_back(path);
  }
  candidates.push_back("beam");
  for (const std::string& path : candidates) {
    const toml::node* node = root.at_path(path).node();
    if (node && node->source().begin.line > 0) return node;
  }
  return nullptr;
}

}  // namespace metabeam::io::internal
