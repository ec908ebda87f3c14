#pragma once

namespace shapedb {

// The library's version, "major.minor.patch".
[[nodiscard]] const char* Version();

}  // namespace shapedb
