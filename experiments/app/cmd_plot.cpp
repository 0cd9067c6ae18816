// `vipsodom plot RESULTS --out DIR`: the figures of a results tree (result_plots.h) as gnuplot
// scripts + data, rendered to PNG when gnuplot is installed (otherwise scripts only, with a
// note). Exit code 0 also without gnuplot; 2 for an empty or unreadable results tree.
#include <iostream>

#include "cli_command.h"
#include "vipsodom/experiments/result_plots.h"

namespace po = boost::program_options;

namespace vipsodom::cli {
namespace {

namespace ex = vipsodom::experiments;

int runPlot(const std::vector<std::string>& args) {
  po::options_description options("plot options");
  std::string results, out, sweep;
  options.add_options()("results", po::value<std::string>(&results)->required(),
                        "results tree RESULTS/<sweep>/<method>/<lot>/<trajectory>/seed<k>/")(
      "out", po::value<std::string>(&out)->required(), "output directory (OUT/<sweep>/*.png)")(
      "sweep", po::value<std::string>(&sweep), "plot only this sweep")(
      "no-render", po::bool_switch(), "write gnuplot scripts and data only");
  po::positional_options_description positional;
  positional.add("results", 1);
  po::variables_map vm;
  if (!parseArguments("plot", "RESULTS --out DIR [--sweep NAME] [--no-render]", options, positional,
                      args, vm)) {
    return 0;
  }
  const ex::ResultsScan scan = ex::scanResults(results);
  ex::ResultPlotsOptions plot_options;
  plot_options.sweep = sweep;
  plot_options.render = !vm["no-render"].as<bool>();
  const ex::ResultPlotsReport report = ex::plotResults(scan, out, plot_options);
  for (const std::string& note : report.notes) std::cerr << "plot: " << note << "\n";
  std::cout << "plot: " << report.scripts.size() << " figures, " << report.images.size()
            << " PNG in " << out << "\n";
  return 0;
}

}  // namespace

CliCommand makePlotCommand() {
  return {"plot", "figures of a results tree (top views, ATE over time, parameters, seeds)",
          runPlot};
}

}  // namespace vipsodom::cli
