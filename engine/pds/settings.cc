#include "engine/pds/settings.h"

#include <cmath>
#include <string>

namespace shapedb::engine {

PdsSettings SettingsOf(const QueryOptions& options) {
  PdsSettings s;
  static_cast<QueryOptions&>(s) = options;
  return s;
}

Status ValidateSettings(const PdsSettings& s) {
  if (s.top < 1) return Status::InvalidArgument("query top must be at least 1, not " + std::to_string(s.top));
  if (s.k < 1 || s.k > 16) return Status::InvalidArgument("query k must be in [1, 16], not " + std::to_string(s.k));
  if (s.fast && s.fast_features < 1) {
    return Status::InvalidArgument("fast_features must be at least 1, not " + std::to_string(s.fast_features));
  }
  if (s.candidates < 1) return Status::InvalidArgument("query candidates must be at least 1");
  if (s.candidate_neighbors < 1) return Status::InvalidArgument("query candidate_neighbors must be at least 1");
  if (s.candidate_probes < 0) return Status::InvalidArgument("query candidate_probes must be at least 0");
  if (s.max_target_features < -1) {
    return Status::InvalidArgument("max_target_features must be -1 (the stored selection) or at least 0, not " +
                                   std::to_string(s.max_target_features));
  }
  const struct {
    const char* name;
    double value;
  } fields[] = {{"max_rank", s.max_rank},
                {"alpha_rank", s.alpha_rank},
                {"gamma_rank", s.gamma_rank},
                {"distinction_weight", s.distinction_weight},
                {"missing_cost", s.missing_cost},
                {"max_radius", s.max_radius},
                {"max_normal", s.max_normal},
                {"max_length", s.max_length},
                {"max_orientation", s.max_orientation},
                {"min_length", s.min_length},
                {"alpha_radius", s.alpha_radius},
                {"gamma_radius", s.gamma_radius},
                {"alpha_normal", s.alpha_normal},
                {"gamma_normal", s.gamma_normal},
                {"alpha_length", s.alpha_length},
                {"gamma_length", s.gamma_length},
                {"alpha_orient", s.alpha_orient},
                {"gamma_orient", s.gamma_orient},
                {"alpha_l2", s.alpha_l2},
                {"gamma_l2", s.gamma_l2}};
  for (const auto& f : fields) {
    // Infinite thresholds are allowed (no threshold); a NaN or negative one would reject or
    // admit pairs inconsistently.
    if (std::isnan(f.value) || f.value < 0) {
      return Status::InvalidArgument(std::string("query ") + f.name + " must be a non-negative number");
    }
  }
  for (double w : s.scale_weights) {
    if (!std::isfinite(w) || w < 0) {
      return Status::InvalidArgument("query scale_weights must be finite non-negative numbers");
    }
  }
  if (s.distinction_weight > 1) {
    // Above 1 a distinctive target feature's factor 1 - beta x D would turn negative.
    return Status::InvalidArgument("query distinction_weight must be in [0, 1]");
  }
  if (s.max_queue < 1) return Status::InvalidArgument("max_queue must be at least 1");
  return Status::OK();
}

}  // namespace shapedb::engine
