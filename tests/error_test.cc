#include "metabeam/error.h"

#include <gtest/gtest.h>

#include <string>

namespace metabeam {
namespace {

TEST(ErrorTest, DemandThrowsLogicErrorNamingTheCondition) {
  const int cells = 3;
  EXPECT_NO_THROW(METABEAM_DEMAND(cells == 3));
  try {
    METABEAM_DEMAND(cells == 4);
    FAIL() << "expected std::logic_error";
  } catch (const std::logic_error& e) {
    EXPECT_NE(std::string(e.what()).find("cells == 4"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("error_test.cc"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace metabeam
