#include "metabeam/beam/fe_model.h"

#include <gtest/gtest.h>

#include <cmath>

#include "metabeam/beam/twin.h"
#include "testing/tolerances.h"

namespace metabeam::beam {
namespace {

// β_k L of a clamped-free Euler–Bernoulli beam: the k-th root of 1 + cos x cosh x = 0, by Newton
// from the asymptotic (2k − 1)π/2.
double CantileverRoot(int k) {
  double x = k == 1 ? 1.875 : (2 * k - 1) * M_PI / 2;
  for (int it = 0; it < 100; ++it) {
    const double f = 1 + std::cos(x) * std::cosh(x);
    const double df = -std::sin(x) * std::cosh(x) + std::cos(x) * std::sinh(x);
    const double step = f / df;
    x -= step;
    if (std::abs(step) < 1e-15 * x) break;
  }
  return x;
}

// The tabulated roots are given to seven decimals.
constexpr double kTableDigits = 1e-7;
// 160 and 400 Hermite elements: the h⁴ discretization error of the fifth mode is below this.
constexpr double kFineMeshError = 1e-6;
// Double-precision modes against long-double ones: the generalized eigenproblem's condition
// (K and M span ~1e10) times ε, for frequencies (1e-11) and for shapes, whose error is larger
// by 1/gap (1e-9).
constexpr double kModeFrequencyTol = 1e-11;
constexpr double kModeShapeTol = 1e-9;
// Mass normalization φᵀMφ = 1 after the solver's scaling: a few roundings of a 100-term sum.
constexpr double kNormalizationTol = testing::kRoundOff;
// Mesh coordinates are sums of element lengths of ~1e-3 m: a few ulps of 0.4 m.
constexpr double kCoordinateRoundOffM = 1e-15;
// Static solves: Hermite elements are exact at the nodes, so only the Cholesky round-off of the
// stiffness (condition ~1e6 for these meshes) remains.
constexpr double kStaticSolveTol = 1e-10;
// The residual bound of the modes of a 2 mm mesh: ε_ld (1e-19) times a condition of ~1e8, with
// two decades of margin.
constexpr double kCoarseMeshBound = 1e-8;
// BuildTwin's limit on the bound (twin.h).
constexpr double kModeAccuracyLimit = kModeAccuracy;

SectionProperties Uniform() { return SectionOf(BareLayers(HostBeam{})); }

double ExactOmega(int k) {
  const HostBeam beam;
  const SectionProperties s = Uniform();
  const double bl = CantileverRoot(k);
  return bl * bl * std::sqrt(s.EI / (s.rhoA * std::pow(beam.length, 4)));
}

Eigen::VectorXd FeOmegas(int elements, int count) {
  const FeModel fe = AssembleStructure(UniformMesh(HostBeam{}.length, elements), {Uniform()});
  return SolveModes(fe, count).omega;
}

TEST(FeModelTest, CantileverRootsMatchTheTabulatedValues) {
  const double table[] = {1.8751041, 4.6940911, 7.8547574, 10.9955407, 14.1371684};
  for (int k = 1; k <= 5; ++k) EXPECT_NEAR(CantileverRoot(k), table[k - 1], kTableDigits);
}

TEST(FeModelTest, BareCantileverMatchesEulerBernoulliWithAFineMesh) {
  for (int elements : {160, 400}) {  // the dense solver below 80 DOFs is not used here
    const Eigen::VectorXd omega = FeOmegas(elements, 5);
    for (int k = 1; k <= 5; ++k) {
      EXPECT_NEAR(omega(k - 1) / ExactOmega(k), 1.0, kFineMeshError)
          << "mode " << k << ", " << elements << " elements";
    }
  }
}

TEST(FeModelTest, FrequencyErrorFallsWithTheFourthPowerOfTheElementLength) {
  // Hermite cubics with a consistent mass converge as h⁴ in frequency.
  double previous = 0.0;
  for (int elements : {8, 16, 32, 64}) {
    const double error = FeOmegas(elements, 5)(4) / ExactOmega(5) - 1.0;
    EXPECT_GT(error, 0.0) << "the consistent-mass FE model bounds ω from above";
    if (previous > 0.0) {
      const double order = std::log2(previous / error);
      EXPECT_GT(order, 3.7) << elements << " elements";
      EXPECT_LT(order, 4.3) << elements << " elements";
    }
    previous = error;
  }
}

TEST(FeModelTest, DenseAndLanczosSolversAgreeWithAnExtendedPrecisionReference) {
  // 30 elements (60 DOFs) take the dense path, 50 elements (100 DOFs) the Lanczos path. The
  // reference solves M φ = μ K φ densely in long double from the same matrices.
  for (int elements : {30, 50}) {
    const FeModel fe = AssembleStructure(UniformMesh(HostBeam{}.length, elements), {Uniform()});
    const ModalBasis basis = SolveModes(fe, 10);
    using Extended = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
    const Extended K(fe.K_extended), M(fe.M.cast<long double>());
    Eigen::GeneralizedSelfAdjointEigenSolver<Extended> eig(M, K);
    const Eigen::Index last = K.rows() - 1;
    for (int r = 0; r < 10; ++r) {
      const double omega = static_cast<double>(1.0L / std::sqrt(eig.eigenvalues()(last - r)));
      EXPECT_NEAR(basis.omega(r) / omega, 1.0, kModeFrequencyTol)
          << "mode " << r << ", " << elements;
      const auto phi = basis.shapes.col(r);
      const Eigen::VectorXd ref = eig.eigenvectors().col(last - r).cast<double>();
      EXPECT_NEAR(phi.dot(fe.M * phi), 1.0, kNormalizationTol);
      EXPECT_NEAR(std::abs(phi.dot(fe.M * ref)) / std::sqrt(ref.dot(fe.M * ref)), 1.0,
                  kModeShapeTol);
      EXPECT_GT(phi(fe.tip_w), 0.0);
    }
  }
}

TEST(FeModelTest, ResidualBoundCertifiesACoarseMeshAndCoversTheErrorOfAFineOne) {
  // 200 elements (2 mm): the bound certifies every mode far below BuildTwin's limit.
  const ModalBasis coarse =
      SolveModes(AssembleStructure(UniformMesh(HostBeam{}.length, 200), {Uniform()}), 5);
  ASSERT_EQ(coarse.relative_error.size(), 5);
  EXPECT_LT(coarse.relative_error.maxCoeff(), kCoarseMeshBound);
  // 20,000 elements (0.02 mm): the discretization error (h⁴) is ~1e-16, so what separates ω₁²
  // from the closed form is rounding, and the bound must cover it.
  const ModalBasis fine =
      SolveModes(AssembleStructure(UniformMesh(HostBeam{}.length, 20000), {Uniform()}), 2);
  const double error = std::abs(std::pow(fine.omega(0) / ExactOmega(1), 2) - 1.0);
  EXPECT_GT(error, kCoarseMeshBound) << "the fine mesh is expected to show rounding";
  EXPECT_LE(error, fine.relative_error(0));
  EXPECT_GT(fine.relative_error(0), kModeAccuracyLimit) << "BuildTwin would accept it";
}

TEST(FeModelTest, StaticMomentPairCurvesOnlyItsSegment) {
  const BeamSpec spec = BeamSpec::Seed();
  const FeModel fe = AssembleFeModel(spec);
  const PatchSections s = PatchSectionsOf(spec);
  const StaticSolver statics(fe);
  const double L = spec.beam.length, moment = 0.37;
  for (int i : {0, 3, 6}) {
    const int a = fe.mesh.ceramic_start[i], b = fe.mesh.ceramic_end[i];
    const double x1 = fe.mesh.x[a], x2 = fe.mesh.x[b];
    EXPECT_NEAR(x2 - x1, spec.patch.ceramic.length, kCoordinateRoundOffM);
    const Eigen::VectorXd q = statics.Solve(MomentPair(fe.num_dofs(), a, b, moment));
    const double theta = moment * (x2 - x1) / s.ceramic.EI;
    const double w = moment * (x2 - x1) * (L - (x1 + x2) / 2) / s.ceramic.EI;
    EXPECT_NEAR(q(fe.tip_theta) / theta, 1.0, kStaticSolveTol) << "cell " << i;
    EXPECT_NEAR(q(fe.tip_w) / w, 1.0, kStaticSolveTol) << "cell " << i;
  }
}

TEST(FeModelTest, UniformBaseAccelerationGivesTheClosedFormTipDeflection) {
  // −M r is the consistent load of the distributed force −ρA a_b; Hermite elements are exact at
  // the nodes: w_tip = −ρA a_b L⁴/(8 EI).
  const HostBeam beam;
  const SectionProperties s = Uniform();
  const FeModel fe = AssembleStructure(UniformMesh(beam.length, 40), {s});
  const Eigen::VectorXd q = StaticSolver(fe).Solve(fe.base_load);
  EXPECT_NEAR(q(fe.tip_w) / (-s.rhoA * std::pow(beam.length, 4) / (8 * s.EI)), 1.0,
              kStaticSolveTol);
}

TEST(FeModelTest, RejectsBadInput) {
  const FeModel fe = AssembleStructure(UniformMesh(0.4, 10), {Uniform()});
  EXPECT_THROW(SolveModes(fe, 0), std::invalid_argument);
  EXPECT_THROW(SolveModes(fe, 21), std::invalid_argument);
  EXPECT_THROW(AssembleStructure(UniformMesh(0.4, 10), {}), std::invalid_argument);
  EXPECT_THROW(UniformMesh(0.4, 0), std::invalid_argument);
}

}  // namespace
}  // namespace metabeam::beam
