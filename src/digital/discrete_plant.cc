#include "metabeam/digital/discrete_plant.h"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>
#include <unsupported/Eigen/MatrixFunctions>

#include "metabeam/lti/balance.h"

namespace metabeam::digital {
namespace {

void CheckRate(double fs_hz) {
  if (!(fs_hz > 0.0) || !std::isfinite(fs_hz))
    throw std::invalid_argument(fmt::format("DiscretizeZoh(): fs_hz must be > 0; got {}.", fs_hz));
}

// The parts a ZOH leaves as they are: C, D, the names, and the rate.
DiscreteStateSpace Unchanged(const lti::StateSpace& model, double fs_hz) {
  CheckRate(fs_hz);
  DiscreteStateSpace d;
  d.fs_hz = fs_hz;
  d.C = model.C();
  d.D = model.D();
  d.input_names = model.input_names();
  d.output_names = model.output_names();
  return d;
}

}  // namespace

DiscreteStateSpace DiscretizeZoh(const lti::StateSpace& model, double fs_hz) {
  DiscreteStateSpace d = Unchanged(model, fs_hz);
  const int n = model.num_states(), m = model.num_inputs();
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n + m, n + m);
  M.topLeftCorner(n, n) = model.A();
  M.topRightCorner(n, m) = model.B();
  // Balanced first: the exponential of a matrix whose states have very different scales
  // (ω² next to 1 in modal blocks) loses accuracy otherwise. e^{M} = T e^{T⁻¹MT} T⁻¹.
  const lti::Balanced b = lti::Balance(M / fs_hz);
  const Eigen::MatrixXd E = b.scale.asDiagonal() * b.A.exp() * b.scale.cwiseInverse().asDiagonal();
  d.Phi = E.topLeftCorner(n, n);
  d.Gamma = E.topRightCorner(n, m);
  return d;
}

DiscreteStateSpace DiscretizeZoh(const lti::ModalStateSpace& model, double fs_hz) {
  DiscreteStateSpace d = Unchanged(model.ToStateSpace(), fs_hz);
  const int N = model.num_modes(), m = model.num_inputs();
  const double T = 1.0 / fs_hz;
  d.Phi = Eigen::MatrixXd::Zero(2 * N, 2 * N);
  d.Gamma = Eigen::MatrixXd::Zero(2 * N, m);
  for (int r = 0; r < N; ++r) {
    // A_r = [0 1; −ω² −2ζω]: e^{A_r t} in closed form (any ζ ≥ 0, by the functions
    // c(t) = e^{−ζωt} cos ω_d t and s(t) = e^{−ζωt} sin(ω_d t)/ω_d, continued for ζ >= 1).
    const double w = model.omega()(r), z = model.zeta()(r);
    const double decay = std::exp(-z * w * T);
    double cs, sn;  // cos-like and sin/ω_d-like factors
    const double disc = 1.0 - z * z;
    if (disc > 0.0) {
      const double wd = w * std::sqrt(disc);
      cs = decay * std::cos(wd * T);
      sn = decay * std::sin(wd * T) / wd;
    } else if (disc < 0.0) {
      const double wh = w * std::sqrt(-disc);
      cs = decay * std::cosh(wh * T);
      sn = decay * std::sinh(wh * T) / wh;
    } else {
      cs = decay;
      sn = decay * T;
    }
    Eigen::Matrix2d Phi;
    Phi << cs + z * w * sn, sn, -w * w * sn, cs - z * w * sn;
    // Γ_r = A_r⁻¹ (Φ_r − I) [0; b_rᵀ]: with A_r⁻¹ = [−2ζ/ω −1/ω²; 1 0].
    Eigen::Matrix2d Ainv;
    Ainv << -2 * z / w, -1 / (w * w), 1, 0;
    const Eigen::Vector2d g = Ainv * (Phi - Eigen::Matrix2d::Identity()).col(1);
    d.Phi.block<2, 2>(2 * r, 2 * r) = Phi;
    d.Gamma.row(2 * r) = g(0) * model.b().col(r).transpose();
    d.Gamma.row(2 * r + 1) = g(1) * model.b().col(r).transpose();
  }
  return d;
}

}  // namespace metabeam::digital
