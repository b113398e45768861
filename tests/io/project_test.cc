#include "metabeam/io/project.h"

#include <gtest/gtest.h>

namespace metabeam::io {
namespace {

std::string ErrorOf(const std::string& text) {
  try {
    ParseProject(text, "dir/p.toml");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(ProjectTest, ReadsTheSeedProject) {
  const Project p = ReadProject(METABEAM_SOURCE_DIR "/examples/seed.toml");
  EXPECT_EQ(p.plant_file, METABEAM_SOURCE_DIR "/examples/seed_plant.json");
  EXPECT_EQ(p.controller.bank.fc_hz, 500.0);
  EXPECT_EQ(p.controller.bank.zeta, 0.1);
  EXPECT_FALSE(p.controller.bank.sign.has_value());
  EXPECT_EQ(p.analysis.points, 4000);
  EXPECT_TRUE(p.analysis.log_spacing);
}

TEST(ProjectTest, DefaultsApplyAndPathsResolveAgainstTheProjectFolder) {
  const Project p = ParseProject("[plant]\nfile = \"x.json\"\n", "dir/p.toml");
  EXPECT_EQ(p.plant_file, "dir/x.json");
  EXPECT_EQ(p.controller.bank.gain_fraction, 0.5);
  EXPECT_EQ(p.analysis.f_stop_hz, 2000.0);
  EXPECT_EQ(p.analysis.window_lo, 0.85);
}

TEST(ProjectTest, ErrorsNameTheKeyTheLineAndTheValue) {
  EXPECT_EQ(ErrorOf("[plant]\nfile = \"x.json\"\n[controller]\nzeta = -0.1\n"),
            "dir/p.toml:4: controller.zeta must be > 0; got -0.1.");
  EXPECT_NE(ErrorOf("[plant]\nfile = \"x.json\"\n[controller]\nzetta = 0.1\n")
                .find("dir/p.toml:4: unknown key 'controller.zetta'"),
            std::string::npos);
  EXPECT_NE(ErrorOf("[controller]\nzeta = 0.1\n").find("[plant]"), std::string::npos);
  EXPECT_NE(ErrorOf("[plant]\nfile = 3\n").find("plant.file must be a string"), std::string::npos);
  EXPECT_NE(ErrorOf("[plant]\nfile = \"x\"\n[analysis]\npoints = 1\n")
                .find("analysis.points must be in [2"),
            std::string::npos);
  EXPECT_NE(ErrorOf("[plant]\nfile = \"x\"\n[analysis]\nf_start_hz = 10.0\nf_stop_hz = 5.0\n")
                .find("dir/p.toml:5: analysis.f_stop_hz must be > analysis.f_start_hz"),
            std::string::npos);
  EXPECT_NE(ErrorOf("[plant]\nfile = \"x\"\n[controller]\nsign = 2\n").find("controller.sign"),
            std::string::npos);
  EXPECT_NE(ErrorOf("[plant]\nfile = \"x\"\n[controller]\ngain = 1.0\ngain_fraction = 0.5\n")
                .find("not both"),
            std::string::npos);
  EXPECT_NE(ErrorOf("[plant\n").find("not valid TOML"), std::string::npos);
  EXPECT_NE(ErrorOf("[plant]\nfile = \"x\"\n[analysis]\nband = [1.2, 0.9]\n").find("analysis.band"),
            std::string::npos);
}

}  // namespace
}  // namespace metabeam::io
