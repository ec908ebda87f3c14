// The settings of priority-driven search and of the ranking of its targets (SPEC 2): one
// struct for Database::Query and for the evaluation's matrices.
#pragma once

#include <cstdint>

#include "shapedb/options.h"
#include "shapedb/status.h"

namespace shapedb::engine {

// The public part is QueryOptions (shapedb/options.h), field for field: every default a user
// can change is written there, once, with why it is what it is. The fields below are the
// weights of the base configuration that §5.2 fixes (every alpha but alpha_rank is 1, every
// gamma but gamma_rank is 2) and a safety limit; only tests change them.
struct PdsSettings : QueryOptions {
  double alpha_radius = 1, gamma_radius = 2;  // C_radius term of a correspondence
  double alpha_normal = 1, gamma_normal = 2;  // C_normal term of a correspondence
  double alpha_length = 1, gamma_length = 2;  // C_length term of a chord
  double alpha_orient = 1, gamma_orient = 2;  // C_orient term of a chord
  // With use_rank = false (the L2 ablation), a correspondence's shape term is
  // alpha_l2 * distance^gamma_l2 instead of alpha_rank * C_rank^gamma_rank.
  double alpha_l2 = 1, gamma_l2 = 1;
  // Queue entries beyond which a search gives up on the targets it has not finished (they
  // keep their best partial match). Far above what the thresholds let through: a guard
  // against settings without thresholds, not a tuning knob.
  std::int64_t max_queue = 50'000'000;
};

// The settings of a query: its options, and the fixed weights.
[[nodiscard]] PdsSettings SettingsOf(const QueryOptions& options);

// InvalidArgument naming the first field out of its range: QueryOptions' fields by their
// bounds in shapedb/fields.h, the fixed weights finite and non-negative.
[[nodiscard]] Status ValidateSettings(const PdsSettings& settings);

}  // namespace shapedb::engine
