// Calibration of the beam model against FRFs the twin itself synthesized with known parameters:
// recovery without noise, the uncertainty against the scatter over noise seeds, the
// identifiability warning, the measured peaks, and the refusals of bad free sets and bounds.

#include "metabeam/sysid/calibration.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <random>
#include <string>
#include <vector>

#include "metabeam/beam/twin.h"
#include "metabeam/lti/frequency_grid.h"

namespace metabeam::sysid {
namespace {

// The measurement grid of these tests: fewer points than a rig's, the same band of modes.
lti::FrequencyGrid CalibrationGrid() { return lti::FrequencyGrid::LogarithmicHz(3.0, 1800.0, 400); }

// The seed with the changes a rig might have: stiffer, cells shifted, uneven damping, cell 4's
// patch 10 % weaker.
beam::BeamSpec TrueRig() {
  beam::BeamSpec rig = beam::BeamSpec::Seed();
  rig.beam.youngs_modulus *= 1.03;
  rig.cell_centers = beam::BeamSpec::UniformCenters(7, 0.031, 0.050);
  rig.damping.per_mode = {{1, 0.015}, {3, 0.008}};
  rig.cell_coupling = {1, 1, 1, 0.9, 1, 1, 1};
  return rig;
}

lti::FrequencyResponse Synthesize(const beam::BeamSpec& spec, double noise, unsigned seed) {
  lti::FrequencyResponse G = beam::BuildTwin(spec).plant.LoopResponse(CalibrationGrid());
  if (noise > 0.0) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> normal;
    for (int k = 0; k < G.num_frequencies(); ++k)
      for (int j = 0; j < G.num_inputs(); ++j)
        for (int i = 0; i < G.num_outputs(); ++i) {
          // Complex noise relative to the entry: H (1 + noise (a + jb)/√2).
          const std::complex<double> e(normal(rng), normal(rng));
          G(k, i, j) *= 1.0 + noise * e / std::sqrt(2.0);
        }
  }
  return G;
}

double TrueValue(const beam::BeamSpec& rig, const CalibrationParameter& p) {
  if (p.group == "beam.youngs_modulus_gpa") return rig.beam.youngs_modulus;
  if (p.group == "beam.thickness_mm") return rig.beam.thickness;
  if (p.group == "beam.density_kg_m3") return rig.beam.density;
  if (p.group == "cells.first_center_mm") return rig.cell_centers[0];
  if (p.group == "cells.pitch_mm") return rig.cell_centers[1] - rig.cell_centers[0];
  if (p.group == "cells.centers_mm") return rig.cell_centers[p.index];
  if (p.group == "damping.zeta") return rig.damping.zeta;
  if (p.group == "patch.laminate.thickness_mm") return rig.patch.laminate.thickness;
  if (p.group == "patch.ceramic.thickness_mm") return rig.patch.ceramic.thickness;
  if (p.group == "electrical.charge_amplifier.feedback_capacitance_nf")
    return rig.electrical.charge_amplifier.feedback_capacitance;
  if (p.group == "cells.coupling") return rig.coupling(p.index);
  if (p.group == "damping.modes") {
    for (const auto& [mode, zeta] : rig.damping.per_mode)
      if (mode == p.index) return zeta;
    return rig.damping.zeta;
  }
  ADD_FAILURE() << "no true value for " << p.key;
  return 0.0;
}

std::vector<CalibrationParameter> Parameters(const std::vector<std::string>& groups) {
  const beam::BeamSpec seed = beam::BeamSpec::Seed();
  const Eigen::VectorXd f = CalibrationGrid().hz();
  return MakeCalibrationParameters(seed, beam::BuildTwin(seed), groups, {},
                                   {f.minCoeff(), f.maxCoeff()});
}

TEST(CalibrationTest, NoiselessDataGiveBackEveryParameter) {
  const beam::BeamSpec rig = TrueRig();
  const std::vector<CalibrationParameter> p = Parameters(DefaultFreeGroups());
  const CalibrationResult r = Calibrate(beam::BeamSpec::Seed(), p, Synthesize(rig, 0.0, 0));
  EXPECT_TRUE(r.converged) << r.termination;
  ASSERT_EQ(r.values.size(), static_cast<Eigen::Index>(p.size()));
  for (size_t k = 0; k < p.size(); ++k) {
    const double truth = TrueValue(rig, p[k]);
    EXPECT_NEAR(r.values[static_cast<Eigen::Index>(k)] / truth, 1.0, 1e-6) << p[k].key;
  }
  EXPECT_LT(r.sigma, 1e-7);
  // The calibrated spec is the rig's.
  EXPECT_NEAR(r.calibrated.cell_centers[6], rig.cell_centers[6], 1e-9);
  EXPECT_NEAR(r.calibrated.coupling(3), 0.9, 1e-6);
  // The modal stage paired the modes in the band and brought them to the peaks.
  ASSERT_GE(r.pairs.size(), 7u);
  for (const ModePair& m : r.pairs) EXPECT_NEAR(m.model_hz / m.measured_hz, 1.0, 2e-3) << m.mode;
}

// Every other group, each moved within its plausible range, in sets the FRF can separate:
// the frequencies fix h/√ρ, the static gains the stiffness, the residues the positions.
// Without noise each comes back to 1e-6; with 1 % noise (one fixed seed) each lies within 3
// standard uncertainties of the truth.
TEST(CalibrationTest, NoiselessDataGiveBackTheOtherGroups) {
  struct Case {
    std::vector<std::string> groups;
    void (*perturb)(beam::BeamSpec&);
  };
  const Case cases[] = {
      {{"beam.thickness_mm", "cells.pitch_mm", "damping.zeta",
        "electrical.charge_amplifier.feedback_capacitance_nf"},
       [](beam::BeamSpec& b) {
         b.beam.thickness *= 1.02;
         b.cell_centers = beam::BeamSpec::UniformCenters(7, 0.030, 0.0505);
         b.damping.zeta = 0.012;
         b.electrical.charge_amplifier.feedback_capacitance *= 0.95;
       }},
      {{"beam.density_kg_m3", "cells.centers_mm", "patch.laminate.thickness_mm",
        "patch.ceramic.thickness_mm"},
       [](beam::BeamSpec& b) {
         b.beam.density *= 0.98;
         const double shift[7] = {0.4e-3, -0.3e-3, 0.8e-3, 0.0, -0.6e-3, 0.2e-3, 1.0e-3};
         for (int i = 0; i < 7; ++i) b.cell_centers[i] += shift[i];
         b.patch.laminate.thickness *= 1.04;
         b.patch.ceramic.thickness *= 0.95;
       }},
  };
  for (const Case& c : cases) {
    beam::BeamSpec rig = beam::BeamSpec::Seed();
    c.perturb(rig);
    const std::vector<CalibrationParameter> p = Parameters(c.groups);
    const CalibrationResult r = Calibrate(beam::BeamSpec::Seed(), p, Synthesize(rig, 0.0, 0));
    EXPECT_TRUE(r.converged) << c.groups[0] << ": " << r.termination;
    ASSERT_EQ(r.values.size(), static_cast<Eigen::Index>(p.size()));
    for (size_t k = 0; k < p.size(); ++k) {
      const double truth = TrueValue(rig, p[k]);
      EXPECT_NEAR(r.values[static_cast<Eigen::Index>(k)] / truth, 1.0, 1e-6) << p[k].key;
    }
    EXPECT_LT(r.sigma, 1e-7) << c.groups[0];

    const CalibrationResult noisy = Calibrate(beam::BeamSpec::Seed(), p, Synthesize(rig, 0.01, 31));
    EXPECT_TRUE(noisy.converged) << c.groups[0] << ": " << noisy.termination;
    EXPECT_NEAR(noisy.sigma, 0.01 / std::sqrt(2.0), 0.001) << c.groups[0];
    for (size_t k = 0; k < p.size(); ++k) {
      const auto e = static_cast<Eigen::Index>(k);
      const double u = noisy.standard_uncertainty[e];
      ASSERT_TRUE(u > 0.0) << p[k].key;
      EXPECT_LT(std::abs(noisy.values[e] - TrueValue(rig, p[k])), 3 * u) << p[k].key;
    }
  }
}

TEST(CalibrationTest, UncertaintyMatchesTheScatterOverNoiseSeeds) {
  // The default set on the rig, every change of which it can follow, so that the misfit is
  // the noise alone.
  const beam::BeamSpec rig = TrueRig();
  const std::vector<CalibrationParameter> p = Parameters(DefaultFreeGroups());
  const int seeds = 20, count = static_cast<int>(p.size());
  Eigen::MatrixXd z(seeds, count);  // (value − truth)/σ per seed
  Eigen::VectorXd sd_reported = Eigen::VectorXd::Zero(count);
  Eigen::MatrixXd values(seeds, count);
  for (int s = 0; s < seeds; ++s) {
    const CalibrationResult r =
        Calibrate(beam::BeamSpec::Seed(), p, Synthesize(rig, 0.01, 100 + s));
    ASSERT_TRUE(r.converged) << r.termination;
    EXPECT_NEAR(r.sigma, 0.01 / std::sqrt(2.0), 0.001);
    for (int k = 0; k < count; ++k) {
      const double u = r.standard_uncertainty[k];
      ASSERT_TRUE(u > 0.0) << p[k].key;
      z(s, k) = (r.values[k] - TrueValue(rig, p[k])) / u;
      values(s, k) = r.values[k];
      sd_reported[k] += u / seeds;
      EXPECT_LT(std::abs(z(s, k)), 3.0) << p[k].key << " seed " << s;
    }
  }
  // The scatter of the estimates over the seeds against the uncertainty reported: their ratio
  // has a sampling spread of about 1/√(2·19) = 16 %; 0.6…1.6 holds it with room.
  for (int k = 0; k < count; ++k) {
    const double mean = values.col(k).mean();
    const double scatter = std::sqrt((values.col(k).array() - mean).square().sum() / (seeds - 1));
    EXPECT_GT(scatter / sd_reported[k], 0.6) << p[k].key;
    EXPECT_LT(scatter / sd_reported[k], 1.6) << p[k].key;
  }
}

TEST(CalibrationTest, CoherenceWeightsFollowTheRandomErrorOfAnFrfEstimate) {
  const lti::FrequencyGrid grid = lti::FrequencyGrid::LogarithmicHz(1.0, 10.0, 5);
  lti::FrequencyResponse c(grid, 1, 1);
  const double g[5] = {1.0, 0.995, 0.99, 0.5, 0.0};
  for (int k = 0; k < 5; ++k) c(k, 0, 0) = g[k];
  const Eigen::ArrayXd w = CoherenceWeights(c);
  ASSERT_EQ(w.size(), 5);
  EXPECT_EQ(w[0], 1.0);
  EXPECT_EQ(w[1], 1.0);
  EXPECT_NEAR(w[2], 1.0, 1e-12);
  // σ ∝ √(1 − γ²)/γ: at γ² = 0.5 the error is √(0.5/0.5)/√(0.01/0.99) = 9.95 times a full bin's.
  EXPECT_NEAR(w[3], std::sqrt(0.01 / 0.99), 1e-12);
  EXPECT_EQ(w[4], 0.0);
  c(2, 0, 0) = 1.2;
  EXPECT_THROW(CoherenceWeights(c), std::invalid_argument);
}

// A band spoiled by a disturbance (the values 40 % off over 150–260 Hz, modes 3 and 4 among
// them), with the coherence saying so: weighted, the fit ignores the band; unweighted, it is
// pulled off.
TEST(CalibrationTest, LowCoherenceBinsDoNotPullTheFit) {
  const beam::BeamSpec rig = TrueRig();
  lti::FrequencyResponse H = Synthesize(rig, 0.0, 0);
  lti::FrequencyResponse coherence(H.grid(), 7, 7);
  const Eigen::VectorXd f = H.grid().hz();
  for (int k = 0; k < H.num_frequencies(); ++k) {
    const bool spoiled = f(k) > 150.0 && f(k) < 260.0;
    for (int j = 0; j < 7; ++j)
      for (int i = 0; i < 7; ++i) {
        if (spoiled) H(k, i, j) *= std::complex<double>(1.4, 0.2);
        coherence(k, i, j) = spoiled ? 0.0 : 0.999;
      }
  }
  const std::vector<CalibrationParameter> p =
      Parameters({"beam.youngs_modulus_gpa", "cells.first_center_mm", "cells.coupling"});
  CalibrationOptions weighted;
  weighted.weights = CoherenceWeights(coherence);
  CalibrationOptions plain;
  // The modal stage reads the peaks, spoiled band included; both start from the FRF stage.
  weighted.modal_stage = plain.modal_stage = false;
  beam::BeamSpec start = beam::BeamSpec::Seed();
  start.damping.per_mode = rig.damping.per_mode;
  start.beam.youngs_modulus *= 1.02;  // within the start's reach of the modes without stage 1
  const CalibrationResult a = Calibrate(start, p, H, weighted);
  const CalibrationResult b = Calibrate(start, p, H, plain);
  double worst_weighted = 0.0, worst_plain = 0.0;
  for (size_t k = 0; k < p.size(); ++k) {
    const double truth = TrueValue(rig, p[k]);
    worst_weighted =
        std::max(worst_weighted, std::abs(a.values[static_cast<Eigen::Index>(k)] / truth - 1.0));
    worst_plain =
        std::max(worst_plain, std::abs(b.values[static_cast<Eigen::Index>(k)] / truth - 1.0));
  }
  EXPECT_LT(worst_weighted, 1e-6);
  EXPECT_GT(worst_plain, 1e-3);
  EXPECT_LT(a.sigma, 1e-7);  // the spoiled values, of weight 0, are not counted
  EXPECT_LT(a.residuals, b.residuals);
}

TEST(CalibrationTest, ThicknessAndModulusTogetherAreReportedInseparable) {
  beam::BeamSpec rig = beam::BeamSpec::Seed();
  rig.beam.thickness *= 1.02;
  rig.beam.youngs_modulus *= 1.03;
  const std::vector<CalibrationParameter> p =
      Parameters({"beam.thickness_mm", "beam.youngs_modulus_gpa"});
  const CalibrationResult r = Calibrate(beam::BeamSpec::Seed(), p, Synthesize(rig, 0.01, 7));
  EXPECT_GT(std::abs(r.correlation(0, 1)), 0.95);
  bool warned = false;
  for (const std::string& w : r.warnings) {
    if (w.find("beam.thickness_mm and beam.youngs_modulus_gpa cannot be separated") !=
            std::string::npos &&
        w.find("what the data determine is beam.thickness_mm × beam.youngs_modulus_gpa^") !=
            std::string::npos)
      warned = true;
  }
  EXPECT_TRUE(warned);
}

// A parameter the FRF does not depend on (damping.zeta when every mode of the model has its own
// damping) is reported undetermined, and the others keep their uncertainty.
TEST(CalibrationTest, AParameterTheDataDoNotDetermineIsNamed) {
  beam::BeamSpec start = beam::BeamSpec::Seed();
  const beam::Twin twin = beam::BuildTwin(start);
  for (int m = 1; m <= twin.frequencies_hz.size(); ++m) start.damping.per_mode.push_back({m, 0.01});
  beam::BeamSpec rig = start;
  rig.beam.youngs_modulus *= 1.03;
  const Eigen::VectorXd f = CalibrationGrid().hz();
  const std::vector<CalibrationParameter> p = MakeCalibrationParameters(
      start, beam::BuildTwin(start), {"beam.youngs_modulus_gpa", "damping.zeta"}, {},
      {f.minCoeff(), f.maxCoeff()});
  const CalibrationResult r = Calibrate(start, p, Synthesize(rig, 0.01, 5));
  ASSERT_EQ(p[0].group, "beam.youngs_modulus_gpa");
  EXPECT_TRUE(std::isfinite(r.standard_uncertainty[0]) && r.standard_uncertainty[0] > 0.0);
  EXPECT_LT(std::abs(r.values[0] - rig.beam.youngs_modulus), 3 * r.standard_uncertainty[0]);
  EXPECT_TRUE(std::isnan(r.standard_uncertainty[1]));
  bool warned = false;
  for (const std::string& w : r.warnings)
    warned = warned || w.find("these data do not determine damping.zeta (") != std::string::npos;
  EXPECT_TRUE(warned);
}

// Scaling every weight by one factor changes neither the estimates nor their uncertainty: the
// residuals and every Jacobian column (numeric and closed-form) carry the weights alike.
TEST(CalibrationTest, AUniformWeightChangesNothing) {
  const beam::BeamSpec rig = TrueRig();
  const lti::FrequencyResponse H = Synthesize(rig, 0.01, 9);
  const std::vector<CalibrationParameter> p = Parameters(DefaultFreeGroups());
  CalibrationOptions half;
  half.weights =
      Eigen::ArrayXd::Constant(static_cast<Eigen::Index>(H.num_frequencies()) * 7 * 7, 0.5);
  const CalibrationResult a = Calibrate(beam::BeamSpec::Seed(), p, H);
  const CalibrationResult b = Calibrate(beam::BeamSpec::Seed(), p, H, half);
  EXPECT_NEAR(b.sigma / a.sigma, 0.5, 1e-6);
  for (size_t k = 0; k < p.size(); ++k) {
    const auto e = static_cast<Eigen::Index>(k);
    EXPECT_NEAR(b.values[e] / a.values[e], 1.0, 1e-7) << p[k].key;
    EXPECT_NEAR(b.standard_uncertainty[e] / a.standard_uncertainty[e], 1.0, 1e-4) << p[k].key;
  }
}

TEST(CalibrationTest, MeasuredPeaksAreTheTwinsResonances) {
  const beam::BeamSpec rig = TrueRig();
  const beam::Twin twin = beam::BuildTwin(rig);
  const lti::FrequencyResponse G = Synthesize(rig, 0.0, 0);
  const std::vector<MeasuredPeak> peaks = FindMeasuredPeaks(G);
  const std::vector<ModePair> pairs = PairModes(twin, peaks, {3.0, 1800.0});
  ASSERT_GE(pairs.size(), 7u);
  for (const ModePair& m : pairs) {
    // The one-mode fit's resonance against the twin's natural frequency: what is left is the
    // neighbouring modes' curvature over the window.
    EXPECT_NEAR(m.measured_hz / m.model_hz, 1.0, 1e-3) << "mode " << m.mode;
    EXPECT_GT(m.mac, 0.99) << "mode " << m.mode;
  }
}

TEST(CalibrationTest, MacIsTheSquaredCosine) {
  Eigen::VectorXd a(3), b(3);
  a << 1, 0, 0;
  b << 1, 1, 0;
  EXPECT_NEAR(Mac(a, b), 0.5, 1e-15);
  EXPECT_NEAR(Mac(a, -a), 1.0, 1e-15);
  EXPECT_EQ(Mac(a, Eigen::VectorXd::Zero(3)), 0.0);
}

TEST(CalibrationTest, ParametersCarryPhysicalBounds) {
  const std::vector<CalibrationParameter> p =
      Parameters({"cells.centers_mm", "patch.ceramic.thickness_mm", "cells.coupling"});
  const beam::BeamSpec seed = beam::BeamSpec::Seed();
  const double half = seed.patch.laminate.length / 2;
  for (const CalibrationParameter& q : p) {
    EXPECT_LE(q.lower, q.start) << q.key;
    EXPECT_GE(q.upper, q.start) << q.key;
    if (q.group == "cells.centers_mm") {
      // Each cell inside its own slot: on the beam and clear of its neighbours.
      EXPECT_GE(q.lower, half - 1e-12) << q.key;
      EXPECT_LE(q.upper, seed.beam.length - half + 1e-12) << q.key;
      if (q.index > 0) {
        EXPECT_GE(q.lower - half, seed.cell_centers[q.index - 1] + half - 1e-12);
      }
    }
    if (q.group == "patch.ceramic.thickness_mm") {
      EXPECT_LE(q.upper, seed.patch.laminate.thickness - seed.patch.ceramic.offset + 1e-15);
    }
    if (q.group == "cells.coupling") {
      EXPECT_GT(q.lower, 0.0);
    }
  }
}

TEST(CalibrationTest, BadFreeSetsAndBoundsAreRefused) {
  const beam::BeamSpec seed = beam::BeamSpec::Seed();
  const beam::Twin twin = beam::BuildTwin(seed);
  auto make = [&](const std::vector<std::string>& groups,
                  const std::vector<ParameterBound>& bounds) {
    return MakeCalibrationParameters(seed, twin, groups, bounds, {3.0, 1800.0});
  };
  auto message = [&](const std::vector<std::string>& groups,
                     const std::vector<ParameterBound>& bounds) -> std::string {
    try {
      make(groups, bounds);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(message({"beam.stiffness"}, {}).find("unknown parameter 'beam.stiffness'"),
            std::string::npos);
  EXPECT_NE(message({"beam.thickness_mm", "beam.thickness_mm"}, {}).find("twice"),
            std::string::npos);
  EXPECT_NE(message({"cells.pitch_mm", "cells.centers_mm"}, {}).find("cannot both be free"),
            std::string::npos);
  EXPECT_NE(message({"beam.thickness_mm"}, {{"beam.thickness_mm", -1e-3, 3e-3}})
                .find("leaves the physical range"),
            std::string::npos);
  EXPECT_NE(message({"beam.thickness_mm"}, {{"beam.thickness_mm", 2.1e-3, 3e-3}})
                .find("does not hold the start value"),
            std::string::npos);
  EXPECT_NE(
      message({"beam.thickness_mm"}, {{"beam.density_kg_m3", 2000, 3000}}).find("is not free"),
      std::string::npos);
  EXPECT_NE(
      message({"cells.coupling"}, {{"cells.coupling", 0.5, 20}}).find("leaves the physical range"),
      std::string::npos);
  // Each group's own physical range: laminates apart and on the beam, the ceramic inside.
  EXPECT_NE(message({"cells.pitch_mm"}, {{"cells.pitch_mm", 0.010, 0.052}})
                .find("leaves the physical range (neighbouring laminates clear of each other"),
            std::string::npos)
      << message({"cells.pitch_mm"}, {{"cells.pitch_mm", 0.010, 0.052}});
  EXPECT_NE(message({"cells.first_center_mm"}, {{"cells.first_center_mm", 0.02, 0.2}})
                .find("every laminate on the beam at the pitch 50 mm: 8 … 92 mm"),
            std::string::npos)
      << message({"cells.first_center_mm"}, {{"cells.first_center_mm", 0.02, 0.2}});
  EXPECT_NE(message({"patch.ceramic.thickness_mm"}, {{"patch.ceramic.thickness_mm", 1e-4, 4e-4}})
                .find("at most laminate − offset = 0.35 mm"),
            std::string::npos);
  EXPECT_NE(message({"cells.centers_mm"}, {{"cells.centers_mm", 0.01, 0.39}})
                .find("each centre is bounded by its own slot"),
            std::string::npos);
  beam::BeamSpec uneven = seed;
  uneven.cell_centers[3] += 0.002;
  EXPECT_THROW(
      MakeCalibrationParameters(uneven, twin, {"cells.first_center_mm"}, {}, {3.0, 1800.0}),
      std::invalid_argument);
  // A narrower bound that holds the start is taken.
  const auto p = make({"beam.thickness_mm"}, {{"beam.thickness_mm", 1.9e-3, 2.2e-3}});
  EXPECT_DOUBLE_EQ(p[0].lower, 1.9e-3);
  EXPECT_DOUBLE_EQ(p[0].upper, 2.2e-3);
}

TEST(CalibrationTest, UniformLayoutHasTheShortestPitch) {
  const auto layout = UniformLayout(beam::BeamSpec::UniformCenters(7, 0.030, 0.050));
  ASSERT_TRUE(layout);
  EXPECT_EQ(layout->first, 0.030);
  EXPECT_EQ(layout->second, 0.050);
  std::vector<double> uneven = beam::BeamSpec::UniformCenters(7, 0.030, 0.050);
  uneven[2] += 1e-4;
  EXPECT_FALSE(UniformLayout(uneven));
}

}  // namespace
}  // namespace metabeam::sysid
