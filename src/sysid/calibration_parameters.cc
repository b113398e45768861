// The free parameters of a calibration: the groups --free accepts, their physical bounds and
// a user's bounds, the uniform layout, and a beam model with the parameters' values set.

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "metabeam/sysid/calibration.h"
#include "sysid/internal/calibration_internal.h"

namespace metabeam::sysid {

using internal::FileValue;
using internal::FindGroup;
using internal::Group;
using internal::Groups;
using internal::kMm;

namespace internal {

const std::vector<Group>& Groups() {
  static const std::vector<Group> kGroups = {
      {"beam.thickness_mm", "the host beam's thickness h", -3, "mm", true, true},
      {"beam.youngs_modulus_gpa", "the host beam's Young's modulus E", 9, "GPa", true, true},
      {"beam.density_kg_m3", "the host beam's density ρ", 0, "kg/m³", true, true},
      {"cells.first_center_mm", "the centre of cell 1 (every cell moves with it)", -3, "mm", false,
       true},
      {"cells.pitch_mm", "the distance between neighbouring cells", -3, "mm", false, true},
      {"cells.centers_mm", "the centre of every cell, one parameter each", -3, "mm", false, true},
      {"cells.coupling", "a factor on each cell's electromechanical coupling", 0, "", true, false},
      {"damping.zeta", "the damping ratio of every mode without an override", 0, "", true, false},
      {"damping.modes", "the damping ratio of every mode inside the measured band", 0, "", true,
       false},
      {"patch.laminate.thickness_mm", "the patches' laminate thickness", -3, "mm", true, true},
      {"patch.ceramic.thickness_mm", "the patches' ceramic thickness", -3, "mm", true, true},
      {"electrical.charge_amplifier.feedback_capacitance_nf",
       "the charge amplifiers' feedback capacitance C_f", -9, "nF", true, false},
  };
  return kGroups;
}

const Group& FindGroup(const std::string& key) {
  for (const Group& g : Groups())
    if (key == g.key) return g;
  std::string known;
  for (const Group& g : Groups()) known += std::string(known.empty() ? "" : ", ") + g.key;
  throw std::invalid_argument(fmt::format(
      "calibrate: --free: unknown parameter '{}'; the free parameters are {}.", key, known));
}

}  // namespace internal

const std::vector<std::pair<std::string, std::string>>& CalibrationGroups() {
  static const std::vector<std::pair<std::string, std::string>> kList = [] {
    std::vector<std::pair<std::string, std::string>> list;
    for (const Group& g : Groups()) list.emplace_back(g.key, g.meaning);
    return list;
  }();
  return kList;
}

std::vector<std::string> DefaultFreeGroups() {
  return {"beam.youngs_modulus_gpa", "cells.first_center_mm", "damping.modes", "cells.coupling"};
}

std::optional<std::pair<double, double>> UniformLayout(const std::vector<double>& centers) {
  if (centers.empty()) return std::nullopt;
  const int n = static_cast<int>(centers.size());
  const double first = centers[0];
  const double pitch = n > 1 ? (centers[n - 1] - centers[0]) / (n - 1) : 0.050;
  auto matches = [&](double candidate) {
    const std::vector<double> uniform = beam::BeamSpec::UniformCenters(n, first, candidate);
    for (int i = 0; i < n; ++i)
      if (std::abs(uniform[i] - centers[i]) > 1e-12) return false;
    return true;
  };
  // The shortest decimal pitch that gives the centres: the 50 mm a user wrote, not the
  // 0.05000000000000001 m that c₁ − c₀ may round to.
  for (int digits = 1; digits <= 17; ++digits) {
    const double candidate = std::stod(fmt::format("{:.{}g}", pitch, digits));
    if (matches(candidate)) return std::pair{first, candidate};
  }
  return std::nullopt;
}

std::vector<CalibrationParameter> MakeCalibrationParameters(
    const beam::BeamSpec& spec, const beam::Twin& twin, const std::vector<std::string>& groups,
    const std::vector<ParameterBound>& bounds, std::pair<double, double> band_hz) {
  const int n = spec.num_cells();
  const double half = spec.patch.laminate.length / 2;
  const double L = spec.beam.length;
  std::set<std::string> seen;
  for (const std::string& g : groups) {
    FindGroup(g);
    if (!seen.insert(g).second)
      throw std::invalid_argument(fmt::format("calibrate: --free names {} twice.", g));
  }
  for (const char* layout : {"cells.first_center_mm", "cells.pitch_mm"}) {
    if (seen.count(layout) && seen.count("cells.centers_mm")) {
      throw std::invalid_argument(fmt::format(
          "calibrate: --free: {} and cells.centers_mm cannot both be free (centers_mm frees every "
          "centre on its own).",
          layout));
    }
  }
  const std::optional<std::pair<double, double>> uniform = UniformLayout(spec.cell_centers);

  std::vector<CalibrationParameter> out;
  // Each parameter's physical range, which a user's bound must stay inside: (lo, hi) open for
  // factors (> 0), closed for positions; and what it means, for the message.
  struct Physical {
    double lo, hi;
    std::string text;
  };
  std::vector<Physical> physical;
  const double inf = std::numeric_limits<double>::infinity();
  auto add = [&](const Group& g, std::string key, double start, double lo, double hi, int index,
                 Physical range = {0.0, std::numeric_limits<double>::infinity(),
                                   "the value must be > 0"}) {
    physical.push_back(std::move(range));
    CalibrationParameter p;
    p.key = std::move(key);
    p.group = g.key;
    p.exponent = g.exponent;
    p.unit = g.unit;
    p.log_scale = g.log_scale;
    p.start = start;
    p.lower = std::min(lo, start);
    p.upper = std::max(hi, start);
    p.index = index;
    out.push_back(std::move(p));
  };
  for (const std::string& name : groups) {
    const Group& g = FindGroup(name);
    const std::string key = g.key;
    if (key == "beam.thickness_mm") {
      add(g, key, spec.beam.thickness, spec.beam.thickness / 2, spec.beam.thickness * 2, -1);
    } else if (key == "beam.youngs_modulus_gpa") {
      add(g, key, spec.beam.youngs_modulus, spec.beam.youngs_modulus / 2,
          spec.beam.youngs_modulus * 2, -1);
    } else if (key == "beam.density_kg_m3") {
      add(g, key, spec.beam.density, spec.beam.density / 2, spec.beam.density * 2, -1);
    } else if (key == "cells.first_center_mm" || key == "cells.pitch_mm") {
      if (!uniform) {
        throw std::invalid_argument(fmt::format(
            "calibrate: --free: {} needs a uniform layout (count, pitch_mm, first_center_mm); "
            "the project's cells.centers_mm are not uniform: free cells.centers_mm instead.",
            key));
      }
      const auto [first, pitch] = *uniform;
      if (key == "cells.first_center_mm") {
        // Every laminate stays on the beam: [half, L − half − (n − 1) pitch].
        const double hi = L - half - (n - 1) * pitch;
        add(g, key, first, half, hi, -1,
            {half, hi,
             fmt::format("every laminate on the beam at the pitch {:g} mm: {:g} … {:g} mm",
                         pitch / kMm, half / kMm, hi / kMm)});
      } else {
        // Neighbours stay clear of each other, the last cell stays on the beam.
        const double hi = n > 1 ? (L - half - first) / (n - 1) : inf;
        const double lo = spec.patch.laminate.length;
        add(g, key, pitch, lo, n > 1 ? hi : pitch * 2, -1,
            {lo, hi,
             fmt::format("neighbouring laminates clear of each other and the last on the beam: "
                         "{:g} … {:g} mm",
                         lo / kMm, hi / kMm)});
      }
    } else if (key == "cells.centers_mm") {
      // Each cell keeps to its own slot, bounded by the midpoints between the start centres,
      // so that box bounds alone keep the laminates apart and on the beam.
      for (int i = 0; i < n; ++i) {
        const double c = spec.cell_centers[i];
        const double lo_slot = i == 0 ? 0.0 : 0.5 * (spec.cell_centers[i - 1] + c);
        const double hi_slot = i == n - 1 ? L : 0.5 * (spec.cell_centers[i + 1] + c);
        add(g, fmt::format("cells.centers_mm[{}]", i), c, lo_slot + half, hi_slot - half, i,
            {lo_slot + half, hi_slot - half, "each centre inside its own slot"});
      }
    } else if (key == "cells.coupling") {
      for (int i = 0; i < n; ++i)
        add(g, fmt::format("cells.coupling[{}]", i), spec.coupling(i), 0.05, beam::kMaxCoupling, i,
            {0.0, beam::kMaxCoupling, fmt::format("0 < coupling <= {:g}", beam::kMaxCoupling)});
    } else if (key == "damping.zeta") {
      add(g, key, spec.damping.zeta, 1e-4, 0.3, -1, {0.0, 1.0, "0 < zeta < 1"});
    } else if (key == "damping.modes") {
      int count = 0;
      for (int r = 0; r < twin.frequencies_hz.size(); ++r) {
        const double f = twin.frequencies_hz(r);
        if (f < band_hz.first || f > band_hz.second) continue;
        add(g, fmt::format("damping.modes[mode={}]", r + 1), twin.damping(r), 1e-4, 0.3, r + 1,
            {0.0, 1.0, "0 < zeta < 1"});
        ++count;
      }
      if (count == 0) {
        throw std::invalid_argument(
            fmt::format("calibrate: --free: damping.modes frees the modes inside the measured band "
                        "{:.6g}–{:.6g} Hz, and the model has none there.",
                        band_hz.first, band_hz.second));
      }
    } else if (key == "patch.laminate.thickness_mm") {
      const beam::PatchSpec& p = spec.patch;
      const double lo = p.ceramic.offset + p.ceramic.thickness;
      add(g, key, p.laminate.thickness, std::max(p.laminate.thickness / 2, lo),
          p.laminate.thickness * 2, -1,
          {lo, inf,
           fmt::format("the ceramic inside the laminate: at least offset + ceramic = {:g} mm",
                       lo / kMm)});
    } else if (key == "patch.ceramic.thickness_mm") {
      const beam::PatchSpec& p = spec.patch;
      const double hi = p.laminate.thickness - p.ceramic.offset;
      add(g, key, p.ceramic.thickness, p.ceramic.thickness / 2,
          std::min(p.ceramic.thickness * 2, hi), -1,
          {0.0, hi,
           fmt::format("the ceramic inside the laminate: above 0 and at most laminate − offset = "
                       "{:g} mm",
                       hi / kMm)});
    } else if (key == "electrical.charge_amplifier.feedback_capacitance_nf") {
      if (spec.electrical.sensing != beam::Sensing::kChargeAmplifier) {
        throw std::invalid_argument(
            "calibrate: --free: electrical.charge_amplifier.feedback_capacitance_nf needs "
            "electrical.sensing = \"charge_amplifier\".");
      }
      const double cf = spec.electrical.charge_amplifier.feedback_capacitance;
      add(g, key, cf, cf / 10, cf * 10, -1);
    }
  }

  for (const ParameterBound& b : bounds) {
    if (!seen.count(b.group)) {
      FindGroup(b.group);
      throw std::invalid_argument(fmt::format(
          "calibrate: --bound {}: the parameter is not free (add it to --free).", b.group));
    }
    if (b.group == "cells.centers_mm") {
      throw std::invalid_argument(
          "calibrate: --bound cells.centers_mm: each centre is bounded by its own slot (between "
          "the midpoints to its neighbours), which keeps the laminates apart; one range for "
          "every centre cannot. Free cells.first_center_mm and cells.pitch_mm to bound the "
          "layout.");
    }
    for (size_t k = 0; k < out.size(); ++k) {
      CalibrationParameter& p = out[k];
      if (p.group != b.group) continue;
      const auto shown = [&](double v) { return FileValue(p, v); };
      if (!(std::isfinite(b.lower) && std::isfinite(b.upper) && b.lower < b.upper)) {
        throw std::invalid_argument(fmt::format(
            "calibrate: --bound {}: the lower bound must be below the upper; got {} … {}.", b.group,
            shown(b.lower), shown(b.upper)));
      }
      // The default bounds are the physical range (with the factor-of-2 trust region of the
      // materials): a user's bound may narrow it and widen the trust region, not leave the
      // physics. Factors' ranges are open at 0 (and at 1 for damping), positions' closed.
      const Physical& range = physical[k];
      const double slack = 1e-12 * std::max(1.0, std::abs(range.hi));
      const bool open = p.log_scale;
      const bool physical_low = open ? b.lower > range.lo : b.lower >= range.lo - slack;
      const bool physical_high =
          (p.group.rfind("damping.", 0) == 0) ? b.upper < range.hi : b.upper <= range.hi + slack;
      if (!physical_low || !physical_high) {
        throw std::invalid_argument(
            fmt::format("calibrate: --bound {}: {} … {} leaves the physical range ({}).", b.group,
                        shown(b.lower), shown(b.upper), range.text));
      }
      if (!(b.lower <= p.start && p.start <= b.upper)) {
        throw std::invalid_argument(
            fmt::format("calibrate: --bound {}: {} … {} does not hold the start value {} of {}.",
                        b.group, shown(b.lower), shown(b.upper), shown(p.start), p.key));
      }
      p.lower = b.lower;
      p.upper = b.upper;
    }
  }
  return out;
}

beam::BeamSpec ApplyParameters(beam::BeamSpec spec, const std::vector<CalibrationParameter>& p,
                               const Eigen::VectorXd& values) {
  const int n = spec.num_cells();
  std::optional<std::pair<double, double>> layout;
  for (size_t k = 0; k < p.size(); ++k) {
    const double v = values[static_cast<Eigen::Index>(k)];
    const std::string& g = p[k].group;
    if (g == "beam.thickness_mm") {
      spec.beam.thickness = v;
    } else if (g == "beam.youngs_modulus_gpa") {
      spec.beam.youngs_modulus = v;
    } else if (g == "beam.density_kg_m3") {
      spec.beam.density = v;
    } else if (g == "cells.first_center_mm" || g == "cells.pitch_mm") {
      if (!layout) layout = UniformLayout(spec.cell_centers);
      if (!layout) throw std::invalid_argument("calibrate: the cell layout is not uniform.");
      (g == "cells.first_center_mm" ? layout->first : layout->second) = v;
    } else if (g == "cells.centers_mm") {
      spec.cell_centers[p[k].index] = v;
    } else if (g == "cells.coupling") {
      if (spec.cell_coupling.empty()) spec.cell_coupling.assign(n, 1.0);
      spec.cell_coupling[p[k].index] = v;
    } else if (g == "damping.zeta") {
      spec.damping.zeta = v;
    } else if (g == "damping.modes") {
      auto& modes = spec.damping.per_mode;
      const auto it = std::find_if(modes.begin(), modes.end(),
                                   [&](const auto& m) { return m.first == p[k].index; });
      if (it != modes.end())
        it->second = v;
      else
        modes.emplace_back(p[k].index, v);
    } else if (g == "patch.laminate.thickness_mm") {
      spec.patch.laminate.thickness = v;
    } else if (g == "patch.ceramic.thickness_mm") {
      spec.patch.ceramic.thickness = v;
    } else if (g == "electrical.charge_amplifier.feedback_capacitance_nf") {
      spec.electrical.charge_amplifier.feedback_capacitance = v;
    }
  }
  if (layout) spec.cell_centers = beam::BeamSpec::UniformCenters(n, layout->first, layout->second);
  std::sort(spec.damping.per_mode.begin(), spec.damping.per_mode.end());
  return spec;
}

}  // namespace metabeam::sysid
