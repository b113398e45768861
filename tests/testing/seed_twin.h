#pragma once
// The seed beam's twin, built once per test executable.

#include "metabeam/beam/twin.h"

namespace metabeam::testing {

inline const beam::Twin& SeedTwin() {
  static const beam::Twin twin = beam::BuildTwin(beam::BeamSpec::Seed());
  return twin;
}

}  // namespace metabeam::testing
