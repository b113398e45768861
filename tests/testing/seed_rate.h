#pragma once
// The seed experiment's sample rate, shared by the tests of the sampled-data parts.

namespace metabeam::testing {

// The seed's FPGA rate, Hz (seed paper §2.1).
inline constexpr double kSeedFsHz = 10000.0;

}  // namespace metabeam::testing
