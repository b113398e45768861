#include "metabeam/analysis/closed_loop.h"

#include <fmt/format.h>

#include <stdexcept>

#include "internal/lu.h"

namespace metabeam::analysis {
namespace {

using Complex = std::complex<double>;

void CheckPlant(const lti::FrequencyResponse& G, int excitation, const char* where) {
  if (G.num_outputs() != G.num_inputs() || G.num_inputs() < 1) {
    throw std::invalid_argument(
        fmt::format("{}(): G must be square n×n (sensors × actuators); got {}×{}.", where,
                    G.num_outputs(), G.num_inputs()));
  }
  if (excitation < 0 || excitation >= G.num_inputs()) {
    throw std::invalid_argument(fmt::format("{}(): excitation must be a cell in 1…{}; got {}.",
                                            where, G.num_inputs(), excitation + 1));
  }
}

void FillRatio(Transmissibility& t) {
  t.ratio.resize(t.response.rows(), t.response.cols());
  for (Eigen::Index k = 0; k < t.response.rows(); ++k) {
    const Complex xj = t.response(k, t.excitation);
    if (!(std::abs(xj) > 0.0) || !std::isfinite(std::abs(xj))) {
      throw std::runtime_error(fmt::format(
          "Transmissibility: x_{} is {} at {:.6g} Hz, so the ratios x_k/x_{} have no value there.",
          t.excitation + 1, std::abs(xj), t.grid[static_cast<int>(k)] / lti::kTwoPi,
          t.excitation + 1));
    }
    const Complex inv = 1.0 / xj;
    t.ratio.row(k) = t.response.row(k) * inv;
    t.ratio(k, t.excitation) = 1.0;
  }
}

[[noreturn]] void ThrowSingular(const lti::FrequencyGrid& grid, int k) {
  throw std::runtime_error(fmt::format(
      "ClosedLoopTransmissibility(): I + G·C is singular at {:.6g} Hz; the closed loop has a pole "
      "on the grid.",
      grid[k] / lti::kTwoPi));
}

}  // namespace

const char* ToString(ClosedLoopMethod method) {
  return method == ClosedLoopMethod::kFullSolve ? "full" : "block";
}

ClosedLoopMethod ClosedLoopMethodFromString(const std::string& name) {
  if (name == "full") return ClosedLoopMethod::kFullSolve;
  if (name == "block") return ClosedLoopMethod::kBlockElimination;
  throw std::invalid_argument(fmt::format(
      "ClosedLoopMethodFromString(): method must be 'full' or 'block'; got '{}'.", name));
}

Transmissibility OpenLoopTransmissibility(const lti::FrequencyResponse& G, int excitation) {
  CheckPlant(G, excitation, "OpenLoopTransmissibility");
  Transmissibility t{
      G.grid(), excitation, Eigen::MatrixXcd(G.num_frequencies(), G.num_inputs()), {}};
  for (int k = 0; k < G.num_frequencies(); ++k)
    t.response.row(k) = G.Matrix(k).col(excitation).transpose();
  FillRatio(t);
  return t;
}

Transmissibility ClosedLoopTransmissibility(const lti::FrequencyResponse& G,
                                            const Eigen::MatrixXcd& c, int excitation,
                                            ClosedLoopMethod method) {
  CheckPlant(G, excitation, "ClosedLoopTransmissibility");
  const int n = G.num_inputs(), F = G.num_frequencies();
  if (c.rows() != F || c.cols() != n) {
    throw std::invalid_argument(fmt::format(
        "ClosedLoopTransmissibility(): the controller response must be {}×{} (frequencies × "
        "cells); got {}×{}.",
        F, n, c.rows(), c.cols()));
  }
  Transmissibility t{G.grid(), excitation, Eigen::MatrixXcd(F, n), {}};
  if (method == ClosedLoopMethod::kFullSolve) {
    Eigen::MatrixXcd M(n, n);
    Eigen::VectorXcd rhs(n), x(n);
    Eigen::PartialPivLU<Eigen::MatrixXcd> lu(n);
    for (int k = 0; k < F; ++k) {
      const auto Gk = G.Matrix(k);
      M.noalias() = Gk * c.row(k).transpose().asDiagonal();
      M.diagonal().array() += 1.0;
      lu.compute(M);
      if (internal::HasUnusablePivot(lu)) ThrowSingular(G.grid(), k);
      rhs = Gk.col(excitation);
      x = lu.solve(rhs);
      t.response.row(k) = x.transpose();
    }
  } else {
    // Reorder so the excited cell comes first; the other cells keep their order.
    std::vector<int> order{excitation};
    for (int i = 0; i < n; ++i)
      if (i != excitation) order.push_back(i);
    const int r = n - 1;
    Eigen::MatrixXcd M(r, r);
    Eigen::VectorXcd g21(r), g12(r), c2(r), eta(r);
    Eigen::PartialPivLU<Eigen::MatrixXcd> lu(r);
    for (int k = 0; k < F; ++k) {
      const auto Gk = G.Matrix(k);
      const Complex G11 = Gk(excitation, excitation);
      for (int a = 0; a < r; ++a) c2[a] = c(k, order[a + 1]);
      for (int a = 0; a < r; ++a) {
        g21[a] = Gk(order[a + 1], excitation);
        g12[a] = Gk(excitation, order[a + 1]);
        for (int b = 0; b < r; ++b) M(a, b) = Gk(order[a + 1], order[b + 1]) * c2[b];
        M(a, a) += 1.0;
      }
      if (r > 0) {
        lu.compute(M);
        if (internal::HasUnusablePivot(lu)) ThrowSingular(G.grid(), k);
        eta = lu.solve(g21);
      }
      // x_1 = s u_1 with s = G11 − g12ᵀ C2 η, and u_1 = d_1 − c_1 x_1 ⇒ u_1 = d_1/(1 + c_1 s).
      const Complex s = G11 - (r > 0 ? (g12.array() * c2.array() * eta.array()).sum() : 0.0);
      const Complex u1 = 1.0 / (1.0 + c(k, excitation) * s);
      t.response(k, excitation) = s * u1;
      for (int a = 0; a < r; ++a) t.response(k, order[a + 1]) = eta[a] * u1;
    }
  }
  FillRatio(t);
  return t;
}

Transmissibility ClosedLoopTransmissibility(const lti::FrequencyResponse& G,
                                            const control::ControllerBank& bank, int excitation,
                                            ClosedLoopMethod method) {
  if (bank.size() != G.num_inputs()) {
    throw std::invalid_argument(fmt::format(
        "ClosedLoopTransmissibility(): the bank must have one controller per cell ({}); got {}.",
        G.num_inputs(), bank.size()));
  }
  return ClosedLoopTransmissibility(G, bank.Evaluate(G.grid()), excitation, method);
}

BaseResponse ClosedLoopBaseResponse(const lti::FrequencyResponse& W, const Eigen::MatrixXcd& c) {
  const int m = W.num_inputs(), n = m - 1, F = W.num_frequencies();
  if (W.num_outputs() != m || n < 1) {
    throw std::invalid_argument(fmt::format(
        "ClosedLoopBaseResponse(): the widened loop must be (n+1)×(n+1) with n >= 1; got {}×{}.",
        W.num_outputs(), m));
  }
  if (c.rows() != F || c.cols() != n) {
    throw std::invalid_argument(
        fmt::format("ClosedLoopBaseResponse(): the controller response must be {}×{} "
                    "(frequencies × cells); got {}×{}.",
                    F, n, c.rows(), c.cols()));
  }
  BaseResponse r{W.grid(), Eigen::MatrixXcd(F, n), Eigen::VectorXcd(F)};
  Eigen::MatrixXcd M(n, n);
  Eigen::VectorXcd y(n);
  Eigen::PartialPivLU<Eigen::MatrixXcd> lu(n);
  for (int k = 0; k < F; ++k) {
    const auto Wk = W.Matrix(k);
    M.noalias() = Wk.topLeftCorner(n, n) * c.row(k).transpose().asDiagonal();
    M.diagonal().array() += 1.0;
    lu.compute(M);
    if (internal::HasUnusablePivot(lu)) ThrowSingular(W.grid(), k);
    y = lu.solve(Wk.col(n).head(n));
    r.sensors.row(k) = y.transpose();
    r.tip(k) = Wk(n, n) - (Wk.row(n).head(n) * c.row(k).transpose().asDiagonal() * y)(0);
  }
  return r;
}

lti::FrequencyResponse ClosedLoopResponse(const lti::FrequencyResponse& G,
                                          const control::ControllerBank& bank) {
  const int n = G.num_outputs();
  if (G.num_inputs() != n || bank.size() != n) {
    throw std::invalid_argument(fmt::format(
        "ClosedLoopResponse(): the loop must be n×n with one controller per cell; got {}×{} and "
        "{} controllers.",
        G.num_outputs(), G.num_inputs(), bank.size()));
  }
  const Eigen::MatrixXcd c = bank.Evaluate(G.grid());
  lti::FrequencyResponse out = G;
  Eigen::MatrixXcd M(n, n);
  Eigen::PartialPivLU<Eigen::MatrixXcd> lu(n);
  for (int k = 0; k < G.num_frequencies(); ++k) {
    const auto Gk = G.Matrix(k);
    // (I + G C) y = G d, with C diagonal: G's columns scaled by c.
    M.noalias() = Gk * c.row(k).transpose().asDiagonal();
    M.diagonal().array() += 1.0;
    lu.compute(M);
    if (internal::HasUnusablePivot(lu)) ThrowSingular(G.grid(), k);
    out.Matrix(k) = lu.solve(Gk);
  }
  return out;
}

Decomposition Decompose(const lti::FrequencyResponse& G, const control::ControllerBank& bank) {
  CheckPlant(G, 0, "Decompose");
  const int n = G.num_inputs(), F = G.num_frequencies(), r = n - 1;
  if (n < 2) {
    throw std::invalid_argument("Decompose(): the decomposition needs at least 2 cells; got 1.");
  }
  if (bank.size() != n) {
    throw std::invalid_argument(fmt::format(
        "Decompose(): the bank must have one controller per cell ({}); got {}.", n, bank.size()));
  }
  const bool identical = bank.IsIdenticalFrom(1);
  Decomposition d{G.grid(),
                  identical ? Eigen::VectorXcd(F) : Eigen::VectorXcd(),
                  Eigen::MatrixXcd(F, r),
                  identical ? Eigen::MatrixXcd(F, r) : Eigen::MatrixXcd(),
                  Eigen::MatrixXcd(F, r),
                  Eigen::MatrixXcd(F, r)};
  Eigen::MatrixXcd M(r, r);
  Eigen::VectorXcd rhs(r), eta(r), c2(r);
  Eigen::PartialPivLU<Eigen::MatrixXcd> lu(r);
  for (int k = 0; k < F; ++k) {
    const auto Gk = G.Matrix(k);
    for (int i = 0; i < r; ++i) c2[i] = bank[i + 1].EvaluateAt(G.grid()[k]);
    if (identical) d.c[k] = c2[0];
    // I + G22 C2: column j of G22 times c_{j+2}.
    M = Gk.bottomRightCorner(r, r) * c2.asDiagonal();
    M.diagonal().array() += 1.0;
    lu.compute(M);
    if (internal::HasUnusablePivot(lu)) ThrowSingular(G.grid(), k);
    rhs = Gk.col(0).tail(r);
    eta = lu.solve(rhs);
    const Complex controllers =
        (Gk.row(0).tail(r).transpose().array() * c2.array() * eta.array()).sum();
    const Complex coupling =
        identical ? (Gk.row(0).tail(r).transpose().array() * eta.array()).sum() : Complex();
    for (int a = 0; a < r; ++a) {
      d.alpha(k, a) = Gk(0, 0) / eta[a];
      d.c_beta(k, a) = controllers / eta[a];
      if (identical) d.beta(k, a) = coupling / eta[a];
      d.D(k, a) = d.alpha(k, a) - d.c_beta(k, a);
    }
  }
  return d;
}

lti::FrequencyResponse ScaleCellCoupling(const lti::FrequencyResponse& G, double factor) {
  CheckPlant(G, 0, "ScaleCellCoupling");
  if (!std::isfinite(factor)) {
    throw std::invalid_argument(
        fmt::format("ScaleCellCoupling(): the factor must be finite; got {}.", factor));
  }
  const int n = G.num_inputs(), F = G.num_frequencies();
  lti::FrequencyResponse out = G;
  for (int k = 0; k < F; ++k) {
    auto Mk = out.Matrix(k);
    for (int j = 1; j < n; ++j) {
      for (int i = 1; i < n; ++i) {
        if (i != j) Mk(i, j) *= factor;
      }
    }
  }
  return out;
}

}  // namespace metabeam::analysis
