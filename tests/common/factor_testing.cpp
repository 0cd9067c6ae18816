#include "factor_testing.h"

#include <cstdlib>
#include <filesystem>
#include <sstream>

namespace vipsodom::testing {

::testing::AssertionResult correctJacobians(const Factor& factor, const Values& values,
                                            double tolerance, double step) {
  Eigen::VectorXd r0;
  std::vector<Eigen::MatrixXd> analytic;
  factor.linearize(values, &r0, &analytic);
  for (std::size_t i = 0; i < factor.keys().size(); ++i) {
    const Key key = factor.keys()[i];
    const VariableType& type = values.type(key);
    Eigen::MatrixXd numeric(r0.size(), type.tangent_size);
    for (int k = 0; k < type.tangent_size; ++k) {
      Values plus = values, minus = values;
      Eigen::VectorXd delta = Eigen::VectorXd::Zero(type.tangent_size);
      delta[k] = step;
      plus.retract(key, delta);
      minus.retract(key, -delta);
      numeric.col(k) = (factor.whitenedError(plus) - factor.whitenedError(minus)) / (2 * step);
    }
    const Eigen::MatrixXd scale = numeric.cwiseAbs().cwiseMax(1.0);
    const Eigen::MatrixXd rel = (analytic[i] - numeric).cwiseAbs().cwiseQuotient(scale);
    Eigen::Index row, col;
    const double worst = rel.maxCoeff(&row, &col);
    if (!(worst <= tolerance)) {
      std::ostringstream msg;
      msg << factor.kind() << " factor: Jacobian w.r.t. " << keyToString(key) << " (" << type.name
          << ") entry (" << row << ", " << col << ") analytic " << analytic[i](row, col)
          << " vs numeric " << numeric(row, col) << " (error " << worst << " > " << tolerance
          << ")\nanalytic:\n"
          << analytic[i] << "\nnumeric:\n"
          << numeric;
      return ::testing::AssertionFailure() << msg.str();
    }
  }
  return ::testing::AssertionSuccess();
}

Pose3 randomPose(std::mt19937& rng, double extent) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(-extent, extent);
  Eigen::Quaterniond q(gauss(rng), gauss(rng), gauss(rng), gauss(rng));
  return Pose3(q.normalized(), Eigen::Vector3d(uniform(rng), uniform(rng), uniform(rng)));
}

std::string sharedDataPath(const std::string& relative) {
  namespace fs = std::filesystem;
  std::vector<fs::path> roots;
  if (const char* env = std::getenv("VIPS_SHARED_DATA")) roots.emplace_back(env);
  roots.emplace_back(VIPSODOM_SHARED_DATA_DIR);
  for (const auto& root : roots) {
    const fs::path candidate = root / relative;
    if (fs::exists(candidate)) return candidate.string();
  }
  return {};
}

}  // namespace vipsodom::testing
