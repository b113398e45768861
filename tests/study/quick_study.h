#pragma once
// A study that runs in a fraction of a second, shared by the study's and the report's tests:
// the seed plant file (40 states) on a coarse grid, two targets, no sampled-data experiment.

#include "metabeam/io/project.h"
#include "metabeam/study/run.h"

namespace metabeam::testing {

inline io::Project QuickProject() {
  io::Project p = io::ReadProject(METABEAM_SOURCE_DIR "/examples/ideal_plant_file.toml");
  p.analysis.points = 600;
  p.analysis.targets_hz = {120.0, 500.0};  // studied high to low
  return p;
}

inline study::StudyOptions NoExperiment() {
  study::StudyOptions o;
  o.experiment = false;
  return o;
}

// Run once per test executable.
inline const study::Study& QuickStudy() {
  static const study::Study s = study::RunStudy(QuickProject(), NoExperiment());
  return s;
}

}  // namespace metabeam::testing
