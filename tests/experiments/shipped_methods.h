// Skip helper for tests that need the shipped method files (experiments/configs/methods/),
// which are absent when the test binaries run from an installed tree or a partial checkout.
#pragma once

#include <exception>
#include <initializer_list>
#include <string>

#include "vipsodom/experiments/method_config.h"

namespace vipsodom::testing {

// True when every named method resolves to a file.
inline bool shippedMethodsAvailable(std::initializer_list<const char*> names) {
  try {
    for (const char* name : names) experiments::resolveMethodPath(name);
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace vipsodom::testing

// Skips the current test unless every listed shipped method exists.
#define REQUIRE_SHIPPED_METHODS(...)                                \
  if (!::vipsodom::testing::shippedMethodsAvailable({__VA_ARGS__})) \
  GTEST_SKIP() << "shipped methods (" #__VA_ARGS__                  \
                  ") not found under "                              \
                  "experiments/configs/methods"
