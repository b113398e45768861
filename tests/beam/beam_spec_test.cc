#include "metabeam/beam/beam_spec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>

namespace metabeam::beam {
namespace {

// The field() of the SpecError that Validate() throws for `spec`, or "" if it validates.
std::string FieldOf(const BeamSpec& spec) {
  try {
    spec.Validate();
  } catch (const SpecError& e) {
    return e.field();
  }
  return "";
}

// The field of the error for the seed configuration changed by `change`.
std::string FieldAfter(const std::function<void(BeamSpec&)>& change) {
  BeamSpec spec = BeamSpec::Seed();
  change(spec);
  return FieldOf(spec);
}

std::string MessageAfter(const std::function<void(BeamSpec&)>& change) {
  BeamSpec spec = BeamSpec::Seed();
  change(spec);
  try {
    spec.Validate();
  } catch (const SpecError& e) {
    return e.what();
  }
  return "";
}

// ε0 · ε_r · l · b / t for the seed ceramic, computed independently: 1750 · 8.8541878128e-12 ·
// 10 mm · 10 mm / 0.2 mm = 7.7474143362 nF.
constexpr double kSeedCapacitance = 7.7474143362e-9;
// Relative tolerance: the product of five doubles rounds at most five times.
constexpr double kProductTolerance = 1e-14;

TEST(BeamSpecTest, TheSeedIsSevenCellsAt30Plus50MmAndValidates) {
  const BeamSpec seed = BeamSpec::Seed();
  ASSERT_EQ(seed.num_cells(), 7);
  for (int i = 0; i < 7; ++i) EXPECT_EQ(seed.cell_centers[i], 0.030 + 0.050 * i);
  EXPECT_NO_THROW(seed.Validate());
  EXPECT_EQ(FieldOf(seed), "");
}

TEST(BeamSpecTest, CeramicPropertiesFollowFromTheDatasheetValues) {
  const Ceramic c;
  EXPECT_NEAR(c.capacitance(), kSeedCapacitance, kProductTolerance * kSeedCapacitance);
  EXPECT_DOUBLE_EQ(c.youngs_modulus(), 1.0 / 16.1e-12);
  EXPECT_DOUBLE_EQ(c.e31(), -180e-12 / 16.1e-12);
}

TEST(BeamSpecTest, UniformCentersStartAtFirstAndStepByPitch) {
  EXPECT_EQ(BeamSpec::UniformCenters(3, 0.5, 0.25), (std::vector<double>{0.5, 0.75, 1.0}));
  EXPECT_TRUE(BeamSpec::UniformCenters(0, 0.5, 0.25).empty());
}

TEST(BeamSpecTest, NonPositiveSizesNameTheirKey) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.beam.length = 0.0; }), "beam.length_mm");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.beam.width = -0.02; }), "beam.width_mm");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.beam.thickness = -0.002; }), "beam.thickness_mm");
  EXPECT_EQ(FieldAfter([&](BeamSpec& s) { s.beam.thickness = nan; }), "beam.thickness_mm");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.beam.youngs_modulus = 0.0; }),
            "beam.youngs_modulus_gpa");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.beam.density = -1.0; }), "beam.density_kg_m3");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.patch.laminate.length = 0.0; }),
            "patch.laminate.length_mm");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.patch.laminate.thickness = -1e-3; }),
            "patch.laminate.thickness_mm");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.patch.laminate.youngs_modulus = -1.0; }),
            "patch.laminate.youngs_modulus_gpa");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.patch.ceramic.thickness = 0.0; }),
            "patch.ceramic.thickness_mm");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.patch.ceramic.offset = -1e-4; }),
            "patch.ceramic.offset_mm");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.patch.ceramic.d31 = 0.0; }),
            "patch.ceramic.d31_c_per_n");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.patch.ceramic.s11e = 0.0; }),
            "patch.ceramic.s11e_m2_per_n");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.patch.ceramic.relative_permittivity = -1.0; }),
            "patch.ceramic.relative_permittivity");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.patch.bond.thickness = -1e-5; }),
            "patch.bond.thickness_mm");
  EXPECT_EQ(MessageAfter([](BeamSpec& s) { s.beam.thickness = -0.002; }),
            "beam.thickness_mm must be > 0; got -2.");
}

TEST(BeamSpecTest, AZeroStiffnessLaminateOrBondIsAllowed) {
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.patch.laminate.youngs_modulus = 0.0; }), "");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.patch.bond = Bond{}; }), "");
}

TEST(BeamSpecTest, ALaminateWiderThanTheBeamIsRejected) {
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.patch.laminate.width = 0.025; }),
            "patch.laminate.width_mm");
  EXPECT_EQ(MessageAfter([](BeamSpec& s) { s.patch.laminate.width = 0.025; }),
            "patch.laminate.width_mm must be <= beam.width_mm (20): a patch wider than the beam; "
            "got 25.");
  // Exactly as wide as the beam is allowed.
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.patch.laminate.width = s.beam.width; }), "");
}

TEST(BeamSpecTest, TheCeramicMustFitInsideItsLaminate) {
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.patch.ceramic.length = 0.017; }),
            "patch.ceramic.length_mm");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.patch.ceramic.width = 0.014; }),
            "patch.ceramic.width_mm");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.patch.ceramic.offset = 0.4e-3; }),
            "patch.ceramic.offset_mm");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.patch.ceramic.thickness = 0.4e-3; }),
            "patch.ceramic.offset_mm");
  // A ceramic as long and wide as its laminate is allowed.
  EXPECT_EQ(FieldAfter([](BeamSpec& s) {
              s.patch.ceramic.length = s.patch.laminate.length;
              s.patch.ceramic.width = s.patch.laminate.width;
            }),
            "");
}

TEST(BeamSpecTest, ActuatorAndSensorMustBeOnDifferentFaces) {
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.patch.sensor_face = Face::kTop; }), "patch.sensor_face");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) {
              s.patch.actuator_face = Face::kBottom;
              s.patch.sensor_face = Face::kTop;
            }),
            "");
}

// Dyadic lengths (exact in binary) so that touching laminates touch exactly: beam 0.5 m,
// laminate 0.125 m (half 0.0625 m), ceramic left at 10 mm.
BeamSpec DyadicBeam(std::vector<double> centers) {
  BeamSpec spec = BeamSpec::Seed();
  spec.beam.length = 0.5;
  spec.patch.laminate.length = 0.125;
  spec.cell_centers = std::move(centers);
  return spec;
}

TEST(BeamSpecTest, LaminatesMayTouchButNotOverlapTheClampTheTipOrEachOther) {
  EXPECT_EQ(FieldOf(DyadicBeam({0.0625, 0.1875, 0.4375})), "");             // touching everywhere
  EXPECT_EQ(FieldOf(DyadicBeam({0.0600, 0.1875})), "cells.centers_mm[0]");  // clamp
  EXPECT_EQ(FieldOf(DyadicBeam({0.0625, 0.1875, 0.4400})), "cells.centers_mm[2]");  // tip
  EXPECT_EQ(FieldOf(DyadicBeam({0.0625, 0.1800, 0.4375})), "cells.centers_mm[1]");  // overlap
  EXPECT_EQ(FieldOf(DyadicBeam({0.0625, 0.3125, 0.1875})), "cells.centers_mm[2]");  // order
  EXPECT_EQ(FieldOf(DyadicBeam({})), "cells.count");
  EXPECT_EQ(FieldOf(DyadicBeam({0.0625, std::nan("")})), "cells.centers_mm[1]");
  EXPECT_EQ(
      FieldAfter([](BeamSpec& s) { s.cell_centers = BeamSpec::UniformCenters(7, 0.03, 0.01); }),
      "cells.centers_mm[1]");
}

TEST(BeamSpecTest, PlacementMessagesGiveTheCellAndItsSpanInMillimetres) {
  EXPECT_EQ(MessageAfter([](BeamSpec& s) {
              s.cell_centers = {0.005, 0.040};
            }),
            "cells.centers_mm[0] puts the laminate of cell 1 over the clamp: it spans [-3, 13] mm "
            "and must start at x >= 0.");
  EXPECT_EQ(MessageAfter([](BeamSpec& s) {
              s.cell_centers = {0.030, 0.395};
            }),
            "cells.centers_mm[1] puts the laminate of cell 2 past the tip: it spans [387, 403] mm "
            "and must end at x <= beam.length_mm (400).");
  EXPECT_EQ(MessageAfter([](BeamSpec& s) {
              s.cell_centers = {0.030, 0.040};
            }),
            "cells.centers_mm[1] overlaps cell 1: laminates of cells 1 and 2 span [22, 38] and "
            "[32, 48] mm; centres must be increasing and at least patch.laminate.length_mm (16) "
            "apart.");
}

TEST(BeamSpecTest, DampingMustBeUnderdampedAndOverridesMustNameAMode) {
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.damping.zeta = 0.0; }), "damping.zeta");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.damping.zeta = 1.0; }), "damping.zeta");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) {
              s.damping.per_mode = {{1, 0.02}, {0, 0.02}};
            }),
            "damping.modes[1]");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.damping.per_mode = {{2, 1.5}}; }), "damping.modes[0]");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.damping.per_mode = {{2, 0.0}}; }), "damping.modes[0]");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.damping.per_mode = {{1, 0.02}, {5, 0.5}}; }), "");
}

TEST(BeamSpecTest, ElectricalValuesNameTheirKey) {
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.electrical.charge_amplifier.feedback_capacitance = 0; }),
            "electrical.charge_amplifier.feedback_capacitance_nf");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.electrical.charge_amplifier.feedback_resistance = -1; }),
            "electrical.charge_amplifier.feedback_resistance_mohm");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.electrical.charge_amplifier.input_resistance = -1; }),
            "electrical.charge_amplifier.input_resistance_kohm");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.electrical.charge_amplifier.cable_capacitance = -1; }),
            "electrical.charge_amplifier.cable_capacitance_nf");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.electrical.voltage_mode.input_resistance = 0; }),
            "electrical.voltage_mode.input_resistance_mohm");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.electrical.patch_capacitance = 0.0; }),
            "electrical.patch_capacitance_nf");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.electrical.actuator_amplifier.gain = 0; }),
            "electrical.actuator_amplifier.gain");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.electrical.actuator_amplifier.output_max = 0; }),
            "electrical.actuator_amplifier.output_max_v");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.electrical.actuator_amplifier.patch_max = -100; }),
            "electrical.actuator_amplifier.patch_max_v");
  // An ideal charge amplifier (no input resistance, no cable) is allowed.
  EXPECT_EQ(FieldAfter([](BeamSpec& s) {
              s.electrical.charge_amplifier.input_resistance = 0;
              s.electrical.charge_amplifier.cable_capacitance = 0;
            }),
            "");
}

TEST(BeamSpecTest, MeshAndModeSelectionNameTheirKey) {
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.mesh.max_element_length = 0; }), "mesh.max_element_mm");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.mesh.max_element_length = 1e-10; }),
            "mesh.max_element_mm");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.modes.count = 0; }), "modes.count");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.modes.count = 12; }), "");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.modes.cutoff_factor = 0; }), "modes.cutoff_factor");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.modes.min_per_cell = -1; }), "modes.min_per_cell");
  EXPECT_EQ(FieldAfter([](BeamSpec& s) { s.modes.frequency_of_interest_hz = 0; }),
            "analysis.f_stop_hz");
}

TEST(BeamSpecTest, SpecErrorIsAnInvalidArgument) {
  BeamSpec spec = BeamSpec::Seed();
  spec.beam.length = -1.0;
  EXPECT_THROW(spec.Validate(), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::beam
