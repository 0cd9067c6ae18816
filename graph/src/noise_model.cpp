#include "vipsodom/graph/noise_model.h"

#include <yaml-cpp/yaml.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <stdexcept>

namespace vipsodom {

NoiseModel NoiseModel::isotropic(int dim, double sigma) {
  if (dim <= 0 || !(sigma > 0.0)) {
    throw std::invalid_argument("isotropic noise needs dim > 0 and sigma > 0, got dim " +
                                std::to_string(dim) + ", sigma " + std::to_string(sigma));
  }
  return NoiseModel(Eigen::MatrixXd::Identity(dim, dim) / sigma);
}

NoiseModel NoiseModel::diagonal(const Eigen::VectorXd& sigmas) {
  if (sigmas.size() == 0 || !(sigmas.array() > 0.0).all()) {
    throw std::invalid_argument("diagonal noise needs positive sigmas");
  }
  return NoiseModel(sigmas.cwiseInverse().asDiagonal());
}

NoiseModel NoiseModel::fromCovariance(const Eigen::MatrixXd& covariance) {
  if (covariance.rows() != covariance.cols() || covariance.rows() == 0) {
    throw std::invalid_argument("covariance must be square and non-empty");
  }
  const Eigen::MatrixXd symmetric = 0.5 * (covariance + covariance.transpose());
  // W = L⁻¹ with Σ = L Lᵀ gives WᵀW = Σ⁻¹.
  Eigen::LLT<Eigen::MatrixXd> llt(symmetric);
  if (llt.info() != Eigen::Success) {
    throw std::invalid_argument("covariance is not positive definite");
  }
  const Eigen::MatrixXd L = llt.matrixL();
  return NoiseModel(
      L.triangularView<Eigen::Lower>().solve(Eigen::MatrixXd::Identity(L.rows(), L.cols())));
}

NoiseModel NoiseModel::fromSqrtInformation(const Eigen::MatrixXd& sqrt_information) {
  if (sqrt_information.rows() == 0 || sqrt_information.cols() == 0) {
    throw std::invalid_argument("square-root information must be non-empty");
  }
  return NoiseModel(sqrt_information);
}

NoiseModel NoiseModel::scaled(double weight) const {
  if (!(weight >= 0.0)) throw std::invalid_argument("noise weight must be >= 0");
  return NoiseModel(std::sqrt(weight) * sqrt_information_);
}

RobustLoss RobustLoss::fromName(const std::string& name, double scale) {
  if (name == "none") return none();
  if (!(scale > 0.0)) {
    throw std::invalid_argument("robust loss '" + name + "' needs scale > 0");
  }
  if (name == "huber") return huber(scale);
  if (name == "cauchy") return cauchy(scale);
  throw std::invalid_argument("unknown robust loss '" + name + "'; accepted: none, huber, cauchy");
}

std::string RobustLoss::name() const {
  switch (type) {
    case RobustLossType::kHuber:
      return "huber";
    case RobustLossType::kCauchy:
      return "cauchy";
    default:
      return "none";
  }
}

std::unique_ptr<ceres::LossFunction> RobustLoss::makeCeresLoss() const {
  switch (type) {
    case RobustLossType::kHuber:
      return std::make_unique<ceres::HuberLoss>(scale);
    case RobustLossType::kCauchy:
      return std::make_unique<ceres::CauchyLoss>(scale);
    default:
      return nullptr;
  }
}

void RobustLoss::evaluate(double squared_norm, double rho[3]) const {
  // Ceres' own loss objects on the stack: the same numbers Ceres uses, no allocation in
  // error(), which runs for every factor before and after each solve.
  switch (type) {
    case RobustLossType::kHuber:
      ceres::HuberLoss(scale).Evaluate(squared_norm, rho);
      return;
    case RobustLossType::kCauchy:
      ceres::CauchyLoss(scale).Evaluate(squared_norm, rho);
      return;
    default:
      rho[0] = squared_norm;
      rho[1] = 1.0;
      rho[2] = 0.0;
  }
}

RobustLoss parseRobustLoss(const YAML::Node& node, const std::string& context,
                           const RobustLoss& fallback) {
  if (!node || node.IsNull()) return fallback;
  try {
    if (node.IsScalar()) return RobustLoss::fromName(node.as<std::string>(), fallback.scale);
    for (const auto& item : node) {
      const auto key = item.first.as<std::string>();
      if (key != "type" && key != "scale") {
        throw std::invalid_argument("unknown key '" + key + "' (expected type, scale)");
      }
    }
    const std::string type = node["type"] ? node["type"].as<std::string>() : fallback.name();
    const double scale = node["scale"] ? node["scale"].as<double>() : fallback.scale;
    return RobustLoss::fromName(type, scale);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(context + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(context + ": " + e.what());
  }
}

NoiseModel parseNoiseModel(const YAML::Node& node, int dim, const std::string& context) {
  try {
    if (!node || !node.IsMap()) {
      throw std::invalid_argument("expected a map with sigma, sigmas or covariance");
    }
    if (node["sigma"]) return NoiseModel::isotropic(dim, node["sigma"].as<double>());
    if (node["sigmas"]) {
      const auto sigmas = node["sigmas"].as<std::vector<double>>();
      if (static_cast<int>(sigmas.size()) != dim) {
        throw std::invalid_argument("sigmas has " + std::to_string(sigmas.size()) +
                                    " entries, expected " + std::to_string(dim));
      }
      return NoiseModel::diagonal(Eigen::Map<const Eigen::VectorXd>(sigmas.data(), dim));
    }
    if (node["covariance"]) {
      const auto cov = node["covariance"].as<std::vector<double>>();
      if (static_cast<int>(cov.size()) != dim * dim) {
        throw std::invalid_argument("covariance has " + std::to_string(cov.size()) +
                                    " entries, expected " + std::to_string(dim * dim));
      }
      return NoiseModel::fromCovariance(
          Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
              cov.data(), dim, dim));
    }
    throw std::invalid_argument("expected one of sigma, sigmas, covariance");
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(context + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(context + ": " + e.what());
  }
}

}  // namespace vipsodom
