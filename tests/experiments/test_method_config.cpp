// Method configs: lookup by name, --set overrides (types, lists, errors naming the key), the
// resolved YAML text.
#include <gtest/gtest.h>

#include <fstream>

#include "test_table_fixture.h"
#include "vipsodom/experiments/method_config.h"

namespace {

namespace fs = std::filesystem;
using namespace vipsodom::experiments;

// A config directory of its own, so the tests do not depend on the shipped method files.
struct ConfigTree {
  vipsodom::testing::TemporaryDirectory dir{"method_config"};
  ConfigTree() {
    fs::create_directories(dir.path() / "methods");
    std::ofstream(dir.path() / "methods" / "demo.yaml")
        << "# a demo method\nmethod: demo\nestimator: ekf\nfrontend:\n  max_features: 110\n"
           "  mode: measurements\nbackend:\n  window_size: 10\n  solver: {max_iterations: 8}\n"
           "weights: [1, 2]\n";
  }
  std::string root() const { return dir.path().string(); }
};

TEST(MethodConfig, LoadsByNameAndByPath) {
  ConfigTree tree;
  const MethodConfig by_name = loadMethodConfig("demo", {}, tree.root());
  EXPECT_EQ(by_name.name, "demo");
  EXPECT_EQ(by_name.file, fs::weakly_canonical(tree.dir.path() / "methods" / "demo.yaml"));
  EXPECT_EQ(by_name.config["frontend"]["max_features"].as<int>(), 110);
  const MethodConfig by_path =
      loadMethodConfig((tree.dir.path() / "methods" / "demo.yaml").string(), {}, "/nonexistent");
  EXPECT_EQ(by_path.name, "demo");
  EXPECT_EQ(by_path.config["backend"]["window_size"].as<int>(), 10);
}

TEST(MethodConfig, UnknownMethodListsTheAvailableOnes) {
  ConfigTree tree;
  try {
    loadMethodConfig("dmeo", {}, tree.root());
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("unknown method 'dmeo'"), std::string::npos) << message;
    EXPECT_NE(message.find("available: demo"), std::string::npos) << message;
  }
  EXPECT_THROW(loadMethodConfig("../demo", {}, tree.root()), std::invalid_argument);
}

TEST(MethodConfig, OverridesAreYamlParsed) {
  ConfigTree tree;
  const MethodConfig method = loadMethodConfig(
      "demo",
      {parseOverride("frontend.max_features=50"), parseOverride("frontend.mode=images"),
       parseOverride("backend.solver.max_iterations=3"), parseOverride("weights=[4, 5, 6]"),
       parseOverride("backend.solver={max_iterations: 2, linear_solver: DENSE_QR}")},
      tree.root());
  EXPECT_EQ(method.config["frontend"]["max_features"].as<int>(), 50);
  EXPECT_EQ(method.config["frontend"]["mode"].as<std::string>(), "images");
  ASSERT_TRUE(method.config["weights"].IsSequence());
  EXPECT_EQ(method.config["weights"].size(), 3u);
  EXPECT_EQ(method.config["weights"][2].as<int>(), 6);
  // The later override of the whole map wins over the earlier one of its member.
  EXPECT_EQ(method.config["backend"]["solver"]["max_iterations"].as<int>(), 2);
  EXPECT_EQ(method.config["backend"]["solver"]["linear_solver"].as<std::string>(), "DENSE_QR");
  // Untouched keys keep their values, in order.
  EXPECT_EQ(method.config["backend"]["window_size"].as<int>(), 10);
  EXPECT_EQ(method.overrides.size(), 5u);
}

TEST(MethodConfig, OverrideOfAMissingKeyNamesIt) {
  ConfigTree tree;
  try {
    loadMethodConfig("demo", {parseOverride("frontend.max_featres=50")}, tree.root());
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("frontend.max_featres"), std::string::npos) << message;
    EXPECT_NE(message.find("no key 'max_featres' in 'frontend'"), std::string::npos) << message;
    EXPECT_NE(message.find("max_features, mode"), std::string::npos) << message;
  }
  try {
    loadMethodConfig("demo", {parseOverride("frontend.max_features.x=1")}, tree.root());
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("'frontend.max_features' is not a map"),
              std::string::npos)
        << error.what();
  }
  EXPECT_THROW(loadMethodConfig("demo", {parseOverride("nothing=1")}, tree.root()),
               std::invalid_argument);
}

TEST(MethodConfig, OverrideSyntaxErrors) {
  EXPECT_THROW(parseOverride("frontend.max_features"), std::invalid_argument);
  EXPECT_THROW(parseOverride("=5"), std::invalid_argument);
  EXPECT_THROW(parseOverride("frontend..x=5"), std::invalid_argument);
  EXPECT_THROW(parseOverride("frontend.x="), std::invalid_argument);
  const ConfigOverride o = parseOverride("a.b=x=y");  // only the first '=' splits
  EXPECT_EQ(o.key, "a.b");
  EXPECT_EQ(o.value, "x=y");
  ConfigTree tree;
  EXPECT_THROW(loadMethodConfig("demo", {parseOverride("weights=[1, 2")}, tree.root()),
               std::invalid_argument);
}

TEST(MethodConfig, ResolvedYamlRoundTripsWithHeader) {
  ConfigTree tree;
  const MethodConfig method =
      loadMethodConfig("demo", {parseOverride("frontend.max_features=200")}, tree.root());
  const std::string text = resolvedConfigYaml(method.config, "method demo\noverride x");
  EXPECT_EQ(text.rfind("# method demo\n# override x\n", 0), 0u) << text;
  const YAML::Node back = YAML::Load(text);
  EXPECT_EQ(back["frontend"]["max_features"].as<int>(), 200);
  EXPECT_EQ(yamlValueText(back), yamlValueText(method.config));
  EXPECT_EQ(yamlValueText(lookupKey(back, "backend.solver.max_iterations")), "8");
  EXPECT_FALSE(lookupKey(back, "backend.nothing").IsDefined());
}

TEST(MethodConfig, ShippedMethodsAreFound) {
  // The source tree's configs, found from the test executable (build/tests/test_experiments).
  const auto methods = availableMethods();
  for (const char* name : {"vips", "vins", "visslam", "vips_front", "vips_back", "vips_hardmatch",
                           "vips_noreweight"}) {
    EXPECT_NE(std::find(methods.begin(), methods.end(), name), methods.end()) << name;
  }
  EXPECT_EQ(loadMethodConfig("vips").config["backend"]["window_size"].as<int>(), 10);
}

}  // namespace
