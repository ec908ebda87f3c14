// The checker: Database::Check and CheckDeep side by side. Check decodes every record and
// cross-checks the column families (storage/store_check*.cc) and the open database's id
// counter; the deep check then recomputes distinction from scratch on one snapshot and
// compares every stored distinction, RTD, feature and R-list record with it.
//
// Locking: a Checker only reads (snapshots and the store's thread-safe reads); CheckIdCounter
// needs the writer lock held by its caller, so that no write runs between reading the stored
// counter and the one given.
#pragma once

#include <vector>

#include "api/distinction_build.h"
#include "api/shards.h"
#include "index/rlist_maintainer.h"
#include "shapedb/types.h"
#include "storage/store.h"

namespace shapedb {

class Checker {
 public:
  // store and config must outlive this object.
  Checker(const storage::Store* store, const storage::DescriptorConfig* config);

  // Every record decodes, nothing is orphaned or missing; problems go to report. Returns an
  // error only when the check itself could not run (an I/O error, not damage).
  [[nodiscard]] Status CheckStore(CheckReport* report) const;
  // The stored next mesh id equals the open database's: an id counter behind the store could
  // reuse an id. Requires the writer lock.
  [[nodiscard]] Status CheckIdCounter(MeshId next_id, CheckReport* report) const;
  // When distinction is complete: every distinction, RTD and feature record, and in a
  // maintained database every R-list, equals a computation from scratch on one snapshot. On
  // shards (a collective), each shard's records with its part of a computation over all.
  // Approximate lists, which no computation reproduces: every other record is recomputed from
  // the stored lists (loaded as a reopen loads them: a list out of order is a problem), and a
  // sample of the lists (kDeepListSample per scale) is compared with exact ones: each entry
  // must name its mesh's nearest descriptor, and their mean recall@R must be at least
  // min_list_recall.
  [[nodiscard]] Status CheckDistinction(CheckReport* report, Shards& shards, double min_list_recall = 0.9) const;

  // Approximate lists compared with exact ones per scale by the deep check.
  static constexpr std::size_t kDeepListSample = 256;

  // OK when report holds no problem, else Corruption counting them and naming the first.
  [[nodiscard]] static Status Verdict(const CheckReport& report);

 private:
  const storage::Store* store_;
  const storage::DescriptorConfig* config_;
};

// The deep check's comparison, of the stored records with `computed` (distinction recomputed
// from scratch with the stored models, of the meshes it holds): every distinction, RTD and
// feature record equal; when maintained, every R-list a prefix (at least min(R, n - 1) long) of
// lists[scale]'s from-scratch list, of the state's generation, and `want_lists` R-lists stored.
// On shards, each shard runs it with its part of a computation over all of them. Problems go
// to report.
[[nodiscard]] Status CompareDistinction(const storage::Store& store, const storage::Store::Snapshot* snap,
                                        const storage::DescriptorConfig& config,
                                        const storage::DistinctionState& stored_state,
                                        const ComputedDistinction& computed,
                                        const std::vector<const index::RListMaintainer*>& lists, std::size_t want_lists,
                                        CheckReport* report);

}  // namespace shapedb
