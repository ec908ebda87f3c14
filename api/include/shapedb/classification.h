// Hierarchical classifications in the Princeton Shape Benchmark's .cla format.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "shapedb/export.h"
#include "shapedb/status.h"

SHAPEDB_API_BEGIN
namespace shapedb {

// One class of a classification; a class with no models is an inner node of the hierarchy.
struct ClassNode {
  std::string name;                 // unique, no whitespace
  std::string parent;               // the parent class's name; empty for a top-level class
  std::vector<std::string> models;  // model ids in file order
};

// A whole .cla file: classes in file order (every parent before its children).
struct Classification {
  std::vector<ClassNode> classes;

  // Every model id in file order, which is the row/column order of a distance matrix.
  [[nodiscard]] std::vector<std::string> ModelOrder() const;
  // Map from model id to the index of its class in `classes`.
  [[nodiscard]] std::unordered_map<std::string, std::size_t> ClassOfModel() const;
  // Total number of models over all classes.
  [[nodiscard]] std::size_t model_count() const;
  // Index of the class named `name`, or npos.
  [[nodiscard]] std::size_t Find(std::string_view name) const;
  static constexpr std::size_t npos = static_cast<std::size_t>(-1);
};

// Parses .cla text ("PSB 1", counts, classes); every defect is an InvalidArgument naming
// `source` and the line: unknown parent, duplicate class or model, counts that do not match.
[[nodiscard]] Result<Classification> ParseClassification(std::string_view text, std::string_view source);
// Reads and parses a .cla file.
[[nodiscard]] Result<Classification> ReadClassificationFile(const std::string& path);
// The .cla text of a classification, which ParseClassification reads back unchanged.
[[nodiscard]] std::string FormatClassification(const Classification& cla);
// Checks the invariants ParseClassification enforces (unique names, parents defined first,
// every model in one class, names without whitespace).
[[nodiscard]] Status ValidateClassification(const Classification& cla);

}  // namespace shapedb
SHAPEDB_API_END
