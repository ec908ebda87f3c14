// The benchmark's .matrix files (declared in shapedb/eval.h, implemented in matrix_io.cc).
#pragma once

#include "shapedb/eval.h"

namespace shapedb::engine {

using ::shapedb::ReadDistanceMatrix;
using ::shapedb::WriteDistanceMatrix;

}  // namespace shapedb::engine
