// Every class declared in nodelet_plugins.xml is found by pluginlib through package.xml's export
// and can be instantiated from the library the XML names (onInit is not called).
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <nodelet/nodelet.h>
#include <pluginlib/class_loader.hpp>

#include "test_data.h"

namespace {

struct DeclaredClass {
  std::string name, type, base;
};

std::string readFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<DeclaredClass> declaredClasses(const std::string& xml) {
  std::vector<DeclaredClass> out;
  const std::regex cls(R"(<class\s+([^>]*)>)");
  const std::regex attr(R"re((\w+)="([^"]*)")re");
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), cls); it != std::sregex_iterator();
       ++it) {
    DeclaredClass c;
    const std::string attrs = (*it)[1];
    for (auto a = std::sregex_iterator(attrs.begin(), attrs.end(), attr);
         a != std::sregex_iterator(); ++a) {
      if ((*a)[1] == "name") c.name = (*a)[2];
      if ((*a)[1] == "type") c.type = (*a)[2];
      if ((*a)[1] == "base_class_type") c.base = (*a)[2];
    }
    out.push_back(c);
  }
  return out;
}

TEST(NodeletPlugins, EveryDeclaredClassLoads) {
  const std::string xml_path = ilc::test::sourceDir() + "/nodelet_plugins.xml";
  const std::string xml = readFile(xml_path);
  ASSERT_FALSE(xml.empty()) << xml_path;
  const std::vector<DeclaredClass> classes = declaredClasses(xml);
  ASSERT_FALSE(classes.empty());
  std::smatch lib;
  ASSERT_TRUE(std::regex_search(xml, lib, std::regex(R"re(<library\s+path="lib/(\w+)")re")));
  const std::string library = lib[1];

  pluginlib::ClassLoader<nodelet::Nodelet> loader("nodelet", "nodelet::Nodelet");
  bool exported = false;
  for (const auto& p : loader.getPluginXmlPaths()) {
    exported =
        exported || (p.find("nodelet_plugins.xml") != std::string::npos && readFile(p) == xml);
  }
  EXPECT_TRUE(exported) << "package.xml does not export " << xml_path;
  for (const DeclaredClass& c : classes) {
    EXPECT_EQ(c.base, "nodelet::Nodelet") << c.name;
    ASSERT_TRUE(loader.isClassAvailable(c.name)) << c.name;
    EXPECT_EQ(loader.getClassType(c.name), c.type);
    EXPECT_NE(loader.getClassLibraryPath(c.name).find(library), std::string::npos)
        << loader.getClassLibraryPath(c.name);
    pluginlib::UniquePtr<nodelet::Nodelet> instance;
    ASSERT_NO_THROW(instance = loader.createUniqueInstance(c.name)) << c.name;
    EXPECT_NE(instance.get(), nullptr) << c.name;
  }
}

}  // namespace
