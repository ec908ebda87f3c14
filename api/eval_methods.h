// The matching methods of Database::DistanceMatrix, parsed from their names (the names
// `shapedb eval --method` takes). One definition of the grammar, with clear errors: an unknown
// name, suffix or a number out of range is InvalidArgument naming the method.
//
//   ghsd | d2 | shells                         global descriptors, L2
//   local-l2[-distinct|-random|-likely][@S]    §7.2.3 at scale S (default 1.0)
//   pds{-random|-unlikely|-midlikely|-predicted|-nodistinct|-l2|-scale1|-fast[N]|-f<N>|-k<N>|-maxrank<R>|-exhaustive|-c<N>|-cn<N>|-cp<N>|
//       -hsd|-fsd|...}                         priority-driven search and its ablations: the
//                                              QueryOptions distinct, use_rank, scales = {1},
//                                              fast (+ fast_features), max_target_features, k,
//                                              max_rank, exhaustive, candidates,
//                                              candidate_neighbors, candidate_probes (and the
//                                              decimal ones, kDecimalSuffixes), each within the
//                                              bounds of its field (shapedb/fields.h); -hsd /
//                                              -fsd: the descriptor searched; suffixes in any
//                                              order
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "api/feature_index.h"
#include "shapedb/options.h"
#include "shapedb/status.h"

namespace shapedb {

struct MatchingMethod {
  enum class Kind { kGlobal, kLocalL2, kPds };
  Kind kind = Kind::kGlobal;
  std::string global;           // kGlobal: "ghsd", "d2" or "shells"
  std::string targets = "all";  // kLocalL2: "all", "distinct", "random" or "likely"
  double scale = 1.0;           // kLocalL2: the scale matched at
  QueryOptions pds;             // kPds: the query options the name sets (the rest default)
  // kPds, "-random", "-unlikely", "-midlikely" or "-predicted": every mesh's target features
  // (and a query's priorities) another selection of as many features as its distinctive one,
  // spaced the same (Reselected, feature_index.h); empty: the stored selection.
  std::string selection;
  // kPds: the descriptor searched, with its own distinction; empty: the one the evaluation's
  // distinction was computed on.
  std::optional<DescriptorType> descriptor;
};

[[nodiscard]] Result<MatchingMethod> ParseMatchingMethod(std::string_view name);

// The reselection a pds method names (its `selection` not empty).
[[nodiscard]] TargetSelection SelectionOf(const MatchingMethod& m);

}  // namespace shapedb
