// A byte-exact dump of every column family, to prove that a failed operation left the
// database exactly as it was. The database must be closed while dumping.
#pragma once

#include <map>
#include <string>

#include <gtest/gtest.h>

#include "storage/store.h"

namespace shapedb::testing {

using StoreDump = std::map<std::string, std::map<std::string, std::string>>;

inline StoreDump DumpStore(const std::string& path) {
  StoreDump dump;
  storage::StoreOptions o;
  o.create_if_missing = false;
  Result<std::unique_ptr<storage::Store>> store = storage::Store::Open(path, o);
  EXPECT_TRUE(store.ok()) << store.status().ToString();
  if (!store.ok()) return dump;
  for (int f = 0; f < static_cast<int>(storage::Family::kCount); ++f) {
    auto& family = dump[storage::kFamilyNames[f]];
    const Status s =
        (*store)->ForEachRaw(nullptr, static_cast<storage::Family>(f), [&](std::string_view k, std::string_view v) {
          family.emplace(std::string(k), std::string(v));
          return Status::OK();
        });
    EXPECT_TRUE(s.ok()) << s.ToString();
  }
  return dump;
}

}  // namespace shapedb::testing
