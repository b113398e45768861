// The seed project calibrated against the example rig's measured open-loop FRFs
// (examples/rig/open_loop.uff: a beam 2 % thicker and 3 % stiffer than the seed, cells 1 mm
// further out, uneven damping, 0.5 % noise): a wrong start that must end at the rig's modes,
// its quasi-static gains and the gain limit that the measured data themselves give.

#include "metabeam/study/calibrate.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <string>
#include <vector>

#include "metabeam/control/loop_plant.h"
#include "metabeam/control/resonant_bank.h"
#include "metabeam/io/atomic_file.h"
#include "metabeam/io/project.h"
#include "metabeam/io/uff58.h"
#include "metabeam/study/project_plant.h"
#include "testing/temp_dir.h"

namespace metabeam::study {
namespace {

std::string RigSource(const std::string& relative) {
  return std::string(METABEAM_SOURCE_DIR) + "/" + relative;
}

// One calibration for every test of this file (about 5 s).
const Calibration& SeedAgainstTheRig() {
  static const Calibration c = [] {
    CalibrateRequest request;
    request.measured = RigSource("examples/rig/open_loop.uff");
    request.out = RigSource("examples/calibrated-by-test.toml");  // anchors paths; not written
    request.date = "2026-12-24";
    return CalibrateProject(io::ReadProject(RigSource("examples/seed.toml")), request);
  }();
  return c;
}

// The measured plant exactly as a measured project loads it (G^qs from the plateau).
const ProjectPlant& MeasuredRig() {
  static const ProjectPlant p = LoadProjectPlant(io::ReadProject(RigSource("examples/rig.toml")));
  return p;
}

TEST(CalibrateProjectTest, AWrongStartEndsAtTheMeasuredModes) {
  const Calibration& c = SeedAgainstTheRig();
  EXPECT_TRUE(c.result.converged) << c.result.termination;
  int checked = 0;
  for (const sysid::ModePair& m : c.result.pairs) {
    if (m.mode > 8) continue;
    ++checked;
    EXPECT_LT(std::abs(m.model_hz / m.measured_hz - 1.0), 3e-3) << "mode " << m.mode;
    EXPECT_GT(m.mac, 0.99) << "mode " << m.mode;
  }
  EXPECT_EQ(checked, 8);
  // The start was some 3.4 % low on every mode: the test starts away from the answer.
  for (const sysid::ModePair& m : c.result.pairs_start) {
    if (m.mode > 8) continue;
    EXPECT_LT(m.model_hz / m.measured_hz, 0.975) << "mode " << m.mode;
  }
  // The misfit is the measurement's noise (0.5 % relative, complex: σ = 0.005/√2 per part)
  // plus what the default set cannot follow (the thickness change stands in E and the
  // couplings).
  EXPECT_LT(c.result.sigma, 0.006);
}

TEST(CalibrateProjectTest, TheCalibratedQuasiStaticGainsAreTheRigs) {
  const Calibration& c = SeedAgainstTheRig();
  const Eigen::VectorXd calibrated = c.calibrated_twin->plant.QuasiStaticGains();
  const Eigen::VectorXd start = c.start_twin->plant.QuasiStaticGains();
  // Against the measured plateau (what a user has) and against the rig's own twin (the truth
  // the data were made from; examples/rig/rig_beam.toml).
  const Eigen::VectorXd measured = MeasuredRig().plant.QuasiStaticGains();
  const io::Project rig_project = io::ReadProject(RigSource("examples/rig/rig_beam.toml"));
  const beam::Twin rig = BuildProjectTwin(rig_project, *rig_project.beam);
  const Eigen::VectorXd truth = rig.plant.QuasiStaticGains();
  ASSERT_EQ(calibrated.size(), 7);
  for (int i = 0; i < 7; ++i) {
    EXPECT_LT(std::abs(calibrated(i) / measured(i) - 1.0), 0.02) << "cell " << i + 1;
    EXPECT_LT(std::abs(calibrated(i) / truth(i) - 1.0), 0.02) << "cell " << i + 1;
    // The seed's were 4 % off: the check can tell.
    EXPECT_GT(std::abs(start(i) / truth(i) - 1.0), 0.03) << "cell " << i + 1;
  }
}

// The gain limit of the calibrated twin (closed-loop eigenvalues) against the limit the
// measured FRFs give by the generalized Nyquist criterion, at the rig's controller and at a
// low corner, for identical gains with the sign rule.
TEST(CalibrateProjectTest, TheCalibratedGainLimitIsTheMeasuredOne) {
  const Calibration& c = SeedAgainstTheRig();
  const control::LoopPlant twin(c.calibrated_twin->plant);
  const control::LoopPlant start(c.start_twin->plant);
  const control::LoopPlant& measured = MeasuredRig().plant;
  struct Law {
    double fc_hz, zeta;
  };
  for (const Law law : {Law{500.0, 0.1}, Law{150.0, 0.1}}) {
    control::ResonantBankSpec spec;
    spec.fc_hz = law.fc_hz;
    spec.zeta = law.zeta;
    spec.gain = 1.0;
    const control::GainLimit on_twin =
        control::FindGainLimit(twin, control::MakeResonantBank(twin, spec));
    const control::GainLimit on_data =
        control::FindGainLimit(measured, control::MakeResonantBank(measured, spec));
    const control::GainLimit on_start =
        control::FindGainLimit(start, control::MakeResonantBank(start, spec));
    ASSERT_EQ(on_twin.status, control::GainLimitStatus::kFound) << on_twin.message;
    ASSERT_EQ(on_data.status, control::GainLimitStatus::kFound) << on_data.message;
    EXPECT_EQ(on_data.method, "nyquist");
    EXPECT_LT(std::abs(on_twin.scale_limit / on_data.scale_limit - 1.0), 0.02)
        << "f_c = " << law.fc_hz << " Hz: twin " << on_twin.scale_limit << ", data "
        << on_data.scale_limit << ", start " << on_start.scale_limit;
    EXPECT_GT(std::abs(on_start.scale_limit / on_data.scale_limit - 1.0), 0.02)
        << "f_c = " << law.fc_hz << " Hz: the start was already within the tolerance";
  }
}

// A UFF58 file with coherence records beside the FRFs: the calibration weights the bins by it
// and says so, and a band the coherence marks as bad (here spoiled by 40 %) does not move the
// modes.
TEST(CalibrateProjectTest, TheFilesCoherenceWeightsTheBins) {
  const io::Project rig_project = io::ReadProject(RigSource("examples/rig/rig_beam.toml"));
  const beam::Twin rig = BuildProjectTwin(rig_project, *rig_project.beam);
  const lti::FrequencyGrid grid = lti::FrequencyGrid::LogarithmicHz(3.0, 1800.0, 600);
  lti::FrfMatrix frf, coherence;
  frf.response = rig.plant.LoopResponse(grid);
  for (int i = 0; i < 7; ++i) {
    frf.outputs.push_back({fmt::format("Vs{}", i + 1), 101 + i, 0, "V"});
    frf.inputs.push_back({fmt::format("Va{}", i + 1), 1 + i, 0, "V"});
  }
  coherence = frf;
  coherence.function = lti::FunctionType::kCoherence;
  const Eigen::VectorXd f = grid.hz();
  for (int k = 0; k < grid.size(); ++k) {
    const bool spoiled = f(k) > 150.0 && f(k) < 260.0;
    for (int j = 0; j < 7; ++j)
      for (int i = 0; i < 7; ++i) {
        if (spoiled) frf.response(k, i, j) *= std::complex<double>(1.4, 0.2);
        coherence.response(k, i, j) = spoiled ? 0.0 : 0.999;
      }
  }
  std::vector<io::Uff58Record> records = io::FrfRecords(frf);
  for (const io::Uff58Record& r : io::FrfRecords(coherence)) records.push_back(r);
  const testing::TempDir dir("metabeam_calibrate_coherence");
  io::WriteFileAtomically(dir / "rig.uff", io::FormatUff58(records));

  CalibrateRequest request;
  request.measured = dir / "rig.uff";
  request.out = dir / "calibrated.toml";
  request.date = "2026-12-24";
  const Calibration c = CalibrateProject(io::ReadProject(RigSource("examples/seed.toml")), request);
  EXPECT_TRUE(c.coherence_weighted);
  bool noted = false;
  for (const std::string& note : c.notes)
    noted = noted || note.find("weighted by the file's coherence") != std::string::npos;
  EXPECT_TRUE(noted);
  EXPECT_TRUE(CalibrationJson(c, request)["coherence_weighted"].get<bool>());
  for (int r = 0; r < 8; ++r) {
    EXPECT_LT(std::abs(c.calibrated_twin->frequencies_hz(r) / rig.frequencies_hz(r) - 1.0), 3e-3)
        << "mode " << r + 1;
  }
  // The same file without its coherence: the spoiled band pulls the fit, and the calibrated
  // twin ends farther from the rig's true FRF.
  io::WriteFileAtomically(dir / "plain.uff", io::FormatUff58(io::FrfRecords(frf)));
  CalibrateRequest plain = request;
  plain.measured = dir / "plain.uff";
  const Calibration u = CalibrateProject(io::ReadProject(RigSource("examples/seed.toml")), plain);
  EXPECT_FALSE(u.coherence_weighted);
  const lti::FrequencyResponse truth = rig.plant.LoopResponse(grid);
  auto error = [&](const Calibration& k) {
    const lti::FrequencyResponse G = k.calibrated_twin->plant.LoopResponse(grid);
    double sum = 0.0;
    for (int q = 0; q < grid.size(); ++q)
      for (int j = 0; j < 7; ++j)
        for (int i = 0; i < 7; ++i) sum += std::norm(std::log(G(q, i, j) / truth(q, i, j)));
    return std::sqrt(sum / (grid.size() * 49.0));
  };
  const double weighted = error(c), unweighted = error(u);
  EXPECT_LT(weighted, 0.5 * unweighted) << "weighted " << weighted << ", plain " << unweighted;
}

}  // namespace
}  // namespace metabeam::study
