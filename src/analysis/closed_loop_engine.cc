#include "metabeam/analysis/closed_loop_engine.h"

#include <fmt/format.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <mutex>
#include <stdexcept>

#include "analysis/internal/engine_kernels.h"
#include "internal/lu.h"

namespace metabeam::analysis {
namespace {

using Complex = std::complex<double>;

using kernels::kChunk;
// EvaluateMany hands settings to threads in blocks of this many, evaluated chunk by chunk.
constexpr int kSettingsPerBlock = 8;

// Per-thread scratch, grown once and reused so that evaluations do not allocate.
struct Workspace {
  std::vector<double> a, b, c, d, e, f;
  std::vector<int> bad;
  Eigen::MatrixXcd controller;
  std::vector<Eigen::MatrixXcd> block_controllers;
  Transmissibility transmissibility;  // EvaluateRatio's full evaluation of a per-cell bank
  void Reserve(int n) {
    const size_t nn = static_cast<size_t>(n) * n * kChunk, nk = static_cast<size_t>(n) * kChunk;
    if (a.size() < nn) {
      a.resize(nn);
      b.resize(nn);
    }
    if (c.size() < nk) {
      c.resize(nk);
      d.resize(nk);
      e.resize(nk);
      f.resize(nk);
    }
    if (bad.size() < static_cast<size_t>(kChunk)) bad.resize(kChunk);
  }
};

Workspace& ThreadWorkspace() {
  thread_local Workspace ws;
  return ws;
}

}  // namespace

double EigenvectorCondition(const Eigen::MatrixXcd& V, const Eigen::MatrixXcd& V_inverse) {
  // maxCoeff() passes over NaN, so a non-finite entry is caught first.
  if (!V.allFinite() || !V_inverse.allFinite()) return std::numeric_limits<double>::infinity();
  const double cond =
      V.cwiseAbs().colwise().sum().maxCoeff() * V_inverse.cwiseAbs().colwise().sum().maxCoeff();
  return std::isfinite(cond) ? cond : std::numeric_limits<double>::infinity();
}

void ClosedLoopEngineOptions::Validate() const {
  if (!(max_eigenvector_condition >= 1.0)) {
    throw std::invalid_argument(
        fmt::format("ClosedLoopEngineOptions: max_eigenvector_condition must be >= 1; got {}.",
                    max_eigenvector_condition));
  }
  if (!(min_pivot_ratio > 0.0 && min_pivot_ratio <= 1.0)) {
    throw std::invalid_argument(fmt::format(
        "ClosedLoopEngineOptions: min_pivot_ratio must be in (0, 1]; got {}.", min_pivot_ratio));
  }
  if (common_law_after < 1) {
    throw std::invalid_argument(fmt::format(
        "ClosedLoopEngineOptions: common_law_after must be >= 1; got {}.", common_law_after));
  }
}

// The common-law route's cache: the last kSlots gain-ratio directions seen, each with how often
// it was asked for and, once built, its eigen-structure (at most kBuilt of them at a time).
struct ClosedLoopEngine::DirectionCache {
  static constexpr int kSlots = 4;
  static constexpr int kBuilt = 2;
  struct Slot {
    std::vector<double> d;
    int requests = 0;
    bool building = false;
    std::uint64_t used = 0;
    std::shared_ptr<const Direction> direction;
  };
  // The least recently used slot that is not being built, preferring one without a structure;
  // nullptr if every slot is being built.
  Slot* Victim() {
    Slot* best = nullptr;
    for (Slot& s : slots) {
      if (s.building) continue;
      if (!best || (!s.direction && best->direction) ||
          (!s.direction == !best->direction && s.used < best->used))
        best = &s;
    }
    return best;
  }
  std::mutex mutex;
  std::vector<Slot> slots;
  std::uint64_t clock = 0;
  int builds = 0;
};

// The common-law route divides by the excited cell's share d_j/‖d‖∞ of the gains; its error
// grows as ε over that share, so a bank whose excited cell has less than this share of the
// largest gain takes the per-cell route (at 1e-2 the route keeps 1e-13 of each frequency's
// largest ratio; at 1e-4, 1e-11; measured on the 7-cell test plant).
constexpr double kMinExcitedShare = 1e-2;

ClosedLoopEngine::ClosedLoopEngine(const lti::FrequencyResponse& G, int excitation,
                                   ClosedLoopEngineOptions options)
    : n_(G.num_inputs()),
      F_(G.num_frequencies()),
      excitation_(excitation),
      options_(options),
      grid_(G.grid()),
      G_(G),
      directions_(std::make_shared<DirectionCache>()) {
  options_.Validate();
  if (G.num_outputs() != G.num_inputs() || n_ < 1) {
    throw std::invalid_argument(fmt::format("ClosedLoopEngine(): G must be square n×n; got {}×{}.",
                                            G.num_outputs(), G.num_inputs()));
  }
  if (excitation < 0 || excitation >= n_) {
    throw std::invalid_argument(fmt::format(
        "ClosedLoopEngine(): excitation must be a cell in 1…{}; got {}.", n_, excitation + 1));
  }
  const size_t n = n_, F = F_;
  g_re_.resize(n * n * F);
  g_im_.resize(n * n * F);
  // G is taken as symmetric when its asymmetry is below this fraction of its largest entry at
  // every frequency: using the lower triangle is then a backward perturbation of that normwise
  // size, the same kind and order as the backward error of the LU reference itself (measured
  // 5e-16 on the seed plant; entry by entry, small entries near a zero differ by up to 5e-12 of
  // themselves, which a pairwise test would wrongly call asymmetric).
  constexpr double kMaxAsymmetry = 1e-14;
  symmetric_ = options_.use_symmetric_route;
  for (int k = 0; k < F_; ++k) {
    const auto Gk = G.Matrix(k);
    if (symmetric_ && !((Gk - Gk.transpose()).cwiseAbs().maxCoeff() <=
                        kMaxAsymmetry * Gk.cwiseAbs().maxCoeff())) {
      symmetric_ = false;
    }
    for (size_t a = 0; a < n; ++a)
      for (size_t b = 0; b < n; ++b) {
        g_re_[(a * n + b) * F + k] = Gk(a, b).real();
        g_im_[(a * n + b) * F + k] = Gk(a, b).imag();
      }
  }
  identical_ = Diagonalize(nullptr);
}

ClosedLoopEngine::Eigenstructure ClosedLoopEngine::Diagonalize(const double* d) const {
  const size_t n = n_, F = F_;
  Eigenstructure e;
  e.lam_re.assign(n * F, 0.0);
  e.lam_im.assign(n * F, 0.0);
  e.p_re.assign(n * n * F, 0.0);
  e.p_im.assign(n * n * F, 0.0);
  // With C = c·diag(d): G·diag(d) = W Λ W⁻¹ and G e_j = G diag(d) e_j / d_j give
  // T = W diag(λ/(1 + cλ)) W⁻¹ e_j / d_j, so P_ir = W_ir (W⁻¹)_rj / d_j, for any signs of d.
  // The error bound is cond(W)'s, as cond(V)'s for identical controllers (d = 1).
  Eigen::ComplexEigenSolver<Eigen::MatrixXcd> es(n_);
  Eigen::MatrixXcd M(n_, n_), Vinv;
  const double d_j = d ? d[excitation_] : 1.0;
  for (int k = 0; k < F_; ++k) {
    M = G_.Matrix(k);
    if (d)
      for (int b = 0; b < n_; ++b) M.col(b) *= d[b];
    es.compute(M);
    bool ok = es.info() == Eigen::Success;
    if (ok) {
      Vinv = Eigen::PartialPivLU<Eigen::MatrixXcd>(es.eigenvectors()).inverse();
      ok = EigenvectorCondition(es.eigenvectors(), Vinv) <= options_.max_eigenvector_condition;
    }
    if (!ok) {
      e.fallback.push_back(k);
      continue;
    }
    const Eigen::MatrixXcd& V = es.eigenvectors();
    for (size_t r = 0; r < n; ++r) {
      e.lam_re[r * F + k] = es.eigenvalues()[r].real();
      e.lam_im[r * F + k] = es.eigenvalues()[r].imag();
      const Complex w = Vinv(r, excitation_) / d_j;
      for (size_t i = 0; i < n; ++i) {
        const Complex p = V(i, r) * w;
        e.p_re[(i * n + r) * F + k] = p.real();
        e.p_im[(i * n + r) * F + k] = p.imag();
      }
    }
  }
  return e;
}

int ClosedLoopEngine::num_common_law_builds() const {
  if (!directions_) return 0;  // a moved-from engine
  const std::lock_guard<std::mutex> lock(directions_->mutex);
  return directions_->builds;
}

std::shared_ptr<const ClosedLoopEngine::Direction> ClosedLoopEngine::CommonLawDirection(
    const control::ControllerBank& bank, double* kappa) const {
  std::vector<double> d = bank.GainDirection(kappa);
  if (!(std::abs(d[excitation_]) >= kMinExcitedShare)) return nullptr;
  DirectionCache& cache = *directions_;
  std::unique_lock<std::mutex> lock(cache.mutex);
  DirectionCache::Slot* slot = nullptr;
  for (DirectionCache::Slot& s : cache.slots)
    if (control::SameGainDirection(s.d, d)) slot = &s;
  if (!slot) {
    if (static_cast<int>(cache.slots.size()) < DirectionCache::kSlots) {
      slot = &cache.slots.emplace_back();
    } else if (!(slot = cache.Victim())) {
      return nullptr;  // every slot is being built by another thread
    }
    *slot = DirectionCache::Slot{std::move(d), 0, false, 0, nullptr};
  }
  slot->used = ++cache.clock;
  ++slot->requests;
  if (slot->direction || slot->building || slot->requests < options_.common_law_after)
    return slot->direction;
  std::vector<double> key = slot->d;  // copied before the flag, so a failed copy leaves none
  slot->building = true;
  lock.unlock();
  std::shared_ptr<Direction> built;
  try {
    built = std::make_shared<Direction>(Direction{key, Diagonalize(key.data())});
  } catch (...) {
    lock.lock();
    for (DirectionCache::Slot& s : cache.slots)
      if (s.building && s.d == key) s.building = false;
    throw;
  }
  lock.lock();
  ++cache.builds;
  // A slot being built is never a victim, so ours is still there.
  for (DirectionCache::Slot& s : cache.slots) {
    if (s.building && s.d == key) {
      s.building = false;
      s.direction = built;
      s.used = ++cache.clock;
    }
  }
  // At most kBuilt structures are kept: the least recently used others are dropped.
  while (true) {
    int count = 0;
    DirectionCache::Slot* oldest = nullptr;
    for (DirectionCache::Slot& s : cache.slots) {
      if (!s.direction) continue;
      ++count;
      if (!oldest || s.used < oldest->used) oldest = &s;
    }
    if (count <= DirectionCache::kBuilt) break;
    oldest->direction.reset();
    oldest->requests = 0;
  }
  return built;
}

void ClosedLoopEngine::Route(const control::ControllerBank& bank, Eigen::MatrixXcd* c,
                             Setting* setting, std::shared_ptr<const Direction>* keep) const {
  if (bank.size() != n_) {
    throw std::invalid_argument(
        fmt::format("ClosedLoopEngine: the bank must have one controller per cell ({}); got {}.",
                    n_, bank.size()));
  }
  keep->reset();
  const auto common = [&](const control::ResonantLowPass& law) {
    if (c->rows() != F_ || c->cols() != 1) c->resize(F_, 1);
    for (int k = 0; k < F_; ++k) (*c)(k, 0) = law.EvaluateAt(grid_[k]);
  };
  if (bank.IsIdentical()) {
    common(bank[0]);
    *setting = {&identical_, nullptr, c->data(), nullptr};
    return;
  }
  bool positive = true;
  for (int i = 0; i < n_; ++i) positive = positive && bank[i].gain > 0.0;
  if (options_.use_common_law_route && positive && bank.HasCommonLaw()) {
    double kappa = 0.0;
    *keep = CommonLawDirection(bank, &kappa);
    if (*keep) {
      common({1.0, kappa, bank[0].zeta, bank[0].omega_c});
      *setting = {&(*keep)->eigen, (*keep)->d.data(), c->data(), nullptr};
      return;
    }
  }
  bank.Evaluate(grid_, c);
  *setting = {nullptr, nullptr, c->data(), nullptr};
}

void ClosedLoopEngine::PrepareOutput(Transmissibility* out) const {
  if (out->grid.size() != F_ || out->grid.omega() != grid_.omega()) out->grid = grid_;
  out->excitation = excitation_;
  if (out->response.rows() != F_ || out->response.cols() != n_) out->response.resize(F_, n_);
  if (out->ratio.rows() != F_ || out->ratio.cols() != n_) out->ratio.resize(F_, n_);
}

Eigen::VectorXcd ClosedLoopEngine::SolveAt(int k, const Setting& setting) const {
  const auto Gk = G_.Matrix(k);
  Eigen::MatrixXcd M(n_, n_);
  for (int b = 0; b < n_; ++b) {
    const Complex cb = setting.eigen ? setting.c[k] * (setting.scale ? setting.scale[b] : 1.0)
                                     : setting.c[k + static_cast<size_t>(b) * F_];
    M.col(b) = Gk.col(b) * cb;
  }
  M.diagonal().array() += 1.0;
  Eigen::PartialPivLU<Eigen::MatrixXcd> lu(M);
  if (internal::HasUnusablePivot(lu)) {
    throw std::runtime_error(
        fmt::format("ClosedLoopEngine: I + G·C is singular at {:.6g} Hz.", grid_[k] / lti::kTwoPi));
  }
  Eigen::VectorXcd T = lu.solve(Gk.col(excitation_));
  if (!(std::abs(T[excitation_]) > 0.0)) {
    throw std::runtime_error(
        fmt::format("ClosedLoopEngine: x_{} is 0 at {:.6g} Hz; the ratios have no value there.",
                    excitation_ + 1, grid_[k] / lti::kTwoPi));
  }
  return T;
}

void ClosedLoopEngine::SolveByLu(int k, const Setting& setting) const {
  Transmissibility* out = setting.out;
  const Eigen::VectorXcd T = SolveAt(k, setting);
  out->response.row(k) = T.transpose();
  out->ratio.row(k) = T.transpose() / T[excitation_];
  out->ratio(k, excitation_) = 1.0;
}

bool ClosedLoopEngine::HasZero(const std::complex<double>* c, int k0, int k1) const {
  for (int a = 0; a < n_; ++a)
    for (int k = k0; k < k1; ++k)
      if (c[k + static_cast<size_t>(a) * F_] == std::complex<double>(0.0, 0.0)) return true;
  return false;
}

void ClosedLoopEngine::EvaluateBlock(const Setting* settings, int count) const {
  Workspace& ws = ThreadWorkspace();
  ws.Reserve(n_);
  for (int s = 0; s < count; ++s) PrepareOutput(settings[s].out);
  const double tau2 = options_.min_pivot_ratio * options_.min_pivot_ratio;
  // Chunk-major order: one chunk of the cached plant data serves every setting of the block
  // while it is in cache.
  for (int k0 = 0; k0 < F_; k0 += kChunk) {
    const int k1 = std::min(F_, k0 + kChunk);
    for (int s = 0; s < count; ++s) {
      const Setting& set = settings[s];
      const double* c = reinterpret_cast<const double*>(set.c);
      double* t = reinterpret_cast<double*>(set.out->response.data());
      double* q = reinterpret_cast<double*>(set.out->ratio.data());
      if (const Eigenstructure* e = set.eigen) {
        kernels::IdenticalKernel(n_, F_, excitation_, k0, k1, e->lam_re.data(), e->lam_im.data(),
                                 e->p_re.data(), e->p_im.data(), c, ws.c.data(), ws.d.data(),
                                 ws.e.data(), ws.f.data(), t, q);
      } else {
        (symmetric_ && !HasZero(set.c, k0, k1) ? kernels::SymmetricKernel : kernels::PerCellKernel)(
            n_, F_, excitation_, k0, k1, tau2, g_re_.data(), g_im_.data(), c, ws.a.data(),
            ws.b.data(), ws.c.data(), ws.d.data(), ws.e.data(), ws.f.data(), ws.bad.data(), t, q);
        for (int k = 0; k < k1 - k0; ++k)
          if (ws.bad[k]) SolveByLu(k0 + k, set);
      }
    }
  }
  for (int s = 0; s < count; ++s) {
    const Setting& set = settings[s];
    if (set.eigen)
      for (int k : set.eigen->fallback) SolveByLu(k, set);
    for (int k = 0; k < F_; ++k) set.out->ratio(k, excitation_) = 1.0;
  }
}

void ClosedLoopEngine::EvaluateIdentical(const Eigen::VectorXcd& c, Transmissibility* out) const {
  if (c.size() != F_) {
    throw std::invalid_argument(fmt::format(
        "ClosedLoopEngine::EvaluateIdentical(): c must have {} entries (one per frequency); got "
        "{}.",
        F_, c.size()));
  }
  const Setting setting{&identical_, nullptr, c.data(), out};
  EvaluateBlock(&setting, 1);
}

void ClosedLoopEngine::EvaluatePerCell(const Eigen::MatrixXcd& c, Transmissibility* out) const {
  if (c.rows() != F_ || c.cols() != n_) {
    throw std::invalid_argument(fmt::format(
        "ClosedLoopEngine::EvaluatePerCell(): c must be {}×{} (frequencies × cells); got {}×{}.",
        F_, n_, c.rows(), c.cols()));
  }
  const Setting setting{nullptr, nullptr, c.data(), out};
  EvaluateBlock(&setting, 1);
}

void ClosedLoopEngine::Evaluate(const control::ControllerBank& bank, Transmissibility* out) const {
  Workspace& ws = ThreadWorkspace();
  Setting setting;
  std::shared_ptr<const Direction> keep;
  Route(bank, &ws.controller, &setting, &keep);
  setting.out = out;
  EvaluateBlock(&setting, 1);
}

void ClosedLoopEngine::EvaluateRatio(const control::ControllerBank& bank, int k,
                                     Eigen::VectorXcd* ratio) const {
  if (k < 0 || k >= n_) {
    throw std::invalid_argument(
        fmt::format("ClosedLoopEngine::EvaluateRatio(): the sensor must be a cell in 1…{}; got {}.",
                    n_, k + 1));
  }
  if (ratio->size() != F_) ratio->resize(F_);
  Workspace& ws = ThreadWorkspace();
  Setting setting;
  std::shared_ptr<const Direction> keep;
  Route(bank, &ws.controller, &setting, &keep);
  if (!setting.eigen) {
    setting.out = &ws.transmissibility;
    EvaluateBlock(&setting, 1);
    *ratio = ws.transmissibility.ratio.col(k);
    return;
  }
  if (k == excitation_) {
    ratio->setOnes();
    return;
  }
  const Eigenstructure& e = *setting.eigen;
  const double* c = reinterpret_cast<const double*>(ws.controller.data());
  double* out = reinterpret_cast<double*>(ratio->data());
  for (int k0 = 0; k0 < F_; k0 += kChunk) {
    kernels::IdenticalRatioKernel(n_, F_, excitation_, k, k0, std::min(F_, k0 + kChunk),
                                  e.lam_re.data(), e.lam_im.data(), e.p_re.data(), e.p_im.data(), c,
                                  out);
  }
  for (int f : e.fallback) {
    const Eigen::VectorXcd T = SolveAt(f, setting);
    (*ratio)(f) = T[k] / T[excitation_];
  }
}

void ClosedLoopEngine::EvaluateMany(const std::vector<control::ControllerBank>& banks,
                                    std::vector<Transmissibility>* out, int threads) const {
  const int count = static_cast<int>(banks.size());
  out->resize(banks.size());
  const int blocks = (count + kSettingsPerBlock - 1) / kSettingsPerBlock;
  const int use = threads > 0 ? threads : omp_get_max_threads();
  // Exceptions must not leave an OpenMP region; the first one is kept and rethrown.
  std::mutex error_mutex;  // not `omp critical`: see RunSweep (sweep.cc)
  std::exception_ptr error;
#pragma omp parallel for num_threads(use) schedule(dynamic, 1)
  for (int b = 0; b < blocks; ++b) {
    try {
      Workspace& ws = ThreadWorkspace();
      const int first = b * kSettingsPerBlock;
      const int size = std::min(kSettingsPerBlock, count - first);
      if (static_cast<int>(ws.block_controllers.size()) < size) ws.block_controllers.resize(size);
      Setting settings[kSettingsPerBlock];
      std::shared_ptr<const Direction> keep[kSettingsPerBlock];
      for (int s = 0; s < size; ++s) {
        Route(banks[first + s], &ws.block_controllers[s], &settings[s], &keep[s]);
        settings[s].out = &(*out)[first + s];
      }
      EvaluateBlock(settings, size);
    } catch (...) {
      const std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
}

std::vector<Transmissibility> ClosedLoopEngine::EvaluateMany(
    const std::vector<control::ControllerBank>& banks, int threads) const {
  std::vector<Transmissibility> out;
  EvaluateMany(banks, &out, threads);
  return out;
}

}  // namespace metabeam::analysis
