#include "frontend/params.h"

#include <algorithm>

namespace shapedb::frontend {

namespace params_internal {

Status Bad(std::string_view name, const std::string& text, const std::string& expected) {
  return Status::InvalidArgument("parameter " + std::string(name) + ": '" + text + "' is not " + expected);
}

}  // namespace params_internal

// A fixed-time comparison, so that the time a refusal takes tells nothing about the token.
bool SameToken(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  const std::size_t n = std::max(a.size(), b.size());
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff = static_cast<unsigned char>(diff | (x ^ y));
  }
  return diff == 0;
}

bool BearerTokenMatches(const std::string& authorization, const std::string& token) {
  const std::string prefix = "Bearer ";
  return !token.empty() && authorization.compare(0, prefix.size(), prefix) == 0 &&
         SameToken(authorization.substr(prefix.size()), token);
}

}  // namespace shapedb::frontend
