#include "metabeam/lti/eigenvalues.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace metabeam::lti {
namespace {

// Eigenvalues of a well-conditioned 2×2 of order-1 entries.
constexpr double kEigenvalueRoundOff = 1e-14;
// Against LAPACK's dgeev on the 130×130 matrix: each eigenvalue within 1e-9 ‖A‖_F. Its
// eigenvalues include pairs a few ulp·‖A‖ apart, whose computed values may differ by
// √(ε)·‖A‖-sized amounts between two backward-stable methods; 1e-9 is far below any pole's
// distance from the imaginary axis that a stability verdict depends on.
constexpr double kAgreesWithLapack = 1e-9;

std::string Data(const std::string& name) {
  return std::string(METABEAM_SOURCE_DIR) + "/tests/data/eigen/" + name;
}

// The lines of a data file without its comments.
std::vector<std::string> Lines(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << "cannot read " << path;
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line[0] != '#') lines.push_back(line);
  }
  return lines;
}

Eigen::MatrixXd StallingMatrix() {
  const std::vector<std::string> lines = Lines(Data("realschur_stall_130.txt"));
  std::istringstream head(lines.at(0));
  int n = 0;
  size_t nnz = 0;
  head >> n >> nnz;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  for (size_t k = 1; k <= nnz; ++k) {
    std::istringstream line(lines.at(k));
    int i = 0, j = 0;
    double v = 0.0;
    line >> i >> j >> v;
    A(i, j) = v;
  }
  return A;
}

TEST(EigenvaluesTest, AreTheClosedFormOfARotationScaling) {
  Eigen::MatrixXd A(2, 2);
  A << -0.5, 3.0, -3.0, -0.5;  // −0.5 ± 3j
  const Eigen::VectorXcd w = Eigenvalues(A, "test");
  ASSERT_EQ(w.size(), 2);
  EXPECT_NEAR(std::abs(w[0] + w[1] - std::complex<double>(-1.0, 0.0)), 0.0, kEigenvalueRoundOff);
  EXPECT_NEAR(std::abs(w[0] * w[1] - std::complex<double>(9.25, 0.0)), 0.0,
              10 * kEigenvalueRoundOff);
  EXPECT_NEAR(std::abs(std::abs(w[0].imag()) - 3.0), 0.0, kEigenvalueRoundOff);
  EXPECT_EQ(Eigenvalues(Eigen::MatrixXd(0, 0), "test").size(), 0);
}

TEST(EigenvaluesTest, RefusesANonSquareMatrixNamingTheCaller) {
  try {
    Eigenvalues(Eigen::MatrixXd::Zero(2, 3), "Caller()");
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("Caller()"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("2×3"), std::string::npos) << e.what();
  }
}

// The matrix of tests/data/eigen/ (a closed loop of an identified plant) stalls Eigen's real
// Schur iteration; the eigenvalues still come out, and agree with LAPACK's dgeev
// (make_reference.py beside the data).
TEST(EigenvaluesTest, AreFoundWhereTheRealSchurIterationStallsAndAgreeWithLapack) {
  const Eigen::MatrixXd A = StallingMatrix();
  ASSERT_EQ(A.rows(), 130);
  const Eigen::EigenSolver<Eigen::MatrixXd> plain(A, false);
  if (plain.info() == Eigen::Success) {
    // A later Eigen may converge here; the comparison below still holds.
    std::cout << "note: this Eigen's real Schur iteration converges on the test matrix\n";
  }
  const Eigen::VectorXcd w = Eigenvalues(A, "test");
  ASSERT_EQ(w.size(), 130);

  std::vector<std::complex<double>> ref;
  for (const std::string& line : Lines(Data("realschur_stall_130.eig"))) {
    std::istringstream in(line);
    double re = 0.0, im = 0.0;
    in >> re >> im;
    ref.emplace_back(re, im);
  }
  ASSERT_EQ(ref.size(), 130u);
  // Each computed eigenvalue is matched with the nearest reference one not yet taken.
  const double tol = kAgreesWithLapack * A.norm();
  std::vector<bool> taken(ref.size(), false);
  double worst = 0.0, max_real = -std::numeric_limits<double>::infinity();
  for (Eigen::Index k = 0; k < w.size(); ++k) {
    size_t best = ref.size();
    for (size_t r = 0; r < ref.size(); ++r) {
      if (!taken[r] && (best == ref.size() || std::abs(w[k] - ref[r]) < std::abs(w[k] - ref[best])))
        best = r;
    }
    taken[best] = true;
    worst = std::max(worst, std::abs(w[k] - ref[best]));
    max_real = std::max(max_real, w[k].real());
  }
  EXPECT_LE(worst, tol);
  // The slowest pole, which decides stability: −0.6430690432893802 by dgeev.
  double ref_max_real = -std::numeric_limits<double>::infinity();
  for (const auto& z : ref) ref_max_real = std::max(ref_max_real, z.real());
  EXPECT_NEAR(max_real, ref_max_real, tol);
  EXPECT_LT(max_real, 0.0);
}

}  // namespace
}  // namespace metabeam::lti
