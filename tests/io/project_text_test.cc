// ProjectText: a project written out and read back is the same project, to the last bit.

#include "metabeam/io/project_text.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "metabeam/io/project.h"

namespace metabeam::io {
namespace {

std::string SourceFile(const std::string& relative) {
  std::ifstream in(std::string(METABEAM_SOURCE_DIR) + "/" + relative);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void ExpectSameProject(const Project& a, const Project& b) {
  ASSERT_EQ(a.beam.has_value(), b.beam.has_value());
  if (a.beam) {
    // An unset cells.coupling is written out as its value, one in every cell.
    beam::BeamSpec expected = *a.beam;
    if (expected.cell_coupling.empty()) expected.cell_coupling.assign(expected.num_cells(), 1.0);
    EXPECT_TRUE(expected == *b.beam);
  }
  EXPECT_EQ(a.plant_file, b.plant_file);
  EXPECT_EQ(a.measured_plant.has_value(), b.measured_plant.has_value());
  EXPECT_TRUE(a.controller.bank == b.controller.bank);
  EXPECT_EQ(a.controller.law, b.controller.law);
  const AnalysisConfig &x = a.analysis, &y = b.analysis;
  EXPECT_EQ(x.f_start_hz, y.f_start_hz);
  EXPECT_EQ(x.f_stop_hz, y.f_stop_hz);
  EXPECT_EQ(x.points, y.points);
  EXPECT_EQ(x.log_spacing, y.log_spacing);
  EXPECT_EQ(x.excitation, y.excitation);
  EXPECT_EQ(x.window_lo, y.window_lo);
  EXPECT_EQ(x.window_hi, y.window_hi);
  EXPECT_EQ(x.band_lo, y.band_lo);
  EXPECT_EQ(x.band_hi, y.band_hi);
  EXPECT_EQ(x.targets_hz, y.targets_hz);
  EXPECT_EQ(x.thresholds_db, y.thresholds_db);
  EXPECT_EQ(x.light_damping, y.light_damping);
  EXPECT_TRUE(a.experiment == b.experiment);
  EXPECT_EQ(a.measured.closed_loop, b.measured.closed_loop);
}

TEST(ProjectTextTest, TheSeedProjectReadsBackTheSame) {
  const Project seed = ParseProject(SourceFile("examples/seed.toml"), "seed.toml");
  const std::string text = ProjectText(seed);
  ExpectSameProject(seed, ParseProject(text, "copy.toml"));
  // Every key of the beam model is written, the derived layout as centres.
  for (const char* key : {"thickness_mm = 2.0", "youngs_modulus_gpa = 69.0", "centers_mm = [",
                          "coupling = [1.0, 1.0", "feedback_capacitance_nf = 200.0",
                          "cutoff_factor = 5.0", "[digital.amplifier]", "coherence_threshold"})
    EXPECT_NE(text.find(key), std::string::npos) << key;
}

TEST(ProjectTextTest, EveryChangedValueReadsBackBitForBit) {
  Project p = ParseProject(SourceFile("examples/rig/rig_beam.toml"), "rig_beam.toml");
  beam::BeamSpec& b = *p.beam;
  b.beam.thickness = 2.0398765432101234e-3;
  b.beam.youngs_modulus = 71.07123456789e9;
  b.cell_centers = beam::BeamSpec::UniformCenters(7, 0.0309876543210987, 0.050);
  b.cell_coupling = {1.0, 0.98765432109876, 1.0, 0.9, 1.0, 1.0, 1.0000000000000002};
  b.damping.per_mode = {{1, 0.0149995}, {3, 0.007998421}, {12, 0.02}};
  b.electrical.charge_amplifier.feedback_capacitance = 2.0123456789e-7;
  b.electrical.patch_capacitance = 7.7e-9;
  b.modes.count = 30;
  p.controller.bank.gains = {1, 2, 3, 4, 5, 6, 7.25};
  p.controller.bank.signs = {-1, -1, -1, 1, -1, -1, -1};
  p.controller.bank.fcs_hz = {300, 300, 300, 612.5, 612.5, 612.5, 612.5};
  p.controller.bank.zetas = {0.1, 0.1, 0.1, 0.2, 0.2, 0.2, 0.3000000000000001};
  p.experiment.fc_hz = p.controller.bank.ReferenceFcHz();  // derived from [controller]
  p.experiment.excitation.input = digital::ExcitationInput::kBase;
  p.experiment.excitation.kind = digital::ExcitationKind::kNoise;
  p.experiment.excitation.amplitude_v = 2.7182818284590451;
  p.experiment.accelerometers.rate_multiple = 3;
  p.experiment.accelerometers.oversample = 4;
  p.experiment.accelerometers.sensitivity_v_per_ms2 = 0.0101971621297793;
  p.experiment.accelerometers.adc = {-2.5, 2.5, 22};
  p.experiment.accelerometers.noise_rms_v = 3.3e-6;
  p.calibration = CalibrationSource{
      "rig/open_loop.uff", "2026-12-22", {"beam.youngs_modulus_gpa", "cells.coupling"}, 0.0049944};
  ExpectSameProject(p, ParseProject(ProjectText(p), "copy.toml"));
  const Project back = ParseProject(ProjectText(p), "copy.toml");
  ASSERT_TRUE(back.calibration.has_value());
  EXPECT_EQ(back.calibration->measured, "rig/open_loop.uff");
  EXPECT_EQ(back.calibration->date, "2026-12-22");
  EXPECT_EQ(back.calibration->free, p.calibration->free);
  EXPECT_EQ(back.calibration->sigma, 0.0049944);

  ProjectTextOptions uniform;
  uniform.uniform_cells = std::pair{0.0309876543210987, 0.050};
  const std::string text = ProjectText(p, uniform);
  EXPECT_NE(text.find("pitch_mm = 50.0"), std::string::npos);
  ExpectSameProject(p, ParseProject(text, "copy.toml"));
}

TEST(ProjectTextTest, HeaderCommentsAndPathsAreWritten) {
  const Project p = ParseProject("[plant]\nfile = \"plants/seed.json\"\n", "dir/p.toml");
  ProjectTextOptions options;
  options.header = {"calibrated against rig.uff on 2026-12-22", ""};
  options.comments["controller.zeta"] = "the seed's";
  options.base_dir = "dir";
  const std::string text = ProjectText(p, options);
  EXPECT_EQ(text.rfind("# calibrated against rig.uff on 2026-12-22\n#\n", 0), 0u) << text;
  EXPECT_NE(text.find("file = \"plants/seed.json\""), std::string::npos) << text;
  EXPECT_NE(text.find("# the seed's"), std::string::npos);
  const Project back = ParseProject(text, "dir/copy.toml");
  EXPECT_EQ(back.plant_file, p.plant_file);
}

TEST(ProjectTextTest, FileNumbersAreShortAndExact) {
  EXPECT_EQ(FileNumber(0.002, -3), "2.0");
  EXPECT_EQ(FileNumber(69e9, 9), "69.0");
  EXPECT_EQ(FileNumber(2e-7, -9), "200.0");
  EXPECT_EQ(FileNumber(-180e-12), "-1.8e-10");
  EXPECT_EQ(FileNumber(0.1), "0.1");
}

}  // namespace
}  // namespace metabeam::io
