#include "storage/rlist_merge.h"

#include <string>

#include <rocksdb/merge_operator.h>

#include "storage/distinction_codec.h"

namespace shapedb::storage {
namespace {

class RListMergeOperator final : public rocksdb::MergeOperator {
 public:
  const char* Name() const override { return "shapedb.RListEdit"; }

  bool FullMergeV2(const MergeOperationInput& in, MergeOperationOutput* out) const override {
    const Result<std::string> merged = Merge(in);
    out->new_value = merged.ok() ? *merged : std::string(kFailedRListMerge) + merged.status().message();
    return true;
  }

 private:
  static Result<std::string> Merge(const MergeOperationInput& in) {
    if (in.existing_value == nullptr) return Status::Corruption("an R-list edit has no list to apply to");
    const std::string_view base(in.existing_value->data(), in.existing_value->size());
    SHAPEDB_ASSIGN_OR_RETURN(RListRecord list, DecodeRList(base));
    for (std::size_t i = 0; i < in.operand_list.size(); ++i) {
      const rocksdb::Slice& operand = in.operand_list[i];
      Result<RListEdit> edit = DecodeRListEdit(std::string_view(operand.data(), operand.size()));
      if (!edit.ok()) return edit.status().WithContext("edit " + std::to_string(i));
      SHAPEDB_RETURN_IF_ERROR(ApplyRListEdit(*edit, &list).WithContext("edit " + std::to_string(i)));
    }
    return EncodeRList(list);
  }
};

}  // namespace

std::shared_ptr<rocksdb::MergeOperator> NewRListMergeOperator() { return std::make_shared<RListMergeOperator>(); }

}  // namespace shapedb::storage
