#include "metabeam/study/run.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <utility>

#include "internal/parallel.h"
#include "metabeam/analysis/attenuation.h"
#include "metabeam/analysis/closed_loop.h"
#include "metabeam/analysis/sweep.h"
#include "metabeam/control/resonant_bank.h"
#include "metabeam/digital/sampled_loop.h"
#include "metabeam/io/frf_file.h"
#include "metabeam/io/plant_json.h"
#include "metabeam/lti/frequency_grid.h"
#include "metabeam/lti/pole_modes.h"
#include "metabeam/study/project_plant.h"

namespace metabeam::study {
namespace {

// Times one stage and tells the progress callback when it starts.
class Stages {
 public:
  Stages(const StudyOptions& options, std::vector<StageTime>* timings)
      : options_(options), timings_(timings) {}

  template <class F>
  auto Run(const std::string& stage, F&& work) {
    if (options_.progress) options_.progress(stage);
    const auto start = std::chrono::steady_clock::now();
    struct Record {
      Stages* self;
      const std::string& stage;
      std::chrono::steady_clock::time_point start;
      ~Record() {
        self->timings_->push_back(
            {stage,
             std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()});
      }
    } record{this, stage, start};
    return work();
  }

 private:
  const StudyOptions& options_;
  std::vector<StageTime>* timings_;
};

TargetStudy StudyTarget(const analysis::DesignEvaluator& evaluator, const io::Project& project,
                        const Eigen::VectorXd& signs, double fc_hz, const StudyOptions& options,
                        const std::optional<beam::Twin>& twin) {
  TargetStudy t;
  t.fc_hz = fc_hz;
  const analysis::DesignGoal goal = io::DesignGoalFor(
      project.analysis, io::ApplyDesignConfig(project.design, options.design), signs, fc_hz);
  t.design = analysis::DesignController(evaluator, goal);
  t.status = t.design.status;
  if (!t.design.designed()) {
    t.message = t.design.message;
    return t;
  }
  // The curves of the chosen design (the helper keeps only its metrics).
  const control::ControllerBank bank = control::ControllerBank::PerCell(t.design.laws);
  t.design.result = evaluator.Evaluate(bank, goal.bandgap, /*keep_curve=*/true);
  t.stable = t.design.result.stable;
  t.zeta_at_bound = std::abs(t.design.zeta - goal.zeta_min) <= 1e-9 * goal.zeta_min ||
                    std::abs(t.design.zeta - goal.zeta_max) <= 1e-9 * goal.zeta_max;
  if (!t.stable) {
    t.status = analysis::DesignStatus::kNoStableDesign;
    t.message = "the chosen design is not stable";
    return t;
  }
  t.stability = control::AnalyzeStability(evaluator.plant(), bank);
  t.cells = analysis::AnalyzeCellImportance(evaluator, t.design.laws, t.design.band_lo_hz,
                                            t.design.band_hi_hz);
  if (twin) t.modes_near = analysis::ModesNear(twin->frequencies_hz, fc_hz);
  return t;
}

}  // namespace

const sysid::ExperimentResult* BaseExcitedExperiment(const Study& s) {
  if (s.experiment && s.experiment->stable() && s.experiment->base_excited()) return &*s.experiment;
  if (s.base_experiment && s.base_experiment->stable()) return &*s.base_experiment;
  return nullptr;
}

int StudyStageCount(const io::Project& project, const StudyOptions& options) {
  const bool has_model = !project.measured_plant || project.measured_plant->model == "fit";
  // plant, stability, designs, the graded array, sweeps; then the optional ones.
  return 5 + (options.paper ? 1 : 0) + (options.experiment && has_model ? 1 : 0) +
         (project.measured.closed_loop.empty() ? 0 : 1);
}

void CheckTargetsOnGrid(const io::Project& project, const lti::FrequencyGrid& grid) {
  const io::AnalysisConfig& ac = project.analysis;
  const Eigen::VectorXd hz = grid.hz();
  auto holds = [&](double lo, double hi) { return (hz.array() >= lo && hz.array() <= hi).any(); };
  for (size_t k = 0; k < ac.targets_hz.size(); ++k) {
    const double fc = ac.targets_hz[k];
    const double lo = std::min(ac.window_lo, ac.band_lo) * fc,
                 hi = std::max(ac.window_hi, ac.band_hi) * fc;
    if (!holds(ac.window_lo * fc, ac.window_hi * fc) || !holds(ac.band_lo * fc, ac.band_hi * fc)) {
      throw std::invalid_argument(fmt::format(
          "{}: analysis.targets_hz[{}] = {:g} Hz: its depth window and band ({:g}–{:g} Hz) need "
          "points of the analysis grid {:g}–{:g} Hz; choose a target inside the grid or widen "
          "it.",
          project.path, k, fc, lo, hi, hz(0), hz(hz.size() - 1)));
    }
  }
}

ClosedLoopComparison CompareClosedLoop(const std::string& path, const control::LoopPlant& plant,
                                       const control::ControllerBank& bank, int excitation) {
  const int n = plant.num_cells();
  // The plant's channel names, from its response at one frequency (a measured plant: its own).
  const lti::FrequencyResponse names =
      plant.measured() ? *plant.measured()
                       : plant.LoopResponse(lti::FrequencyGrid(Eigen::VectorXd::Ones(1)));
  std::vector<std::string> notes;
  const io::FrfMatrix all = io::ReadFrfFile(path, &notes);
  const std::vector<std::string> inputs =
      all.inputs.size() == 1 ? std::vector<std::string>{all.inputs[0].name}
                             : std::vector<std::string>{names.input_names()[excitation]};
  io::FrfMatrix m;
  try {
    m = io::SelectChannels(all, names.output_names(), inputs);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format(
        "{}: measured.closed_loop must hold the plant's sensors ({}…) as outputs and the "
        "disturbance at {} as its input: {}",
        path, names.output_names()[0], names.input_names()[excitation], e.what()));
  }
  const lti::FrequencyGrid& grid = m.response.grid();
  const int F = grid.size();
  if (plant.measured()) {
    const Eigen::VectorXd& a = plant.measured()->grid().omega();
    const bool same =
        a.size() == F &&
        ((a - grid.omega()).cwiseAbs().array() <= 1e-9 * grid.omega().cwiseAbs().array()).all();
    if (!same) {
      throw std::invalid_argument(fmt::format(
          "{}: the measured closed loop's grid ({} points, {:.6g}–{:.6g} Hz) is not the measured "
          "plant's ({} points, {:.6g}–{:.6g} Hz); a plant known only on its grid predicts there "
          "only: measure both with the same frequency lines.",
          path, F, grid.hz()(0), grid.hz()(F - 1), a.size(), a(0) / lti::kTwoPi,
          a(a.size() - 1) / lti::kTwoPi));
    }
  }
  ClosedLoopComparison c;
  c.file = path;
  c.f_hz = grid.hz();
  c.measured.resize(F, n);
  for (int k = 0; k < F; ++k) {
    for (int i = 0; i < n; ++i) {
      const std::complex<double> v = m.response(k, i, 0);
      if (!std::isfinite(v.real()) || !std::isfinite(v.imag()) || v == 0.0) {
        throw std::invalid_argument(
            fmt::format("{}: {}/{} at {:.9g} Hz is {}{:+}j: not a finite, "
                        "non-zero response.",
                        path, m.outputs[static_cast<size_t>(i)].name, m.inputs[0].name, c.f_hz(k),
                        v.real(), v.imag()));
      }
      c.measured(k, i) = v;
    }
  }
  const lti::FrequencyResponse G = plant.measured() ? *plant.measured() : plant.LoopResponse(grid);
  const analysis::Transmissibility t = analysis::ClosedLoopTransmissibility(
      G, bank, excitation, analysis::ClosedLoopMethod::kFullSolve);
  c.predicted = t.response;
  c.predicted_ratio = t.EndToEnd();
  c.measured_ratio = c.measured.col(n - 1).cwiseQuotient(c.measured.col(excitation));
  c.band_hz = {c.f_hz(0), c.f_hz(F - 1)};
  c.note = "the file holds no coherence: every measured frequency is compared";
  c.rms_db_error.resize(n + 1);
  c.max_db_error.resize(n + 1);
  auto errors = [&](const Eigen::VectorXcd& predicted, const Eigen::VectorXcd& measured, int at) {
    const Eigen::ArrayXd db =
        20.0 * (predicted.cwiseAbs().array() / measured.cwiseAbs().array()).log10();
    c.rms_db_error(at) = std::sqrt(db.square().mean());
    c.max_db_error(at) = db.abs().maxCoeff();
  };
  for (int i = 0; i < n; ++i) errors(c.predicted.col(i), c.measured.col(i), i);
  errors(c.predicted_ratio, c.measured_ratio, n);
  return c;
}

Study RunStudy(const io::Project& project, const StudyOptions& options) {
  std::vector<StageTime> timings;
  Stages first(options, &timings);
  ProjectPlant loaded = first.Run("plant", [&] { return LoadProjectPlant(project); });
  control::ControllerBank project_bank = MakeProjectBank(project, loaded.plant);
  Study s(project, std::move(loaded.plant), std::move(project_bank));
  s.notes = std::move(loaded.notes);
  s.design_goal = io::ApplyDesignConfig(project.design, options.design);
  s.timings = std::move(timings);
  s.twin = std::move(loaded.twin);
  s.plant_description = std::move(loaded.description);
  Stages stages(options, &s.timings);
  const io::AnalysisConfig& ac = project.analysis;
  if (s.plant.has_state_space()) s.open_loop_poles = s.plant.model().state_space().Poles();
  if (!s.plant.has_state_space()) {
    s.notes.push_back(NeedsModelNote("the open-loop poles and the closed-loop poles"));
  } else if (s.twin) {
    s.mode_hz = s.twin->frequencies_hz;
    s.mode_zeta = s.twin->damping;
  } else {
    const std::vector<lti::PoleMode> modes = lti::PolesAsModes(s.open_loop_poles);
    s.mode_hz.resize(static_cast<Eigen::Index>(modes.size()));
    s.mode_zeta.resize(static_cast<Eigen::Index>(modes.size()));
    for (size_t k = 0; k < modes.size(); ++k) {
      s.mode_hz(static_cast<Eigen::Index>(k)) = modes[k].f_hz;
      s.mode_zeta(static_cast<Eigen::Index>(k)) = modes[k].zeta;
    }
  }
  const int n = s.plant.num_cells();
  if (ac.excitation > n || ac.excitation == n) {
    throw std::invalid_argument(fmt::format(
        "{}: analysis.excitation must be a cell in 1…{} (not the last, whose x_n/x_n is 1); "
        "got {}.",
        project.path, n - 1, ac.excitation));
  }
  s.grid = ProjectGrid(project, s.plant, &s.notes);
  CheckTargetsOnGrid(project, s.grid);

  // The project's own controller: verdict, true gain limit, transmissibility, closed loop.
  stages.Run("stability and the project's controller", [&] {
    analysis::DesignAnalysisOptions o;
    o.grid = s.grid;
    o.excitation = ac.excitation - 1;
    o.fc_hz = project.controller.bank.ReferenceFcHz();
    o.window_lo = ac.window_lo;
    o.window_hi = ac.window_hi;
    o.band_lo = ac.band_lo;
    o.band_hi = ac.band_hi;
    s.baseline = analysis::AnalyzeDesign(s.plant, s.bank, o);
    s.loop_open = s.plant.LoopResponse(s.grid);
    if (s.baseline.stability.stable)
      s.loop_closed = analysis::ClosedLoopResponse(s.loop_open, s.bank);
  });

  // Early, so that a wrong file fails the run before the designs.
  if (!project.measured.closed_loop.empty() && !s.baseline.stability.stable) {
    s.notes.push_back(fmt::format(
        "{}: measured.closed_loop not compared: the project's controller is {}, so there is no "
        "steady state to predict",
        project.path, s.baseline.stability.decided ? "unstable" : "undecided by the data"));
  } else if (!project.measured.closed_loop.empty()) {
    stages.Run("the measured closed loop against its prediction", [&] {
      try {
        s.measured_closed_loop =
            CompareClosedLoop(project.measured.closed_loop, s.plant, s.bank, ac.excitation - 1);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(fmt::format("{}: measured.closed_loop: {}",
                                                io::KeyPlace(project, "measured.closed_loop"),
                                                e.what()));
      }
    });
  }

  const analysis::DesignEvaluator evaluator(s.plant, s.grid, ac.excitation - 1);
  // The designs keep the project's signs: the bank has them resolved (controller.sign, a list
  // per cell, or the sign rule).
  Eigen::VectorXd signs(s.bank.size());
  for (int i = 0; i < s.bank.size(); ++i) signs(i) = s.bank[i].sign;
  // The targets are independent: one thread each (the evaluator is thread-safe).
  // High to low, as the paper's bandgap figure steps down the modes.
  std::vector<double> targets_hz = ac.targets_hz;
  std::sort(targets_hz.begin(), targets_hz.end(), std::greater<>());
  std::string list;
  for (double fc : targets_hz) list += fmt::format("{}{:g}", list.empty() ? "" : ", ", fc);
  stages.Run(fmt::format("designs at f_c = {} Hz", list), [&] {
    const int count = static_cast<int>(targets_hz.size());
    s.targets.resize(static_cast<size_t>(count));
    internal::ParallelFor(count, [&](int t) {
      s.targets[static_cast<size_t>(t)] = StudyTarget(
          evaluator, project, signs, targets_hz[static_cast<size_t>(t)], options, s.twin);
    });
  });

  // a_tip/a_b without and with control, where the plant has the base and the tip.
  if (s.plant.has_state_space() && digital::HasBaseChannels(s.plant.model())) {
    const lti::Plant& model = s.plant.model();
    const lti::FrequencyResponse W = digital::WidenedBasePlant(model).LoopResponse(s.grid);
    const Eigen::MatrixXcd off = Eigen::MatrixXcd::Zero(s.grid.size(), n);
    TipStudy tip;
    tip.open = analysis::ClosedLoopBaseResponse(W, off).tip;
    if (s.baseline.stability.stable)
      tip.project = analysis::ClosedLoopBaseResponse(W, s.bank.Evaluate(s.grid)).tip;
    const Eigen::VectorXd hz = s.grid.hz();
    for (const TargetStudy& t : s.targets) {
      tip.targets.emplace_back();
      tip.metrics.emplace_back();
      if (!t.stable) continue;
      const control::ControllerBank bank = control::ControllerBank::PerCell(t.design.laws);
      tip.targets.back() = analysis::ClosedLoopBaseResponse(W, bank.Evaluate(s.grid)).tip;
      tip.metrics.back() =
          analysis::ComputeBandgapMetrics(hz, analysis::AttenuationDb(tip.open, tip.targets.back()),
                                          io::BandgapOptionsFor(ac, t.fc_hz));
    }
    s.tip = std::move(tip);
  }

  stages.Run("gain and damping sweeps", [&] {
    const double fc = project.controller.bank.ReferenceFcHz();
    const analysis::BandgapOptions bandgap = io::BandgapOptionsFor(ac, fc);
    const control::GainLimit& limit = s.baseline.limit;
    if (limit.status != control::GainLimitStatus::kFound) return;
    s.sweep_gain_limit = s.bank[0].gain * limit.scale_limit;
    auto curve = [&](const control::ControllerBank& bank, double value) {
      SweepCurve c;
      c.value = value;
      c.gain = bank[0].gain;
      const analysis::DesignEvaluator::Result r = evaluator.Evaluate(bank, bandgap, true);
      c.stable = r.stable;
      if (r.stable) {
        c.attenuation_db = r.attenuation_db;
        c.metrics = r.strain;
      }
      return c;
    };
    for (double fraction : options.gain_fractions)
      s.gain_sweep.push_back(curve(s.bank.WithGainScaled(fraction * limit.scale_limit), fraction));
    for (double zeta : options.zetas) {
      std::vector<control::ResonantLowPass> laws = s.bank.laws();
      for (auto& law : laws) law.zeta = zeta;
      s.damping_sweep.push_back(curve(control::ControllerBank::PerCell(laws), zeta));
    }
  });

  {
    const double fc = project.controller.bank.ReferenceFcHz();
    const double lo = options.graded_band.first * fc, hi = options.graded_band.second * fc;
    Eigen::VectorXd direction(s.bank.size());
    for (int i = 0; i < s.bank.size(); ++i) direction(i) = s.bank[i].gain;
    const Eigen::VectorXd hz = s.grid.hz();
    // Always announced (StudyStageCount counts it); a project it cannot apply to gets a note.
    stages.Run(fmt::format("graded and uniform designs for {:g}–{:g} Hz", lo, hi), [&] {
      if (!(direction.array() > 0.0).all()) {
        s.notes.push_back(
            "the graded array is not designed: a controller of the project has gain 0");
      } else if (lo < hz(0) || hi > hz(hz.size() - 1)) {
        s.notes.push_back(fmt::format(
            "the graded array is not designed: its band {:g}–{:g} Hz leaves the grid", lo, hi));
      } else {
        analysis::DesignGoal goal = s.design_goal;
        goal.signs = signs;
        goal.bandgap = io::BandgapOptionsFor(ac, fc);
        s.graded = analysis::DesignGraded(evaluator, goal, lo, hi, direction);
      }
    });
  }

  if (options.paper) {
    stages.Run("the paper's mechanism, gain study and trends", [&] {
      PaperStudyInputs in;
      in.project = &project;
      in.plant = &s.plant;
      in.bank = &s.bank;
      in.bank_stable = s.baseline.stability.stable;
      in.grid = &s.grid;
      in.twin = &s.twin;
      in.evaluator = &evaluator;
      in.margin = s.design_goal.margin;
      in.goal = &s.design_goal;
      s.paper = RunPaperStudy(in);
      for (const std::string& note : s.paper.notes) s.notes.push_back(note);
    });
  }

  if (!options.experiment) {
    s.experiment_message = "not run";
  } else if (!s.plant.has_state_space()) {
    s.experiment_message = NeedsModelNote("the sampled-data experiment");
    s.notes.push_back(s.experiment_message);
  } else if (!s.baseline.stability.stable) {
    s.experiment_message = "not run: the project's controller is unstable";
  } else {
    stages.Run("sampled-data experiment", [&] {
      lti::Plant plant = s.plant.model();
      if (project.beam) {
        const beam::BeamSpec spec =
            sysid::ExperimentBeamSpec(*project.beam, project.experiment.digital.fs_hz);
        plant = BuildProjectTwin(project, spec).plant;
      }
      const control::ControllerBank bank = MakeProjectBank(project, plant);
      if (project.experiment.excitation_cell >= n) {
        throw std::invalid_argument(
            fmt::format("{}: excitation.cell must be a cell in 1…{}; got {}.", project.path, n,
                        project.experiment.excitation_cell + 1));
      }
      // The project's experiment and, beside it, the same with a shaker at the base.
      const bool base = options.base_experiment &&
                        project.experiment.excitation.input == digital::ExcitationInput::kActuator;
      const bool has_base = digital::HasBaseChannels(plant);
      sysid::ExperimentSpec shaker = project.experiment;
      shaker.excitation = shaker.excitation.AtInput(digital::ExcitationInput::kBase);
      const bool both = base && has_base;
      if (base && !has_base)
        s.base_experiment_message = "not run: the plant has no base and tip channels";
      internal::ParallelFor(both ? 2 : 1, [&](int k) {
        if (k == 0)
          s.experiment = sysid::RunExperiment(plant, bank, project.experiment);
        else
          s.base_experiment = sysid::RunExperiment(plant, bank, shaker);
      });
      auto unstable = [](const sysid::ExperimentResult& r) {
        return fmt::format(
            "the digital loop is unstable (spectral radius {:.6g}); it is stable only below "
            "{:.4g}× the design gains",
            r.stability.spectral_radius, r.stability.gain_scale_limit);
      };
      if (!s.experiment->stable()) s.experiment_message = unstable(*s.experiment);
      if (s.base_experiment && !s.base_experiment->stable())
        s.base_experiment_message = unstable(*s.base_experiment);
    });
  }
  return s;
}

}  // namespace metabeam::study
