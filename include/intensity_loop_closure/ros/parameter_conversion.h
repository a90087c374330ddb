#pragma once
/// @file parameter_conversion.h
/// @brief A ROS parameter namespace (XmlRpc::XmlRpcValue, as NodeHandle::getParam returns it)
/// as a YAML::Node, so that parameters and the YAML files in config/ share one schema and one
/// validation (ilc::detectorSettingsFromYaml).

#include <string>

#include <xmlrpcpp/XmlRpcValue.h>
#include <yaml-cpp/yaml.h>

namespace ilc {

/// @brief Converts @p value to YAML: structs become maps, arrays sequences, and scalars the
/// text the YAML reader parses back to the same value (doubles always with a decimal point or
/// exponent, so that a double never reads as an integer; infinities and NaN as .inf/.nan).
/// @p key names the value in errors (e.g. "matcher.ratio"). Throws ConfigError for base64 and
/// date-time values, which no parameter of this package takes.
YAML::Node toYaml(const XmlRpc::XmlRpcValue& value, const std::string& key = "");

/// @brief The text of a double that YAML reads back as the same double.
std::string yamlDouble(double value);

}  // namespace ilc
