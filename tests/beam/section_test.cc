#include "metabeam/beam/section.h"

#include <gtest/gtest.h>

#include <cmath>

#include "testing/tolerances.h"

namespace metabeam::beam {
namespace {

// Sums and products of a few layer properties against the closed form: a few ulps.
constexpr double kSectionRoundOff = 1e-14;
// The same with more layers (beam, two laminates, two ceramics), each summed about the axis.
constexpr double kLayeredRoundOff = testing::kRoundOff;
// A layer's own EI about a distant axis: (z_top³ − z_bot³) loses the digits of the offset
// (z ~ 1.5 mm against h = 0.5 mm), and the parallel-axis term removed again loses more.
constexpr double kOffsetLayerCancellation = 1e-9;
// A symmetric section's neutral axis: the round-off of Σ E_k b_k h_k z_k over sums of ~1e-3 m.
constexpr double kSymmetricAxisM = 1e-18;
// Heights of ~1 mm computed from layer thicknesses: a few ulps.
constexpr double kHeightRoundOffM = 1e-15;

TEST(SectionTest, RectangleIsEbhCubedOverTwelve) {
  const HostBeam beam;
  const SectionProperties s = SectionOf(BareLayers(beam));
  EXPECT_NEAR(s.EI / (69e9 * 0.02 * 8e-9 / 12), 1.0, kSectionRoundOff);
  EXPECT_NEAR(s.rhoA / (2700 * 0.02 * 0.002), 1.0, kSectionRoundOff);
  EXPECT_NEAR(s.neutral_axis, 0.0, kSymmetricAxisM);
}

TEST(SectionTest, OffsetLayerUsesTheParallelAxisTheorem) {
  // One layer above the mid-plane: about its own centroid, EI = E b t³/12.
  const SectionProperties s = SectionOf({Layer{3e9, 1800, 0.013, 0.001, 0.0015}});
  EXPECT_NEAR(s.neutral_axis, 0.00125, kHeightRoundOffM);
  EXPECT_NEAR(s.EI / (3e9 * 0.013 * std::pow(0.0005, 3) / 12), 1.0, kOffsetLayerCancellation);
}

TEST(SectionTest, SeedSectionsAreSymmetricAndStiffenedByTheCeramic) {
  const BeamSpec spec = BeamSpec::Seed();
  const PatchSections s = PatchSectionsOf(spec);
  EXPECT_NEAR(s.ceramic.neutral_axis, 0.0, kSymmetricAxisM);
  EXPECT_NEAR(s.laminate.neutral_axis, 0.0, kSymmetricAxisM);
  EXPECT_GT(s.laminate.EI, s.bare.EI);
  EXPECT_GT(s.ceramic.EI, s.laminate.EI);
  // Ceramic mid-plane 0.25 mm above the surface (docs/theory.md §10): z_m = h/2 + 0.25 mm.
  EXPECT_NEAR(s.actuator_z, 1.25e-3, kHeightRoundOffM);
  EXPECT_NEAR(s.sensor_z, -1.25e-3, kHeightRoundOffM);
  // The ceramic section written out by hand: beam, then per face laminate 0.15 mm, ceramic
  // 0.2 mm (10 mm wide) beside 3 mm of laminate, laminate 0.15 mm.
  const double E = 69e9, El = 3e9, Ec = 1 / 16.1e-12;
  auto I = [](double b, double z0, double z1) { return b * (z1 * z1 * z1 - z0 * z0 * z0) / 3; };
  const double face = El * I(0.013, 1.0e-3, 1.15e-3) + Ec * I(0.010, 1.15e-3, 1.35e-3) +
                      El * I(0.003, 1.15e-3, 1.35e-3) + El * I(0.013, 1.35e-3, 1.5e-3);
  EXPECT_NEAR(s.ceramic.EI / (E * 0.02 * 8e-9 / 12 + 2 * face), 1.0, kLayeredRoundOff);
  const double mass = 2700 * 0.02 * 0.002 +
                      2 * (1800 * 0.013 * 0.3e-3 + 7800 * 0.01 * 0.2e-3 + 1800 * 0.003 * 0.2e-3);
  EXPECT_NEAR(s.ceramic.rhoA / mass, 1.0, kLayeredRoundOff);
}

TEST(SectionTest, ABareFaceMovesTheNeutralAxis) {
  const SectionProperties s =
      SectionOf({Layer{69e9, 2700, 0.02, -0.001, 0.001}, Layer{69e9, 2700, 0.02, 0.001, 0.002}});
  EXPECT_NEAR(s.neutral_axis, 0.0005, kHeightRoundOffM);
  EXPECT_NEAR(s.EI / (69e9 * 0.02 * std::pow(0.003, 3) / 12), 1.0, kLayeredRoundOff);
}

TEST(SectionTest, RejectsBadLayers) {
  EXPECT_THROW(SectionOf({Layer{1e9, 1, 0.01, 0.002, 0.001}}), std::invalid_argument);
  EXPECT_THROW(SectionOf({Layer{-1e9, 1, 0.01, 0.0, 0.001}}), std::invalid_argument);
  EXPECT_THROW(SectionOf({}), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::beam
