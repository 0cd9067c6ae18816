// Shared test helpers: the numerical Jacobian check of any factor (like GTSAM's
// EXPECT_CORRECT_FACTOR_JACOBIANS), and paths to the real data sets.
#pragma once

#include <gtest/gtest.h>

#include <random>
#include <string>

#include "vipsodom/graph/factor.h"
#include "vipsodom/graph/values.h"
#include "vipsodom/graph/variable_types.h"

namespace vipsodom::testing {

// Compares the factor's analytic whitened Jacobians, mapped to each key's tangent space
// (J_ambient · PlusJacobian), with central differences of the whitened residual along the
// manifold (x ⊞ ±h e_k). Adds a gtest failure naming the key and entry on mismatch.
// Tolerance is absolute on |J_analytic − J_numeric| scaled by max(1, |J_numeric|).
::testing::AssertionResult correctJacobians(const Factor& factor, const Values& values,
                                            double tolerance = 1e-6, double step = 1e-6);
#define EXPECT_CORRECT_FACTOR_JACOBIANS(factor, values, tol) \
  EXPECT_TRUE(::vipsodom::testing::correctJacobians((factor), (values), (tol)))
inline void expectCorrectJacobians(const Factor& factor, const Values& values,
                                   double tolerance = 1e-6) {
  EXPECT_TRUE(correctJacobians(factor, values, tolerance));
}

// Random unit quaternion / pose (uniform rotation, translation in a box of `extent`).
Pose3 randomPose(std::mt19937& rng, double extent = 5.0);

// Absolute path of a folder under ../shared/data (or $VIPS_SHARED_DATA), empty if absent.
std::string sharedDataPath(const std::string& relative);

}  // namespace vipsodom::testing

// Skips the current test with a clear message when a shared data folder is missing.
#define VIPSODOM_REQUIRE_SHARED_DATA(var, relative)                                 \
  const std::string var = ::vipsodom::testing::sharedDataPath(relative);            \
  if (var.empty()) {                                                                \
    GTEST_SKIP() << "shared data '" << (relative)                                   \
                 << "' not found (looked in ../shared/data and $VIPS_SHARED_DATA)"; \
  }
