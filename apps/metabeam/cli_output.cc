#include "cli_output.h"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <system_error>
#include <utility>

#include "cli_options.h"
#include "metabeam/io/atomic_file.h"
#include "metabeam/lti/frequency_grid.h"
#include "metabeam/lti/pole_modes.h"
#include "metabeam/study/modes.h"

namespace metabeam::cli {

std::string FormatPole(const std::complex<double>& p) {
  const double wn = std::abs(p);
  return fmt::format("{:>14.6g} {:>+14.6g}j   {:>10.4g} Hz   zeta {:>9.3g}", p.real(), p.imag(),
                     std::abs(p.imag()) / lti::kTwoPi, wn > 0.0 ? -p.real() / wn : 0.0);
}

std::string GainLimitLine(const control::GainLimit& limit) {
  std::string line;
  switch (limit.status) {
    case control::GainLimitStatus::kUnstableAtZero:
      return "gain limit: none (the open loop is unstable)";
    case control::GainLimitStatus::kInsufficientData:
      return "gain limit: insufficient data: " + limit.reason;
    case control::GainLimitStatus::kZeroGains:
      line = "gain limit: not searched (every gain is 0)";
      break;
    case control::GainLimitStatus::kUnbounded:
      line = fmt::format("gain limit: none found up to {:.3g}× the given gains", limit.scale_limit);
      break;
    case control::GainLimitStatus::kFound:
      line = fmt::format("gain limit: {:.6g}× the given gains", limit.scale_limit);
      if (limit.identical_gains) line += fmt::format(" (g = {:.6g})", limit.gain_limit);
      line += fmt::format(", crossing at {:.6g} Hz ({})", limit.crossing_hz,
                          limit.method == "nyquist" ? "characteristic loci" : "closed-loop poles");
      break;
  }
  if (limit.qs_limit.size() > 0) {
    line += fmt::format("; quasi-static limit 1/|G_ii^qs| = {:.6g}", limit.qs_limit.minCoeff());
  } else {
    line += "; no quasi-static limit (G(0) undefined)";
  }
  return line;
}

void PrintBandgap(const char* label, const analysis::BandgapMetrics& m) {
  fmt::print("{:<6} depth {:.2f} dB at {:.1f} Hz\n", label, m.depth_db, m.f_depth_hz);
  for (const analysis::Band& b : m.bands) {
    if (!b.found) {
      fmt::print("       {:>4.1f} dB band: none (the depth does not reach -{:.1f} dB)\n",
                 b.threshold_db, b.threshold_db);
      continue;
    }
    fmt::print(
        "       {:>4.1f} dB band {:.1f}{}–{:.1f}{} Hz (width {:.3f} f_c), mean {:.2f} dB, "
        "spillover "
        "{:+.2f} dB at {:.1f} Hz{}\n",
        b.threshold_db, b.f_lo_hz, b.open_lo ? "(grid start)" : "", b.f_hi_hz,
        b.open_hi ? "(grid end)" : "", b.rel_width, b.mean_db, b.spillover_db, b.f_spillover_hz,
        b.valid()
            ? ""
            : fmt::format("; NOT VALID: {} lightly damped pole(s) inside", b.light_poles.size()));
  }
}

void PrintQuasiStaticGain(const study::QuasiStaticSummary& s) {
  const int n = static_cast<int>(s.gain.size());
  fmt::print("\nquasi-static loop gain G^qs (V/V; row = sensor i, column = actuator j):\n");
  fmt::print("{:>7}", "");
  for (int j = 1; j <= n; ++j) fmt::print(" {:>10}", fmt::format("Va{}", j));
  fmt::print("\n");
  for (int i = 0; i < n; ++i) {
    fmt::print("{:>7}", fmt::format("Vs{}", i + 1));
    for (int j = 0; j < n; ++j) fmt::print(" {:>+10.3e}", s.gain[i][j]);
    fmt::print("\n");
  }
  fmt::print(
      "collocated G_ii^qs {:.6g}…{:.6g} V/V; largest cross-gain |G_ij^qs| {:.3g} "
      "({:.2g} of the collocated)\n",
      s.collocated_min, s.collocated_max, s.largest_cross, s.cross_ratio);
}

void PrintModelLine(const beam::Twin& twin) {
  const bool charge = twin.spec.electrical.sensing == beam::Sensing::kChargeAmplifier;
  fmt::print("model       {} cells, {} nodes, {} DOFs, {} modes kept\n", twin.spec.num_cells(),
             twin.num_nodes, twin.num_dofs, twin.mechanical.num_modes());
  fmt::print("electrical  {}: pass-band gain {:.6g} V/C, high-pass corner {:.4g} Hz",
             charge ? "charge amplifier" : "voltage mode", twin.sensor.passband_gain(),
             twin.sensor.high_pass_corner_hz());
  if (twin.sensor.low_pass_corner_hz() > 0.0)
    fmt::print(", low-pass corner {:.4g} Hz", twin.sensor.low_pass_corner_hz());
  fmt::print("; C_p = {:.4g} nF; actuator amplifier {:.6g} V/V\n", twin.patch_capacitance * 1e9,
             twin.actuator_gain);
}

void PrintPlantModes(const lti::Plant& plant, const std::string& path) {
  const lti::StateSpace& ss = plant.state_space();
  fmt::print("plant       {}: {} states, {} inputs, {} outputs, {} cells\n", path, ss.num_states(),
             ss.num_inputs(), ss.num_outputs(), plant.num_cells());
  const std::vector<lti::PoleMode> modes = lti::PolesAsModes(ss.Poles());
  fmt::print("\npoles of the plant as modes (slope differences need a beam model):\n");
  fmt::print("{:>5} {:>11} {:>10}  {}\n", "pole", "f (Hz)", "zeta", "kind");
  for (size_t r = 0; r < modes.size(); ++r) {
    fmt::print("{:>5} {:>11.6g} {:>10.4g}  {}\n", r + 1, modes[r].f_hz, modes[r].zeta,
               modes[r].kind());
  }
  PrintQuasiStaticGain(study::SummarizeQuasiStaticGain(plant.QuasiStaticLoopGain()));
  if (plant.declared_quasi_static_gain()) fmt::print("(G^qs as declared in the plant file)\n");
}

namespace {

std::string FormatFixed(const digital::FixedFormat& f) {
  return fmt::format("{} bits, {} fraction", f.word, f.fraction);
}

}  // namespace

void PrintDigital(const digital::DigitalSpec& d) {
  fmt::print("digital     {:.6g} Hz, delay {} sample{}, {} biquads", d.fs_hz, d.delay_samples,
             d.delay_samples == 1 ? "" : "s", digital::ToString(d.method));
  if (d.fixed_point) {
    fmt::print(" in fixed point (coefficients {}, signals {}, rounding {})",
               FormatFixed(d.fixed.coefficients), FormatFixed(d.fixed.signals),
               digital::ToString(d.fixed.rounding));
  } else {
    fmt::print(" in double precision");
  }
  fmt::print("\n");
  if (d.quantize) {
    fmt::print("converters  ADC {:g}…{:g} V {} bit, DAC {:g}…{:g} V {} bit\n", d.adc.min_v,
               d.adc.max_v, d.adc.bits, d.dac.min_v, d.dac.max_v, d.dac.bits);
  } else {
    fmt::print("converters  ideal (no quantization or saturation)\n");
  }
  if (d.amplifier) {
    fmt::print(
        "amplifier   {:g} V/V, {:g}…{:g} V around {:g} V (command swing {:+.3g}…{:+.3g} V)\n",
        d.amplifier->gain, d.amplifier->min_v, d.amplifier->max_v, d.amplifier->bias_v,
        (d.amplifier->min_v - d.amplifier->bias_v) / d.amplifier->gain,
        (d.amplifier->max_v - d.amplifier->bias_v) / d.amplifier->gain);
  } else {
    fmt::print("amplifier   no output limits\n");
  }
}

std::vector<std::string> ProjectInputs(const std::string& project_path,
                                       const io::Project& project) {
  std::vector<std::string> inputs = {project_path};
  if (!project.beam && !project.plant_file.empty()) inputs.push_back(project.plant_file);
  if (project.measured_plant) inputs.push_back(project.measured_plant->frf);
  if (!project.measured.closed_loop.empty()) inputs.push_back(project.measured.closed_loop);
  return inputs;
}

void CheckOutputs(const std::vector<std::string>& outputs, const std::vector<std::string>& inputs,
                  const std::string& out_dir, const std::vector<std::string>& out_files) {
  namespace fs = std::filesystem;
  std::vector<std::string> all = outputs;
  if (!out_dir.empty()) {
    io::CheckOutputFolder(out_dir, {}, inputs);
    // Files in a folder that does not exist yet cannot be inputs or special files.
    std::error_code ec;
    if (fs::exists(out_dir, ec))
      for (const std::string& name : out_files) all.push_back((fs::path(out_dir) / name).string());
  }
  std::vector<std::pair<fs::path, std::string>> seen;
  for (const std::string& path : all) {
    if (path.empty()) continue;
    io::CheckOutputPath(path, inputs);
    // Devices and FIFOs are written through: naming one twice (e.g. /dev/null) is no clash.
    std::error_code ec;
    const fs::file_status status = fs::status(path, ec);
    if (fs::is_character_file(status) || fs::is_fifo(status)) continue;
    const fs::path canonical = fs::weakly_canonical(path, ec);
    if (ec) continue;
    for (const auto& [other, name] : seen) {
      if (other == canonical) {
        throw std::invalid_argument(fmt::format(
            "cannot write '{}' and '{}': they are the same file; choose two outputs.", name, path));
      }
    }
    seen.emplace_back(canonical, path);
  }
}

void WriteJsonFile(const std::string& path, const nlohmann::json& j, int indent) {
  io::WriteFileAtomically(path, j.dump(indent) + "\n");
}

int ReportUnstable(const std::string& message) {
  std::fprintf(stderr, "metabeam: %s\n", message.c_str());
  return kExitUnstable;
}

Progress::Progress(std::string label)
    : label_(std::move(label)), start_(std::chrono::steady_clock::now()) {}

void Progress::operator()(int done, int total) {
  const double elapsed = SecondsSince(start_);
  if (elapsed < 1.0 && done < total) return;
  if (!shown_ && done == total && elapsed < 1.0) return;
  if (done < total && elapsed - drawn_ < 0.1) return;  // redraw at most ten times a second
  drawn_ = elapsed;
  const int width = 30, filled = total > 0 ? width * done / total : width;
  fmt::print(stderr, "\r{} [{}{}] {}/{} {:.1f} s", label_, std::string(filled, '#'),
             std::string(width - filled, '.'), done, total, elapsed);
  shown_ = true;
  if (done == total) fmt::print(stderr, "\n");
}

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace metabeam::cli
