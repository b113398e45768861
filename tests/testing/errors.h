#pragma once
// The message of a refused input, for the tests of the error texts.

#include <gtest/gtest.h>

#include <functional>
#include <stdexcept>
#include <string>

namespace metabeam::testing {

// The message of the std::invalid_argument that `f` throws; "" and a test failure if it throws
// none.
inline std::string InvalidArgumentMessage(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected std::invalid_argument";
  return "";
}

}  // namespace metabeam::testing
