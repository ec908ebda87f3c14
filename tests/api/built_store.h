// A small database built through the public API and then reopened as a bare store, so that a
// subsystem (FeatureIndex, MaintainedDistinction, Checker) can be tested on its own.
#pragma once

#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "shapedb/shapedb.h"
#include "storage/store.h"
#include "tests/test_util.h"

namespace shapedb::testing {

struct BuiltStore {
  std::unique_ptr<storage::Store> store;
  storage::DescriptorConfig config;
};

// 12 procedural meshes of 4 classes (the last one unclassified), built exact or maintained
// (R = 4) on HSD or FSD, with the fast test options; `path` must not exist yet.
// approximate_lists_from > 0: BuildOptions' (2: a maintained build's lists approximate).
inline BuiltStore MakeBuiltStore(const std::string& path, bool maintained,
                                 DescriptorType descriptor = DescriptorType::kHsd, int approximate_lists_from = 0) {
  {
    std::unique_ptr<Database> db = Database::Open(path, FastOptions()).value();
    for (int i = 0; i < 12; ++i) {
      const std::string cls = ProceduralClasses()[static_cast<std::size_t>(i) % 4];
      const Status s = db->Insert(GenerateShape(cls, static_cast<std::uint64_t>(i)).value(),
                                  {.name = "m" + std::to_string(i), .class_name = i == 11 ? "" : cls, .create_class = true})
                           .status();
      EXPECT_TRUE(s.ok()) << s.ToString();
    }
    BuildOptions b;
    b.mode = maintained ? BuildMode::kMaintained : BuildMode::kExact;
    b.truncation = maintained ? 4 : 0;
    b.descriptor = descriptor;
    if (approximate_lists_from > 0) b.approximate_lists_from = approximate_lists_from;
    const Status s = db->Build(b).status();
    EXPECT_TRUE(s.ok()) << s.ToString();
  }
  BuiltStore out;
  storage::StoreOptions so;
  so.create_if_missing = false;
  out.store = storage::Store::Open(path, so).value();
  out.config = out.store->ReadDescriptorConfig(nullptr).value().value();
  return out;
}

}  // namespace shapedb::testing
