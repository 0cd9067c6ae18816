// `vipsodom eval` end to end: runs the built executable (path from $VIPSODOM_CLI, set by
// CTest) on the TUM fr1/xyz files and checks the JSON it writes and its exit codes.
#include <gtest/gtest.h>

#include "common/cli_testing.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "common/factor_testing.h"

namespace {

namespace fs = std::filesystem;

using vipsodom::testing::cliPath;
using vipsodom::testing::readAll;
using vipsodom::testing::runCli;

double jsonNumberAfter(const std::string& json, const std::string& object, const std::string& key) {
  const auto start = json.find("\"" + object + "\"");
  if (start == std::string::npos) return -1.0;
  std::smatch match;
  const std::string rest = json.substr(start);
  if (!std::regex_search(rest, match, std::regex("\"" + key + "\": ([-0-9.eE+]+)"))) return -1.0;
  return std::stod(match[1]);
}

TEST(EvaluationCli, WritesJsonWithTheKnownRmseAndRejectsBadInput) {
  if (cliPath().empty()) GTEST_SKIP() << "VIPSODOM_CLI not set (run through ctest)";
  VIPSODOM_REQUIRE_SHARED_DATA(dir, "tum-fr1-xyz");
  const fs::path work = fs::temp_directory_path() / "vipsodom_eval_cli_test";
  fs::create_directories(work);
  const std::string gt = dir + "/freiburg1_xyz-groundtruth.txt";
  const std::string est = dir + "/freiburg1_xyz-rgbdslam_drift.txt";
  const fs::path json = work / "metrics.json";
  ASSERT_EQ(runCli("eval '" + gt + "' '" + est + "' --align sim3 --rpe-delta 0.1 --json '" +
                       json.string() + "'",
                   work / "log.txt"),
            0)
      << readAll(work / "log.txt");
  const std::string text = readAll(json);
  EXPECT_NEAR(jsonNumberAfter(text, "ate_translation", "rmse"), 0.013389, 1e-5) << text;
  EXPECT_NEAR(jsonNumberAfter(text, "associated_poses", "associated_poses"), 785, 0) << text;
  EXPECT_NE(text.find("\"rpe\""), std::string::npos);
  const std::string log = readAll(work / "log.txt");
  for (const char* key : {"rmse", "mean", "median", "std", "min", "max"}) {
    EXPECT_NE(log.find(key), std::string::npos) << key;
  }
  // Bad alignment name and missing file: exit code 2 with a message naming the problem.
  EXPECT_EQ(runCli("eval '" + gt + "' '" + est + "' --align bogus", work / "bad.txt"), 2);
  EXPECT_NE(readAll(work / "bad.txt").find("none, origin, se3, sim3, posyaw"), std::string::npos);
  EXPECT_EQ(runCli("eval '" + gt + "' '" + (work / "missing.txt").string() + "'",
                   work / "missing.txt.log"),
            2);
  EXPECT_NE(readAll(work / "missing.txt.log").find("missing.txt: cannot open"), std::string::npos);
  fs::remove_all(work);
}

}  // namespace
