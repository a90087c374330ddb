#include "intensity_loop_closure/ros/parameter_conversion.h"

#include <cmath>
#include <cstdio>
#include <cstring>

#include "intensity_loop_closure/io/config_yaml.h"

namespace ilc {

std::string yamlDouble(double value) {
  if (std::isnan(value)) return ".nan";
  if (std::isinf(value)) return value > 0 ? ".inf" : "-.inf";
  char buf[40];
  // 17 significant digits round-trip every double.
  std::snprintf(buf, sizeof(buf), "%.17g", value);
  std::string text = buf;
  if (text.find_first_of(".eEn") == std::string::npos) text += ".0";
  return text;
}

YAML::Node toYaml(const XmlRpc::XmlRpcValue& value, const std::string& key) {
  // The XmlRpcValue accessors are non-const; the value is not modified.
  XmlRpc::XmlRpcValue& v = const_cast<XmlRpc::XmlRpcValue&>(value);
  const std::string name = key.empty() ? "the parameter namespace" : "'" + key + "'";
  switch (v.getType()) {
    case XmlRpc::XmlRpcValue::TypeBoolean:
      return YAML::Node(static_cast<bool>(v) ? "true" : "false");
    case XmlRpc::XmlRpcValue::TypeInt:
      return YAML::Node(std::to_string(static_cast<int>(v)));
    case XmlRpc::XmlRpcValue::TypeDouble:
      return YAML::Node(yamlDouble(static_cast<double>(v)));
    case XmlRpc::XmlRpcValue::TypeString:
      return YAML::Node(static_cast<std::string>(v));
    case XmlRpc::XmlRpcValue::TypeArray: {
      YAML::Node seq(YAML::NodeType::Sequence);
      for (int i = 0; i < v.size(); ++i) {
        seq.push_back(toYaml(v[i], key + "[" + std::to_string(i) + "]"));
      }
      return seq;
    }
    case XmlRpc::XmlRpcValue::TypeStruct: {
      YAML::Node map(YAML::NodeType::Map);
      for (auto it = v.begin(); it != v.end(); ++it) {
        map[it->first] = toYaml(it->second, key.empty() ? it->first : key + "." + it->first);
      }
      return map;
    }
    case XmlRpc::XmlRpcValue::TypeInvalid:
      return YAML::Node(YAML::NodeType::Null);
    case XmlRpc::XmlRpcValue::TypeBase64:
    case XmlRpc::XmlRpcValue::TypeDateTime:
      break;
  }
  throw ConfigError("parameter " + name +
                    " is binary or a date-time value, which no parameter takes (allowed: "
                    "booleans, numbers, strings, lists and maps)");
}

}  // namespace ilc
