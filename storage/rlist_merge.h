// The merge operator of the "reverse" family: maintained R-lists are written as small edits
// (RListEdit merge operands) and RocksDB folds them into the stored RListRecord on reads and
// compactions. Internal to storage/.
#pragma once

#include <memory>

namespace rocksdb {
class MergeOperator;
}  // namespace rocksdb

namespace shapedb::storage {

// Applies RListEdit operands in order to an RListRecord; edits that do not decode or do not
// fit (or have no list under them) leave a value that DecodeRList reports as Corruption with
// the reason, rather than failing the merge, which would stop every later compaction.
[[nodiscard]] std::shared_ptr<rocksdb::MergeOperator> NewRListMergeOperator();

}  // namespace shapedb::storage
