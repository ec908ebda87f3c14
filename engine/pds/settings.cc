#include "engine/pds/settings.h"

#include <cmath>
#include <string>

#include "shapedb/fields.h"

namespace shapedb::engine {

PdsSettings SettingsOf(const QueryOptions& options) {
  PdsSettings s;
  static_cast<QueryOptions&>(s) = options;
  return s;
}

Status ValidateSettings(const PdsSettings& s) {
  // The public part: the bounds of QueryOptions' description, the one definition of them.
  SHAPEDB_RETURN_IF_ERROR(fields::Validate(static_cast<const QueryOptions&>(s)));
  // The fixed weights only tests change.
  const struct {
    const char* name;
    double value;
  } fixed[] = {{"alpha_radius", s.alpha_radius}, {"gamma_radius", s.gamma_radius}, {"alpha_normal", s.alpha_normal},
               {"gamma_normal", s.gamma_normal}, {"alpha_length", s.alpha_length}, {"gamma_length", s.gamma_length},
               {"alpha_orient", s.alpha_orient}, {"gamma_orient", s.gamma_orient}, {"alpha_l2", s.alpha_l2},
               {"gamma_l2", s.gamma_l2}};
  for (const auto& f : fixed) {
    if (!std::isfinite(f.value) || f.value < 0) {
      return Status::InvalidArgument(std::string("query ") + f.name + " must be a non-negative number");
    }
  }
  if (s.max_queue < 1) return Status::InvalidArgument("max_queue must be at least 1");
  return Status::OK();
}

}  // namespace shapedb::engine
