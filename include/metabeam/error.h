#pragma once
/// @file
/// Error helpers shared by every module.
///
/// metabeam distinguishes three kinds of failure (docs/style.md, "Errors"):
/// | failure                               | how it is reported          |
/// |---------------------------------------|-----------------------------|
/// | bad user input                        | `std::invalid_argument`     |
/// | a computation that cannot give a value| `std::runtime_error`        |
/// | a broken internal invariant           | `METABEAM_DEMAND` → `std::logic_error` |
/// Numerical outcomes (instability, no bandgap) are values in result structs, never exceptions.

#include <stdexcept>
#include <string>

namespace metabeam {

/// Throws std::logic_error naming the failed condition and its source location.
/// Used by METABEAM_DEMAND; not meant to be called directly.
[[noreturn]] inline void DemandFailed(const char* condition, const char* file, int line) {
  throw std::logic_error(std::string("metabeam internal error: ") + condition + " failed at " +
                         file + ":" + std::to_string(line) + ".");
}

}  // namespace metabeam

/// Checks an internal invariant; on failure throws std::logic_error (never aborts).
#define METABEAM_DEMAND(cond)                                         \
  do {                                                                \
    if (!(cond)) ::metabeam::DemandFailed(#cond, __FILE__, __LINE__); \
  } while (false)
