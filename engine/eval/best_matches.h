// Best-match web pages (declared in shapedb/eval.h).
#pragma once

#include "shapedb/eval.h"

namespace shapedb::engine {

using ::shapedb::WriteBestMatchPages;

}  // namespace shapedb::engine
