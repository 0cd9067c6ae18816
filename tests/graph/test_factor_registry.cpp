// The extension path a researcher uses: a factor kind defined and registered in this test
// file (outside factors/), created from YAML by name, and optimized with the backend.
#include <ceres/autodiff_cost_function.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "common/factor_testing.h"
#include "vipsodom/factors/builtin_factors.h"
#include "vipsodom/graph/ceres_backend.h"
#include "vipsodom/graph/factor_graph.h"
#include "vipsodom/graph/factor_registry.h"

namespace vipsodom {
namespace {

// Range from a Point3 to a known anchor: r = |p − anchor| − measured.
struct RangeResidual {
  Eigen::Vector3d anchor;
  double measured;
  template <typename T>
  bool operator()(const T* p, T* r) const {
    const T dx = p[0] - anchor.x(), dy = p[1] - anchor.y(), dz = p[2] - anchor.z();
    r[0] = ceres::sqrt(dx * dx + dy * dy + dz * dz) - measured;
    return true;
  }
};

class RangeFactor : public CostFunctionFactor {
 public:
  RangeFactor(Key key, const Eigen::Vector3d& anchor, double measured, NoiseModel noise,
              RobustLoss loss)
      : CostFunctionFactor({key}, std::move(noise), loss,
                           std::make_unique<ceres::AutoDiffCostFunction<RangeResidual, 1, 3>>(
                               new RangeResidual{anchor, measured})) {}
  std::string kind() const override { return "test_range"; }
  std::vector<std::string> variableTypes() const override { return {"Point3"}; }
};

const FactorRegistration kRangeRegistration{
    {"test_range", "range to a known anchor (defined in a test)", [](const YAML::Node& spec) {
       const auto anchor = spec["anchor"].as<std::vector<double>>();
       return std::make_shared<RangeFactor>(
           parseKeys(spec["keys"], 1, "test_range.keys")[0],
           Eigen::Vector3d(anchor.at(0), anchor.at(1), anchor.at(2)), spec["range"].as<double>(),
           parseNoiseModel(spec["noise"], 1, "test_range.noise"),
           parseRobustLoss(spec["loss"], "test_range.loss"));
     }}};

TEST(FactorRegistry, FactorKindFromATestFileIsCreatedFromYamlAndOptimized) {
  const Eigen::Vector3d target(1.0, -2.0, 0.5);
  const std::vector<Eigen::Vector3d> anchors = {
      {0, 0, 0}, {10, 0, 0}, {0, 10, 0}, {0, 0, 10}, {10, 10, 10}};
  FactorGraph graph;
  for (const auto& anchor : anchors) {
    YAML::Node spec =
        YAML::Load("{keys: [p0], noise: {sigma: 0.01}, loss: {type: huber, scale: 2.0}}");
    for (int i = 0; i < 3; ++i) spec["anchor"].push_back(anchor[i]);
    spec["range"] = (target - anchor).norm();
    graph.add(FactorRegistry::global().create("test_range", spec));
  }
  Values values;
  values.insert(Symbol('p', 0), Point3(5, 5, 5));
  CeresBackend backend;
  const SolveSummary summary = backend.solve(graph, values);
  EXPECT_TRUE(summary.usable);
  EXPECT_LT((values.at<Point3>(Symbol('p', 0)) - target).norm(), 1e-6);
  EXPECT_GT(summary.cost_by_kind_before.at("test_range"), 1.0);
  EXPECT_LT(summary.cost_by_kind_after.at("test_range"), 1e-9);
  EXPECT_CORRECT_FACTOR_JACOBIANS(*graph.at(0), values, 1e-6);
}

TEST(FactorRegistry, UnknownKindListsTheRegisteredNames) {
  factors::registerBuiltinFactors();
  try {
    FactorRegistry::global().create("no_such_factor", YAML::Node());
    FAIL();
  } catch (const std::out_of_range& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("no_such_factor"), std::string::npos);
    for (const char* name : {"between", "prior", "marginalization_prior", "test_range"}) {
      EXPECT_NE(message.find(name), std::string::npos) << message;
    }
  }
}

TEST(FactorRegistry, EnabledKindsFromConfig) {
  factors::registerBuiltinFactors();
  const YAML::Node config =
      YAML::Load("{prior: {enabled: true}, between: {enabled: false}, test_range: {}}");
  const auto enabled = FactorRegistry::global().enabledKinds(config);
  EXPECT_EQ(enabled, (std::vector<std::string>{"prior", "test_range"}));
  EXPECT_THROW(FactorRegistry::global().enabledKinds(YAML::Load("{prior: {enabled: maybe}}")),
               std::invalid_argument);
  try {
    FactorRegistry::global().enabledKinds(YAML::Load("{reprojektion: {enabled: true}}"));
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("factors.reprojektion"), std::string::npos);
  }
}

TEST(FactorRegistry, BadSpecsGiveMessagesNamingTheKey) {
  factors::registerBuiltinFactors();
  const auto expectMessage = [](const std::string& kind, const std::string& yaml,
                                const std::string& fragment) {
    try {
      FactorRegistry::global().create(kind, YAML::Load(yaml));
      ADD_FAILURE() << "expected an error for " << yaml;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expectMessage("between", "{keys: [x0], noise: {sigma: 1}}", "between.keys");
  expectMessage("between",
                "{keys: [x0, x1], measurement: {translation: [1, 2]}, noise: {sigma: 1}}",
                "between.measurement");
  expectMessage("prior",
                "{keys: [x0], measurement: {translation: [0, 0, 0]}, noise: {sigmas: [1]}}",
                "prior.noise");
  expectMessage("prior",
                "{keys: [x0], measurement: {translation: [0, 0, 0]}, noise: {sigma: 1}, "
                "loss: {type: tukey}}",
                "accepted: none, huber, cauchy");
}

// error(values) must equal the cost Ceres assigns to the block, for every robust loss.
TEST(Factor, ErrorEqualsCeresCostWithEveryLoss) {
  for (const RobustLoss loss :
       {RobustLoss::none(), RobustLoss::huber(0.5), RobustLoss::cauchy(0.7)}) {
    FactorGraph graph;
    Values values;
    values.insert(Symbol('p', 0), Point3(3, 1, 2));
    graph.add(std::make_shared<RangeFactor>(Symbol('p', 0), Eigen::Vector3d::Zero(), 2.0,
                                            NoiseModel::isotropic(1, 0.3), loss));
    SolverOptions options;
    options.max_iterations = 0;  // evaluate only
    CeresBackend backend(options);
    const SolveSummary summary = backend.solve(graph, values);
    EXPECT_NEAR(graph.error(values), summary.initial_cost, 1e-12 * summary.initial_cost)
        << loss.name();
  }
}

}  // namespace
}  // namespace vipsodom
