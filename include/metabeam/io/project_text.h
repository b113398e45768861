#pragma once
/// @file
/// A project written out as a project file: every key of every table, in the file units of
/// docs/project-file.md, so that ParseProject of the text gives the same project back (the same
/// BeamSpec, controller, analysis and experiment, to the last bit of every value; an unset
/// cells.coupling comes back as its value, 1 in every cell).

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "metabeam/io/project.h"

namespace metabeam::io {

/// What ProjectText writes besides the keys.
struct ProjectTextOptions {
  /// Comment lines at the top of the file (without the leading "# ").
  std::vector<std::string> header;
  /// A comment written after a key, by its full name ("beam.thickness_mm", "cells.coupling",
  /// "damping.modes"); keys not named get none.
  std::map<std::string, std::string> comments;
  /// The folder the text will be saved in: the paths of plant.file, plant.frf and
  /// measured.closed_loop are written relative to it. Empty: the current folder.
  std::string base_dir;
  /// Write [cells] as count, first_center_mm and pitch_mm (SI: m) rather than centers_mm. The
  /// beam's centres must then be beam::BeamSpec::UniformCenters(count, first, pitch).
  std::optional<std::pair<double, double>> uniform_cells;
};

/// The project as project-file text. A beam model is written with its [beam], [cells], [patch],
/// [damping], [electrical], [mesh] and [modes] tables (centers_mm, or the uniform layout of
/// `uniform_cells`); a plant file or a measured FRF with its [plant] table. [controller],
/// [analysis], [measured] (when it names a file), [digital], [excitation] and [estimation] follow.
std::string ProjectText(const Project& project, const ProjectTextOptions& options = {});

/// The shortest decimal text of an SI value in file units 10^exponent (e.g. −3 for mm), such
/// that the project reader gives back exactly `si`; "400.0", "1.5e-10".
std::string FileNumber(double si, int exponent = 0);

}  // namespace metabeam::io
