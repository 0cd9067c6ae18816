// `vipsodom selfcheck`: builds a small pose graph through the factor registry, solves it
// with the Ceres backend and checks that the graph's own error equals Ceres' final cost.
// A quick end-to-end check that an installation works.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <iostream>
#include <random>

#include "cli_command.h"
#include "vipsodom/factors/builtin_factors.h"
#include "vipsodom/graph/ceres_backend.h"
#include "vipsodom/graph/factor_registry.h"

namespace po = boost::program_options;

namespace vipsodom::cli {
namespace {

YAML::Node poseNode(const Pose3& pose) {
  YAML::Node node;
  for (int i = 0; i < 3; ++i) node["translation"].push_back(pose.translation[i]);
  for (int i = 0; i < 4; ++i) node["rotation_xyzw"].push_back(pose.rotation.coeffs()[i]);
  return node;
}

int runSelfcheck(const std::vector<std::string>& args) {
  po::options_description options("selfcheck options");
  int num_poses = 20;
  options.add_options()("poses", po::value<int>(&num_poses)->default_value(20),
                        "poses on the test circle");
  po::variables_map vm;
  if (!parseArguments("selfcheck", "[--poses N]", options, {}, args, vm)) return 0;
  // The upper bound keeps the check a check (a few seconds), not an out-of-memory benchmark.
  if (num_poses < 3 || num_poses > 100000)
    throw std::invalid_argument("--poses must be between 3 and 100000");

  factors::registerBuiltinFactors();
  const FactorRegistry& registry = FactorRegistry::global();
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.05);
  FactorGraph graph;
  Values values;
  std::vector<Pose3> truth;
  for (int i = 0; i < num_poses; ++i) {
    const double yaw = 2.0 * M_PI * i / num_poses;
    truth.push_back(Pose3::fromYaw(yaw + M_PI / 2, {5 * std::cos(yaw), 5 * std::sin(yaw), 0}));
    Pose3 guess = truth.back();
    guess.translation += Eigen::Vector3d(noise(rng), noise(rng), noise(rng)) * 10.0;
    values.insert(X(i), guess);
  }
  YAML::Node prior;
  prior["keys"].push_back("x0");
  prior["measurement"] = poseNode(truth[0]);
  prior["noise"]["sigma"] = 0.01;
  graph.add(registry.create("prior", prior));
  for (int i = 0; i < num_poses; ++i) {
    const int j = (i + 1) % num_poses;  // the last edge closes the loop
    YAML::Node between;
    between["keys"].push_back(Symbol('x', i).string());
    between["keys"].push_back(Symbol('x', j).string());
    between["measurement"] = poseNode(truth[i].inverse() * truth[j]);
    between["noise"]["sigma"] = 0.05;
    between["loss"]["type"] = "cauchy";
    between["loss"]["scale"] = 1.0;
    graph.add(registry.create("between", between));
  }
  CeresBackend backend;
  const SolveSummary summary = backend.solve(graph, values);
  double max_error = 0.0;
  for (int i = 0; i < num_poses; ++i) {
    max_error =
        std::max(max_error, (values.at<Pose3>(X(i)).translation - truth[i].translation).norm());
  }
  const double graph_cost = graph.error(values);
  const double relative =
      std::abs(graph_cost - summary.final_cost) / std::max(1e-12, std::abs(summary.final_cost));
  std::cout << "registered factor kinds:";
  for (const auto& name : registry.names()) std::cout << " " << name;
  std::cout << "\n"
            << summary.brief_report << "\nmax position error " << max_error
            << " m, graph error vs Ceres cost relative difference " << relative << "\n";
  const bool ok = summary.usable && max_error < 1e-3 && relative < 1e-9;
  std::cout << (ok ? "selfcheck: PASS" : "selfcheck: FAIL") << "\n";
  return ok ? 0 : 1;
}

}  // namespace

CliCommand makeSelfcheckCommand() {
  return {"selfcheck", "solve a small pose graph end to end (installation check)", runSelfcheck};
}

}  // namespace vipsodom::cli
