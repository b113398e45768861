#include "metabeam/lti/modal_state_space.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "metabeam/error.h"
#include "metabeam/lti/balance.h"

namespace metabeam::lti {
namespace {

void CheckFinite(const Eigen::MatrixXd& M, const char* name) {
  for (Eigen::Index j = 0; j < M.cols(); ++j)
    for (Eigen::Index i = 0; i < M.rows(); ++i)
      if (!std::isfinite(M(i, j))) {
        throw std::invalid_argument(fmt::format(
            "ModalStateSpace(): {}({}, {}) must be finite; got {}.", name, i, j, M(i, j)));
      }
}

}  // namespace

ModalStateSpace::ModalStateSpace(Eigen::VectorXd omega, Eigen::VectorXd zeta, Eigen::MatrixXd b,
                                 Eigen::MatrixXd c, Eigen::MatrixXd D,
                                 std::vector<std::string> input_names,
                                 std::vector<std::string> output_names)
    : ModalStateSpace(omega, zeta, b, c, Eigen::MatrixXd::Zero(c.rows(), c.cols()), std::move(D),
                      std::move(input_names), std::move(output_names)) {}

ModalStateSpace::ModalStateSpace(Eigen::VectorXd omega, Eigen::VectorXd zeta, Eigen::MatrixXd b,
                                 Eigen::MatrixXd c, Eigen::MatrixXd v, Eigen::MatrixXd D,
                                 std::vector<std::string> input_names,
                                 std::vector<std::string> output_names)
    : omega_(std::move(omega)),
      zeta_(std::move(zeta)),
      b_(std::move(b)),
      c_(std::move(c)),
      v_(std::move(v)),
      D_(std::move(D)),
      input_names_(std::move(input_names)),
      output_names_(std::move(output_names)) {
  const auto N = omega_.size();
  if (zeta_.size() != N || b_.cols() != N || c_.cols() != N || v_.cols() != N) {
    throw std::invalid_argument(fmt::format(
        "ModalStateSpace(): zeta, b, c and v must have one entry/column per mode ({} modes); got "
        "{}, {}, {}, {}.",
        N, zeta_.size(), b_.cols(), c_.cols(), v_.cols()));
  }
  if (v_.rows() != c_.rows() || D_.rows() != c_.rows() || D_.cols() != b_.rows()) {
    throw std::invalid_argument(fmt::format(
        "ModalStateSpace(): v must be {}×{} and D {}×{} (outputs × inputs); got {}×{} and {}×{}.",
        c_.rows(), N, c_.rows(), b_.rows(), v_.rows(), v_.cols(), D_.rows(), D_.cols()));
  }
  CheckFinite(omega_, "omega");
  CheckFinite(zeta_, "zeta");
  CheckFinite(b_, "b");
  CheckFinite(c_, "c");
  CheckFinite(v_, "v");
  CheckFinite(D_, "D");
  for (Eigen::Index r = 0; r < N; ++r) {
    if (!(omega_[r] > 0.0)) {
      throw std::invalid_argument(
          fmt::format("ModalStateSpace(): omega[{}] must be > 0 rad/s; got {}.", r, omega_[r]));
    }
    if (!(zeta_[r] >= 0.0)) {
      throw std::invalid_argument(
          fmt::format("ModalStateSpace(): zeta[{}] must be >= 0; got {}.", r, zeta_[r]));
    }
  }
  if (input_names_.empty()) input_names_ = DefaultNames("u", num_inputs());
  if (output_names_.empty()) output_names_ = DefaultNames("y", num_outputs());
  if (static_cast<int>(input_names_.size()) != num_inputs() ||
      static_cast<int>(output_names_.size()) != num_outputs()) {
    throw std::invalid_argument(
        fmt::format("ModalStateSpace(): expected {} input and {} output names; got {} and {}.",
                    num_inputs(), num_outputs(), input_names_.size(), output_names_.size()));
  }
}

Eigen::MatrixXd ModalStateSpace::StaticGain() const {
  return c_ * omega_.array().square().inverse().matrix().asDiagonal() * b_.transpose() + D_;
}

StateSpace ModalStateSpace::ToStateSpace() const {
  const int N = num_modes();
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * N, 2 * N);
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(2 * N, num_inputs());
  Eigen::MatrixXd C(num_outputs(), 2 * N);
  for (int r = 0; r < N; ++r) {
    A(2 * r, 2 * r + 1) = 1.0;
    A(2 * r + 1, 2 * r) = -omega_[r] * omega_[r];
    A(2 * r + 1, 2 * r + 1) = -2.0 * zeta_[r] * omega_[r];
    B.row(2 * r + 1) = b_.col(r).transpose();
    C.col(2 * r) = c_.col(r);
    C.col(2 * r + 1) = v_.col(r);
  }
  return StateSpace(std::move(A), std::move(B), std::move(C), D_, input_names_, output_names_);
}

ModalStateSpace ModalStateSpace::FromStateSpace(const StateSpace& ss, double phase_tolerance) {
  const int n = ss.num_states();
  if (n % 2 != 0) {
    throw std::invalid_argument(fmt::format(
        "ModalStateSpace::FromStateSpace(): a modal model has an even number of states; got {}.",
        n));
  }
  const Balanced bal = Balance(ss.A());
  Eigen::EigenSolver<Eigen::MatrixXd> es(bal.A);
  if (es.info() != Eigen::Success) {
    throw std::runtime_error("ModalStateSpace::FromStateSpace(): eigenvalues did not converge.");
  }
  const Eigen::MatrixXcd V = es.eigenvectors();
  Eigen::PartialPivLU<Eigen::MatrixXcd> lu(V);
  // An eigenvector matrix this close to singular means a defective (repeated) mode.
  constexpr double kDefectiveRcond = 1e-12;
  if (lu.rcond() < kDefectiveRcond) {
    throw std::invalid_argument(
        fmt::format("ModalStateSpace::FromStateSpace(): A is defective or nearly so (eigenvector "
                    "reciprocal condition {:.3g}); it has no modal form.",
                    lu.rcond()));
  }
  const Eigen::VectorXd inv_scale = bal.scale.cwiseInverse();
  const Eigen::MatrixXcd Bm =
      lu.solve((inv_scale.asDiagonal() * ss.B()).cast<std::complex<double>>());
  const Eigen::MatrixXcd Cm = (ss.C() * bal.scale.asDiagonal()).cast<std::complex<double>>() * V;

  std::vector<int> upper;
  for (int k = 0; k < n; ++k) {
    const auto lambda = es.eigenvalues()[k];
    if (lambda.imag() == 0.0) {
      throw std::invalid_argument(fmt::format(
          "ModalStateSpace::FromStateSpace(): pole {} = {} is real; a modal model has only "
          "complex pairs.",
          k, lambda.real()));
    }
    if (lambda.imag() > 0.0) upper.push_back(k);
  }
  const int N = static_cast<int>(upper.size());
  // A real matrix has its complex eigenvalues in conjugate pairs, and real ones were rejected.
  METABEAM_DEMAND(2 * N == n);
  Eigen::VectorXd omega(N), zeta(N);
  Eigen::MatrixXd b(ss.num_inputs(), N), c(ss.num_outputs(), N), v(ss.num_outputs(), N);
  for (int r = 0; r < N; ++r) {
    const int k = upper[r];
    const std::complex<double> lambda = es.eigenvalues()[k];
    Eigen::VectorXcd bt = Bm.row(k).transpose();
    Eigen::VectorXcd ct = Cm.col(k);
    Eigen::Index kmax = 0;
    const double bnorm = bt.norm();
    if (bnorm == 0.0) {
      b.col(r).setZero();
      c.col(r).setZero();
      v.col(r).setZero();
    } else {
      bt.cwiseAbs().maxCoeff(&kmax);
      const std::complex<double> rot = std::polar(1.0, -std::arg(bt[kmax]));
      bt *= rot;
      ct /= rot;
      if (bt.imag().norm() > phase_tolerance * bnorm) {
        throw std::invalid_argument(fmt::format(
            "ModalStateSpace::FromStateSpace(): the input residues of mode {} ({:.6g} rad/s) are "
            "not in phase (spread {:.3g} > {:.3g}); the model is not classically damped.",
            r, std::abs(lambda), bt.imag().norm() / bnorm, phase_tolerance));
      }
      b.col(r) = bt.real();
      // R/(s−λ) + R̄/(s−λ̄) = (2 Re R · s − 2 Re(R λ̄)) / (s² − 2 Re λ s + |λ|²), R = c̃ bᵀ.
      v.col(r) = 2.0 * ct.real();
      c.col(r) = -2.0 * (ct * std::conj(lambda)).real();
    }
    omega[r] = std::abs(lambda);
    zeta[r] = -lambda.real() / std::abs(lambda);
  }
  // Sort modes by frequency so that the modal model reads like a mode table.
  std::vector<int> order(N);
  for (int r = 0; r < N; ++r) order[r] = r;
  std::sort(order.begin(), order.end(), [&](int x, int y) { return omega[x] < omega[y]; });
  Eigen::VectorXd so(N), sz(N);
  Eigen::MatrixXd sb(b.rows(), N), sc(c.rows(), N), sv(v.rows(), N);
  for (int r = 0; r < N; ++r) {
    so[r] = omega[order[r]];
    sz[r] = zeta[order[r]];
    sb.col(r) = b.col(order[r]);
    sc.col(r) = c.col(order[r]);
    sv.col(r) = v.col(order[r]);
  }
  return ModalStateSpace(so, sz, sb, sc, sv, ss.D(), ss.input_names(), ss.output_names());
}

}  // namespace metabeam::lti
