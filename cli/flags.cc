#include "cli/flags.h"

#include <algorithm>

namespace shapedb::cli {

std::string FlagOf(std::string_view field) {
  std::string flag = "--" + std::string(field);
  std::replace(flag.begin() + 2, flag.end(), '_', '-');
  return flag;
}

bool AnyGiven(const std::vector<std::pair<std::string, CLI::Option*>>& flags) {
  return std::any_of(flags.begin(), flags.end(), [](const auto& f) { return f.second->count() > 0; });
}

}  // namespace shapedb::cli
