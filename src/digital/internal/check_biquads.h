#pragma once
// A check shared by the sampled-data loop and its predictions (digital module only).

#include <fmt/format.h>

#include <stdexcept>
#include <vector>

#include "metabeam/digital/biquad.h"
#include "metabeam/digital/loop_kernel.h"

namespace metabeam::internal {

/// @throws std::invalid_argument unless there is one biquad per cell of `kernel`.
inline void CheckBiquads(const digital::LoopKernel& kernel,
                         const std::vector<digital::Biquad>& biquads) {
  if (static_cast<int>(biquads.size()) != kernel.num_cells()) {
    throw std::invalid_argument(
        fmt::format("{} biquads for a plant with {} cells.", biquads.size(), kernel.num_cells()));
  }
}

}  // namespace metabeam::internal
