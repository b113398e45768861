#pragma once
/// @file
/// One-dimensional beam meshes with nodes at every laminate and ceramic edge (docs/theory.md §2).

#include <vector>

#include "metabeam/beam/beam_spec.h"

namespace metabeam::beam {

/// Which cross-section an element has (an index into PatchSections' order).
enum class Region : int { kBare = 0, kLaminate = 1, kCeramic = 2 };

/// Node positions from the clamp (x = 0, node 0) to the tip (x = L, the last node), and each
/// element's region. Element e joins nodes e and e + 1.
struct Mesh {
  std::vector<double> x;
  std::vector<Region> region;
  /// Per cell, the nodes at the ceramic's start and end (the actuator's moment pair and the
  /// sensor's slope difference act there).
  std::vector<int> ceramic_start, ceramic_end;

  int num_nodes() const { return static_cast<int>(x.size()); }
  int num_elements() const { return static_cast<int>(region.size()); }
};

/// The mesh of `spec`: breakpoints at 0, L and every laminate and ceramic edge; each interval
/// between breakpoints is split into the fewest equal elements no longer than
/// `spec.mesh.max_element_length`. Edges closer than 1e-9 L are merged.
/// @throws SpecError if the spec is invalid (BeamSpec::Validate).
Mesh BuildMesh(const BeamSpec& spec);

/// A uniform mesh of a bare beam: `elements` equal elements over [0, length].
Mesh UniformMesh(double length, int elements);

}  // namespace metabeam::beam
