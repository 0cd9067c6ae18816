#include "vipsodom/graph/factor.h"

#include <stdexcept>
#include <vector>

namespace vipsodom {
namespace {

using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Ceres-facing wrapper: evaluates the factor's raw residual and whitens residual and
// Jacobians with the factor's square-root information.
class WhitenedCostFunction : public ceres::CostFunction {
 public:
  explicit WhitenedCostFunction(std::shared_ptr<const Factor> factor) : factor_(std::move(factor)) {
    set_num_residuals(factor_->residualDimension());
    for (int size : factor_->parameterBlockSizes())
      mutable_parameter_block_sizes()->push_back(size);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const int dim = num_residuals();
    const auto& sizes = parameter_block_sizes();
    // Raw residual and Jacobians go to a per-thread scratch buffer that only grows: Ceres calls
    // this for every residual block at every iteration, and allocating here was ~8 % of a
    // window solve (perf, lot1/round vips). The products below are the same Eigen expressions
    // as with owned matrices, so the results are the same to the bit.
    thread_local std::vector<double> scratch;
    thread_local std::vector<double*> raw_pointers;
    std::size_t needed = static_cast<std::size_t>(dim);
    if (jacobians) {
      for (std::size_t i = 0; i < sizes.size(); ++i)
        if (jacobians[i]) needed += static_cast<std::size_t>(dim) * sizes[i];
    }
    if (scratch.size() < needed) scratch.resize(needed);
    raw_pointers.assign(sizes.size(), nullptr);
    double* next = scratch.data() + dim;
    if (jacobians) {
      for (std::size_t i = 0; i < sizes.size(); ++i) {
        if (!jacobians[i]) continue;
        raw_pointers[i] = next;
        next += static_cast<std::size_t>(dim) * sizes[i];
      }
    }
    const Eigen::Map<const Eigen::VectorXd> raw(scratch.data(), dim);
    if (!factor_->evaluateUnwhitened(parameters, scratch.data(),
                                     jacobians ? raw_pointers.data() : nullptr)) {
      return false;
    }
    const Eigen::MatrixXd& W = factor_->noiseModel().sqrtInformation();
    // Most noise models are diagonal; as a dense product W · J was 11 % of a whole vips run
    // (callgrind). Scaling the rows gives the same values: the dense sum adds only exact zeros
    // to the one product W_ii·J_ij (a zero's sign may differ, no value does).
    const bool diagonal = W.isDiagonal(0.0);
    if (diagonal) {
      const auto w = W.diagonal().array();
      Eigen::Map<Eigen::VectorXd>(residuals, dim) = (w * raw.array()).matrix();
    } else {
      Eigen::Map<Eigen::VectorXd>(residuals, dim) = W * raw;
    }
    if (jacobians) {
      for (std::size_t i = 0; i < sizes.size(); ++i) {
        if (!jacobians[i]) continue;
        const Eigen::Map<const RowMajorMatrix> raw_jacobian(raw_pointers[i], dim, sizes[i]);
        Eigen::Map<RowMajorMatrix> jacobian(jacobians[i], dim, sizes[i]);
        if (diagonal) {
          jacobian = W.diagonal().asDiagonal() * raw_jacobian;
        } else {
          jacobian = W * raw_jacobian;
        }
      }
    }
    return true;
  }

 private:
  std::shared_ptr<const Factor> factor_;
};

}  // namespace

Factor::Factor(std::vector<Key> keys, NoiseModel noise, RobustLoss loss)
    : keys_(std::move(keys)), noise_(std::move(noise)), loss_(loss) {
  if (keys_.empty()) throw std::invalid_argument("a factor needs at least one key");
  if (noise_.dim() == 0) {
    throw std::invalid_argument("factor on " + keysToString(keys_) + " has no noise model");
  }
}

void Factor::setNoiseModel(NoiseModel noise) {
  if (noise.dim() != noise_.dim()) {
    throw std::invalid_argument("setNoiseModel: dimension " + std::to_string(noise.dim()) +
                                " != residual dimension " + std::to_string(noise_.dim()));
  }
  noise_ = std::move(noise);
}

ceres::CostFunction* Factor::makeCostFunction(std::shared_ptr<const Factor> self) {
  return new WhitenedCostFunction(std::move(self));
}

std::vector<int> Factor::parameterBlockSizes() const {
  std::vector<int> sizes;
  for (const auto& type_name : variableTypes()) {
    sizes.push_back(VariableTypeRegistry::global().get(type_name).ambient_size);
  }
  return sizes;
}

std::vector<const double*> Factor::gatherBlocks(const Values& values) const {
  const auto types = variableTypes();
  if (types.size() != keys_.size()) {
    throw std::logic_error(kind() + " factor declares " + std::to_string(types.size()) +
                           " variable types for " + std::to_string(keys_.size()) + " keys");
  }
  std::vector<const double*> blocks;
  for (std::size_t i = 0; i < keys_.size(); ++i) blocks.push_back(values.data(keys_[i], types[i]));
  return blocks;
}

Eigen::VectorXd Factor::unwhitenedError(const Values& values) const {
  const auto blocks = gatherBlocks(values);
  Eigen::VectorXd r(residualDimension());
  if (!evaluateUnwhitened(blocks.data(), r.data(), nullptr)) {
    throw std::runtime_error(kind() + " factor on " + keysToString(keys_) +
                             ": residual undefined at these values");
  }
  return r;
}

Eigen::VectorXd Factor::whitenedError(const Values& values) const {
  return noise_.whiten(unwhitenedError(values));
}

double Factor::error(const Values& values) const {
  double rho[3];
  loss_.evaluate(whitenedError(values).squaredNorm(), rho);
  return 0.5 * rho[0];
}

void Factor::linearize(const Values& values, Eigen::VectorXd* residual,
                       std::vector<Eigen::MatrixXd>* tangent_jacobians) const {
  const auto blocks = gatherBlocks(values);
  const auto types = variableTypes();
  const int dim = residualDimension();
  std::vector<RowMajorMatrix> ambient(keys_.size());
  std::vector<double*> pointers(keys_.size());
  for (std::size_t i = 0; i < keys_.size(); ++i) {
    ambient[i].resize(dim, VariableTypeRegistry::global().get(types[i]).ambient_size);
    pointers[i] = ambient[i].data();
  }
  Eigen::VectorXd raw(dim);
  if (!evaluateUnwhitened(blocks.data(), raw.data(), pointers.data())) {
    throw std::runtime_error(kind() + " factor on " + keysToString(keys_) +
                             ": cannot linearize, residual undefined");
  }
  const Eigen::MatrixXd& W = noise_.sqrtInformation();
  *residual = W * raw;
  tangent_jacobians->resize(keys_.size());
  for (std::size_t i = 0; i < keys_.size(); ++i) {
    const VariableType& type = VariableTypeRegistry::global().get(types[i]);
    (*tangent_jacobians)[i] = W * ambient[i] * type.plusJacobian(blocks[i]);
  }
}

CostFunctionFactor::CostFunctionFactor(std::vector<Key> keys, NoiseModel noise, RobustLoss loss,
                                       std::unique_ptr<ceres::CostFunction> unwhitened)
    : Factor(std::move(keys), std::move(noise), loss), unwhitened_(std::move(unwhitened)) {
  if (!unwhitened_ || unwhitened_->num_residuals() != residualDimension()) {
    throw std::invalid_argument("CostFunctionFactor: residual size of the cost function (" +
                                std::to_string(unwhitened_ ? unwhitened_->num_residuals() : 0) +
                                ") differs from the noise model's (" +
                                std::to_string(residualDimension()) + ")");
  }
}

bool CostFunctionFactor::evaluateUnwhitened(double const* const* parameters, double* residual,
                                            double** jacobians) const {
  return unwhitened_->Evaluate(parameters, residual, jacobians);
}

}  // namespace vipsodom
