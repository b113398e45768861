#include "metabeam/io/plant_json.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "testing/test_plants.h"

namespace metabeam::io {
namespace {

using nlohmann::json;

std::string ErrorOf(const std::string& text) {
  try {
    ParsePlantJson(text, "p.json");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

json Valid() {
  return json::parse(FormatPlantJson(testing::IdealCollocatedPlant(2, 2, 0.01, 1.0)));
}

TEST(PlantJsonTest, RoundTripsExactly) {
  lti::ChannelRoles roles = testing::SquareRoles(3);
  const lti::Plant plant(testing::IdealCollocatedModal(4, 5, 0.01, 0.3).ToStateSpace(),
                         lti::ChannelRoles{{0, 1, 2}, {0, 1, 2}, {3}, {3}});
  const lti::Plant back = ParsePlantJson(FormatPlantJson(plant));
  EXPECT_EQ(back.state_space().A(), plant.state_space().A());
  EXPECT_EQ(back.state_space().B(), plant.state_space().B());
  EXPECT_EQ(back.state_space().C(), plant.state_space().C());
  EXPECT_EQ(back.state_space().D(), plant.state_space().D());
  EXPECT_EQ(back.state_space().input_names(), plant.state_space().input_names());
  EXPECT_EQ(back.roles().disturbances, std::vector<int>{3});
  EXPECT_EQ(back.roles().performance, std::vector<int>{3});
  EXPECT_FALSE(back.declared_quasi_static_gain().has_value());
}

TEST(PlantJsonTest, RoundTripsADeclaredQuasiStaticGain) {
  Eigen::Matrix2d qs;
  qs << 0.07, 1e-12, -2e-13, 0.07;
  const lti::Plant plant = lti::Plant(testing::IdealCollocatedModal(2, 3, 0.01, 0.3).ToStateSpace(),
                                      testing::SquareRoles(2))
                               .WithQuasiStaticGain(qs);
  const lti::Plant back = ParsePlantJson(FormatPlantJson(plant));
  ASSERT_TRUE(back.declared_quasi_static_gain().has_value());
  EXPECT_EQ(*back.declared_quasi_static_gain(), qs);
  EXPECT_NE(ErrorOf(R"({"format": "metabeam.statespace/1", "A": [], "B": [], "C": [[]], "D": [[1]],
                      "inputs": ["u"], "outputs": ["y"], "actuators": [0], "sensors": [0],
                      "quasi_static_gain": [[1, 2]]})")
                .find("field 'quasi_static_gain' row 0 must be an array of 1 numbers"),
            std::string::npos);
}

TEST(PlantJsonTest, ReadsTheCommittedExample) {
  const lti::Plant plant = ReadPlantJson(METABEAM_SOURCE_DIR "/examples/ideal_plant.json");
  EXPECT_EQ(plant.num_cells(), 7);
  EXPECT_EQ(plant.state_space().num_states(), 40);
  EXPECT_EQ(plant.state_space().input_names()[6], "Va7");
}

TEST(PlantJsonTest, MalformedFilesGetOneMessageNamingTheField) {
  EXPECT_NE(ErrorOf("{ not json").find("not valid JSON"), std::string::npos);
  EXPECT_NE(ErrorOf("[1, 2]").find("top level must be an object"), std::string::npos);
  json j = Valid();
  j.erase("C");
  EXPECT_NE(ErrorOf(j.dump()).find("missing field 'C'"), std::string::npos);
  j = Valid();
  j["format"] = "other/2";
  EXPECT_NE(ErrorOf(j.dump()).find("field 'format'"), std::string::npos);
  j = Valid();
  j["B"][1].erase(0);
  EXPECT_NE(ErrorOf(j.dump()).find("field 'B' row 1 must be an array of 2 numbers"),
            std::string::npos)
      << ErrorOf(j.dump());
  j = Valid();
  j["A"][0][1] = "x";
  EXPECT_NE(ErrorOf(j.dump()).find("field 'A' entry (0, 1) must be a finite number; got \"x\""),
            std::string::npos);
  j = Valid();
  j["D"].push_back({1.0, 2.0});
  EXPECT_NE(ErrorOf(j.dump()).find("field 'D' must have 2 rows"), std::string::npos);
  j = Valid();
  j["actuators"] = {0, 5};
  EXPECT_NE(
      ErrorOf(j.dump()).find("field 'actuators' entry 1 must be an input index in [0, 2); got 5"),
      std::string::npos);
  j = Valid();
  j["sensors"] = {0};
  EXPECT_NE(ErrorOf(j.dump()).find("same length"), std::string::npos);
  j = Valid();
  j["inputs"] = {"a", "a"};
  EXPECT_NE(ErrorOf(j.dump()).find("field 'inputs'"), std::string::npos);
  EXPECT_EQ(ErrorOf(Valid().dump()), "");
}

TEST(PlantJsonTest, MessagesShowControlCharactersInNamesEscaped) {
  // JSON can spell any control character (here ESC, \u001b); the message shows it as \x1B.
  json j = Valid();
  j["inputs"] = {"a\x1B[2J", "a\x1B[2J"};
  const std::string message = ErrorOf(j.dump());
  EXPECT_NE(message.find("'a\\x1B[2J' appears twice"), std::string::npos) << message;
  EXPECT_EQ(message.find('\x1B'), std::string::npos) << message;
}

TEST(PlantJsonTest, MissingFileIsBadInputNamingThePath) {
  try {
    ReadPlantJson("/nonexistent/plant.json");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/plant.json"), std::string::npos);
  }
}

}  // namespace
}  // namespace metabeam::io
