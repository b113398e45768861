#include "metabeam/digital/loop_kernel.h"

// The SIMD helpers below pass 32-byte vectors by value; they are inlined into every clone of
// the stepping kernels, so no such vector crosses a call and the ABI note does not apply.
#pragma GCC diagnostic ignored "-Wpsabi"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <optional>
#include <stdexcept>

namespace metabeam::digital {
namespace {

// One block of the decoupled form, before packing.
struct Block {
  Eigen::MatrixXd Phi;    // s×s
  Eigen::MatrixXd Gamma;  // s×n
  Eigen::MatrixXd C;      // n×s
  // A mode's Γ is rank one, Γ = dir · weightsᵀ: the mode sees the scalar weightsᵀ u.
  bool rank_one = false;
  Eigen::Vector2d dir = Eigen::Vector2d::Zero();
  Eigen::VectorXd weights;
};

// The continuous data of the loop block around a modal core with static input filters and
// SISO output filters; empty optional when the plant does not have that shape.
struct StructuredLoop {
  lti::ModalStateSpace core;       // actuators (with their gains) → core sensor outputs
  std::vector<lti::StateSpace> h;  // output filter per sensor (possibly 0 states)
};

std::optional<StructuredLoop> Structure(const lti::Plant& plant) {
  if (!plant.modal()) return std::nullopt;
  const lti::ModalStateSpace& m = *plant.modal();
  const auto& roles = plant.roles();
  const int n = plant.num_cells(), N = m.num_modes();
  Eigen::VectorXd k = Eigen::VectorXd::Ones(n);
  std::vector<lti::StateSpace> h;
  if (plant.filters()) {
    const lti::ChannelFilters& f = *plant.filters();
    for (int j = 0; j < n && !f.inputs.empty(); ++j) {
      const lti::StateSpace& g = f.inputs[roles.actuators[j]];
      if (g.num_states() != 0) return std::nullopt;
      k(j) = g.D()(0, 0);
    }
    for (int i = 0; i < n && !f.outputs.empty(); ++i) h.push_back(f.outputs[roles.sensors[i]]);
  }
  Eigen::MatrixXd b(n, N), c(n, N), v(n, N), D(n, n);
  for (int j = 0; j < n; ++j) b.row(j) = k(j) * m.b().row(roles.actuators[j]);
  for (int i = 0; i < n; ++i) {
    c.row(i) = m.c().row(roles.sensors[i]);
    v.row(i) = m.v().row(roles.sensors[i]);
    for (int j = 0; j < n; ++j) D(i, j) = m.D()(roles.sensors[i], roles.actuators[j]) * k(j);
  }
  if (h.empty()) {
    for (int i = 0; i < n; ++i) {
      h.emplace_back(Eigen::MatrixXd(0, 0), Eigen::MatrixXd(0, 1), Eigen::MatrixXd(1, 0),
                     Eigen::MatrixXd::Ones(1, 1));
    }
  }
  return StructuredLoop{lti::ModalStateSpace(m.omega(), m.zeta(), b, c, v, D), std::move(h)};
}

// X with A_f X − X A_r + B_f C_r = 0 for one filter (s states) and one mode (2 states), by
// the Kronecker form (I₂ ⊗ A_f − A_rᵀ ⊗ I_s) vec X = −vec(B_f C_r). Returns false when the
// system is singular or badly conditioned (a filter pole on a mode's pole).
bool SolveSylvester(const Eigen::MatrixXd& Af, const Eigen::MatrixXd& Bf, const Eigen::Matrix2d& Ar,
                    const Eigen::RowVector2d& Cr, Eigen::MatrixXd* X) {
  const int s = static_cast<int>(Af.rows());
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(2 * s, 2 * s);
  for (int col = 0; col < 2; ++col) {
    K.block(col * s, col * s, s, s) += Af;
    for (int row = 0; row < 2; ++row) {
      K.block(col * s, row * s, s, s) -= Ar(row, col) * Eigen::MatrixXd::Identity(s, s);
    }
  }
  const Eigen::MatrixXd rhs = -(Bf * Cr);
  const Eigen::VectorXd r = Eigen::Map<const Eigen::VectorXd>(rhs.data(), 2 * s);
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(K);
  if (lu.rank() < 2 * s || lu.rcond() < 1e-12) return false;
  const Eigen::VectorXd x = lu.solve(r);
  *X = Eigen::Map<const Eigen::MatrixXd>(x.data(), s, 2);
  return true;
}

bool Decouple(const StructuredLoop& L, double fs_hz, std::vector<Block>* blocks,
              Eigen::MatrixXd* D) {
  const lti::ModalStateSpace& m = L.core;
  const int n = m.num_outputs(), N = m.num_modes();
  const DiscreteStateSpace modes = DiscretizeZoh(m, fs_hz);
  // Continuous core: x' = A x + B u, p = Cc x + Dc u (p: the filters' inputs).
  const lti::StateSpace core = m.ToStateSpace();
  Eigen::MatrixXd Cy = Eigen::MatrixXd::Zero(n, 2 * N);  // sensor rows on the modal states
  *D = Eigen::MatrixXd::Zero(n, n);
  std::vector<Block> filters;
  for (int i = 0; i < n; ++i) {
    const lti::StateSpace& h = L.h[i];
    const double dh = h.D()(0, 0);
    Cy.row(i) += dh * core.C().row(i);
    D->row(i) = dh * core.D().row(i);
    const int s = h.num_states();
    if (s == 0) continue;
    Eigen::MatrixXd X(s, 2 * N);
    for (int r = 0; r < N; ++r) {
      Eigen::MatrixXd Xr;
      const Eigen::Matrix2d Ar = core.A().block<2, 2>(2 * r, 2 * r);
      const Eigen::RowVector2d Cr = core.C().block<1, 2>(i, 2 * r);
      if (!SolveSylvester(h.A(), h.B(), Ar, Cr, &Xr)) return false;
      X.middleCols(2 * r, 2) = Xr;
    }
    // z̃' = A_f z̃ + (B_f Dc_i − X B) u;  y_i = C_f z̃ + (C_f X + D_f Cc_i) x + D_f Dc_i u.
    const Eigen::MatrixXd Bt = h.B() * core.D().row(i) - X * core.B();
    Cy.row(i) += h.C() * X;
    const DiscreteStateSpace zf = DiscretizeZoh(
        lti::StateSpace(h.A(), Bt, Eigen::MatrixXd::Zero(1, s), Eigen::MatrixXd::Zero(1, n)),
        fs_hz);
    Block b;
    b.Phi = zf.Phi;
    b.Gamma = zf.Gamma;
    b.C = Eigen::MatrixXd::Zero(n, s);
    b.C.row(i) = h.C();
    filters.push_back(std::move(b));
  }
  for (int r = 0; r < N; ++r) {
    Block b;
    b.Phi = modes.Phi.block(2 * r, 2 * r, 2, 2);
    b.Gamma = modes.Gamma.middleRows(2 * r, 2);
    b.C = Cy.middleCols(2 * r, 2);
    // Γ_r = A_r⁻¹(Φ_r − I)[0; 1] b_rᵀ: its direction from the largest input weight.
    Eigen::Index j = 0;
    m.b().col(r).cwiseAbs().maxCoeff(&j);
    if (m.b()(j, r) != 0.0) {
      b.rank_one = true;
      b.weights = m.b().col(r);
      b.dir = b.Gamma.col(j) / m.b()(j, r);
      b.Gamma = b.dir * b.weights.transpose();
    }
    blocks->push_back(std::move(b));
  }
  for (Block& b : filters) blocks->push_back(std::move(b));
  return true;
}

// The stepping kernels work on four doubles at a time (GCC/Clang vector extensions) and are
// compiled twice, for AVX and for the baseline, chosen at load time. Neither contracts
// multiply-adds, so both give the same bits. Every array they touch is padded to whole
// vectors.
// Under ThreadSanitizer they are compiled once: it instruments the clones' resolver, which the
// loader runs before the sanitizer's runtime is set up (a crash at load time).
#if defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define METABEAM_NO_CLONES
#endif
#endif
#if defined(__SANITIZE_THREAD__)
#define METABEAM_NO_CLONES
#endif
#if defined(METABEAM_NO_CLONES)
#define METABEAM_STEP_CLONES
#else
#define METABEAM_STEP_CLONES __attribute__((target_clones("avx", "default")))
#endif

typedef double V4 __attribute__((vector_size(32), aligned(8)));

#if defined(__clang__)
// Clang refuses every call that passes a V4 by value in the baseline clone ("AVX vector return
// ... changes the ABI"), at any optimization level and even for always_inline functions, so
// there the helpers are macros and no call is made.
#define Load(p) (V4{(p)[0], (p)[1], (p)[2], (p)[3]})
#define Store(p, v)                                  \
  do {                                               \
    const V4 metabeam_store_v = (v);                 \
    std::memcpy((p), &metabeam_store_v, sizeof(V4)); \
  } while (false)
#define Splat(a) (V4{(a), (a), (a), (a)})
#else
inline V4 Load(const double* p) {
  V4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void Store(double* p, V4 v) { std::memcpy(p, &v, sizeof v); }
inline V4 Splat(double a) { return V4{a, a, a, a}; }
#endif

// y[i0…i0+8) = Σ_s C[i, s] x[s] + Σ_j D[i, j] u[j] for one chunk of 8 cells (C, D column-major
// with columns of P ≥ i0 + 8 entries).
METABEAM_STEP_CLONES
void OutputChunk8(const double* c_cm, const double* d_cm, int N, int n, int P, int i0,
                  bool feedthrough, const double* x, const double* u_prev, double* out) {
  // Four partial sums over the states (eight accumulators) keep the add chains short.
  V4 a0 = {}, a1 = {}, b0 = {}, b1 = {}, c0 = {}, c1 = {}, e0 = {}, e1 = {};
  int s = 0;
  for (; s + 3 < N; s += 4) {
    const double* c = c_cm + static_cast<size_t>(s) * P + i0;
    const V4 x0 = Splat(x[s]), x1 = Splat(x[s + 1]), x2 = Splat(x[s + 2]), x3 = Splat(x[s + 3]);
    a0 += Load(c) * x0;
    a1 += Load(c + 4) * x0;
    b0 += Load(c + P) * x1;
    b1 += Load(c + P + 4) * x1;
    c0 += Load(c + 2 * P) * x2;
    c1 += Load(c + 2 * P + 4) * x2;
    e0 += Load(c + 3 * P) * x3;
    e1 += Load(c + 3 * P + 4) * x3;
  }
  for (; s < N; ++s) {
    const double* c = c_cm + static_cast<size_t>(s) * P + i0;
    a0 += Load(c) * Splat(x[s]);
    a1 += Load(c + 4) * Splat(x[s]);
  }
  if (feedthrough) {
    for (int j = 0; j < n; ++j) {
      const double* d = d_cm + static_cast<size_t>(j) * P + i0;
      b0 += Load(d) * Splat(u_prev[j]);
      b1 += Load(d + 4) * Splat(u_prev[j]);
    }
  }
  a0 += c0;
  a1 += c1;
  b0 += e0;
  b1 += e1;
  Store(out, a0 + b0);
  Store(out + 4, a1 + b1);
}

// The modes (M4 a multiple of 4): f = Wᵀ u, then (a, b) ← Φ_r (a, b) + dir_r f_r.
METABEAM_STEP_CLONES
void AdvanceModes(const double* p00, const double* p01, const double* p10, const double* p11,
                  const double* d0, const double* d1, const double* w_cm, int M4, int n,
                  const double* u, double* a, double* b) {
  for (int r = 0; r < M4; r += 4) {
    V4 f = {};
    for (int j = 0; j < n; ++j) f += Load(w_cm + static_cast<size_t>(j) * M4 + r) * Splat(u[j]);
    const V4 x0 = Load(a + r), x1 = Load(b + r);
    Store(a + r, Load(p00 + r) * x0 + Load(p01 + r) * x1 + Load(d0 + r) * f);
    Store(b + r, Load(p10 + r) * x0 + Load(p11 + r) * x1 + Load(d1 + r) * f);
  }
}

// Other pairs (F4 a multiple of 4), split storage: (a, b) ← Φ (a, b).
METABEAM_STEP_CLONES
void AdvancePairs(const double* p00, const double* p01, const double* p10, const double* p11,
                  int F4, double* a, double* b) {
  for (int r = 0; r < F4; r += 4) {
    const V4 x0 = Load(a + r), x1 = Load(b + r);
    Store(a + r, Load(p00 + r) * x0 + Load(p01 + r) * x1);
    Store(b + r, Load(p10 + r) * x0 + Load(p11 + r) * x1);
  }
}

// x[s] += Σ_j Γ[s, j] u[j] (Γ column-major, NB a multiple of 4), 8 states at a time in
// registers.
METABEAM_STEP_CLONES
void AddHeldInput(const double* gamma_cm, int NB, int n, const double* u, double* x) {
  int s0 = 0;
  for (; s0 + 8 <= NB; s0 += 8) {
    V4 t0 = Load(x + s0), t1 = Load(x + s0 + 4);
    for (int j = 0; j < n; ++j) {
      const double* g = gamma_cm + static_cast<size_t>(j) * NB + s0;
      const V4 uj = Splat(u[j]);
      t0 += Load(g) * uj;
      t1 += Load(g + 4) * uj;
    }
    Store(x + s0, t0);
    Store(x + s0 + 4, t1);
  }
  for (; s0 < NB; s0 += 4) {
    V4 t = Load(x + s0);
    for (int j = 0; j < n; ++j)
      t += Load(gamma_cm + static_cast<size_t>(j) * NB + s0) * Splat(u[j]);
    Store(x + s0, t);
  }
}

int RoundUp4(int v) { return (v + 3) / 4 * 4; }

}  // namespace

LoopKernel LoopKernel::Build(const lti::Plant& plant, double fs_hz) {
  if (!(fs_hz > 0.0) || !std::isfinite(fs_hz)) {
    throw std::invalid_argument(fmt::format("LoopKernel: fs_hz must be > 0; got {}.", fs_hz));
  }
  const int n = plant.num_cells();
  std::vector<Block> blocks;
  Eigen::MatrixXd D;
  bool decoupled = false;
  if (const auto s = Structure(plant)) decoupled = Decouple(*s, fs_hz, &blocks, &D);
  if (!decoupled) {
    blocks.clear();
    const DiscreteStateSpace d = DiscretizeZoh(plant.LoopModel(), fs_hz);
    Block dense;
    dense.Phi = d.Phi;
    dense.Gamma = d.Gamma;
    dense.C = d.C;
    blocks.push_back(std::move(dense));
    D = d.D;
  }
  // Rank-one pairs (modes) first, then the other pairs, then the rest in their order.
  std::stable_partition(blocks.begin(), blocks.end(),
                        [](const Block& b) { return b.Phi.rows() == 2; });
  std::stable_partition(blocks.begin(), blocks.end(), [](const Block& b) { return b.rank_one; });
  LoopKernel k;
  k.fs_hz_ = fs_hz;
  k.decoupled_ = decoupled;
  int N = 0;
  for (const Block& b : blocks) N += static_cast<int>(b.Phi.rows());
  k.Gamma_.resize(N, n);
  k.C_.resize(n, N);
  k.D_ = D;
  int offset = 0;
  for (const Block& b : blocks) {
    const int s = static_cast<int>(b.Phi.rows());
    if (s == 2 && offset == 2 * k.num_pairs_) ++k.num_pairs_;
    if (b.rank_one && offset == 2 * k.num_rank_one_) ++k.num_rank_one_;
    k.block_sizes_.push_back(s);
    k.block_offsets_.push_back(offset);
    k.phi_offsets_.push_back(static_cast<int>(k.phi_.size()));
    for (int r = 0; r < s; ++r)
      for (int c = 0; c < s; ++c) k.phi_.push_back(b.Phi(r, c));
    k.Gamma_.middleRows(offset, s) = b.Gamma;
    k.C_.middleCols(offset, s) = b.C;
    if (s > 2) k.scratch_size_ = std::max(k.scratch_size_, s);
    offset += s;
  }
  // The stepping layout, each group padded to whole vectors of 4 with states that stay 0:
  // the modes' first components, then their second ones (M4 each), the remaining blocks (R4),
  // then the other pairs' first and second components (F4 each). `order[t]` is the
  // block-order state at stepping position t, or −1 for padding.
  const int M = k.num_rank_one_, F = k.num_pairs_ - M;
  const int M4 = RoundUp4(M), F4 = RoundUp4(F), R = N - 2 * (M + F), R4 = RoundUp4(R);
  k.m4_ = M4;
  k.f4_ = F4;
  k.rest_offset_ = 2 * M4;
  k.pair_offset_ = 2 * M4 + R4;
  k.state_size_ = k.pair_offset_ + 2 * F4;
  std::vector<int> order(k.state_size_, -1);
  for (int b = 0; b < M; ++b) {
    order[b] = 2 * b;
    order[M4 + b] = 2 * b + 1;
  }
  for (int t = 0; t < R; ++t) order[k.rest_offset_ + t] = 2 * (M + F) + t;
  for (int b = 0; b < F; ++b) {
    order[k.pair_offset_ + b] = 2 * (M + b);
    order[k.pair_offset_ + F4 + b] = 2 * (M + b) + 1;
  }
  // The pairs' entries: M4 for the modes, then F4 for the other pairs.
  {
    std::vector<double> fresh[4];
    for (int e = 0; e < 4; ++e) fresh[e].assign(M4 + F4, 0.0);
    for (int b = 0; b < k.num_pairs_; ++b) {
      const double* q = &k.phi_[k.phi_offsets_[b]];
      const int t = b < M ? b : M4 + (b - M);
      for (int e = 0; e < 4; ++e) fresh[e][t] = q[e];
    }
    k.p00_ = fresh[0];
    k.p01_ = fresh[1];
    k.p10_ = fresh[2];
    k.p11_ = fresh[3];
  }
  k.dir0_.assign(M4, 0.0);
  k.dir1_.assign(M4, 0.0);
  k.weights_cm_.assign(static_cast<size_t>(M4) * n, 0.0);
  for (int b = 0; b < M; ++b) {
    k.dir0_[b] = blocks[b].dir(0);
    k.dir1_[b] = blocks[b].dir(1);
    for (int j = 0; j < n; ++j)
      k.weights_cm_[static_cast<size_t>(j) * M4 + b] = blocks[b].weights(j);
  }
  const int NB = k.state_size_ - 2 * M4;  // states with a dense Γ
  k.gamma_cm_.assign(static_cast<size_t>(NB) * n, 0.0);
  for (int j = 0; j < n; ++j) {
    for (int t = 0; t < NB; ++t) {
      const int src = order[2 * M4 + t];
      if (src >= 0) k.gamma_cm_[static_cast<size_t>(j) * NB + t] = k.Gamma_(src, j);
    }
  }
  // C and D column by column, each column padded to a multiple of 8 cells.
  k.padded_cells_ = (n + 7) / 8 * 8;
  const int P = k.padded_cells_;
  k.c_cm_.assign(static_cast<size_t>(k.state_size_) * P, 0.0);
  k.d_cm_.assign(static_cast<size_t>(n) * P, 0.0);
  for (int t = 0; t < k.state_size_; ++t) {
    if (order[t] < 0) continue;
    for (int i = 0; i < n; ++i) k.c_cm_[static_cast<size_t>(t) * P + i] = k.C_(i, order[t]);
  }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) k.d_cm_[static_cast<size_t>(j) * P + i] = k.D_(i, j);
  k.has_feedthrough_ = k.D_.cwiseAbs().maxCoeff() > 0.0;
  // Pairs that feed one sensor only (the electrical filters) are added to it one by one
  // rather than through the dense columns.
  k.dense_states_ = k.state_size_;
  if (F > 0) {
    bool single = true;
    std::vector<int> row(F4, 0);
    std::vector<double> c0(F4, 0.0), c1(F4, 0.0);
    for (int b = 0; b < F && single; ++b) {
      int found = -1;
      for (int i = 0; i < n; ++i) {
        const double a = k.C_(i, order[k.pair_offset_ + b]),
                     c = k.C_(i, order[k.pair_offset_ + F4 + b]);
        if (a == 0.0 && c == 0.0) continue;
        if (found >= 0) single = false;
        found = i;
        c0[b] = a;
        c1[b] = c;
      }
      row[b] = std::max(found, 0);
    }
    if (single) {
      k.dense_states_ = k.pair_offset_;
      k.pair_row_ = row;
      k.pair_c0_ = c0;
      k.pair_c1_ = c1;
    }
  }
  return k;
}

Eigen::MatrixXd LoopKernel::Phi() const {
  const int N = num_states();
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(N, N);
  for (size_t b = 0; b < block_sizes_.size(); ++b) {
    const int s = block_sizes_[b], o = block_offsets_[b];
    for (int r = 0; r < s; ++r)
      for (int c = 0; c < s; ++c) P(o + r, o + c) = phi_[phi_offsets_[b] + r * s + c];
  }
  return P;
}

Eigen::MatrixXcd LoopKernel::Response(double omega) const {
  const int n = num_cells();
  const std::complex<double> z = std::polar(1.0, omega / fs_hz_);
  Eigen::MatrixXcd G = D_.cast<std::complex<double>>() / z;
  for (size_t b = 0; b < block_sizes_.size(); ++b) {
    const int s = block_sizes_[b], o = block_offsets_[b];
    const double* p = &phi_[phi_offsets_[b]];
    if (s == 2) {
      // (zI − Φ_b)⁻¹ in closed form.
      const std::complex<double> a = z - p[0], bb = -p[1], c = -p[2], d = z - p[3];
      const std::complex<double> inv_det = 1.0 / (a * d - bb * c);
      for (int j = 0; j < n; ++j) {
        const double g0 = Gamma_(o, j), g1 = Gamma_(o + 1, j);
        const std::complex<double> x0 = (d * g0 - bb * g1) * inv_det;
        const std::complex<double> x1 = (a * g1 - c * g0) * inv_det;
        for (int i = 0; i < n; ++i) G(i, j) += C_(i, o) * x0 + C_(i, o + 1) * x1;
      }
    } else if (s == 1) {
      const std::complex<double> inv = 1.0 / (z - p[0]);
      for (int j = 0; j < n; ++j) {
        const std::complex<double> x0 = Gamma_(o, j) * inv;
        for (int i = 0; i < n; ++i) G(i, j) += C_(i, o) * x0;
      }
    } else {
      Eigen::MatrixXcd M(s, s);
      for (int r = 0; r < s; ++r)
        for (int c = 0; c < s; ++c) M(r, c) = -p[r * s + c];
      M.diagonal().array() += z;
      const Eigen::MatrixXcd X =
          M.partialPivLu().solve(Gamma_.middleRows(o, s).cast<std::complex<double>>());
      G += C_.middleCols(o, s).cast<std::complex<double>>() * X;
    }
  }
  return G;
}

void LoopKernel::Output(const double* x, const double* u_prev, double* y) const {
  const int n = num_cells(), P = padded_cells_;
  for (int i0 = 0; i0 < P; i0 += 8) {
    OutputChunk8(c_cm_.data(), d_cm_.data(), dense_states_, n, P, i0, has_feedthrough_, x, u_prev,
                 y + i0);
  }
  const int F = static_cast<int>(pair_row_.size());
  const double* a = x + pair_offset_;
  const double* b = a + f4_;
  for (int p = 0; p < F; ++p) y[pair_row_[p]] += pair_c0_[p] * a[p] + pair_c1_[p] * b[p];
}

void LoopKernel::Advance(double* x, const double* u, double* work) const {
  const int n = num_cells(), M4 = m4_, F4 = f4_, np = num_pairs_;
  AdvanceModes(p00_.data(), p01_.data(), p10_.data(), p11_.data(), dir0_.data(), dir1_.data(),
               weights_cm_.data(), M4, n, u, x, x + M4);
  AdvancePairs(p00_.data() + M4, p01_.data() + M4, p10_.data() + M4, p11_.data() + M4, F4,
               x + pair_offset_, x + pair_offset_ + F4);
  // The remaining blocks, in their order, after the modes.
  const int shift = rest_offset_ - 2 * np;
  for (size_t b = np; b < block_sizes_.size(); ++b) {
    const int s = block_sizes_[b], o = block_offsets_[b] + shift;
    const double* q = &phi_[phi_offsets_[b]];
    if (s == 1) {
      x[o] *= q[0];
    } else if (s == 2) {
      const double x0 = x[o], x1 = x[o + 1];
      x[o] = q[0] * x0 + q[1] * x1;
      x[o + 1] = q[2] * x0 + q[3] * x1;
    } else {
      for (int r = 0; r < s; ++r) {
        double acc = 0.0;
        for (int c = 0; c < s; ++c) acc += q[r * s + c] * x[o + c];
        work[r] = acc;
      }
      for (int r = 0; r < s; ++r) x[o + r] = work[r];
    }
  }
  AddHeldInput(gamma_cm_.data(), state_size_ - 2 * M4, n, u, x + 2 * M4);
}

}  // namespace metabeam::digital
