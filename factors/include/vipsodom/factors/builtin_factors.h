#pragma once

namespace vipsodom::factors {

// Registers every factor kind of this library in FactorRegistry::global() (idempotent).
// Called by the odometry and the CLI; explicit because static registration inside a
// static library can be dropped by the linker.
void registerBuiltinFactors();

}  // namespace vipsodom::factors
