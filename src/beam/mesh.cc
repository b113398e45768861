#include "metabeam/beam/mesh.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace metabeam::beam {
namespace {

// The index of the breakpoint nearest to `x`.
int NearestNode(const std::vector<double>& nodes, double x) {
  const auto it = std::lower_bound(nodes.begin(), nodes.end(), x);
  int k = static_cast<int>(it - nodes.begin());
  if (k == static_cast<int>(nodes.size()) || (k > 0 && x - nodes[k - 1] < nodes[k] - x)) --k;
  return k;
}

}  // namespace

Mesh BuildMesh(const BeamSpec& spec) {
  spec.Validate();
  const double L = spec.beam.length;
  const double merge = 1e-9 * L;
  const double lam = spec.patch.laminate.length / 2, cer = spec.patch.ceramic.length / 2;
  std::vector<double> breaks{0.0, L};
  for (double c : spec.cell_centers) {
    for (double x : {c - lam, c - cer, c + cer, c + lam}) breaks.push_back(std::clamp(x, 0.0, L));
  }
  std::sort(breaks.begin(), breaks.end());
  std::vector<double> unique{breaks.front()};
  for (size_t k = 1; k < breaks.size(); ++k) {
    if (breaks[k] - unique.back() > merge) {
      unique.push_back(breaks[k]);
    } else if (breaks[k] == L) {
      unique.back() = L;  // keep the tip exact
    }
  }

  Mesh mesh;
  mesh.x.push_back(0.0);
  for (size_t k = 1; k < unique.size(); ++k) {
    const double a = unique[k - 1], b = unique[k];
    const int pieces =
        std::max(1, static_cast<int>(std::ceil((b - a) / spec.mesh.max_element_length - 1e-9)));
    for (int p = 1; p < pieces; ++p) mesh.x.push_back(a + (b - a) * p / pieces);
    mesh.x.push_back(b);
  }

  mesh.region.assign(mesh.x.size() - 1, Region::kBare);
  for (double c : spec.cell_centers) {
    const int l0 = NearestNode(mesh.x, c - lam), l1 = NearestNode(mesh.x, c + lam);
    const int c0 = NearestNode(mesh.x, c - cer), c1 = NearestNode(mesh.x, c + cer);
    for (int e = l0; e < l1; ++e) mesh.region[e] = Region::kLaminate;
    for (int e = c0; e < c1; ++e) mesh.region[e] = Region::kCeramic;
    mesh.ceramic_start.push_back(c0);
    mesh.ceramic_end.push_back(c1);
  }
  return mesh;
}

Mesh UniformMesh(double length, int elements) {
  if (!(length > 0.0) || elements < 1) {
    throw std::invalid_argument(
        fmt::format("UniformMesh(): need length > 0 and at least one element; got {} and {}.",
                    length, elements));
  }
  Mesh mesh;
  for (int k = 0; k <= elements; ++k) mesh.x.push_back(length * k / elements);
  mesh.x.back() = length;
  mesh.region.assign(elements, Region::kBare);
  return mesh;
}

}  // namespace metabeam::beam
