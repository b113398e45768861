#include "metabeam/beam/twin.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "metabeam/beam/fe_model.h"
#include "metabeam/control/stability.h"
#include "metabeam/lti/frequency_evaluation.h"
#include "testing/tolerances.h"

namespace metabeam::beam {
namespace {

// The static gains are exact for Hermite elements, so only round-off remains: a Cholesky solve
// of the seed mesh's stiffness, amplified by its condition (the mesh spans 2.5 mm elements and
// stiff ceramic sections).
constexpr double kTwinStaticSolveTol = 1e-9;
// z-coordinates of ~1 mm from layer thicknesses: a mirror image to a few ulps of 1e-3 m.
constexpr double kMirrorRoundOffM = 1e-18;
// The modal-sum plant against a dense solve of the series realization with its electrical
// filters, ill-conditioned near the 1 % modes and with time constants from 0.4 s (the charge
// amplifier's high-pass) down to microseconds.
constexpr double kRealizationTol = 1e-8;
// a_tip and 1 − ω² w_tip differ by ω² times the static correction of w_tip, which at 150 Hz is
// below a thousandth of a_tip for the seed beam (its modes start at 10 Hz).
constexpr double kTipCorrection = 1e-3;
// A frequency changed by a patch's stiffness or mass moves by far more than this.
constexpr double kNoticeableShift = 1e-6;

const Twin& Seed() {
  static const Twin twin = BuildTwin(BeamSpec::Seed());
  return twin;
}

TEST(TwinTest, SeedPlantHasTheNamedChannelsAndRoles) {
  const Twin& t = Seed();
  const lti::StateSpace& ss = t.plant.state_space();
  EXPECT_EQ(ss.input_names(),
            (std::vector<std::string>{"Va1", "Va2", "Va3", "Va4", "Va5", "Va6", "Va7", "a_base"}));
  EXPECT_EQ(ss.output_names(), (std::vector<std::string>{"Vs1", "Vs2", "Vs3", "Vs4", "Vs5", "Vs6",
                                                         "Vs7", "w_tip", "a_tip"}));
  EXPECT_EQ(t.plant.num_cells(), 7);
  EXPECT_EQ(t.plant.roles().disturbances, std::vector<int>{7});
  EXPECT_EQ(t.plant.roles().performance, (std::vector<int>{7, 8}));
  // Default selection: every mode below 5 × 2 kHz, at least 3 per cell (docs/theory.md §2); the
  // seed has fewer than 21 modes below 10 kHz, so the cell count decides.
  const int modes = t.mechanical.num_modes();
  EXPECT_EQ(modes, 21);
  EXPECT_GT(t.frequencies_hz(modes - 1), 10000.0);
  EXPECT_EQ(ss.num_states(), 2 * modes + 2 * 7);
  EXPECT_EQ(t.slope_difference.rows(), modes);
  EXPECT_EQ(t.slope_difference.cols(), 7);
  for (int r = 1; r < modes; ++r) EXPECT_GT(t.frequencies_hz(r), t.frequencies_hz(r - 1));
}

TEST(TwinTest, StaticCollocatedChargeGainIsTheClosedForm) {
  // −(e31 b_p z_m)² Δx/EI_p for Θ_s = −Θ_a, the same for every cell (docs/theory.md §2).
  const Twin& t = Seed();
  const Ceramic& c = t.spec.patch.ceramic;
  const double coupling = c.e31() * c.width * t.sections.actuator_z;
  EXPECT_NEAR(t.sections.sensor_z, -t.sections.actuator_z, kMirrorRoundOffM);
  const double expected = -coupling * coupling * c.length / t.sections.ceramic.EI;
  const Eigen::MatrixXd& G0 = t.mechanical_static_gain;
  for (int i = 0; i < 7; ++i) {
    EXPECT_NEAR(G0(i, i) / expected, 1.0, kTwinStaticSolveTol) << "cell " << i + 1;
    for (int j = 0; j < 7; ++j) {
      if (j != i) {
        EXPECT_LT(std::abs(G0(i, j)), kTwinStaticSolveTol * std::abs(expected)) << i << "," << j;
      }
    }
  }
  // The reduced model (kept modes plus the static correction) has the same static gain.
  const Eigen::MatrixXd reduced = t.mechanical.StaticGain().topLeftCorner(7, 7);
  EXPECT_LT((reduced - G0).cwiseAbs().maxCoeff(), kTwinStaticSolveTol * std::abs(expected));
}

TEST(TwinTest, QuasiStaticGainIsTheMechanicalGainTimesTheMidBandElectricalGains) {
  const Twin& t = Seed();
  const double k = t.spec.electrical.actuator_amplifier.gain /
                   -t.spec.electrical.charge_amplifier.feedback_capacitance;
  EXPECT_NEAR(t.quasi_static_gain(2, 2) / (k * t.mechanical_static_gain(2, 2)), 1.0,
              testing::kReordered);
  EXPECT_NEAR(t.plant.QuasiStaticGains()(2), t.quasi_static_gain(2, 2), 0.0);
  // Positive (charge gain < 0, charge amplifier inverts): the sign rule picks σ = −1.
  EXPECT_GT(t.quasi_static_gain(0, 0), 0.0);
  for (double s : control::DefaultSigns(t.plant)) EXPECT_EQ(s, -1.0);
  // With the charge amplifier's high-pass, the true G(0) is 0.
  EXPECT_LT(t.plant.StaticLoopGain().cwiseAbs().maxCoeff(),
            testing::kRoundOff * t.quasi_static_gain(0, 0));
}

TEST(TwinTest, CollocatedPolesAndZerosAlternate) {
  // The phase of each mechanical G_ii stays within a 180° band across all kept modes.
  const Twin& t = Seed();
  const auto grid = lti::FrequencyGrid::LogarithmicHz(1.0, 1.2 * t.frequencies_hz.maxCoeff(), 4000);
  const lti::FrequencyResponse G = lti::EvaluateFrequencyResponse(t.mechanical, grid);
  for (int i = 0; i < 7; ++i) {
    const Eigen::VectorXd phase = G.PhaseRad(i, i, /*unwrap=*/true);
    EXPECT_LT((phase.maxCoeff() - phase.minCoeff()) * 180 / std::numbers::pi, 180.0)
        << "cell " << i + 1;
  }
}

TEST(TwinTest, IdenticalPatchesMakeThePlantReciprocal) {
  const Twin& t = Seed();
  const auto grid = lti::FrequencyGrid::LogarithmicHz(5.0, 5000.0, 50);
  const lti::FrequencyResponse G = t.plant.LoopResponse(grid);
  for (int k = 0; k < grid.size(); ++k) {
    const auto Gk = G.Matrix(k);
    const double scale = Gk.cwiseAbs().maxCoeff();
    EXPECT_LT((Gk - Gk.transpose()).cwiseAbs().maxCoeff(), testing::kRoundOff * scale)
        << "frequency " << k;
  }
}

TEST(TwinTest, FactoredResponseEqualsTheRealization) {
  // The modal sum rescaled by the electrical chain equals the series state-space realization.
  const Twin& t = Seed();
  const auto grid = lti::FrequencyGrid::LogarithmicHz(0.1, 5000.0, 60);
  const lti::FrequencyResponse fast = t.plant.FullResponse(grid);
  const lti::FrequencyResponse ref =
      lti::EvaluateFrequencyResponse(t.plant.state_space(), grid, lti::EvaluationMethod::kDirect);
  for (int i = 0; i < 9; ++i) {
    for (int j = 0; j < 8; ++j) {
      const Eigen::VectorXcd a = fast.Channel(i, j), b = ref.Channel(i, j);
      EXPECT_LE((a - b).cwiseAbs().maxCoeff(), kRealizationTol * b.cwiseAbs().maxCoeff())
          << i << " " << j;
    }
  }
}

TEST(TwinTest, TipAccelerationIsTheSecondDerivativeOfTheTipDisplacementPlusTheBase) {
  const Twin& t = Seed();
  const auto grid = lti::FrequencyGrid::FromHz(Eigen::Vector3d(20.0, 55.0, 150.0));
  const lti::FrequencyResponse G = lti::EvaluateFrequencyResponse(t.mechanical, grid);
  for (int k = 0; k < grid.size(); ++k) {
    const double w = grid.omega()(k);
    const std::complex<double> w_tip = G.Matrix(k)(7, 7), a_tip = G.Matrix(k)(8, 7);
    // They differ by −ω² times the static correction of w_tip/a_base, small at low frequency.
    EXPECT_LT(std::abs(a_tip - (1.0 - w * w * w_tip)), kTipCorrection * std::abs(a_tip))
        << grid.hz()(k);
  }
}

TEST(TwinTest, ModeShapesAreTheModesDisplacementsAlongTheBeam) {
  const Twin& t = Seed();
  const int nodes = t.num_nodes, modes = static_cast<int>(t.frequencies_hz.size());
  ASSERT_EQ(t.node_x.size(), nodes);
  ASSERT_EQ(t.mode_shapes.rows(), nodes);
  ASSERT_EQ(t.mode_shapes.cols(), modes);
  EXPECT_EQ(t.node_x(0), 0.0);
  for (int k = 1; k < nodes; ++k) EXPECT_GT(t.node_x(k), t.node_x(k - 1));
  // Clamped at x = 0; the tip's row is the model's w_tip output row (the same mode vectors).
  EXPECT_EQ(t.mode_shapes.row(0).norm(), 0.0);
  const int n = t.spec.num_cells();
  for (int r = 0; r < modes; ++r)
    EXPECT_EQ(t.mode_shapes(nodes - 1, r), t.mechanical.c()(n, r)) << r;
  // A cantilever's r-th bending mode crosses zero r − 1 times between the clamp and the tip
  // (the oscillation property of the beam's fourth-order problem with positive stiffness and
  // mass, piecewise as here).
  for (int r = 0; r < 4; ++r) {
    int crossings = 0;
    for (int k = 2; k < nodes; ++k)
      crossings += (t.mode_shapes(k, r) > 0.0) != (t.mode_shapes(k - 1, r) > 0.0) ? 1 : 0;
    EXPECT_EQ(crossings, r) << "mode " << r + 1;
  }
}

TEST(TwinTest, PatchStiffnessRaisesAndPatchMassLowersTheFrequencies) {
  BeamSpec massless = BeamSpec::Seed(), soft = BeamSpec::Seed();
  massless.patch.laminate.density = 0.0;
  massless.patch.ceramic.density = 0.0;
  soft.patch.laminate.youngs_modulus = 0.0;
  soft.patch.ceramic.s11e = 1e3;  // E = 1e-3 Pa: no stiffness
  for (BeamSpec* s : {&massless, &soft}) s->modes.count = 10;
  // The bare beam on the same mesh (min-max: adding stiffness raises every ω, adding mass lowers
  // every ω).
  const FeModel bare_fe = [] {
    const BeamSpec seed = BeamSpec::Seed();
    const SectionProperties bare = PatchSectionsOf(seed).bare;
    return AssembleStructure(BuildMesh(seed), {bare, bare, bare});
  }();
  const Eigen::VectorXd bare = SolveModes(bare_fe, 10).omega / (2 * std::numbers::pi);
  const Twin stiff = BuildTwin(massless), heavy = BuildTwin(soft);
  for (int r = 0; r < 10; ++r) {
    EXPECT_GT(stiff.frequencies_hz(r), bare(r) * (1 + kNoticeableShift)) << "mode " << r + 1;
    EXPECT_LT(heavy.frequencies_hz(r), bare(r) * (1 - kNoticeableShift)) << "mode " << r + 1;
  }
}

TEST(TwinTest, DampingDefaultsAndPerModeOverrides) {
  BeamSpec spec = BeamSpec::Seed();
  spec.modes.count = 6;
  spec.damping.zeta = 0.02;
  spec.damping.per_mode = {{2, 0.05}, {40, 0.1}};  // a mode beyond the kept ones is ignored
  const Twin t = BuildTwin(spec);
  EXPECT_EQ(t.damping.size(), 6);
  EXPECT_EQ(t.damping(0), 0.02);
  EXPECT_EQ(t.damping(1), 0.05);
  EXPECT_EQ(t.mechanical.zeta()(1), 0.05);
  ASSERT_EQ(t.notes.size(), 1u);
  EXPECT_NE(t.notes[0].find("mode 40 is not used"), std::string::npos) << t.notes[0];
}

TEST(TwinTest, ModeSelectionFollowsTheCutoffAndTheCellCount) {
  BeamSpec spec = BeamSpec::Seed();
  EXPECT_EQ(SelectedModeCount(spec), 21);  // 3 per cell
  // Without the per-cell floor, the cutoff 5 × f_interest decides: every mode below it is kept
  // and the first one dropped lies above it.
  spec.modes.min_per_cell = 0;
  for (double f : {2000.0, 6000.0}) {
    spec.modes.frequency_of_interest_hz = f;
    spec.modes.count.reset();
    const int below = SelectedModeCount(spec);
    spec.modes.count = below + 1;
    const Twin t = BuildTwin(spec);
    EXPECT_LT(t.frequencies_hz(below - 1), 5 * f);
    EXPECT_GT(t.frequencies_hz(below), 5 * f);
  }
  spec.modes.count.reset();
  spec.modes.min_per_cell = 10;
  EXPECT_EQ(SelectedModeCount(spec), 70);
  spec.modes.count = AssembleFeModel(spec).num_dofs();
  EXPECT_EQ(SelectedModeCount(spec), *spec.modes.count);
  spec.modes.count = *spec.modes.count + 1;
  try {
    SelectedModeCount(spec);
    ADD_FAILURE() << "a count above the number of DOFs must be rejected";
  } catch (const SpecError& e) {
    EXPECT_EQ(e.field(), "modes.count");
    EXPECT_NE(std::string(e.what()).find("the number of DOFs"), std::string::npos) << e.what();
  }
}

TEST(TwinTest, SlopeDifferenceIsTheModeShapeAcrossEachCeramic) {
  // A mode's modal actuator force at cell i is e31 b_p z_a times its slope difference there.
  const Twin& t = Seed();
  const Ceramic& c = t.spec.patch.ceramic;
  const double coupling = c.e31() * c.width * t.sections.actuator_z;
  for (int i = 0; i < 7; ++i) {
    for (int r = 0; r < t.mechanical.num_modes(); ++r) {
      EXPECT_NEAR(
          t.mechanical.b()(i, r), coupling * t.slope_difference(r, i),
          testing::kRoundOff * std::abs(coupling) * t.slope_difference.cwiseAbs().maxCoeff());
    }
  }
}

TEST(TwinTest, VoltageModeHasItsOwnHighPassAndDoesNotInvert) {
  BeamSpec spec = BeamSpec::Seed();
  spec.electrical.sensing = Sensing::kVoltage;
  const Twin t = BuildTwin(spec);
  EXPECT_NEAR(t.sensor.high_pass_corner_hz(),
              1 / (2 * std::numbers::pi * spec.electrical.voltage_mode.input_resistance *
                   t.patch_capacitance),
              testing::kVoltageCornerHz);
  EXPECT_LT(t.quasi_static_gain(0, 0), 0.0);
}

TEST(TwinTest, PatchesFlushWithTheTipOrTouchingEachOtherAreAccepted) {
  // Edges that meet exactly must not be rejected for the rounding of centre ± half length.
  BeamSpec spec = BeamSpec::Seed();
  spec.beam.length = 0.370;
  spec.cell_centers = BeamSpec::UniformCenters(7, 0.062, 0.050);  // the last ends at the tip
  EXPECT_NO_THROW(spec.Validate());
  spec.cell_centers = BeamSpec::UniformCenters(7, 0.026, 0.016);  // laminates touching
  EXPECT_NO_THROW(spec.Validate());
  const Twin t = BuildTwin(spec);
  EXPECT_EQ(t.plant.num_cells(), 7);
}

TEST(TwinTest, InvalidSpecsAreRejected) {
  BeamSpec spec = BeamSpec::Seed();
  spec.cell_centers[3] = spec.cell_centers[2] + 0.01;
  EXPECT_THROW(BuildTwin(spec), SpecError);
}

TEST(TwinTest, AMeshTooFineToCertifyTheModesIsRefusedNamingTheKey) {
  // 0.01 mm elements on the 400 mm beam: the first mode comes out 0.2 % high from rounding
  // alone (docs/theory.md §2.10); 2 mm and 0.1 mm certify.
  BeamSpec spec = BeamSpec::Seed();
  spec.mesh.max_element_length = 1e-5;
  try {
    BuildTwin(spec);
    ADD_FAILURE() << "a 0.01 mm mesh was accepted";
  } catch (const SpecError& e) {
    EXPECT_EQ(e.field(), "mesh.max_element_mm");
    EXPECT_NE(std::string(e.what()).find("mesh.max_element_mm = 0.01"), std::string::npos)
        << e.what();
  }
  spec.mesh.max_element_length = 1e-4;
  EXPECT_NO_THROW(BuildTwin(spec));
}

TEST(TwinTest, ABandThatKeepsModesNoMeshResolvesIsRefusedAtTheBandsKey) {
  // f_stop_hz = 1e12 keeps every mode of the seed mesh; its highest ones are not certain, and
  // the cure is the band (or the count), not a finer mesh.
  BeamSpec spec = BeamSpec::Seed();
  spec.modes.frequency_of_interest_hz = 1e12;
  int certain = 0;
  try {
    BuildTwin(spec);
    ADD_FAILURE() << "f_stop_hz = 1e12 was accepted";
  } catch (const SpecError& e) {
    EXPECT_EQ(e.field(), "analysis.f_stop_hz") << e.what();
    const std::string what = e.what();
    EXPECT_NE(what.find("analysis.f_stop_hz = 1e+12"), std::string::npos) << what;
    const size_t at = what.find("modes.count <= ");
    ASSERT_NE(at, std::string::npos) << what;
    certain = std::stoi(what.substr(at + 15));
  }
  // The advice holds: that many modes are accepted.
  ASSERT_GT(certain, 7);
  spec.modes.count = certain;
  EXPECT_NO_THROW(BuildTwin(spec));
}

TEST(TwinTest, CellCouplingScalesRowAndColumnOfTheLoop) {
  // cells.coupling: a factor c_i on cell i's actuator load and sensor row, so that every
  // G_ij(jω) scales by c_i c_j and nothing else changes (the modes are those of the structure).
  BeamSpec spec = BeamSpec::Seed();
  const Twin nominal = BuildTwin(spec);
  spec.cell_coupling = {1.0, 0.9, 1.0, 1.0, 1.2, 1.0, 0.5};
  const Twin scaled = BuildTwin(spec);
  EXPECT_EQ((nominal.frequencies_hz - scaled.frequencies_hz).cwiseAbs().maxCoeff(), 0.0);
  const lti::FrequencyGrid grid = lti::FrequencyGrid::LogarithmicHz(1.0, 2000.0, 200);
  const lti::FrequencyResponse a = nominal.plant.LoopResponse(grid);
  const lti::FrequencyResponse b = scaled.plant.LoopResponse(grid);
  double worst = 0.0;
  for (int k = 0; k < grid.size(); ++k)
    for (int j = 0; j < 7; ++j)
      for (int i = 0; i < 7; ++i) {
        const std::complex<double> expected = a(k, i, j) * spec.coupling(i) * spec.coupling(j);
        worst = std::max(worst, std::abs(b(k, i, j) - expected) / std::abs(expected));
      }
  EXPECT_LT(worst, 1e-10);
  for (int i = 0; i < 7; ++i)
    for (int j = 0; j < 7; ++j)
      EXPECT_NEAR(scaled.quasi_static_gain(i, j),
                  nominal.quasi_static_gain(i, j) * spec.coupling(i) * spec.coupling(j),
                  1e-12 * std::abs(nominal.quasi_static_gain(i, i)));
}

TEST(TwinTest, CellCouplingIsCheckedAtItsKey) {
  BeamSpec spec = BeamSpec::Seed();
  spec.cell_coupling = {1.0, 1.0};
  try {
    spec.Validate();
    FAIL() << "two factors for seven cells";
  } catch (const SpecError& e) {
    EXPECT_EQ(e.field(), "cells.coupling");
  }
  spec.cell_coupling.assign(7, 1.0);
  spec.cell_coupling[2] = 0.0;
  try {
    spec.Validate();
    FAIL() << "a zero factor";
  } catch (const SpecError& e) {
    EXPECT_EQ(e.field(), "cells.coupling[2]");
  }
}

}  // namespace
}  // namespace metabeam::beam
