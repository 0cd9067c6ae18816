// `vipsodom eval GT EST`: evo-compatible trajectory evaluation (association by timestamp,
// alignment, translation/rotation APE and optional RPE), printed like evo_ape/evo_rpe and
// optionally written as JSON.
#include <iostream>
#include <sstream>

#include "cli_command.h"
#include "vipsodom/datasets/atomic_file.h"
#include "vipsodom/datasets/trajectory_io.h"
#include "vipsodom/experiments/evaluation.h"

namespace po = boost::program_options;

namespace vipsodom::cli {
namespace {

int runEval(const std::vector<std::string>& args) {
  po::options_description options("eval options");
  std::string gt_path, est_path, align = "posyaw", json_path, aligned_path;
  experiments::EvaluationOptions evaluation;
  options.add_options()("gt", po::value<std::string>(&gt_path)->required(),
                        "ground truth: TUM file, EuRoC csv, or EuRoC sequence directory")(
      "est", po::value<std::string>(&est_path)->required(), "estimate: TUM file (or EuRoC csv)")(
      "align", po::value<std::string>(&align)->default_value("posyaw"),
      "alignment: none | origin | se3 | sim3 | posyaw (yaw about z + translation)")(
      "max-dt", po::value<double>(&evaluation.max_dt)->default_value(0.01),
      "max. timestamp difference for association (s)")(
      "t-offset", po::value<double>(&evaluation.est_time_offset)->default_value(0.0),
      "time offset added to the estimate's stamps (s)")(
      "rpe-delta", po::value<double>(&evaluation.rpe_delta)->default_value(0.0),
      "RPE over this ground-truth path distance (m); 0 = no RPE")(
      "rpe-all-pairs", po::bool_switch(&evaluation.rpe_all_pairs),
      "RPE from every pose (pairs within 10 % of the delta) instead of consecutive segments")(
      "json", po::value<std::string>(&json_path), "write all results as JSON to FILE")(
      "save-aligned", po::value<std::string>(&aligned_path),
      "write the associated, aligned estimate as TUM to FILE");
  po::positional_options_description positional;
  positional.add("gt", 1).add("est", 1);
  po::variables_map vm;
  if (!parseArguments("eval",
                      "GT EST [--align none|origin|se3|sim3|posyaw] [--max-dt S] "
                      "[--rpe-delta M] [--json FILE]",
                      options, positional, args, vm)) {
    return 0;
  }
  evaluation.alignment = experiments::parseAlignmentMode(align);
  if (!(evaluation.max_dt >= 0.0)) throw std::invalid_argument("--max-dt must be >= 0");
  if (evaluation.rpe_delta < 0.0) throw std::invalid_argument("--rpe-delta must be >= 0");

  const datasets::Trajectory gt = datasets::readTrajectory(gt_path);
  const datasets::Trajectory est = datasets::readTrajectory(est_path);
  std::cout << "ground truth: " << gt.size() << " poses from " << gt_path << "\n"
            << "estimate:     " << est.size() << " poses from " << est_path << "\n";
  const experiments::EvaluationResult result = experiments::evaluateTrajectory(gt, est, evaluation);
  std::cout << experiments::formatReport(result);

  if (!json_path.empty()) {
    // Name the inputs so a metrics file can be traced back to its trajectories.
    const std::string json =
        experiments::toJson(result, {{"gt_file", gt_path}, {"est_file", est_path}});
    datasets::writeFileAtomically(json_path, json);
    std::cout << "\nwrote " << json_path << "\n";
  }
  if (!aligned_path.empty()) {
    datasets::writeTumTrajectory(aligned_path, result.est_aligned,
                                 "estimate " + est_path + " aligned (" + align + ") to " + gt_path);
    std::cout << "wrote " << aligned_path << "\n";
  }
  return 0;
}

}  // namespace

CliCommand makeEvalCommand() {
  return {"eval", "evaluate a trajectory against ground truth (ATE/RPE, evo-compatible)", runEval};
}

}  // namespace vipsodom::cli
