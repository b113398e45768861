#include "metabeam/beam/mesh.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "testing/tolerances.h"

namespace metabeam::beam {
namespace {

// Node coordinates are sums of element lengths of ~1e-3 m: a few ulps of the 0.4 m beam.
constexpr double kMeshCoordinateRoundOffM = 1e-15;
// A node "at" an edge: far below any element length, far above the coordinates' round-off.
constexpr double kSameNodeM = 1e-12;
// The uniform mesh's midpoint 4 × 0.05 m: one or two roundings of 0.2 m.
constexpr double kMidpointRoundOffM = 1e-16;
// No element may be a sliver: shorter than a micrometre would mean two edges were not merged.
constexpr double kShortestElementM = 1e-6;

bool HasNode(const Mesh& mesh, double x) {
  return std::any_of(mesh.x.begin(), mesh.x.end(),
                     [&](double node) { return std::abs(node - x) < kSameNodeM; });
}

TEST(MeshTest, SeedMeshHasANodeAtEveryEdgeAndShortElements) {
  const BeamSpec spec = BeamSpec::Seed();
  const Mesh mesh = BuildMesh(spec);
  EXPECT_EQ(mesh.x.front(), 0.0);
  EXPECT_EQ(mesh.x.back(), spec.beam.length);
  for (double c : spec.cell_centers) {
    for (double dx : {-0.008, -0.005, 0.005, 0.008}) EXPECT_TRUE(HasNode(mesh, c + dx)) << c + dx;
  }
  for (int e = 0; e < mesh.num_elements(); ++e) {
    const double l = mesh.x[e + 1] - mesh.x[e];
    EXPECT_GT(l, 0.0);
    EXPECT_LE(l, spec.mesh.max_element_length * (1 + testing::kRoundOff));
  }
  ASSERT_EQ(mesh.ceramic_start.size(), 7u);
  for (int i = 0; i < 7; ++i) {
    EXPECT_NEAR(mesh.x[mesh.ceramic_start[i]], spec.cell_centers[i] - 0.005,
                kMeshCoordinateRoundOffM);
    EXPECT_NEAR(mesh.x[mesh.ceramic_end[i]], spec.cell_centers[i] + 0.005,
                kMeshCoordinateRoundOffM);
    for (int e = mesh.ceramic_start[i]; e < mesh.ceramic_end[i]; ++e)
      EXPECT_EQ(mesh.region[e], Region::kCeramic);
    EXPECT_EQ(mesh.region[mesh.ceramic_start[i] - 1], Region::kLaminate);
    EXPECT_EQ(mesh.region[mesh.ceramic_end[i]], Region::kLaminate);
  }
}

TEST(MeshTest, RefinementFollowsTheMaximumElementLength) {
  BeamSpec spec = BeamSpec::Seed();
  const int coarse = BuildMesh(spec).num_elements();
  spec.mesh.max_element_length /= 2;
  EXPECT_GE(BuildMesh(spec).num_elements(), 2 * coarse - 30);
}

TEST(MeshTest, PatchesTouchingTheClampTheTipAndEachOtherShareNodes) {
  BeamSpec spec = BeamSpec::Seed();
  spec.patch.ceramic.length = spec.patch.laminate.length;  // ceramic edges = laminate edges
  spec.cell_centers = {0.008, 0.024, 0.392};               // at the clamp, touching, at the tip
  const Mesh mesh = BuildMesh(spec);
  EXPECT_EQ(mesh.ceramic_start[0], 0);
  EXPECT_EQ(mesh.ceramic_end[0], mesh.ceramic_start[1]);
  EXPECT_EQ(mesh.ceramic_end[2], mesh.num_nodes() - 1);
  for (int e = 0; e < mesh.num_elements(); ++e)
    EXPECT_GT(mesh.x[e + 1] - mesh.x[e], kShortestElementM);
}

TEST(MeshTest, UniformMesh) {
  const Mesh mesh = UniformMesh(0.4, 8);
  EXPECT_EQ(mesh.num_nodes(), 9);
  EXPECT_NEAR(mesh.x[4], 0.2, kMidpointRoundOffM);
  EXPECT_TRUE(std::all_of(mesh.region.begin(), mesh.region.end(),
                          [](Region r) { return r == Region::kBare; }));
}

}  // namespace
}  // namespace metabeam::beam
