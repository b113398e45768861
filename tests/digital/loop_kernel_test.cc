#include "metabeam/digital/loop_kernel.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "metabeam/beam/twin.h"
#include "testing/seed_rate.h"
#include "testing/seed_twin.h"
#include "testing/test_plants.h"
#include "testing/tolerances.h"

namespace metabeam::digital {
namespace {

using testing::kSeedFsHz;
// The decoupled kernel against the dense ZOH of the series model: both are exact, so they
// differ by the round-off of the two matrix exponentials and the Sylvester solves.
constexpr double kDecoupledAgreement = 1e-10;
// The kernel's response against a dense solve of (zI − Φ) X = Γ for the seed twin, whose
// discrete poles crowd z = 1 (modes from 10 Hz at 10 kHz): ε times that condition.
constexpr double kDiscreteResponseTol = 1e-9;
// The decoupled and the dense kernel over 3000 steps: two exact ZOH routes, each rounding Φ and Γ
// and accumulating over the steps.
constexpr double kRoutesAgree = testing::kLinearSolve;

using testing::SeedTwin;

// Sensor samples of the kernel for the input sequence u (samples × n): y[k] = C x[k] + D u[k−1].
Eigen::MatrixXd RunKernel(const LoopKernel& k, const Eigen::MatrixXd& u) {
  const int n = k.num_cells();
  std::vector<double> x(k.state_size(), 0.0), work(k.scratch_size() + 1), prev(n, 0.0),
      y(k.output_size());
  Eigen::MatrixXd out(u.rows(), n);
  for (int s = 0; s < u.rows(); ++s) {
    k.Output(x.data(), prev.data(), y.data());
    for (int i = 0; i < n; ++i) out(s, i) = y[i];
    for (int j = 0; j < n; ++j) prev[j] = u(s, j);
    k.Advance(x.data(), prev.data(), work.data());
  }
  return out;
}

// The same from the dense ZOH of the plant's loop model.
Eigen::MatrixXd RunDense(const DiscreteStateSpace& d, const Eigen::MatrixXd& u) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(d.num_states());
  Eigen::VectorXd prev = Eigen::VectorXd::Zero(u.cols());
  Eigen::MatrixXd out(u.rows(), d.C.rows());
  for (int s = 0; s < u.rows(); ++s) {
    out.row(s) = (d.C * x + d.D * prev).transpose();
    prev = u.row(s).transpose();
    x = d.Phi * x + d.Gamma * prev;
  }
  return out;
}

Eigen::MatrixXd RandomInputs(int samples, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> dist(-1.0, 1.0);
  Eigen::MatrixXd u(samples, n);
  for (int s = 0; s < samples; ++s)
    for (int j = 0; j < n; ++j) u(s, j) = dist(rng);
  return u;
}

TEST(LoopKernelTest, SeedTwinDecouplesIntoModeAndFilterBlocks) {
  const LoopKernel k = LoopKernel::Build(SeedTwin().plant, kSeedFsHz);
  EXPECT_TRUE(k.decoupled());
  // 21 modes and 7 two-state charge amplifiers, every block 2×2.
  EXPECT_EQ(k.num_states(), 2 * 21 + 2 * 7);
  for (int s : k.block_sizes()) EXPECT_EQ(s, 2);
  EXPECT_EQ(k.scratch_size(), 0);
  EXPECT_GE(k.state_size(), k.num_states());
  EXPECT_EQ(k.output_size() % 8, 0);
}

TEST(LoopKernelTest, DecoupledStepsEqualTheDenseZohOfTheSeriesModel) {
  const lti::Plant& plant = SeedTwin().plant;
  const LoopKernel k = LoopKernel::Build(plant, kSeedFsHz);
  const DiscreteStateSpace d = DiscretizeZoh(plant.LoopModel(), kSeedFsHz);
  const Eigen::MatrixXd u = RandomInputs(4000, 7, 3);
  const Eigen::MatrixXd a = RunKernel(k, u), b = RunDense(d, u);
  const double scale = b.cwiseAbs().maxCoeff();
  EXPECT_GT(scale, 0.0);
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), kDecoupledAgreement * scale);
}

TEST(LoopKernelTest, VoltageModeAndOtherCellCountsDecoupleExactly) {
  // One-state voltage-mode filters, and mode and cell counts that are not multiples of the
  // SIMD width (3 and 9 cells).
  for (int cells : {3, 9}) {
    beam::BeamSpec spec = beam::BeamSpec::Seed();
    spec.electrical.sensing = beam::Sensing::kVoltage;
    spec.cell_centers = beam::BeamSpec::UniformCenters(cells, 0.030, 0.340 / cells);
    const lti::Plant plant = beam::BuildTwin(spec).plant;
    const LoopKernel k = LoopKernel::Build(plant, kSeedFsHz);
    EXPECT_TRUE(k.decoupled());
    const DiscreteStateSpace d = DiscretizeZoh(plant.LoopModel(), kSeedFsHz);
    const Eigen::MatrixXd u = RandomInputs(3000, cells, 11);
    const Eigen::MatrixXd a = RunKernel(k, u), b = RunDense(d, u);
    EXPECT_LT((a - b).cwiseAbs().maxCoeff(), kDecoupledAgreement * b.cwiseAbs().maxCoeff())
        << cells << " cells";
  }
}

TEST(LoopKernelTest, ResponseEqualsTheDenseDiscreteTransferFunction) {
  const lti::Plant& plant = SeedTwin().plant;
  const LoopKernel k = LoopKernel::Build(plant, kSeedFsHz);
  const DiscreteStateSpace d = DiscretizeZoh(plant.LoopModel(), kSeedFsHz);
  for (double f : {1.0, 10.22, 100.0, 510.0, 2000.0, 4900.0}) {
    const double w = 2 * M_PI * f;
    const std::complex<double> z = std::polar(1.0, w / kSeedFsHz);
    Eigen::MatrixXcd M = -d.Phi.cast<std::complex<double>>();
    M.diagonal().array() += z;
    const Eigen::MatrixXcd ref = d.C.cast<std::complex<double>>() *
                                     M.partialPivLu().solve(d.Gamma.cast<std::complex<double>>()) +
                                 d.D.cast<std::complex<double>>() / z;
    const Eigen::MatrixXcd got = k.Response(w);
    EXPECT_LT((got - ref).cwiseAbs().maxCoeff(), kDiscreteResponseTol * ref.cwiseAbs().maxCoeff())
        << f;
  }
}

TEST(LoopKernelTest, ResponseApproachesTheContinuousOneWithTheHoldsHalfSampleDelay) {
  // A plant whose modes lie far below Nyquist and with no feedthrough: for ω T ≪ 1 the hold
  // acts as e^{−jωT/2}, so G_d(e^{jωT}) = G(jω) e^{−jωT/2} (1 + O((ω_max T)²)).
  const lti::ModalStateSpace base = testing::IdealCollocatedModal(3, 4, 0.05, 1.0, 7, 60.0, 3000.0);
  const lti::Plant plant(lti::ModalStateSpace(base.omega(), base.zeta(), base.b(), base.c(),
                                              Eigen::MatrixXd::Zero(3, 3)),
                         testing::SquareRoles(3));
  const LoopKernel k = LoopKernel::Build(plant, kSeedFsHz);
  const lti::FrequencyGrid grid = lti::FrequencyGrid::FromHz(Eigen::Vector3d(5.0, 50.0, 300.0));
  const lti::FrequencyResponse G = plant.LoopResponse(grid);
  const double bound = std::pow(3000.0 / kSeedFsHz, 2);
  for (int f = 0; f < grid.size(); ++f) {
    const double w = grid.omega()(f);
    const Eigen::MatrixXcd Gd = k.Response(w);
    const Eigen::MatrixXcd Gc = G.Matrix(f) * std::polar(1.0, -w / kSeedFsHz / 2);
    EXPECT_LT((Gd - Gc).cwiseAbs().maxCoeff(), bound * Gc.cwiseAbs().maxCoeff()) << grid.hz()(f);
    EXPECT_GT((Gd - Gc).cwiseAbs().maxCoeff(), 0.0);
  }
}

TEST(LoopKernelTest, PlantsWithoutModalFormTakeTheDenseRoute) {
  const lti::Plant modal = testing::IdealCollocatedPlant(3, 5, 0.02, 0.4);
  const lti::Plant general(modal.state_space(), modal.roles());
  const LoopKernel a = LoopKernel::Build(modal, kSeedFsHz),
                   b = LoopKernel::Build(general, kSeedFsHz);
  EXPECT_TRUE(a.decoupled());
  EXPECT_FALSE(b.decoupled());
  EXPECT_EQ(b.block_sizes().size(), 1u);
  const Eigen::MatrixXd u = RandomInputs(3000, 3, 5);
  const Eigen::MatrixXd ya = RunKernel(a, u), yb = RunKernel(b, u);
  EXPECT_LT((ya - yb).cwiseAbs().maxCoeff(), kRoutesAgree * yb.cwiseAbs().maxCoeff());
  EXPECT_THROW(LoopKernel::Build(modal, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::digital
