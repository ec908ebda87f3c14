#pragma once

#include "shapedb/export.h"

SHAPEDB_API_BEGIN
namespace shapedb {

// The library's version, "major.minor.patch".
[[nodiscard]] const char* Version();

}  // namespace shapedb
SHAPEDB_API_END
