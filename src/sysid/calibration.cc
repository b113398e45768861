#include "metabeam/sysid/calibration.h"

#include <ceres/ceres.h>
#include <fmt/format.h>
#include <omp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <numbers>
#include <set>
#include <stdexcept>

#include "sysid/internal/calibration_internal.h"

namespace metabeam::sysid {

using internal::FileValue;
using internal::Group;
using internal::Groups;
using internal::kMm;
using internal::kNaN;
using internal::ScaleOf;
using internal::ToValue;
using internal::ToX;

namespace {

// The model that both stages evaluate: the beam model with the parameters set, its twin built.
class Model {
 public:
  Model(beam::BeamSpec base, std::vector<CalibrationParameter> parameters)
      : base_(std::move(base)), parameters_(std::move(parameters)) {}

  int size() const { return static_cast<int>(parameters_.size()); }
  const std::vector<CalibrationParameter>& parameters() const { return parameters_; }

  Eigen::VectorXd Values(const double* x) const {
    Eigen::VectorXd v(size());
    for (int k = 0; k < size(); ++k) v[k] = ToValue(parameters_[k], x[k]);
    return v;
  }
  beam::BeamSpec Spec(const double* x) const {
    return ApplyParameters(base_, parameters_, Values(x));
  }
  // The twin at x, or nothing if the parameters make the model invalid.
  std::optional<beam::Twin> Build(const double* x) const {
    ++evaluations_;
    try {
      return beam::BuildTwin(Spec(x));
    } catch (const std::exception&) {
      return std::nullopt;
    }
  }
  long evaluations() const { return evaluations_.load(); }

  // The step of parameter k at x for central differences, inside the bounds: (x_minus, x_plus).
  std::pair<double, double> Step(int k, double x, double step, double lower_x,
                                 double upper_x) const {
    double lo = x - step, hi = x + step;
    if (hi > upper_x) {
      hi = x;
      lo = x - step;
    } else if (lo < lower_x) {
      lo = x;
      hi = x + step;
    }
    (void)k;
    return {lo, hi};
  }

 private:
  beam::BeamSpec base_;
  std::vector<CalibrationParameter> parameters_;
  mutable std::atomic<long> evaluations_{0};
};

// A cost function whose residuals are r(x) from `fill`. Its Jacobian: the columns marked
// `numeric` by central differences (in parallel), the others as `fill` writes them when given a
// Jacobian (row-major, N × p) to fill.
class CentralDifferenceCost : public ceres::CostFunction {
 public:
  using Fill = std::function<bool(const double* x, double* r, double* J)>;
  CentralDifferenceCost(int residuals, const Model& model, Fill fill, std::vector<bool> numeric,
                        double step, Eigen::VectorXd lower_x, Eigen::VectorXd upper_x)
      : model_(model),
        fill_(std::move(fill)),
        numeric_(std::move(numeric)),
        step_(step),
        lower_(std::move(lower_x)),
        upper_(std::move(upper_x)) {
    set_num_residuals(residuals);
    mutable_parameter_block_sizes()->push_back(model.size());
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const int p = model_.size(), N = num_residuals();
    const double* x = parameters[0];
    double* J = jacobians ? jacobians[0] : nullptr;
    if (J) std::fill(J, J + static_cast<size_t>(N) * p, 0.0);
    if (!fill_(x, residuals, J)) return false;
    if (!J) return true;
    std::vector<int> columns;
    for (int k = 0; k < p; ++k)
      if (numeric_[k]) columns.push_back(k);
    std::atomic<bool> ok{true};
    const int count = static_cast<int>(columns.size());
#pragma omp parallel for schedule(dynamic, 1)
    for (int c = 0; c < count; ++c) {
      if (!ok) continue;
      const int k = columns[c];
      std::vector<double> xs(x, x + p), r_lo(N), r_hi(N);
      const auto [lo, hi] = model_.Step(k, x[k], step_, lower_[k], upper_[k]);
      xs[k] = lo;
      const bool ok_lo = lo == x[k] ? (std::copy(residuals, residuals + N, r_lo.begin()), true)
                                    : fill_(xs.data(), r_lo.data(), nullptr);
      xs[k] = hi;
      const bool ok_hi = hi == x[k] ? (std::copy(residuals, residuals + N, r_hi.begin()), true)
                                    : fill_(xs.data(), r_hi.data(), nullptr);
      if (!ok_lo || !ok_hi) {
        ok = false;
        continue;
      }
      const double h = hi - lo;
      for (int i = 0; i < N; ++i) J[static_cast<size_t>(i) * p + k] = (r_hi[i] - r_lo[i]) / h;
    }
    return ok;
  }

 private:
  const Model& model_;
  Fill fill_;
  std::vector<bool> numeric_;
  double step_;
  Eigen::VectorXd lower_, upper_;
};

class Progress : public ceres::IterationCallback {
 public:
  explicit Progress(std::string stage) : stage_(std::move(stage)) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    std::fprintf(stderr, "calibrate: %s iteration %d: cost %.6g, step %s\n", stage_.c_str(),
                 s.iteration, s.cost, s.step_is_successful ? "taken" : "rejected");
    return ceres::SOLVER_CONTINUE;
  }

 private:
  std::string stage_;
};

ceres::Solver::Options SolverOptions(const CalibrationOptions& options) {
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  o.max_num_iterations = options.max_iterations;
  o.function_tolerance = 1e-12;
  o.gradient_tolerance = 1e-14;
  o.parameter_tolerance = 1e-12;
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  o.num_threads = 1;
  return o;
}

// The per-entry RMS of |ln(G/H)| over the grid.
Eigen::MatrixXd RmsLogError(const lti::FrequencyResponse& G, const lti::FrequencyResponse& H) {
  const int n = H.num_outputs(), m = H.num_inputs(), F = H.num_frequencies();
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(n, m);
  for (int k = 0; k < F; ++k)
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < n; ++i) sum(i, j) += std::norm(std::log(G(k, i, j) / H(k, i, j)));
  return (sum / F).cwiseSqrt();
}

// ±sd of a parameter in the solver's coordinate: % for a factor, mm for a position.
std::string SpreadText(const CalibrationParameter& p, double sd_x) {
  return p.log_scale ? fmt::format("±{:.2g} %", 100 * sd_x) : fmt::format("±{:.2g} mm", sd_x);
}

std::string CombinationText(const CalibrationParameter& a, const CalibrationParameter& b,
                            const Eigen::Matrix2d& cov_x) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov_x);
  const Eigen::Vector2d v = eig.eigenvectors().col(0);  // smallest variance
  const double sd = std::sqrt(std::max(eig.eigenvalues()[0], 0.0));
  const double k = v[1] / v[0];
  if (a.log_scale && b.log_scale) {
    return fmt::format("what the data determine is {} × {}^{:.3g}, to ±{:.2g} %", a.key, b.key, k,
                       100 * sd * std::abs(1.0 / v[0]));
  }
  return fmt::format(
      "what the data determine is the combination {} + {:.3g} × {} (in the solver's units: "
      "ln for factors, mm for positions), to ±{:.2g}",
      a.key, k, b.key, sd * std::abs(1.0 / v[0]));
}

}  // namespace

Eigen::ArrayXd CoherenceWeights(const lti::FrequencyResponse& coherence) {
  const int F = coherence.num_frequencies(), p = coherence.num_outputs(),
            m = coherence.num_inputs();
  Eigen::ArrayXd w(static_cast<Eigen::Index>(F) * p * m);
  Eigen::Index q = 0;
  const double full = kCoherenceFull / (1.0 - kCoherenceFull);
  for (int k = 0; k < F; ++k)
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < p; ++i) {
        const double g = coherence(k, i, j).real();
        if (!(g >= 0.0 && g <= 1.0)) {
          throw std::invalid_argument(fmt::format(
              "calibrate: the coherence of entry ({}, {}) at {:.6g} Hz is {}; coherence lies in "
              "[0, 1].",
              i + 1, j + 1, coherence.grid()[k] / (2 * std::numbers::pi), g));
        }
        w[q++] = g >= kCoherenceFull ? 1.0 : std::sqrt(g / (1.0 - g) / full);
      }
  return w;
}

CalibrationResult Calibrate(const beam::BeamSpec& start,
                            const std::vector<CalibrationParameter>& parameters,
                            const lti::FrequencyResponse& measured,
                            const CalibrationOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  const int n = start.num_cells();
  if (measured.num_outputs() != n || measured.num_inputs() != n) {
    throw std::invalid_argument(fmt::format(
        "calibrate: the measurement is {}×{} and the beam model has {} cells: it needs one "
        "sensor and one actuator per cell.",
        measured.num_outputs(), measured.num_inputs(), n));
  }
  if (parameters.empty()) throw std::invalid_argument("calibrate: no free parameters.");
  const int F = measured.num_frequencies();
  const Eigen::Index values = static_cast<Eigen::Index>(F) * n * n;
  if (options.weights.size() != 0 && options.weights.size() != values) {
    throw std::invalid_argument(fmt::format("calibrate: {} weights for {} measured values.",
                                            options.weights.size(), values));
  }
  if (options.weights.size() != 0 &&
      !(options.weights.isFinite().all() && (options.weights >= 0.0).all() &&
        (options.weights > 0.0).any())) {
    throw std::invalid_argument(
        "calibrate: the weights must be finite and ≥ 0, and not all 0 (a coherence of 0 "
        "everywhere leaves nothing to fit).");
  }
  const bool weighted = options.weights.size() != 0;
  for (int k = 0; k < F; ++k) {
    if (!measured.Matrix(k).allFinite() || (measured.Matrix(k).array().abs() == 0.0).any()) {
      throw std::invalid_argument(fmt::format(
          "calibrate: the measurement has a zero or non-finite entry at {:.6g} Hz: the log "
          "residual needs every entry nonzero.",
          measured.grid()[k] / (2 * std::numbers::pi)));
    }
  }
  const int threads = options.threads > 0 ? options.threads : omp_get_max_threads();
  const int saved_threads = omp_get_max_threads();
  omp_set_num_threads(threads);
  struct Restore {
    int t;
    ~Restore() { omp_set_num_threads(t); }
  } restore{saved_threads};

  beam::BeamSpec base = start;
  if (!base.modes.count) base.modes.count = beam::SelectedModeCount(start);
  const Model model(base, parameters);
  const int p = model.size();
  const lti::FrequencyGrid& grid = measured.grid();
  const Eigen::VectorXd f_hz = grid.hz();
  const std::pair<double, double> band{f_hz.minCoeff(), f_hz.maxCoeff()};

  Eigen::VectorXd lower_x(p), upper_x(p);
  for (int k = 0; k < p; ++k) {
    lower_x[k] = ToX(parameters[k], parameters[k].lower);
    upper_x[k] = ToX(parameters[k], parameters[k].upper);
  }
  std::vector<double> x(p, 0.0);

  CalibrationResult result;
  result.parameters = parameters;
  Eigen::VectorXd start_values(p);
  for (int k = 0; k < p; ++k) start_values[k] = parameters[k].start;
  result.start = start_values;

  const std::optional<beam::Twin> start_twin = model.Build(x.data());
  if (!start_twin) {
    beam::BuildTwin(base);  // throws the model's own error
    throw std::runtime_error("calibrate: the start model cannot be built.");
  }
  result.peaks = FindMeasuredPeaks(measured);
  result.pairs_start = PairModes(*start_twin, result.peaks, band);

  // Stage 1: the natural frequencies to the measured peaks.
  std::vector<int> modal;
  for (int k = 0; k < p; ++k)
    for (const Group& g : Groups())
      if (parameters[k].group == g.key && g.moves_modes) modal.push_back(k);
  if (options.modal_stage && !modal.empty()) {
    const std::vector<ModePair> pairs = result.pairs_start;
    if (pairs.size() < modal.size()) {
      result.warnings.push_back(fmt::format(
          "the modal first stage was skipped: {} model modes paired with measured peaks, fewer "
          "than the {} parameters that move the modes.",
          pairs.size(), modal.size()));
    } else {
      const int N = static_cast<int>(pairs.size());
      auto fill = [&](const double* xs, double* r, double*) {
        const std::optional<beam::Twin> twin = model.Build(xs);
        if (!twin) return false;
        for (int q = 0; q < N; ++q) {
          r[q] = std::log(twin->frequencies_hz(pairs[q].mode - 1) / pairs[q].measured_hz);
        }
        return true;
      };
      ceres::Problem problem;
      std::vector<bool> numeric_modal(p, false);
      for (int k : modal) numeric_modal[k] = true;
      auto* cost =
          new CentralDifferenceCost(N, model, fill, numeric_modal, options.step, lower_x, upper_x);
      problem.AddResidualBlock(cost, nullptr, x.data());
      for (int k = 0; k < p; ++k) {
        problem.SetParameterLowerBound(x.data(), k, lower_x[k]);
        problem.SetParameterUpperBound(x.data(), k, upper_x[k]);
      }
      std::vector<int> fixed;
      for (int k = 0; k < p; ++k)
        if (std::find(modal.begin(), modal.end(), k) == modal.end()) fixed.push_back(k);
      if (!fixed.empty()) problem.SetManifold(x.data(), new ceres::SubsetManifold(p, fixed));
      ceres::Solver::Options o = SolverOptions(options);
      Progress progress("modal stage");
      if (options.progress) o.callbacks.push_back(&progress);
      ceres::Solver::Summary summary;
      ceres::Solve(o, &problem, &summary);
      result.iterations_modal = static_cast<int>(summary.iterations.size()) - 1;
    }
  }

  // Stage 2: the FRF.
  const int N = 2 * F * n * n;
  // The columns with a closed form: a cell's coupling c_k scales row k and column k of G, so
  // ∂ln G_ij/∂ln c_k = δ_ik + δ_jk; a mode's damping enters only its own term of the modal sum,
  // ∂G_ij/∂ln ζ_r = S(ω) k_a c_ir b_jr · (−2jω_r ω ζ_r) h_r², h_r = 1/(ω_r² − ω² + 2jζ_rω_rω).
  std::vector<bool> numeric(p, true);
  for (int k = 0; k < p; ++k) {
    if (parameters[k].group == "cells.coupling" || parameters[k].group == "damping.modes")
      numeric[k] = false;
  }
  const Eigen::VectorXd& omega = grid.omega();
  auto fill = [&](const double* xs, double* r, double* J) {
    const std::optional<beam::Twin> twin = model.Build(xs);
    if (!twin) return false;
    const lti::FrequencyResponse G = twin->plant.LoopResponse(grid);
    size_t q = 0;
    for (int k = 0; k < F; ++k) {
      for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i) {
          const std::complex<double> ratio = G(k, i, j) / measured(k, i, j);
          if (!(std::isfinite(ratio.real()) && std::isfinite(ratio.imag()) && ratio != 0.0))
            return false;
          const std::complex<double> l = std::log(ratio);
          const double w = weighted ? options.weights[static_cast<Eigen::Index>(q / 2)] : 1.0;
          r[q++] = w * l.real();
          r[q++] = w * l.imag();
        }
      }
    }
    if (!J) return true;
    const Eigen::MatrixXd& c = twin->mechanical.c();
    const Eigen::MatrixXd& b = twin->mechanical.b();
    for (int col = 0; col < p; ++col) {
      if (numeric[col]) continue;
      const CalibrationParameter& par = parameters[col];
      if (par.group == "cells.coupling") {
        size_t row = 0;
        for (int k = 0; k < F; ++k) {
          for (int j = 0; j < n; ++j) {
            for (int i = 0; i < n; ++i) {
              const double w = weighted ? options.weights[static_cast<Eigen::Index>(row / 2)] : 1.0;
              J[row * p + col] = w * ((i == par.index) + (j == par.index));
              J[(row + 1) * p + col] = 0.0;
              row += 2;
            }
          }
        }
      } else {
        const int m = par.index - 1;
        const double wr = twin->mechanical.omega()[m], zr = twin->mechanical.zeta()[m];
        size_t row = 0;
        for (int k = 0; k < F; ++k) {
          const double w = omega[k];
          const std::complex<double> h =
              1.0 / std::complex<double>(wr * wr - w * w, 2 * zr * wr * w);
          const std::complex<double> factor = twin->sensor.Response(w) * twin->actuator_gain *
                                              std::complex<double>(0.0, -2 * wr * w * zr) * h * h;
          for (int j = 0; j < n; ++j) {
            for (int i = 0; i < n; ++i) {
              const double wt =
                  weighted ? options.weights[static_cast<Eigen::Index>(row / 2)] : 1.0;
              const std::complex<double> d = wt * factor * c(i, m) * b(j, m) / G(k, i, j);
              J[row * p + col] = d.real();
              J[(row + 1) * p + col] = d.imag();
              row += 2;
            }
          }
        }
      }
    }
    return true;
  };
  ceres::Problem problem;
  auto* cost = new CentralDifferenceCost(N, model, fill, numeric, options.step, lower_x, upper_x);
  problem.AddResidualBlock(cost, nullptr, x.data());
  for (int k = 0; k < p; ++k) {
    problem.SetParameterLowerBound(x.data(), k, lower_x[k]);
    problem.SetParameterUpperBound(x.data(), k, upper_x[k]);
  }
  {
    const lti::FrequencyResponse G0 = start_twin->plant.LoopResponse(grid);
    result.rms_log_error_start = RmsLogError(G0, measured);
  }
  ceres::Solver::Options o = SolverOptions(options);
  Progress progress("FRF stage");
  if (options.progress) o.callbacks.push_back(&progress);
  ceres::Solver::Summary summary;
  ceres::Solve(o, &problem, &summary);
  result.iterations = static_cast<int>(summary.iterations.size()) - 1;
  result.cost_start = summary.initial_cost;
  result.cost = summary.final_cost;
  // A value of weight 0 (coherence 0) carries no information: it is not counted.
  result.residuals = weighted ? 2 * static_cast<int>((options.weights > 0.0).count()) : N;
  result.converged = summary.termination_type == ceres::CONVERGENCE;
  result.termination = summary.message;
  result.sigma =
      result.residuals > p ? std::sqrt(2 * summary.final_cost / (result.residuals - p)) : kNaN;

  result.values = model.Values(x.data());
  result.calibrated = ApplyParameters(start, parameters, result.values);

  // Uncertainty: the covariance of x from the Jacobian at the solution, scaled by σ².
  result.standard_uncertainty = Eigen::VectorXd::Constant(p, kNaN);
  result.correlation = Eigen::MatrixXd::Constant(p, p, kNaN);
  Eigen::MatrixXd cov_x = Eigen::MatrixXd::Constant(p, p, kNaN);
  {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.null_space_rank = 0;  // fail on a rank-deficient Jacobian rather than drop directions
    co.num_threads = 1;
    ceres::Covariance covariance(co);
    std::vector<std::pair<const double*, const double*>> blocks = {{x.data(), x.data()}};
    if (covariance.Compute(blocks, &problem)) {
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> c(p, p);
      covariance.GetCovarianceBlock(x.data(), x.data(), c.data());
      cov_x = c * (result.sigma * result.sigma);
    } else {
      // Rank deficient: the directions of JᵀJ whose eigenvalue is below the reciprocal
      // condition number Ceres uses (1e-14 of the largest) are not determined by the data. A
      // parameter with weight in one of them is undetermined (NaN); the others keep the
      // covariance of the determined directions.
      std::vector<double> r(static_cast<size_t>(N));
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> J(N, p);
      const double* xs[] = {x.data()};
      double* js[] = {J.data()};
      if (cost->Evaluate(xs, r.data(), js)) {
        const Eigen::MatrixXd A = J.transpose() * J;
        const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(A);
        const Eigen::VectorXd& lambda = es.eigenvalues();
        const Eigen::MatrixXd& V = es.eigenvectors();
        const double floor = co.min_reciprocal_condition_number * lambda.maxCoeff();
        Eigen::MatrixXd pinv = Eigen::MatrixXd::Zero(p, p);
        std::vector<bool> undetermined(static_cast<size_t>(p), false);
        for (int i = 0; i < p; ++i) {
          if (lambda[i] > floor) {
            pinv += V.col(i) * V.col(i).transpose() / lambda[i];
          } else {
            for (int k = 0; k < p; ++k)
              if (std::abs(V(k, i)) > 1e-6) undetermined[static_cast<size_t>(k)] = true;
          }
        }
        cov_x = pinv * (result.sigma * result.sigma);
        std::string names;
        for (int k = 0; k < p; ++k) {
          if (!undetermined[static_cast<size_t>(k)]) continue;
          cov_x.row(k).setConstant(kNaN);
          cov_x.col(k).setConstant(kNaN);
          names += (names.empty() ? "" : ", ") + parameters[k].key;
        }
        result.warnings.push_back(fmt::format(
            "these data do not determine {} (the Jacobian at the solution is rank deficient: "
            "the FRF does not change, or changes only in a combination, when they move); free "
            "fewer parameters or bound them by another measurement.",
            names));
      } else {
        result.warnings.push_back(
            "the covariance could not be computed: the Jacobian at the solution is rank "
            "deficient.");
      }
    }
  }
  for (int k = 0; k < p; ++k) {
    const double var = cov_x(k, k);
    if (!(var > 0.0)) continue;
    const double sd_x = std::sqrt(var);
    result.standard_uncertainty[k] =
        parameters[k].log_scale ? result.values[k] * sd_x : sd_x * ScaleOf(parameters[k]);
  }
  for (int a = 0; a < p; ++a) {
    for (int b = 0; b < p; ++b) {
      if (cov_x(a, a) > 0.0 && cov_x(b, b) > 0.0)
        result.correlation(a, b) = cov_x(a, b) / std::sqrt(cov_x(a, a) * cov_x(b, b));
    }
  }
  for (int a = 0; a < p; ++a) {
    for (int b = a + 1; b < p; ++b) {
      const double rho = result.correlation(a, b);
      if (!(std::abs(rho) > options.correlation_warning)) continue;
      Eigen::Matrix2d c2;
      c2 << cov_x(a, a), cov_x(a, b), cov_x(b, a), cov_x(b, b);
      result.warnings.push_back(fmt::format(
          "{} and {} cannot be separated by these data (correlation {:+.4f}): {}; each alone is "
          "known only to {} and {}.",
          parameters[a].key, parameters[b].key, rho,
          CombinationText(parameters[a], parameters[b], c2),
          SpreadText(parameters[a], std::sqrt(cov_x(a, a))),
          SpreadText(parameters[b], std::sqrt(cov_x(b, b)))));
    }
  }
  for (int k = 0; k < p; ++k) {
    const double tol = 1e-9 * std::max(1.0, std::abs(upper_x[k] - lower_x[k]));
    if (x[k] <= lower_x[k] + tol || x[k] >= upper_x[k] - tol) {
      result.warnings.push_back(fmt::format(
          "{} ended at its {} bound {}: the fit wants it further; widen the bound with --bound "
          "if that is physical, or free other parameters.",
          parameters[k].key, x[k] <= lower_x[k] + tol ? "lower" : "upper",
          FileValue(parameters[k],
                    x[k] <= lower_x[k] + tol ? parameters[k].lower : parameters[k].upper)));
    }
  }

  const std::optional<beam::Twin> end_twin = model.Build(x.data());
  if (end_twin) {
    result.rms_log_error = RmsLogError(end_twin->plant.LoopResponse(grid), measured);
    result.pairs = PairModes(*end_twin, result.peaks, band);
  }
  result.twin_evaluations = model.evaluations();
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace metabeam::sysid
