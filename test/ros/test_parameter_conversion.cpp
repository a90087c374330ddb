// A parameter namespace as getParam returns it (XmlRpcValue), converted to YAML and read back by
// the same YAML accessors the configuration loader uses.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "intensity_loop_closure/io/config_yaml.h"
#include "intensity_loop_closure/ros/parameter_conversion.h"

namespace ilc {
namespace {

TEST(ParameterConversion, ScalarsKeepTheirTypes) {
  XmlRpc::XmlRpcValue v;
  v["flag"] = true;
  v["count"] = 120;
  v["ratio"] = 0.85;
  v["whole_double"] = 5.0;
  v["name"] = std::string("os1-64");
  v["numeric_string"] = std::string("42");
  const YAML::Node y = toYaml(v);
  ASSERT_TRUE(y.IsMap());
  EXPECT_EQ(y.size(), 6U);
  EXPECT_TRUE(y["flag"].as<bool>());
  EXPECT_EQ(y["count"].as<int>(), 120);
  EXPECT_DOUBLE_EQ(y["ratio"].as<double>(), 0.85);
  // A double parameter stays a double: the loader must see 5.0, not the integer 5.
  EXPECT_EQ(y["whole_double"].as<std::string>(), "5.0");
  EXPECT_THROW(y["whole_double"].as<int>(), YAML::Exception);
  EXPECT_DOUBLE_EQ(y["whole_double"].as<double>(), 5.0);
  EXPECT_EQ(y["name"].as<std::string>(), "os1-64");
  EXPECT_EQ(y["numeric_string"].as<std::string>(), "42");
  // An int parameter reads as a double too (min_score: 0 in a launch file).
  EXPECT_DOUBLE_EQ(y["count"].as<double>(), 120.0);
}

TEST(ParameterConversion, DoublesRoundTrip) {
  for (const double d : {0.1, 1e-300, -2.5e17, 3.141592653589793, 1.0 / 3.0, 0.0, -0.0}) {
    EXPECT_EQ(YAML::Node(yamlDouble(d)).as<double>(), d) << yamlDouble(d);
  }
  EXPECT_TRUE(
      std::isinf(YAML::Node(yamlDouble(std::numeric_limits<double>::infinity())).as<double>()));
  EXPECT_LT(YAML::Node(yamlDouble(-std::numeric_limits<double>::infinity())).as<double>(), 0.0);
  EXPECT_TRUE(std::isnan(YAML::Node(yamlDouble(std::nan(""))).as<double>()));
}

TEST(ParameterConversion, NestedMapsAndLists) {
  XmlRpc::XmlRpcValue v;
  v["matcher"]["ratio"] = 0.8;
  v["matcher"]["mutual"] = false;
  v["projection"]["intensity"]["mapping"] = std::string("percentile");
  v["list"][0] = 1;
  v["list"][1] = std::string("two");
  v["list"][2] = 3.5;
  const YAML::Node y = toYaml(v);
  EXPECT_DOUBLE_EQ(y["matcher"]["ratio"].as<double>(), 0.8);
  EXPECT_FALSE(y["matcher"]["mutual"].as<bool>());
  EXPECT_EQ(y["projection"]["intensity"]["mapping"].as<std::string>(), "percentile");
  ASSERT_TRUE(y["list"].IsSequence());
  ASSERT_EQ(y["list"].size(), 3U);
  EXPECT_EQ(y["list"][0].as<int>(), 1);
  EXPECT_EQ(y["list"][1].as<std::string>(), "two");
  EXPECT_DOUBLE_EQ(y["list"][2].as<double>(), 3.5);
}

TEST(ParameterConversion, BinaryValuesAreNamedInTheError) {
  XmlRpc::XmlRpcValue v;
  char bytes[3] = {1, 2, 3};
  v["matcher"]["blob"] = XmlRpc::XmlRpcValue(bytes, 3);
  try {
    toYaml(v);
    FAIL() << "a base64 value was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("'matcher.blob'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace ilc
