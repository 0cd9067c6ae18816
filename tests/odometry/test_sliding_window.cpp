// The sliding-window estimator on simulated parking-lot runs: configuration errors, accuracy
// of VIPS and VINS, the batch reference, failure handling, and the ablation switches.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <cstdlib>
#include <iostream>
#include <map>
#include <sstream>

#include "vipsodom/datasets/simulator.h"
#include "vipsodom/datasets/trajectory_gen.h"
#include "vipsodom/experiments/evaluation.h"
#include "vipsodom/odometry/estimator.h"
#include "vipsodom/odometry/sliding_window_config.h"
#include "vipsodom/odometry/sliding_window_estimator.h"

namespace vipsodom::odometry {
namespace {

std::string methodPath(const std::string& name) {
  return std::string(VIPSODOM_SOURCE_DIR) + "/experiments/configs/methods/" + name + ".yaml";
}

YAML::Node method(const std::string& name) { return YAML::LoadFile(methodPath(name)); }

// The simulations are cached: several tests use the same runs.
const datasets::Simulation& simulation(const std::string& lot, const std::string& maneuver,
                                       std::uint64_t seed = 1, bool noise_free = false) {
  static std::map<std::string, datasets::Simulation> cache;
  const std::string key =
      lot + "/" + maneuver + "/" + std::to_string(seed) + (noise_free ? "/clean" : "");
  auto it = cache.find(key);
  if (it == cache.end()) {
    datasets::SimConfig config;
    config.noise_free = noise_free;
    it = cache.emplace(key, datasets::simulate(lot, maneuver, seed, config)).first;
  }
  return it->second;
}

struct Result {
  RunOutput output;
  double ate_rmse = 0.0;
  double length = 0.0;
};

Result runMethod(const YAML::Node& config, const datasets::Dataset& dataset) {
  Result result;
  result.output = makeEstimator(config, "test")->run(dataset);
  if (!result.output.failed) {
    const auto evaluation =
        experiments::evaluateTrajectory(dataset.groundtruth, result.output.trajectory);
    result.ate_rmse = evaluation.ate.rmse;
    result.length = evaluation.path_length;
  }
  return result;
}

TEST(SlidingWindowConfig, UnknownAndBadKeysNameTheKey) {
  YAML::Node config = method("vips");
  config["backend"]["windw_size"] = 3;
  try {
    SlidingWindowConfig::fromYaml(config, "vips.yaml");
    FAIL() << "unknown key accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("vips.yaml.backend.windw_size"), std::string::npos)
        << error.what();
  }
  config = method("vips");
  config["backend"]["mode"] = "offline";
  EXPECT_THROW(SlidingWindowConfig::fromYaml(config, "vips.yaml"), std::invalid_argument);
  config = method("vips");
  config["factors"]["between"]["enabled"] = true;
  EXPECT_THROW(SlidingWindowConfig::fromYaml(config, "vips.yaml"), std::invalid_argument);
  config = method("vips");
  config["estimator"] = "particle_filter";
  EXPECT_THROW(makeEstimator(config, "vips.yaml"), std::invalid_argument);
}

TEST(SlidingWindowConfig, EveryMethodConfigParses) {
  for (const char* name : {"vips", "vips_front", "vips_back", "vips_hardmatch", "vips_noreweight",
                           "vins", "visslam"}) {
    SCOPED_TRACE(name);
    const auto config = SlidingWindowConfig::fromYaml(method(name), name);
    EXPECT_EQ(config.method, name);
  }
  const auto vips = SlidingWindowConfig::fromYaml(method("vips"), "vips");
  EXPECT_TRUE(vips.frontend.ps_features && vips.ps_registration.enabled &&
              vips.ps_registration.reweight);
  const auto front = SlidingWindowConfig::fromYaml(method("vips_front"), "vips_front");
  EXPECT_TRUE(front.frontend.ps_features && !front.ps_registration.enabled);
  const auto back = SlidingWindowConfig::fromYaml(method("vips_back"), "vips_back");
  EXPECT_TRUE(!back.frontend.ps_features && back.ps_registration.enabled);
  const auto vins = SlidingWindowConfig::fromYaml(method("vins"), "vins");
  EXPECT_FALSE(vins.useSlots());
  const auto visslam = SlidingWindowConfig::fromYaml(method("visslam"), "visslam");
  EXPECT_FALSE(visslam.imu_wss.use_wss);
  EXPECT_EQ(visslam.slots.tracking.association, perception::SlotAssociation::kHardMatch);
}

TEST(SlidingWindow, NoiseFreeRunIsAccurate) {
  const auto& sim = simulation("lot1", "left_90deg", 1, /*noise_free=*/true);
  const Result result = runMethod(method("vins"), sim.dataset);
  ASSERT_FALSE(result.output.failed) << result.output.failure_reason;
  EXPECT_EQ(result.output.resets, 0);
  // One pose per camera frame.
  EXPECT_EQ(result.output.trajectory.size(), sim.dataset.camera_frame_times.size());
  std::cout << "noise-free vins lot1/left_90deg: ATE " << result.ate_rmse << " m over "
            << result.length << " m\n";
  EXPECT_LT(result.ate_rmse, 0.03);
}

}  // namespace
}  // namespace vipsodom::odometry

namespace vipsodom::odometry {
namespace {

// Accuracy table over the benchmark (not part of the suite: ~1 min per method on 2 cores):
//   VIPSODOM_METHODS="vins vips" VIPSODOM_SEEDS="1" VIPSODOM_LOTS="lot1 lot2" \
//   build/tests/test_odometry --gtest_also_run_disabled_tests --gtest_filter='*BenchmarkTable*'
TEST(SlidingWindow, DISABLED_BenchmarkTable) {
  auto words = [](const char* env, const std::string& fallback) {
    std::vector<std::string> out;
    std::istringstream in(std::getenv(env) ? std::getenv(env) : fallback);
    for (std::string word; in >> word;) out.push_back(word);
    return out;
  };
  const auto methods = words("VIPSODOM_METHODS", "vins vips");
  const auto seeds = words("VIPSODOM_SEEDS", "1");
  const auto lots = words("VIPSODOM_LOTS", "lot1 lot2");
  const auto maneuvers = words("VIPSODOM_MANEUVERS", "");
  std::cout << "lot/trajectory";
  for (const auto& m : methods) std::cout << "\t" << m;
  std::cout << "\n";
  for (const auto& lot : lots) {
    for (const auto& maneuver : maneuvers.empty() ? datasets::maneuverNames() : maneuvers) {
      for (const auto& seed : seeds) {
        const auto& sim = simulation(lot, maneuver, std::stoul(seed));
        std::cout << lot << "/" << maneuver << "/s" << seed;
        for (const auto& m : methods) {
          YAML::Node config = YAML::LoadFile(methodPath(m.substr(0, m.find('@'))));
          if (m.find('@') != std::string::npos) {  // vips@backend.mode=batch
            const std::string assignment = m.substr(m.find('@') + 1);
            const std::string key = assignment.substr(0, assignment.find('='));
            const std::string value = assignment.substr(assignment.find('=') + 1);
            config[key.substr(0, key.find('.'))][key.substr(key.find('.') + 1)] = YAML::Load(value);
          }
          const auto start = std::chrono::steady_clock::now();
          const Result result = runMethod(config, sim.dataset);
          const double wall =
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
          if (const char* dump = std::getenv("VIPSODOM_DUMP_DIR")) {
            const std::string stem = std::string(dump) + "/" + lot + "_" + maneuver + "_s" + seed;
            datasets::writeTumTrajectory(stem + "_gt.tum", sim.dataset.groundtruth);
            datasets::writeTumTrajectory(stem + "_" + m + ".tum", result.output.trajectory);
            for (const auto& event : result.output.events)
              std::cout << "\n  [" << event.t << " " << event.kind << "] " << event.message;
            for (const auto& [name, value] : result.output.stats)
              std::cout << "\n  " << name << " = " << value;
            std::cout << "\n";
          }
          if (result.output.failed)
            std::cout << "\tfail";
          else
            std::cout << "\t" << result.ate_rmse << " (r" << result.output.resets << ", " << wall
                      << "s)";
        }
        std::cout << std::endl;
      }
    }
  }
}

}  // namespace
}  // namespace vipsodom::odometry
