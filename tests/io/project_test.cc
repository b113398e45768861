#include "metabeam/io/project.h"

#include <gtest/gtest.h>

#include <cmath>
#include <ostream>
#include <string>
#include <vector>

namespace metabeam::beam {
// gtest shows a BeamSpec by its size; SpecDiff below names the groups that differ.
void PrintTo(const BeamSpec& spec, std::ostream* os) {
  *os << "BeamSpec with " << spec.num_cells() << " cells";
}
}  // namespace metabeam::beam

namespace metabeam::io {
namespace {

std::string ProjectErrorOf(const std::string& text) {
  try {
    ParseProject(text, "dir/p.toml");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

// Specs are compared whole and exactly (BeamSpec::operator==, so a new field is compared without
// being listed here): the parser converts file units by shifting the decimal exponent, so 0.2 mm
// must give the same double as the literal 0.2e-3 in BeamSpec. For a readable failure this names
// the groups that differ.
std::string SpecDiff(const beam::BeamSpec& got, const beam::BeamSpec& want) {
  std::string out;
  auto note = [&](bool same, const char* name) {
    if (!same) out += std::string(out.empty() ? "differs in: " : ", ") + name;
  };
  note(got.beam == want.beam, "beam");
  note(got.cell_centers == want.cell_centers, "cell_centers");
  note(got.patch.laminate == want.patch.laminate, "patch.laminate");
  note(got.patch.ceramic == want.patch.ceramic, "patch.ceramic");
  note(got.patch.bond == want.patch.bond, "patch.bond");
  note(got.patch.actuator_face == want.patch.actuator_face &&
           got.patch.sensor_face == want.patch.sensor_face,
       "patch faces");
  note(got.damping == want.damping, "damping");
  note(got.electrical.sensing == want.electrical.sensing, "electrical.sensing");
  note(got.electrical.charge_amplifier == want.electrical.charge_amplifier,
       "electrical.charge_amplifier");
  note(got.electrical.voltage_mode == want.electrical.voltage_mode, "electrical.voltage_mode");
  note(got.electrical.patch_capacitance == want.electrical.patch_capacitance,
       "electrical.patch_capacitance");
  note(got.electrical.actuator_amplifier == want.electrical.actuator_amplifier,
       "electrical.actuator_amplifier");
  note(got.mesh == want.mesh, "mesh");
  note(got.modes == want.modes, "modes");
  return out;
}

// ---- the plant-file form ---------------------------------------------------------------------

TEST(ProjectTest, ReadsThePlantFileExample) {
  const Project p = ReadProject(METABEAM_SOURCE_DIR "/examples/ideal_plant_file.toml");
  EXPECT_EQ(p.plant_file, METABEAM_SOURCE_DIR "/examples/ideal_plant.json");
  EXPECT_FALSE(p.beam.has_value());
  EXPECT_EQ(p.controller.bank.fc_hz, 500.0);
  EXPECT_EQ(p.controller.bank.zeta, 0.1);
  EXPECT_FALSE(p.controller.bank.sign.has_value());
  EXPECT_EQ(p.analysis.points, 4000);
  EXPECT_TRUE(p.analysis.log_spacing);
}

TEST(ProjectTest, DefaultsApplyAndPathsResolveAgainstTheProjectFolder) {
  const Project p = ParseProject("[plant]\nfile = \"x.json\"\n", "dir/p.toml");
  EXPECT_EQ(p.plant_file, "dir/x.json");
  EXPECT_FALSE(p.beam.has_value());
  EXPECT_EQ(p.controller.bank.gain_fraction, 0.5);
  EXPECT_EQ(p.analysis.f_stop_hz, 2000.0);
  EXPECT_EQ(p.analysis.window_lo, 0.85);
}

TEST(ProjectTest, AMeasuredPlantNamesItsFileChannelsAndModel) {
  const Project p = ParseProject(
      "[plant]\nfrf = \"rig/open.uff\"\nsensors = [\"Vs1\", \"Vs2\"]\n"
      "actuators = [\"Va1\", \"Va2\"]\nmodel = \"fit\"\nunstable_poles = 1\n"
      "[measured]\nclosed_loop = \"rig/closed.uff\"\n",
      "dir/p.toml");
  ASSERT_TRUE(p.measured_plant);
  EXPECT_FALSE(p.beam);
  EXPECT_TRUE(p.plant_file.empty());
  EXPECT_EQ(p.measured_plant->frf, "dir/rig/open.uff");
  EXPECT_EQ(p.measured_plant->sensors, (std::vector<std::string>{"Vs1", "Vs2"}));
  EXPECT_EQ(p.measured_plant->actuators, (std::vector<std::string>{"Va1", "Va2"}));
  EXPECT_EQ(p.measured_plant->model, "fit");
  EXPECT_EQ(p.measured_plant->unstable_poles, 1);
  EXPECT_EQ(p.measured.closed_loop, "dir/rig/closed.uff");
  // Defaults: the file's channels in order, no model.
  const Project d = ParseProject("[plant]\nfrf = \"open.csv\"\n", "p.toml");
  EXPECT_TRUE(d.measured_plant->sensors.empty());
  EXPECT_EQ(d.measured_plant->model, "none");
  EXPECT_EQ(d.measured_plant->unstable_poles, 0);
  EXPECT_TRUE(d.measured.closed_loop.empty());
}

TEST(ProjectTest, AMeasuredPlantsErrorsNameTheKeyAndTheLine) {
  auto error = [](const std::string& text) { return ProjectErrorOf(text); };
  auto holds = [](const std::string& message, const std::string& part) {
    return message.find(part) != std::string::npos;
  };
  std::string e = error("[plant]\nfile = \"p.json\"\nfrf = \"o.uff\"\n");
  EXPECT_TRUE(holds(e, "dir/p.toml:3") && holds(e, "plant.file (line 2) and plant.frf")) << e;
  e = error("[plant]\nfrf = \"o.uff\"\nmodel = \"modal\"\n");
  EXPECT_TRUE(holds(e, "dir/p.toml:3") && holds(e, "plant.model must be \"none\" or \"fit\"")) << e;
  e = error("[plant]\nfrf = 3\n");
  EXPECT_TRUE(holds(e, "dir/p.toml:2") && holds(e, "plant.frf must name an FRF file")) << e;
  e = error("[plant]\nfrf = \"o.uff\"\nsensors = [\"Vs1\", \"Vs1\"]\n");
  EXPECT_TRUE(holds(e, "plant.sensors[1] = \"Vs1\" repeats")) << e;
  e = error("[plant]\nfrf = \"o.uff\"\nsensors = [\"Vs1\", \"Vs2\"]\nactuators = [\"Va1\"]\n");
  EXPECT_TRUE(holds(e, "dir/p.toml:4") && holds(e, "2 sensors, 1 actuators")) << e;
  e = error("[plant]\nfile = \"p.json\"\nsensors = [\"Vs1\"]\n");
  EXPECT_TRUE(holds(e, "plant.sensors belongs to a measured plant")) << e;
  e = error("[plant]\nfrf = \"o.uff\"\nunstable_poles = -1\n");
  EXPECT_TRUE(holds(e, "plant.unstable_poles must be an integer count in 0…1000")) << e;
  e = error("[plant]\nfrf = \"o.uff\"\n[measured]\nclosed_loop = 1\n");
  EXPECT_TRUE(holds(e, "dir/p.toml:4") && holds(e, "measured.closed_loop must name an FRF file"))
      << e;
  e = error("[plant]\nfrf = \"o.uff\"\n[measured]\nopen_loop = \"x\"\n");
  EXPECT_TRUE(holds(e, "unknown key 'measured.open_loop'")) << e;
}

TEST(ProjectTest, ErrorsNameTheKeyTheLineAndTheValue) {
  EXPECT_EQ(ProjectErrorOf("[plant]\nfile = \"x.json\"\n[controller]\nzeta = -0.1\n"),
            "dir/p.toml:4: controller.zeta must be > 0; got -0.1.");
  EXPECT_NE(ProjectErrorOf("[plant]\nfile = \"x.json\"\n[controller]\nzetta = 0.1\n")
                .find("dir/p.toml:4: unknown key 'controller.zetta'"),
            std::string::npos);
  EXPECT_NE(ProjectErrorOf("[controller]\nzeta = 0.1\n").find("[plant]"), std::string::npos);
  EXPECT_NE(ProjectErrorOf("[plant]\nfile = 3\n").find("plant.file must be a string"),
            std::string::npos);
  EXPECT_NE(ProjectErrorOf("[plant]\nfile = \"x\"\n[analysis]\npoints = 1\n")
                .find("analysis.points must be in [2"),
            std::string::npos);
  EXPECT_NE(
      ProjectErrorOf("[plant]\nfile = \"x\"\n[analysis]\nf_start_hz = 10.0\nf_stop_hz = 5.0\n")
          .find("dir/p.toml:5: analysis.f_stop_hz must be > analysis.f_start_hz"),
      std::string::npos);
  EXPECT_NE(
      ProjectErrorOf("[plant]\nfile = \"x\"\n[controller]\nsign = 2\n").find("controller.sign"),
      std::string::npos);
  EXPECT_NE(ProjectErrorOf("[plant]\nfile = \"x\"\n[controller]\ngain = 1.0\ngain_fraction = 0.5\n")
                .find("not both"),
            std::string::npos);
  EXPECT_NE(ProjectErrorOf("[plant\n").find("not valid TOML"), std::string::npos);
  EXPECT_NE(ProjectErrorOf("[plant]\nfile = \"x\"\n[analysis]\nband = [1.2, 0.9]\n")
                .find("analysis.band"),
            std::string::npos);
}

// ---- the beam-model form ---------------------------------------------------------------------

TEST(ProjectTest, TheSeedProjectIsTheSeedBeamWrittenOut) {
  const Project p = ReadProject(METABEAM_SOURCE_DIR "/examples/seed.toml");
  ASSERT_TRUE(p.beam.has_value());
  EXPECT_EQ(p.plant_file, "");
  beam::BeamSpec seed = beam::BeamSpec::Seed();
  seed.modes.frequency_of_interest_hz = 2000.0;
  EXPECT_EQ(*p.beam, seed) << SpecDiff(*p.beam, seed);
  EXPECT_EQ(p.controller.bank.fc_hz, 500.0);
  EXPECT_EQ(p.controller.bank.gain_fraction, 0.5);
  EXPECT_EQ(p.analysis.f_stop_hz, 2000.0);
  EXPECT_EQ(p.analysis.excitation, 1);
}

TEST(ProjectTest, ABareBeamTableGivesTheSeedAndTheFrequencyOfInterestIsTheGridTop) {
  const beam::BeamSpec parsed = *ParseProject("[beam]\n", "p.toml").beam;
  EXPECT_EQ(parsed, beam::BeamSpec::Seed()) << SpecDiff(parsed, beam::BeamSpec::Seed());
  const Project p = ParseProject("[beam]\n[analysis]\nf_stop_hz = 1500.0\n", "p.toml");
  EXPECT_EQ(p.beam->modes.frequency_of_interest_hz, 1500.0);
}

TEST(ProjectTest, FileUnitsBecomeSiUnits) {
  const Project p = ParseProject(R"([beam]
length_mm = 500
youngs_modulus_gpa = 70.5
[cells]
centers_mm = [20.0, 60, 130.5]
[patch]
actuator_face = "bottom"
sensor_face = "top"
[patch.ceramic]
offset_mm = 0.1
[patch.bond]
thickness_mm = 0.05
youngs_modulus_gpa = 2.5
density_kg_m3 = 1100.0
[damping]
zeta = 0.02
modes = [{ mode = 1, zeta = 0.05 }, { mode = 4, zeta = 0.03 }]
[electrical]
sensing = "voltage"
patch_capacitance_nf = 8.0
[electrical.charge_amplifier]
feedback_capacitance_nf = 100.0
feedback_resistance_mohm = 1.5
input_resistance_kohm = 2.0
cable_capacitance_nf = 0.3
[electrical.voltage_mode]
input_resistance_mohm = 10.0
[electrical.actuator_amplifier]
gain = 20.0
[mesh]
max_element_mm = 1.25
[modes]
count = 40
cutoff_factor = 4.0
min_per_cell = 2
)",
                                 "p.toml");
  const beam::BeamSpec& s = *p.beam;
  EXPECT_EQ(s.beam.length, 0.5);
  EXPECT_EQ(s.beam.youngs_modulus, 70.5e9);
  EXPECT_EQ(s.cell_centers, (std::vector<double>{0.020, 0.060, 0.1305}));
  EXPECT_EQ(s.patch.actuator_face, beam::Face::kBottom);
  EXPECT_EQ(s.patch.sensor_face, beam::Face::kTop);
  EXPECT_EQ(s.patch.ceramic.offset, 0.1e-3);
  EXPECT_EQ(s.patch.bond.thickness, 0.05e-3);
  EXPECT_EQ(s.patch.bond.youngs_modulus, 2.5e9);
  EXPECT_EQ(s.patch.bond.density, 1100.0);
  EXPECT_EQ(s.damping.zeta, 0.02);
  EXPECT_EQ(s.damping.per_mode, (std::vector<std::pair<int, double>>{{1, 0.05}, {4, 0.03}}));
  EXPECT_EQ(s.electrical.sensing, beam::Sensing::kVoltage);
  EXPECT_EQ(s.electrical.patch_capacitance, 8e-9);
  EXPECT_EQ(s.electrical.charge_amplifier.feedback_capacitance, 100e-9);
  EXPECT_EQ(s.electrical.charge_amplifier.feedback_resistance, 1.5e6);
  EXPECT_EQ(s.electrical.charge_amplifier.input_resistance, 2e3);
  EXPECT_EQ(s.electrical.charge_amplifier.cable_capacitance, 0.3e-9);
  EXPECT_EQ(s.electrical.voltage_mode.input_resistance, 10e6);
  EXPECT_EQ(s.electrical.actuator_amplifier.gain, 20.0);
  EXPECT_EQ(s.mesh.max_element_length, 1.25e-3);
  EXPECT_EQ(s.modes.count, 40);
  EXPECT_EQ(s.modes.cutoff_factor, 4.0);
  EXPECT_EQ(s.modes.min_per_cell, 2);
}

TEST(ProjectTest, AUniformLayoutTakesTheSeedValuesForWhatItOmits) {
  const Project p = ParseProject("[beam]\n[cells]\ncount = 3\npitch_mm = 40.0\n", "p.toml");
  EXPECT_EQ(p.beam->cell_centers, beam::BeamSpec::UniformCenters(3, 0.030, 0.040));
  const Project q = ParseProject("[beam]\n[cells]\nfirst_center_mm = 20.0\n", "p.toml");
  EXPECT_EQ(q.beam->cell_centers, beam::BeamSpec::UniformCenters(7, 0.020, 0.050));
}

TEST(ProjectTest, ExactlyOneOfPlantFileAndBeamIsRequired) {
  EXPECT_EQ(ProjectErrorOf("[plant]\nfile = \"x.json\"\n[beam]\nlength_mm = 400.0\n"),
            "dir/p.toml:3: [plant] (line 1) and [beam] are both given: a project takes either "
            "[plant] file = \"...\" (a plant file) or a [beam] table (a beam model), not both.");
  EXPECT_EQ(ProjectErrorOf("[analysis]\npoints = 100\n"),
            "dir/p.toml: a project needs [plant] file = \"...\" (a plant file), [plant] frf = "
            "\"...\" (a measured FRF) or a [beam] table (a beam model); found none.");
  EXPECT_EQ(ProjectErrorOf("[plant]\nfile = \"x.json\"\n\n[mesh]\nmax_element_mm = 1.0\n"),
            "dir/p.toml:4: [mesh] is allowed only with a [beam] table (a beam model); this "
            "project names its plant in [plant].");
}

TEST(ProjectTest, IsoDatesAreCalendarDays) {
  for (const char* good : {"2026-12-24", "2024-02-29", "2000-02-29", "1999-01-31"})
    EXPECT_TRUE(IsIsoDate(good)) << good;
  for (const char* bad : {"2026-13-01", "2026-00-10", "2026-04-31", "2025-02-29", "1900-02-29",
                          "2026-1-01", "26-12-24", "2026/12/24", "", "2026-12-24T00", "abcd-ef-gh"})
    EXPECT_FALSE(IsIsoDate(bad)) << bad;
}

TEST(ProjectTest, TheCalibrationTableNamesTheSourceOfABeamModel) {
  const Project p = ParseProject(
      "[beam]\n[calibration]\nmeasured = \"rig/open.uff\"\ndate = \"2026-12-01\"\n"
      "free = [\"beam.youngs_modulus_gpa\", \"cells.coupling\"]\nsigma = 0.005\n",
      "dir/p.toml");
  ASSERT_TRUE(p.calibration.has_value());
  EXPECT_EQ(p.calibration->measured, "dir/rig/open.uff");  // resolved against the project
  EXPECT_EQ(p.calibration->date, "2026-12-01");
  EXPECT_EQ(p.calibration->free,
            (std::vector<std::string>{"beam.youngs_modulus_gpa", "cells.coupling"}));
  EXPECT_EQ(p.calibration->sigma, 0.005);
  EXPECT_FALSE(ParseProject("[beam]\n", "p.toml").calibration.has_value());

  EXPECT_EQ(ProjectErrorOf("[plant]\nfile = \"x.json\"\n[calibration]\nmeasured = \"o.uff\"\n"),
            "dir/p.toml:3: [calibration] is allowed only with a [beam] table (a beam model); this "
            "project names its plant in [plant].");
  std::string e = ProjectErrorOf("[beam]\n[calibration]\ndate = \"2026-12-01\"\n");
  EXPECT_NE(e.find("calibration.measured must name the file"), std::string::npos) << e;
  e = ProjectErrorOf("[beam]\n[calibration]\nmeasured = 3\n");
  EXPECT_NE(e.find("dir/p.toml:3"), std::string::npos) << e;
  EXPECT_NE(e.find("calibration.measured must be a non-empty string"), std::string::npos) << e;
  e = ProjectErrorOf("[beam]\n[calibration]\nmeasured = \"o.uff\"\nfree = [1]\n");
  EXPECT_NE(e.find("calibration.free[0] must be a key"), std::string::npos) << e;
  e = ProjectErrorOf("[beam]\n[calibration]\nmeasured = \"o.uff\"\ndate = \"2026-02-30\"\n");
  EXPECT_NE(e.find("dir/p.toml:4: calibration.date must be a date YYYY-MM-DD; got \"2026-02-30\""),
            std::string::npos)
      << e;
  e = ProjectErrorOf("[beam]\n[calibration]\nmeasured = \"o.uff\"\nwhen = \"today\"\n");
  EXPECT_NE(e.find("unknown key 'calibration.when'"), std::string::npos) << e;
}

TEST(ProjectTest, BeamTypeErrorsNameTheKeyTheLineTheValueAndTheType) {
  EXPECT_EQ(ProjectErrorOf("[beam]\nlength_mm = \"400\"\n"),
            "dir/p.toml:2: beam.length_mm must be a number; got \"400\".");
  EXPECT_EQ(ProjectErrorOf("[beam]\n[patch.ceramic]\nlength_mm = 10.0\ncolour = \"grey\"\n"),
            "dir/p.toml:4: unknown key 'patch.ceramic.colour' (expected one of: d31_c_per_n, "
            "density_kg_m3, length_mm, offset_mm, relative_permittivity, s11e_m2_per_n, "
            "thickness_mm, width_mm).");
  EXPECT_EQ(ProjectErrorOf("[beam]\n[modes]\ncount = 12.5\n"),
            "dir/p.toml:3: modes.count must be \"auto\" or an integer; got 12.5.");
  EXPECT_EQ(ProjectErrorOf("[beam]\n[modes]\ncount = \"all\"\n"),
            "dir/p.toml:3: modes.count must be \"auto\"; got \"all\".");
  EXPECT_EQ(ProjectErrorOf("[beam]\n[modes]\nmin_per_cell = 3.0\n"),
            "dir/p.toml:3: modes.min_per_cell must be an integer; got 3.0.");
  EXPECT_EQ(ProjectErrorOf("[beam]\n[electrical]\nsensing = \"current\"\n"),
            "dir/p.toml:3: electrical.sensing must be \"charge_amplifier\" or \"voltage\"; got "
            "\"current\".");
  EXPECT_EQ(ProjectErrorOf("[beam]\n[patch]\nsensor_face = 1\n"),
            "dir/p.toml:3: patch.sensor_face must be \"top\" or \"bottom\"; got 1.");
  EXPECT_EQ(ProjectErrorOf("[beam]\n[cells]\ncenters_mm = [30.0,\n  \"80\"]\n"),
            "dir/p.toml:4: cells.centers_mm[1] must be a number; got \"80\".");
  EXPECT_EQ(ProjectErrorOf("[beam]\n[cells]\ncount = 7.0\n"),
            "dir/p.toml:3: cells.count must be an integer; got 7.0.");
  EXPECT_EQ(ProjectErrorOf("[beam]\npatch = 3\n"),
            "dir/p.toml:2: unknown key 'beam.patch' (expected one of: density_kg_m3, length_mm, "
            "thickness_mm, width_mm, youngs_modulus_gpa).");
  EXPECT_EQ(ProjectErrorOf("[beam]\n[damping]\nmodes = [{ mode = 1, zeta = 0.02 },\n"
                           "  { mode = 1, zeta = 0.03 }]\n"),
            "dir/p.toml:4: damping.modes[1].mode repeats mode 1, already given at line 3.");
}

TEST(ProjectTest, BeamRangeErrorsComeFromValidateAtTheLineOfTheKey) {
  EXPECT_EQ(ProjectErrorOf("[beam]\nlength_mm = 400.0\nthickness_mm = -2.0\n"),
            "dir/p.toml:3: beam.thickness_mm must be > 0; got -2.");
  EXPECT_EQ(ProjectErrorOf("[beam]\n[patch.laminate]\nwidth_mm = 25.0\n"),
            "dir/p.toml:3: patch.laminate.width_mm must be <= beam.width_mm (20): a patch wider "
            "than the beam; got 25.");
  // The laminate is not in the file: the message points at the beam width that it exceeds.
  EXPECT_EQ(ProjectErrorOf("[beam]\nwidth_mm = 12.0\n"),
            "dir/p.toml:2: patch.laminate.width_mm must be <= beam.width_mm (12): a patch wider "
            "than the beam; got 13.");
  EXPECT_EQ(ProjectErrorOf("[beam]\n[patch.ceramic]\nwidth_mm = 14.0\n"),
            "dir/p.toml:3: patch.ceramic.width_mm must be <= patch.laminate.width_mm (13); got "
            "14.");
  EXPECT_EQ(ProjectErrorOf("[beam]\n[patch]\nactuator_face = \"bottom\"\n"),
            "dir/p.toml:3: patch.sensor_face must differ from patch.actuator_face: each cell "
            "carries its actuator on one face and its sensor on the other.");
  EXPECT_EQ(ProjectErrorOf("[beam]\n[damping]\nzeta = 1.5\n"),
            "dir/p.toml:3: damping.zeta must be < 1 (an underdamped mode); got 1.5.");
}

TEST(ProjectTest, PatchPlacementErrorsNameTheCellAndItsLine) {
  EXPECT_EQ(ProjectErrorOf("[beam]\n[cells]\ncenters_mm = [30.0, 40.0, 90.0]\n"),
            "dir/p.toml:3: cells.centers_mm[1] overlaps cell 1: laminates of cells 1 and 2 span "
            "[22, 38] and [32, 48] mm; centres must be increasing and at least "
            "patch.laminate.length_mm (16) apart.");
  EXPECT_EQ(ProjectErrorOf("[beam]\n[cells]\ncenters_mm = [5.0, 40.0]\n"),
            "dir/p.toml:3: cells.centers_mm[0] puts the laminate of cell 1 over the clamp: it "
            "spans [-3, 13] mm and must start at x >= 0.");
  EXPECT_EQ(ProjectErrorOf("[beam]\n[cells]\ncenters_mm = [30.0, 395.0]\n"),
            "dir/p.toml:3: cells.centers_mm[1] puts the laminate of cell 2 past the tip: it spans "
            "[387, 403] mm and must end at x <= beam.length_mm (400).");
  // Computed centres: reported at the key they come from, with how they were computed.
  EXPECT_EQ(ProjectErrorOf("[beam]\n[cells]\ncount = 7\npitch_mm = 10.0\n"),
            "dir/p.toml:4: cells.centers_mm[1] overlaps cell 1: laminates of cells 1 and 2 span "
            "[22, 38] and [32, 48] mm; centres must be increasing and at least "
            "patch.laminate.length_mm (16) apart. The centres are cells.first_center_mm + i × "
            "cells.pitch_mm, i = 0 … cells.count − 1.");
  EXPECT_EQ(ProjectErrorOf("[beam]\nlength_mm = 80.0\n[cells]\ncount = 2\npitch_mm = 50.0\n"),
            "dir/p.toml:5: cells.centers_mm[1] puts the laminate of cell 2 past the tip: it spans "
            "[72, 88] mm and must end at x <= beam.length_mm (80). The centres are "
            "cells.first_center_mm + i × cells.pitch_mm, i = 0 … cells.count − 1.");
  // No [cells]: the seed's seven cells, reported at the beam length that no longer holds them.
  EXPECT_NE(ProjectErrorOf("[beam]\nlength_mm = 300.0\n")
                .find("dir/p.toml:2: cells.centers_mm[6] puts the laminate of cell 7 past the tip"),
            std::string::npos);
  EXPECT_EQ(ProjectErrorOf("[beam]\n[cells]\ncenters_mm = [30.0]\ncount = 1\n"),
            "dir/p.toml:3: cells.centers_mm cannot be given with cells.count: give either "
            "centers_mm or count, pitch_mm and first_center_mm.");
  EXPECT_EQ(ProjectErrorOf("[beam]\n[cells]\ncount = 7\n[analysis]\nexcitation = 8\n"),
            "dir/p.toml:5: analysis.excitation must be a cell in 1…7; got 8.");
}

TEST(ProjectTest, ControllerListsAndAnalysisTargets) {
  const Project p = ParseProject(
      "[plant]\nfile = \"x.json\"\n[controller]\ngains = [1, 2.5]\nsign = [-1, 1]\n"
      "[analysis]\ntargets_hz = [500, 40]\nthresholds_db = 6\nlight_damping = 0.01\n",
      "dir/p.toml");
  EXPECT_EQ(p.controller.bank.gains, (std::vector<double>{1.0, 2.5}));
  EXPECT_EQ(p.controller.bank.signs, (std::vector<double>{-1.0, 1.0}));
  EXPECT_EQ(p.analysis.targets_hz, (std::vector<double>{500.0, 40.0}));
  EXPECT_EQ(p.analysis.thresholds_db, std::vector<double>{6.0});
  EXPECT_EQ(p.analysis.light_damping, 0.01);
  const Project d = ParseProject("[plant]\nfile = \"x.json\"\n", "dir/p.toml");
  EXPECT_EQ(d.analysis.targets_hz, (std::vector<double>{500.0, 250.0, 120.0, 40.0}));
  EXPECT_EQ(d.analysis.thresholds_db, (std::vector<double>{3.0, 6.0, 10.0}));
  EXPECT_EQ(ProjectErrorOf("[plant]\nfile = \"x\"\n[controller]\ngains = [1, -2]\n"),
            "dir/p.toml:4: controller.gains[1] must be >= 0; got -2.");
  EXPECT_EQ(ProjectErrorOf("[plant]\nfile = \"x\"\n[controller]\nsign = [1, 0]\n"),
            "dir/p.toml:4: controller.sign[1] must be 1 or -1; got 0.");
  EXPECT_EQ(ProjectErrorOf("[plant]\nfile = \"x\"\n[controller]\ngains = [1]\ngain = 1.0\n"),
            "dir/p.toml:4: give one of controller.gains, controller.gain and "
            "controller.gain_fraction.");
  // ζ and f_c: one value, or one per cell (the paper's ζ_ci).
  const Project per_cell = ParseProject(
      "[plant]\nfile = \"x.json\"\n[controller]\nfc_hz = [300, 300, 600]\nzeta = [0.1, 0.2, 0.3]\n",
      "dir/p.toml");
  EXPECT_EQ(per_cell.controller.bank.fcs_hz, (std::vector<double>{300.0, 300.0, 600.0}));
  EXPECT_EQ(per_cell.controller.bank.zetas, (std::vector<double>{0.1, 0.2, 0.3}));
  EXPECT_NEAR(per_cell.controller.bank.ReferenceZeta(), 0.2, 1e-15);
  EXPECT_EQ(ProjectErrorOf("[plant]\nfile = \"x\"\n[controller]\nfc_hz = [300, 0]\n"),
            "dir/p.toml:4: controller.fc_hz[1] must be > 0; got 0.");
  EXPECT_EQ(ProjectErrorOf("[plant]\nfile = \"x\"\n[controller]\nzeta = [0.1, \"a\"]\n")
                .rfind("dir/p.toml:4: controller.zeta", 0),
            0u);
  EXPECT_EQ(ProjectErrorOf("[plant]\nfile = \"x\"\n[analysis]\ntargets_hz = []\n"),
            "dir/p.toml:4: analysis.targets_hz must be a non-empty array of numbers; got an "
            "empty array.");
  EXPECT_EQ(ProjectErrorOf("[plant]\nfile = \"x\"\n[analysis]\nthresholds_db = [3, -6]\n"),
            "dir/p.toml:4: analysis.thresholds_db[1] must be > 0 dB; got -6.");
}

TEST(ProjectTest, TheDesignTableSetsWhatItGivesAndKeepsTheDefaultsOfTheRest) {
  const Project p = ParseProject(
      "[plant]\nfile = \"x.json\"\n[design]\nmax_spillover_db = 10.0\n"
      "spillover_range = [0.25, \"inf\"]\nzeta_range = [0.01, 0.8]\n",
      "dir/p.toml");
  const analysis::DesignGoal g = ApplyDesignConfig(p.design, {});
  EXPECT_EQ(g.max_spillover_db, 10.0);
  EXPECT_EQ(g.spillover_lo, 0.25);
  EXPECT_TRUE(std::isinf(g.spillover_hi));
  EXPECT_EQ(g.zeta_min, 0.01);
  EXPECT_EQ(g.zeta_max, 0.8);
  EXPECT_EQ(g.margin, analysis::DesignGoal{}.margin);
  const Project none =
      ParseProject("[plant]\nfile = \"x.json\"\n[design]\nmax_spillover_db = \"none\"\n", "p");
  EXPECT_TRUE(std::isinf(ApplyDesignConfig(none.design, {}).max_spillover_db));
  const Project bare = ParseProject("[plant]\nfile = \"x.json\"\n", "p");
  EXPECT_EQ(ApplyDesignConfig(bare.design, {}).max_spillover_db, 6.0);
  EXPECT_EQ(ProjectErrorOf("[plant]\nfile = \"x\"\n[design]\nmax_spillover_db = -3\n"),
            "dir/p.toml:4: design.max_spillover_db must be > 0 dB (or \"none\"); got -3.");
  EXPECT_EQ(
      ProjectErrorOf("[plant]\nfile = \"x\"\n[design]\nmax_spillover_db = \"off\"\n"),
      "dir/p.toml:4: design.max_spillover_db must be a number (dB) or \"none\"; got \"off\".");
  EXPECT_EQ(ProjectErrorOf("[plant]\nfile = \"x\"\n[design]\nspillover_range = [2, 1]\n"),
            "dir/p.toml:4: design.spillover_range must satisfy 0 <= lo < hi (× f_c); got [2, 1].");
  EXPECT_EQ(ProjectErrorOf("[plant]\nfile = \"x\"\n[design]\nmargin = 1.5\n"),
            "dir/p.toml:4: design.margin must be in (0, 1); got 1.5.");
  EXPECT_NE(ProjectErrorOf("[plant]\nfile = \"x\"\n[design]\nspill = 1\n").find("design.spill"),
            std::string::npos);
}

// ---- the sampled-data experiment -----------------------------------------------------------

TEST(ProjectTest, DigitalExcitationAndEstimationTablesAreRead) {
  const Project p = ParseProject(R"([plant]
file = "x.json"
[controller]
fc_hz = 250.0
[digital]
fs_hz = 20000.0
delay_samples = 2
discretization = "zoh"
fixed_point = false
rounding = "truncate"
coefficient_bits = 24
coefficient_fraction = 21
signal_bits = 24
signal_fraction = 19
quantize_converters = false
[digital.adc]
min_v = -5.0
max_v = 5.0
bits = 18
[digital.amplifier]
gain = 20.0
min_v = -200.0
max_v = 200.0
[excitation]
kind = "multisine"
cell = 3
amplitude_v = 0.2
f_lo_hz = 50.0
f_hi_hz = 1500.0
duration_s = 4.0
period_samples = 4096
seed = 7
sensor_noise_rms_v = 1e-4
[estimation]
segment_length = 4096
overlap = 0.0
window = "rectangular"
coherence_threshold = 0.9
)",
                                 "dir/p.toml");
  const sysid::ExperimentSpec& x = p.experiment;
  EXPECT_EQ(x.digital.fs_hz, 20000.0);
  EXPECT_EQ(x.digital.delay_samples, 2);
  EXPECT_EQ(x.digital.method, digital::Discretization::kZoh);
  EXPECT_FALSE(x.digital.fixed_point);
  EXPECT_EQ(x.digital.fixed.rounding, digital::Rounding::kTruncate);
  EXPECT_EQ(x.digital.fixed.coefficients.word, 24);
  EXPECT_EQ(x.digital.fixed.signals.fraction, 19);
  EXPECT_FALSE(x.digital.quantize);
  EXPECT_EQ(x.digital.adc.bits, 18);
  EXPECT_EQ(x.digital.adc.min_v, -5.0);
  EXPECT_EQ(x.digital.dac.bits, 16);
  ASSERT_TRUE(x.digital.amplifier.has_value());
  EXPECT_EQ(x.digital.amplifier->gain, 20.0);
  EXPECT_EQ(x.digital.amplifier->bias_v, 0.0);  // the middle of the range given
  EXPECT_EQ(x.excitation.kind, digital::ExcitationKind::kMultisine);
  EXPECT_EQ(x.excitation_cell, 2);
  EXPECT_EQ(x.excitation.multisine_period, 4096);
  EXPECT_EQ(x.excitation.seed, 7u);
  EXPECT_EQ(x.excitation.sensor_noise_rms_v, 1e-4);
  EXPECT_EQ(x.welch.segment_length, 4096);
  EXPECT_EQ(x.welch.window, sysid::Window::kRectangular);
  EXPECT_EQ(x.coherence_threshold, 0.9);
  EXPECT_EQ(x.fc_hz, 250.0);
}

TEST(ProjectTest, TheExperimentDefaultsAreTheSeedsAndABeamGivesTheAmplifier) {
  const Project plant = ParseProject("[plant]\nfile = \"x.json\"\n", "dir/p.toml");
  EXPECT_EQ(plant.experiment.digital.fs_hz, 10000.0);
  EXPECT_EQ(plant.experiment.digital.delay_samples, 1);
  EXPECT_TRUE(plant.experiment.digital.fixed_point);
  EXPECT_EQ(plant.experiment.digital.adc.bits, 16);
  EXPECT_FALSE(plant.experiment.digital.amplifier.has_value());
  EXPECT_EQ(plant.experiment.excitation.kind, digital::ExcitationKind::kLogChirp);
  const Project seed = ReadProject(METABEAM_SOURCE_DIR "/examples/seed.toml");
  ASSERT_TRUE(seed.experiment.digital.amplifier.has_value());
  EXPECT_EQ(seed.experiment.digital.amplifier->gain, 101.0);
  EXPECT_EQ(seed.experiment.digital.amplifier->min_v, 0.0);
  EXPECT_EQ(seed.experiment.digital.amplifier->max_v, 300.0);
  EXPECT_EQ(seed.experiment.digital.amplifier->bias_v, 150.0);
}

TEST(ProjectTest, ABaseExcitationTakesItsAmplitudeInMs2AndTheAccelerometers) {
  const Project p = ParseProject(R"([plant]
file = "x.json"
[excitation]
kind = "base_linear_chirp"
amplitude_ms2 = 3.5
[accelerometers]
rate_multiple = 4
oversample = 3
sensitivity_v_per_ms2 = 0.00102
min_v = -10.0
max_v = 10.0
bits = 20
noise_rms_v = 2e-6
)",
                                 "dir/p.toml");
  const sysid::ExperimentSpec& x = p.experiment;
  EXPECT_EQ(x.excitation.kind, digital::ExcitationKind::kLinearChirp);
  EXPECT_EQ(x.excitation.input, digital::ExcitationInput::kBase);
  EXPECT_EQ(x.excitation.amplitude_v, 3.5);
  EXPECT_EQ(x.accelerometers.rate_multiple, 4);
  EXPECT_EQ(x.accelerometers.oversample, 3);
  EXPECT_EQ(x.accelerometers.sensitivity_v_per_ms2, 0.00102);
  EXPECT_EQ(x.accelerometers.adc.min_v, -10.0);
  EXPECT_EQ(x.accelerometers.adc.bits, 20);
  EXPECT_EQ(x.accelerometers.noise_rms_v, 2e-6);
  // Without an amplitude, the base's default (not the actuator's volts).
  const Project d =
      ParseProject("[plant]\nfile = \"x.json\"\n[excitation]\nkind = \"base_chirp\"\n", "p.toml");
  EXPECT_EQ(d.experiment.excitation.kind, digital::ExcitationKind::kLogChirp);
  EXPECT_EQ(d.experiment.excitation.amplitude_v, digital::ExcitationSpec::kDefaultBaseAmplitude);
  EXPECT_EQ(d.experiment.accelerometers, digital::AccelerometerSpec{});

  const std::string head = "[plant]\nfile = \"x\"\n";
  EXPECT_NE(ProjectErrorOf(head + "[excitation]\nkind = \"base_chirp\"\namplitude_v = 1.0\n")
                .find("dir/p.toml:5: excitation.amplitude_v is an actuator's amplitude in V; a "
                      "base excitation takes excitation.amplitude_ms2"),
            std::string::npos);
  EXPECT_NE(ProjectErrorOf(head + "[excitation]\namplitude_ms2 = 1.0\n")
                .find("excitation.amplitude_ms2 is the base's amplitude"),
            std::string::npos);
  EXPECT_NE(ProjectErrorOf(head + "[accelerometers]\nrate_multiple = 0\n")
                .find("dir/p.toml:4: accelerometers.rate_multiple must be an integer in [1, 64]"),
            std::string::npos);
  EXPECT_NE(
      ProjectErrorOf(head + "[accelerometers]\noversample = 9\n").find("accelerometers.oversample"),
      std::string::npos);
  EXPECT_NE(ProjectErrorOf(head + "[accelerometers]\nsensitivity_v_per_ms2 = -1.0\n")
                .find("accelerometers.sensitivity_v_per_ms2"),
            std::string::npos);
  EXPECT_NE(ProjectErrorOf(head + "[accelerometers]\nmin_v = 6.0\n").find("accelerometers.max_v"),
            std::string::npos);
  EXPECT_NE(ProjectErrorOf(head + "[accelerometers]\nrange = 5\n")
                .find("unknown key 'accelerometers.range'"),
            std::string::npos);
}

TEST(ProjectTest, ExperimentErrorsNameTheKeyTheLineAndTheValue) {
  const std::string head = "[plant]\nfile = \"x\"\n";
  EXPECT_EQ(ProjectErrorOf(head + "[digital]\ndelay_samples = -1\n"),
            "dir/p.toml:4: digital.delay_samples must be an integer in [0, 20]; got -1.");
  EXPECT_NE(ProjectErrorOf(head + "[digital]\ndiscretization = \"bilinear\"\n")
                .find("dir/p.toml:4: digital.discretization must be \"tustin_prewarp\""),
            std::string::npos);
  EXPECT_NE(ProjectErrorOf(head + "[digital]\nsignal_bits = 16\nsignal_fraction = 20\n")
                .find("digital.signal_fraction must be < digital.signal_bits (16); got 20."),
            std::string::npos);
  EXPECT_NE(ProjectErrorOf(head + "[digital]\nsignal_bits = 64\n").find("digital.signal_bits"),
            std::string::npos);
  EXPECT_NE(ProjectErrorOf(head + "[digital.adc]\nbits = 40\n").find("digital.adc.bits"),
            std::string::npos);
  EXPECT_NE(
      ProjectErrorOf(head + "[digital.amplifier]\nbias_v = 400.0\n").find("min_v < bias_v < max_v"),
      std::string::npos);
  EXPECT_NE(ProjectErrorOf(head + "[excitation]\nkind = \"sweep\"\n").find("excitation.kind"),
            std::string::npos);
  EXPECT_EQ(ProjectErrorOf(head + "[excitation]\nf_hi_hz = 6000.0\n"),
            "dir/p.toml:4: excitation.f_hi_hz must be below the Nyquist frequency 5000 Hz; got "
            "6000.");
  EXPECT_NE(
      ProjectErrorOf(head + "[excitation]\nduration_s = 0.5\n").find("shorter than one Welch"),
      std::string::npos);
  EXPECT_NE(ProjectErrorOf(head + "[estimation]\nwindow = \"hamming\"\n").find("estimation.window"),
            std::string::npos);
  EXPECT_NE(ProjectErrorOf(head + "[estimation]\ncoherence_threshold = 1.0\n")
                .find("dir/p.toml:4: estimation.coherence_threshold must be in [0, 1)"),
            std::string::npos);
  EXPECT_NE(ProjectErrorOf(head + "[digital]\nfsample = 1\n").find("unknown key 'digital.fsample'"),
            std::string::npos);
}

}  // namespace
}  // namespace metabeam::io
