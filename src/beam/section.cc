#include "metabeam/beam/section.h"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

namespace metabeam::beam {
namespace {

// A layer from heights measured outward from the surface on the face `sign`.
Layer FaceLayer(double E, double rho, double width, double sign, double from, double to) {
  return sign > 0 ? Layer{E, rho, width, from, to} : Layer{E, rho, width, -to, -from};
}

}  // namespace

SectionProperties SectionOf(const std::vector<Layer>& layers) {
  double EA = 0.0, ES = 0.0, rhoA = 0.0;
  for (size_t k = 0; k < layers.size(); ++k) {
    const Layer& l = layers[k];
    if (!(l.z_top > l.z_bottom) || !(l.youngs_modulus >= 0.0) || !(l.density >= 0.0) ||
        !(l.width >= 0.0)) {
      throw std::invalid_argument(fmt::format(
          "SectionOf(): layer {} must have z_top > z_bottom and non-negative E, ρ and width; got "
          "z [{}, {}], E {}, ρ {}, width {}.",
          k, l.z_bottom, l.z_top, l.youngs_modulus, l.density, l.width));
    }
    const double Eb = l.youngs_modulus * l.width;
    EA += Eb * (l.z_top - l.z_bottom);
    ES += Eb * (l.z_top * l.z_top - l.z_bottom * l.z_bottom) / 2;
    rhoA += l.density * l.width * (l.z_top - l.z_bottom);
  }
  if (!(EA > 0.0)) throw std::invalid_argument("SectionOf(): the section has no stiffness.");
  SectionProperties s;
  s.neutral_axis = ES / EA;
  s.rhoA = rhoA;
  for (const Layer& l : layers) {
    const double top = l.z_top - s.neutral_axis, bottom = l.z_bottom - s.neutral_axis;
    s.EI += l.youngs_modulus * l.width * (top * top * top - bottom * bottom * bottom) / 3;
  }
  return s;
}

std::vector<Layer> BareLayers(const HostBeam& beam) {
  return {Layer{beam.youngs_modulus, beam.density, beam.width, -beam.thickness / 2,
                beam.thickness / 2}};
}

std::vector<Layer> PatchLayers(const BeamSpec& spec, double sign, bool with_ceramic) {
  const Laminate& lam = spec.patch.laminate;
  const Ceramic& cer = spec.patch.ceramic;
  const Bond& bond = spec.patch.bond;
  std::vector<Layer> layers;
  double z = spec.beam.thickness / 2;
  if (bond.thickness > 0.0) {
    layers.push_back(
        FaceLayer(bond.youngs_modulus, bond.density, lam.width, sign, z, z + bond.thickness));
    z += bond.thickness;
  }
  if (!with_ceramic) {
    layers.push_back(
        FaceLayer(lam.youngs_modulus, lam.density, lam.width, sign, z, z + lam.thickness));
    return layers;
  }
  const double c0 = z + cer.offset, c1 = c0 + cer.thickness, top = z + lam.thickness;
  if (cer.offset > 0.0)
    layers.push_back(FaceLayer(lam.youngs_modulus, lam.density, lam.width, sign, z, c0));
  layers.push_back(FaceLayer(cer.youngs_modulus(), cer.density, cer.width, sign, c0, c1));
  if (lam.width > cer.width) {
    layers.push_back(
        FaceLayer(lam.youngs_modulus, lam.density, lam.width - cer.width, sign, c0, c1));
  }
  if (top > c1)
    layers.push_back(FaceLayer(lam.youngs_modulus, lam.density, lam.width, sign, c1, top));
  return layers;
}

PatchSections PatchSectionsOf(const BeamSpec& spec) {
  PatchSections out;
  const std::vector<Layer> bare = BareLayers(spec.beam);
  out.bare = SectionOf(bare);
  auto both_faces = [&](bool with_ceramic) {
    std::vector<Layer> layers = bare;
    for (double sign : {1.0, -1.0}) {
      const std::vector<Layer> face = PatchLayers(spec, sign, with_ceramic);
      layers.insert(layers.end(), face.begin(), face.end());
    }
    return SectionOf(layers);
  };
  out.laminate = both_faces(false);
  out.ceramic = both_faces(true);
  const double mid = spec.beam.thickness / 2 + spec.patch.bond.thickness +
                     spec.patch.ceramic.offset + spec.patch.ceramic.thickness / 2;
  auto height = [&](Face face) {
    return (face == Face::kTop ? mid : -mid) - out.ceramic.neutral_axis;
  };
  out.actuator_z = height(spec.patch.actuator_face);
  out.sensor_z = height(spec.patch.sensor_face);
  return out;
}

}  // namespace metabeam::beam
