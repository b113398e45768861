#pragma once
/// @file
/// Project files (TOML): what `metabeam run` reads.
///
/// ```toml
/// [plant]
/// file = "seed_plant.json"      # a metabeam.statespace/1 plant, relative to the project file
///
/// [controller]
/// law = "resonant_low_pass"     # the only law so far (paper §2.5)
/// fc_hz = 500.0                 # targeted frequency f_c, Hz
/// zeta = 0.1                    # controller damping ζ_c
/// gain_fraction = 0.5           # g_i = gain_fraction / |G_ii^qs|  (or give `gain`)
/// # gain = 4.0                  # absolute gain g, V/V, the same for every cell
/// sign = "auto"                 # "auto" (σ_i = −sign G_ii^qs), or +1 / −1
///
/// [analysis]
/// f_start_hz = 1.0
/// f_stop_hz = 2000.0
/// points = 4000
/// spacing = "log"               # or "linear"
/// excitation = 1                # the excited cell (1-based)
/// window = [0.85, 1.3]          # search window for the depth, × f_c
/// band = [0.9, 1.25]            # band of the mean attenuation, × f_c
/// ```
/// Every key is optional except `plant.file`; defaults are those shown, from REFERENCE.md §6 and
/// §10. Unknown keys and tables are errors.

#include <optional>
#include <string>

#include "metabeam/control/resonant_bank.h"

namespace metabeam::io {

/// The [controller] table: the law and the bank relative to the plant (resonant_bank.h holds
/// the defaults and their sources).
struct ControllerConfig {
  std::string law = "resonant_low_pass";
  control::ResonantBankSpec bank;
};

/// The [analysis] table.
struct AnalysisConfig {
  double f_start_hz = 1.0;                   ///< REFERENCE.md §10
  double f_stop_hz = 2000.0;                 ///< REFERENCE.md §10
  int points = 4000;                         ///< REFERENCE.md §10
  bool log_spacing = true;                   ///< REFERENCE.md §10
  int excitation = 1;                        ///< 1-based cell; the paper excites actuator 1 (§2.5)
  double window_lo = 0.85, window_hi = 1.3;  ///< REFERENCE.md §6
  double band_lo = 0.9, band_hi = 1.25;      ///< band of the mean attenuation, × f_c
};

/// A parsed project.
struct Project {
  std::string path;        ///< the project file as given
  std::string plant_file;  ///< plant.file resolved against the project's folder
  ControllerConfig controller;
  AnalysisConfig analysis;
};

/// Parses project text; `source` names the file in messages and anchors relative paths.
/// @throws std::invalid_argument naming the key, its line, the value and what was expected,
///         e.g. "seed.toml:12: controller.zeta must be > 0; got -0.1."
Project ParseProject(const std::string& text, const std::string& source);
/// Reads a project file. @throws std::invalid_argument as ParseProject or if unreadable.
Project ReadProject(const std::string& path);

}  // namespace metabeam::io
