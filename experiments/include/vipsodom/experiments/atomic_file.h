// The results tree writes through the one atomic writer of the project (datasets layer).
#pragma once

#include "vipsodom/datasets/atomic_file.h"

namespace vipsodom::experiments {

using datasets::isAtomicWriteTemporary;
using datasets::writeDirectoryAtomically;
using datasets::writeFileAtomically;

}  // namespace vipsodom::experiments
