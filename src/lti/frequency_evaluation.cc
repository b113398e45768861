#include "metabeam/lti/frequency_evaluation.h"

#include <fmt/format.h>

#include <complex>
#include <stdexcept>

#include "metabeam/lti/balance.h"

namespace metabeam::lti {
namespace {

using Complex = std::complex<double>;

// The eigenvector route is used only while V is this well conditioned: its error grows like
// cond(V)·ε ≈ 2e-10 at the limit, inside the 1e-9 the evaluation promises; beyond it the
// Hessenberg route takes over.
constexpr double kMaxEigenvectorCondition = 1e6;

FrequencyResponse MakeResponse(const StateSpace& ss, const FrequencyGrid& grid) {
  return FrequencyResponse(grid, ss.num_outputs(), ss.num_inputs(), ss.input_names(),
                           ss.output_names());
}

[[noreturn]] void ThrowPoleOnGrid(double omega) {
  throw std::runtime_error(fmt::format(
      "EvaluateFrequencyResponse(): jωI − A is singular at ω = {} rad/s (a pole lies on the "
      "grid).",
      omega));
}

FrequencyResponse EvaluateDirect(const StateSpace& ss, const FrequencyGrid& grid) {
  FrequencyResponse out = MakeResponse(ss, grid);
  for (int k = 0; k < grid.size(); ++k) out.Matrix(k) = ss.Evaluate(Complex(0.0, grid[k]));
  return out;
}

// Solves (jω I − H) X = R in place (R is overwritten by X) for upper Hessenberg H.
// Gaussian elimination with pivoting between adjacent rows: the only sub-diagonal entry of
// column k sits in row k+1, so the factorization costs O(n²) and stays backward stable.
void SolveShiftedHessenberg(const Eigen::MatrixXcd& H, double omega, Eigen::MatrixXcd& M,
                            Eigen::MatrixXcd& R) {
  const Eigen::Index n = H.rows();
  M = -H;
  M.diagonal().array() += Complex(0.0, omega);
  for (Eigen::Index k = 0; k + 1 < n; ++k) {
    if (std::norm(M(k + 1, k)) > std::norm(M(k, k))) {
      M.row(k).tail(n - k).swap(M.row(k + 1).tail(n - k));
      R.row(k).swap(R.row(k + 1));
    }
    if (M(k, k) == Complex(0.0, 0.0)) ThrowPoleOnGrid(omega);
    const Complex l = M(k + 1, k) / M(k, k);
    if (l != Complex(0.0, 0.0)) {
      M.row(k + 1).tail(n - k - 1).noalias() -= l * M.row(k).tail(n - k - 1);
      R.row(k + 1).noalias() -= l * R.row(k);
    }
  }
  if (n > 0 && M(n - 1, n - 1) == Complex(0.0, 0.0)) ThrowPoleOnGrid(omega);
  M.triangularView<Eigen::Upper>().solveInPlace(R);
}

FrequencyResponse EvaluateHessenberg(const StateSpace& ss, const FrequencyGrid& grid) {
  const Balanced bal = Balance(ss.A());
  Eigen::HessenbergDecomposition<Eigen::MatrixXd> hess(bal.A);
  const Eigen::MatrixXd Q = hess.matrixQ();
  const Eigen::MatrixXcd H = hess.matrixH().cast<Complex>();
  const Eigen::MatrixXcd Bh =
      (Q.transpose() * (bal.scale.cwiseInverse().asDiagonal() * ss.B())).cast<Complex>();
  const Eigen::MatrixXcd Ch = (ss.C() * bal.scale.asDiagonal() * Q).cast<Complex>();
  const Eigen::MatrixXcd D = ss.D().cast<Complex>();
  FrequencyResponse out = MakeResponse(ss, grid);
  Eigen::MatrixXcd M(H.rows(), H.cols()), X(Bh.rows(), Bh.cols());
  for (int k = 0; k < grid.size(); ++k) {
    X = Bh;
    SolveShiftedHessenberg(H, grid[k], M, X);
    out.Matrix(k).noalias() = Ch * X;
    out.Matrix(k) += D;
  }
  return out;
}

FrequencyResponse EvaluateEigen(const StateSpace& ss, const FrequencyGrid& grid) {
  const Balanced bal = Balance(ss.A());
  Eigen::EigenSolver<Eigen::MatrixXd> es(bal.A);
  if (es.info() != Eigen::Success) return EvaluateHessenberg(ss, grid);
  const Eigen::MatrixXcd V = es.eigenvectors();
  Eigen::FullPivLU<Eigen::MatrixXcd> lu(V);
  // rcond() of FullPivLU is an estimate of 1/cond₁(V); it decides whether V can be trusted.
  if (!lu.isInvertible() || 1.0 / lu.rcond() > kMaxEigenvectorCondition) {
    return EvaluateHessenberg(ss, grid);
  }
  const Eigen::MatrixXcd Bm =
      lu.solve((bal.scale.cwiseInverse().asDiagonal() * ss.B()).cast<Complex>());
  const Eigen::MatrixXcd Cm = (ss.C() * bal.scale.asDiagonal()).cast<Complex>() * V;
  const Eigen::VectorXcd lambda = es.eigenvalues();
  const Eigen::MatrixXcd D = ss.D().cast<Complex>();
  FrequencyResponse out = MakeResponse(ss, grid);
  Eigen::VectorXcd h(lambda.size());
  for (int k = 0; k < grid.size(); ++k) {
    for (Eigen::Index r = 0; r < lambda.size(); ++r) {
      const Complex den = Complex(0.0, grid[k]) - lambda[r];
      if (den == Complex(0.0, 0.0)) ThrowPoleOnGrid(grid[k]);
      h[r] = 1.0 / den;
    }
    out.Matrix(k).noalias() = Cm * (h.asDiagonal() * Bm);
    out.Matrix(k) += D;
  }
  return out;
}

}  // namespace

const char* ToString(EvaluationMethod method) {
  switch (method) {
    case EvaluationMethod::kHessenberg:
      return "hessenberg";
    case EvaluationMethod::kEigen:
      return "eigen";
    case EvaluationMethod::kDirect:
      return "direct";
  }
  return "unknown";
}

EvaluationMethod EvaluationMethodFromString(const std::string& name) {
  if (name == "hessenberg") return EvaluationMethod::kHessenberg;
  if (name == "eigen") return EvaluationMethod::kEigen;
  if (name == "direct") return EvaluationMethod::kDirect;
  throw std::invalid_argument(fmt::format(
      "EvaluationMethodFromString(): method must be one of hessenberg, eigen, direct; got '{}'.",
      name));
}

FrequencyResponse EvaluateFrequencyResponse(const StateSpace& ss, const FrequencyGrid& grid,
                                            EvaluationMethod method) {
  if (ss.num_states() == 0) {
    FrequencyResponse out = MakeResponse(ss, grid);
    for (int k = 0; k < grid.size(); ++k) out.Matrix(k) = ss.D().cast<Complex>();
    return out;
  }
  switch (method) {
    case EvaluationMethod::kHessenberg:
      return EvaluateHessenberg(ss, grid);
    case EvaluationMethod::kEigen:
      return EvaluateEigen(ss, grid);
    case EvaluationMethod::kDirect:
      return EvaluateDirect(ss, grid);
  }
  return EvaluateHessenberg(ss, grid);
}

FrequencyResponse EvaluateFrequencyResponse(const ModalStateSpace& modal,
                                            const FrequencyGrid& grid) {
  FrequencyResponse out(grid, modal.num_outputs(), modal.num_inputs(), modal.input_names(),
                        modal.output_names());
  const int N = modal.num_modes();
  const Eigen::MatrixXcd Bt = modal.b().transpose().cast<Complex>();  // N×m
  const Eigen::MatrixXcd Cd = modal.c().cast<Complex>();
  const Eigen::MatrixXcd Cv = modal.v().cast<Complex>();
  const bool has_velocity = !modal.v().isZero(0.0);
  const Eigen::MatrixXcd D = modal.D().cast<Complex>();
  Eigen::MatrixXcd scaled(N, modal.num_inputs());
  Eigen::VectorXcd h(N);
  for (int k = 0; k < grid.size(); ++k) {
    const double w = grid[k];
    for (int r = 0; r < N; ++r) {
      const double wr = modal.omega()[r];
      const Complex den(wr * wr - w * w, 2.0 * modal.zeta()[r] * wr * w);
      if (den == Complex(0.0, 0.0)) ThrowPoleOnGrid(w);
      h[r] = 1.0 / den;
    }
    scaled.noalias() = h.asDiagonal() * Bt;
    auto G = out.Matrix(k);
    G.noalias() = Cd * scaled;
    if (has_velocity) G.noalias() += Complex(0.0, w) * (Cv * scaled);
    G += D;
  }
  return out;
}

}  // namespace metabeam::lti
