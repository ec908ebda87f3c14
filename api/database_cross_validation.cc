// Database::CrossValidate: held-out evaluation. Each fold's distinction is computed in memory
// (ComputeDistinction under the fold's training classes, likelihood Gaussians fitted on the
// training meshes alone), its feature sets assembled as the query path would read them
// (FeatureSetsOf), once for each descriptor the methods search, its held-out meshes given the
// lists and RTDs a query from a file would have, and every method's lists ranked by the query
// path's own ranking (RankTargets).
#include <algorithm>
#include <map>
#include <set>
#include <string>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "api/database_impl.h"
#include "api/distinction_build.h"
#include "api/eval_methods.h"
#include "engine/common/stopwatch.h"
#include "engine/eval/benchmark.h"
#include "engine/pds/ranking.h"

namespace shapedb {
namespace {

// Which RTDs a method's held-out queries get: methods whose queries measure alike share them.
// Not sampled, they depend on nothing else; sampled, on the sample and the candidate stage that
// picks the meshes measured exactly.
std::string NewQueryRtdKey(const FeatureSets& sets, const engine::PdsSettings& s) {
  if (!SamplesNewQueryRtds(sets, s)) return "every mesh";
  return std::to_string(s.rtd_sample) + "/" + std::to_string(s.candidates) + "/" +
         std::to_string(s.candidate_neighbors) + "/" + std::to_string(s.candidate_probes) + "/" +
         std::to_string(s.max_radius) + "/" + std::to_string(s.max_normal);
}

}  // namespace

namespace {
constexpr std::pair<FoldProtocol, const char*> kFoldProtocols[] = {
    {FoldProtocol::kHeldOut, "held-out"},
    {FoldProtocol::kUnlabeledFold, "unlabeled-fold"},
    {FoldProtocol::kLabeledFold, "labeled-fold"},
};
}  // namespace

const char* FoldProtocolName(FoldProtocol protocol) {
  for (const auto& [p, name] : kFoldProtocols) {
    if (p == protocol) return name;
  }
  return "?";
}

Result<FoldProtocol> ParseFoldProtocol(std::string_view name) {
  std::string known;
  for (const auto& [p, n] : kFoldProtocols) {
    if (name == n) return p;
    known += std::string(known.empty() ? "" : ", ") + n;
  }
  return Status::InvalidArgument("unknown fold protocol '" + std::string(name) + "' (" + known + ")");
}

Result<CrossValidationResult> DatabaseImpl::CrossValidate(const std::vector<MeshId>& meshes,
                                                          const std::vector<std::string>& classes,
                                                          const std::vector<std::string>& methods,
                                                          const CrossValidationOptions& options) const {
  const std::size_t n = meshes.size();
  if (classes.size() != n) {
    return Status::InvalidArgument("cross-validation: " + std::to_string(classes.size()) + " classes for " +
                                   std::to_string(n) + " meshes");
  }
  if (std::set<MeshId>(meshes.begin(), meshes.end()).size() != n) {
    return Status::InvalidArgument("cross-validation: a mesh is named twice");
  }
  // With folds: whether each fold is held out (new queries against the others), or queried
  // among itself, in the database unlabeled (kUnlabeledFold) or labeled (kLabeledFold).
  const bool folded = !options.fold_of.empty();
  const bool held_out = folded && options.protocol == FoldProtocol::kHeldOut;
  const bool among_fold = folded && !held_out;
  if (!folded && options.protocol != FoldProtocol::kHeldOut) {
    return Status::InvalidArgument("cross-validation: a fold protocol needs folds");
  }
  if (options.hide_labels && (held_out || options.protocol == FoldProtocol::kUnlabeledFold)) {
    return Status::InvalidArgument(
        "cross-validation: hidden labels are evaluated leave-one-out or with every fold labeled alike "
        "(folds queried among themselves): held out, nothing would be trained on labels");
  }
  int folds = 0;
  if (folded) {
    if (options.fold_of.size() != n) {
      return Status::InvalidArgument("cross-validation: " + std::to_string(options.fold_of.size()) +
                                     " folds given for " + std::to_string(n) + " meshes");
    }
    for (int f : options.fold_of) {
      if (f < 0) return Status::InvalidArgument("cross-validation: a fold number is negative");
      folds = std::max(folds, f + 1);
    }
    if (folds < 2) return Status::InvalidArgument("cross-validation needs at least 2 folds");
  }
  std::vector<MatchingMethod> parsed;
  for (const std::string& name : methods) {
    SHAPEDB_ASSIGN_OR_RETURN(MatchingMethod m, ParseMatchingMethod(name));
    if (m.kind == MatchingMethod::Kind::kLocalL2 && m.targets != "all") {
      // Its target features are the stored selection's (distinct, likely, or as many random).
      return Status::InvalidArgument("method '" + name +
                                     "': cross-validation takes pds, global and local-l2 (all targets) methods");
    }
    if (m.kind == MatchingMethod::Kind::kPds) SHAPEDB_RETURN_IF_ERROR(engine::ValidateSettings(engine::SettingsOf(m.pds)));
    parsed.push_back(std::move(m));
  }
  const std::shared_ptr<const PcaSet> bases = pca_.Get();
  if (!bases->state.complete) return Status::FailedPrecondition("cross-validation needs compressed descriptors: run build");
  const auto snap = store_->GetSnapshot();
  for (MeshId id : meshes) SHAPEDB_RETURN_IF_ERROR(store_->ReadMesh(snap.get(), id).status());
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionState> old_state, store_->ReadDistinctionState(snap.get()));
  // The descriptors the pds methods search (each method's own, or the evaluation's), and the
  // distinction state each is computed under: the same options but the descriptor.
  const DescriptorType evaluated = BuildDescriptor(options.build, config_, old_state);
  const auto descriptor_of = [&](const MatchingMethod& m) { return m.descriptor.value_or(evaluated); };
  std::vector<DescriptorType> needed;
  for (const MatchingMethod& m : parsed) {
    if (m.kind != MatchingMethod::Kind::kPds) continue;
    if (std::find(needed.begin(), needed.end(), descriptor_of(m)) == needed.end()) needed.push_back(descriptor_of(m));
  }
  std::vector<storage::DistinctionState> states;
  for (DescriptorType d : needed) {
    BuildOptions b = options.build;
    b.descriptor = d;
    SHAPEDB_ASSIGN_OR_RETURN(storage::DistinctionState state,
                             DistinctionStateFor(b, config_, old_state, bases->state.generation));
    states.push_back(std::move(state));
  }
  const auto slot = [&](DescriptorType d) {
    return static_cast<std::size_t>(std::find(needed.begin(), needed.end(), d) - needed.begin());
  };

  CrossValidationResult out;
  out.methods = methods;
  out.folds = folds;
  out.ranked.assign(methods.size(), std::vector<std::vector<int>>(n));
  out.seconds.assign(methods.size(), 0.0);
  const auto fold = [&](std::size_t i) { return folded ? options.fold_of[i] : -1; };
  // Whether mesh t is a target of query q (not q itself): another fold's when held out, its
  // own fold's when queried among it, any other mesh leave-one-out.
  const auto is_target = [&](std::size_t q, std::size_t t) {
    return t != q && (held_out ? fold(t) != fold(q) : !among_fold || fold(t) == fold(q));
  };

  // Global descriptors and local-l2 over all target points train nothing: the leave-one-out
  // order, restricted to the training meshes.
  for (std::size_t mi = 0; mi < parsed.size(); ++mi) {
    if (parsed[mi].kind == MatchingMethod::Kind::kPds) continue;
    const engine::Stopwatch time;
    SHAPEDB_ASSIGN_OR_RETURN(const std::vector<float> matrix, DistanceMatrix(meshes, methods[mi]));
    for (std::size_t q = 0; q < n; ++q) {
      for (int t : engine::RankByDistance(matrix.data() + q * n, static_cast<int>(n), static_cast<int>(q))) {
        if (is_target(q, static_cast<std::size_t>(t))) out.ranked[mi][q].push_back(t);
      }
    }
    out.seconds[mi] += time.Seconds();
  }
  const bool any_pds = std::any_of(parsed.begin(), parsed.end(),
                                   [](const MatchingMethod& m) { return m.kind == MatchingMethod::Kind::kPds; });
  if (!any_pds) return out;

  for (int f = folded ? 0 : -1; f < (folded ? folds : 0); ++f) {
    // The fold's training classes: the other folds' (its own meshes, and any mesh not
    // evaluated, unclassified), or with kLabeledFold every mesh's.
    ClassOverride training;
    std::vector<std::size_t> queries, targets;  // indices into meshes
    for (std::size_t i = 0; i < n; ++i) {
      const bool query = !folded || fold(i) == f;
      if (query) queries.push_back(i);
      if (held_out ? fold(i) != f : !among_fold || fold(i) == f) targets.push_back(i);
      const bool labeled = !folded || fold(i) != f || options.protocol == FoldProtocol::kLabeledFold;
      if (labeled && !classes[i].empty() && !options.hide_labels) training.emplace(meshes[i], classes[i]);
    }
    if (queries.empty()) continue;
    engine::Stopwatch time;
    // Each descriptor's distinction of the fold, as feature sets of the same meshes.
    std::vector<std::shared_ptr<FeatureSets>> sets;
    for (storage::DistinctionState state : states) {
      // A held-out mesh is a new query (MeasureNewQueryRtds below): it takes no part in the training meshes'
      // lists, so the fold's lists run over its training meshes only (as do those of a mesh
      // the evaluation's classification leaves out, leave-one-out). A fold queried among itself
      // is in the database: every mesh is in the lists, as a database lists them.
      state.lists_unclassified = among_fold;
      SHAPEDB_ASSIGN_OR_RETURN(ComputedDistinction c,
                               ComputeBuildDistinction(*store_, snap.get(), config_, state,
                                                       options.build.predict_classes, &training));
      if (!c.computed() || (held_out && c.state.unsupervised())) {
        return Status::FailedPrecondition("cross-validation: fold " + std::to_string(f) +
                                          " leaves fewer than two classified meshes to train on");
      }
      SHAPEDB_ASSIGN_OR_RETURN(std::shared_ptr<FeatureSets> one, FeatureSetsOf(*store_, *snap, config_, c));
      if (!sets.empty() && (one->meshes.size() != sets.front()->meshes.size() ||
                            !std::equal(one->meshes.begin(), one->meshes.end(), sets.front()->meshes.begin(),
                                        [](const MeshInfo& a, const MeshInfo& b) { return a.id == b.id; }))) {
        return Status::Internal("cross-validation: the descriptors' feature sets hold different meshes");
      }
      sets.push_back(std::move(one));
    }
    std::vector<std::size_t> pos(n, 0);
    for (std::size_t i = 0; i < n; ++i) pos[i] = static_cast<std::size_t>(sets.front()->Find(meshes[i]));
    // A held-out mesh is a new query, as from a file: its own retrieval lists over the fold's
    // training meshes (MeasureNewQueryRtds, under each method's options), instead of the
    // mapping the fold's distinction gave it. Per (descriptor, NewQueryRtdKey), per query and
    // scale.
    std::map<std::pair<std::size_t, std::string>, std::vector<std::vector<std::shared_ptr<const engine::PdsFeatures>>>>
        new_queries;
    if (held_out) {
      for (const MatchingMethod& m : parsed) {
        if (m.kind != MatchingMethod::Kind::kPds) continue;
        const engine::PdsSettings settings = engine::SettingsOf(m.pds);
        const std::size_t at = slot(descriptor_of(m));
        const FeatureSets& one = *sets[at];
        // Not a structured binding: the lambda below captures it (clang's C++20 refuses).
        const auto emplaced = new_queries.try_emplace({at, NewQueryRtdKey(one, settings)});
        if (!emplaced.second) continue;
        std::vector<std::vector<std::shared_ptr<const engine::PdsFeatures>>>& measured_features = emplaced.first->second;
        measured_features.resize(n);
        std::vector<Status> measured(queries.size());
        tbb::parallel_for(std::size_t{0}, queries.size(), [&](std::size_t r) {
          const std::size_t q = queries[r];
          std::vector<std::shared_ptr<engine::PdsFeatures>> f(one.scales.size());
          for (std::size_t k = 0; k < f.size(); ++k) f[k] = std::make_shared<engine::PdsFeatures>(*one.full[k][pos[q]]);
          measured[r] = MeasureNewQueryRtds(one, f, settings);
          measured_features[q].assign(f.begin(), f.end());
        });
        for (const Status& st : measured) SHAPEDB_RETURN_IF_ERROR(st);
      }
    }
    out.distinction_seconds += time.Restart();

    std::vector<std::size_t> target_pos;
    for (std::size_t t : targets) target_pos.push_back(pos[t]);
    for (std::size_t mi = 0; mi < parsed.size(); ++mi) {
      if (parsed[mi].kind != MatchingMethod::Kind::kPds) continue;
      const engine::PdsSettings settings = engine::SettingsOf(parsed[mi].pds);
      std::shared_ptr<const FeatureSets> reselected;
      if (!parsed[mi].selection.empty()) {
        reselected = Reselected(*sets[slot(descriptor_of(parsed[mi]))], SelectionOf(parsed[mi]));
      }
      const FeatureSets& one = reselected ? *reselected : *sets[slot(descriptor_of(parsed[mi]))];
      const std::vector<std::vector<std::shared_ptr<const engine::PdsFeatures>>>* as_new =
          held_out ? &new_queries.at({slot(descriptor_of(parsed[mi])),
                                      NewQueryRtdKey(*sets[slot(descriptor_of(parsed[mi]))], settings)})
                   : nullptr;
      SHAPEDB_ASSIGN_OR_RETURN(const std::vector<std::size_t> scales, engine::ScalesToSearch(one.scales, settings));
      const TargetFeatures features(one, target_pos, scales, settings);
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, queries.size(), 1),
                        [&](const tbb::blocked_range<std::size_t>& range) {
                          for (std::size_t r = range.begin(); r != range.end(); ++r) {
                            const std::size_t q = queries[r];
                            std::vector<const engine::PdsFeatures*> query;
                            std::vector<const std::vector<double>*> predicted;
                            for (std::size_t k : scales) {
                              query.push_back(as_new ? (*as_new)[q][k].get() : one.full[k][pos[q]].get());
                              predicted.push_back(&one.predicted[k][pos[q]]);
                            }
                            const std::vector<std::size_t> order =
                                RankTargets(one, features, query, predicted, static_cast<int>(pos[q]), settings);
                            std::vector<int>& list = out.ranked[mi][q];
                            for (std::size_t t : order) {
                              if (is_target(q, targets[t])) list.push_back(static_cast<int>(targets[t]));
                            }
                          }
                        });
      out.seconds[mi] += time.Restart();
    }
    if (options.progress && !options.progress(static_cast<std::uint64_t>(folded ? f + 1 : 1),
                                              static_cast<std::uint64_t>(folded ? folds : 1))) {
      return Status::Cancelled("cross-validation cancelled");
    }
  }
  return out;
}

}  // namespace shapedb
