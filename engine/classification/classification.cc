// The .cla format of the Princeton Shape Benchmark (see $SHAPEDB_PSB/README.md).
#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <unordered_set>

#include "engine/mesh/text_scanner.h"
#include "shapedb/classification.h"

namespace shapedb {

std::vector<std::string> Classification::ModelOrder() const {
  std::vector<std::string> out;
  out.reserve(model_count());
  for (const ClassNode& c : classes) out.insert(out.end(), c.models.begin(), c.models.end());
  return out;
}

std::unordered_map<std::string, std::size_t> Classification::ClassOfModel() const {
  std::unordered_map<std::string, std::size_t> out;
  for (std::size_t i = 0; i < classes.size(); ++i) {
    for (const std::string& m : classes[i].models) out.emplace(m, i);
  }
  return out;
}

std::size_t Classification::model_count() const {
  std::size_t n = 0;
  for (const ClassNode& c : classes) n += c.models.size();
  return n;
}

std::size_t Classification::Find(std::string_view name) const {
  for (std::size_t i = 0; i < classes.size(); ++i) {
    if (classes[i].name == name) return i;
  }
  return npos;
}

namespace {

bool HasSpace(std::string_view s) {
  for (char c : s) {
    if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v' || c == '\0') return true;
  }
  return false;
}

}  // namespace

Status ValidateClassification(const Classification& cla) {
  std::unordered_set<std::string> names, models;
  for (const ClassNode& c : cla.classes) {
    if (c.name.empty() || HasSpace(c.name) || c.name == "0") {
      return Status::InvalidArgument("invalid class name '" + c.name + "'");
    }
    if (!names.insert(c.name).second) return Status::InvalidArgument("duplicate class '" + c.name + "'");
    if (!c.parent.empty() && !names.contains(c.parent)) {
      return Status::InvalidArgument("class '" + c.name + "' has parent '" + c.parent +
                                     "', which is not defined before it");
    }
    if (c.parent == c.name) return Status::InvalidArgument("class '" + c.name + "' is its own parent");
    for (const std::string& m : c.models) {
      if (m.empty() || HasSpace(m)) return Status::InvalidArgument("invalid model id '" + m + "'");
      if (!models.insert(m).second) {
        return Status::InvalidArgument("model " + m + " is in more than one class");
      }
    }
  }
  return Status::OK();
}

namespace {

// Whether a name holds a control character (which no .cla writer can round-trip).
bool HasControl(std::string_view token) {
  return std::any_of(token.begin(), token.end(), [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return u < 32 || u == 127;
  });
}

}  // namespace

Result<Classification> ParseClassification(std::string_view text, std::string_view source) {
  engine::TextScanner in(text, source, /*comment=*/'\0');
  const std::string_view magic = in.Next();
  if (magic != "PSB") {
    if (magic.empty()) return in.Truncated("expected 'PSB 1'");
    return in.Error("not a .cla file: expected 'PSB 1'");
  }
  std::int64_t version = 0;
  SHAPEDB_RETURN_IF_ERROR(in.ReadInt(&version, 1, 1, "format version"));
  std::int64_t num_classes = 0, num_models = 0;
  constexpr std::int64_t kMax = 100'000'000;
  SHAPEDB_RETURN_IF_ERROR(in.ReadInt(&num_classes, 0, kMax, "class count"));
  SHAPEDB_RETURN_IF_ERROR(in.ReadInt(&num_models, 0, kMax, "model count"));
  // Each class needs at least "a 0 0\n" and each model "1\n"; refuse counts the text cannot hold.
  if (6.0 * static_cast<double>(num_classes) + 2.0 * static_cast<double>(num_models) >
      static_cast<double>(in.remaining()) + 1) {
    return in.Error("header declares " + std::to_string(num_classes) + " classes and " + std::to_string(num_models) +
                    " models, more than the file can hold");
  }
  Classification cla;
  cla.classes.reserve(static_cast<std::size_t>(num_classes));
  std::unordered_set<std::string> names, models;
  std::int64_t seen_models = 0;
  for (std::int64_t k = 0; k < num_classes; ++k) {
    ClassNode node;
    node.name = std::string(in.Next());
    if (node.name.empty()) {
      return in.Truncated("expected class " + std::to_string(k + 1) + " of " + std::to_string(num_classes));
    }
    if (node.name == "0") return in.Error("'0' cannot be a class name (it means 'no parent')");
    if (HasControl(node.name)) return in.Error("class name contains a control character");
    if (!names.insert(node.name).second) return in.Error("duplicate class '" + node.name + "'");
    const std::string_view parent = in.Next(true);
    if (parent.empty()) return in.Error("class '" + node.name + "' has no parent field");
    if (parent != "0") {
      if (!names.contains(std::string(parent)) || parent == node.name) {
        return in.Error("class '" + node.name + "' has parent '" + std::string(parent) +
                        "', which is not defined before it");
      }
      node.parent = std::string(parent);
    }
    std::int64_t count = 0;
    SHAPEDB_RETURN_IF_ERROR(
        in.ReadInt(&count, 0, num_models - seen_models, "model count of class '" + node.name + "'", true));
    node.models.reserve(static_cast<std::size_t>(count));
    for (std::int64_t m = 0; m < count; ++m) {
      const std::string_view id = in.Next();
      if (id.empty()) {
        return in.Truncated("expected model " + std::to_string(m + 1) + " of " + std::to_string(count) + " of class '" +
                            node.name + "'");
      }
      if (!in.AtEndOfLine()) return in.Error("expected one model id per line in class '" + node.name + "'");
      if (HasControl(id)) return in.Error("model id in class '" + node.name + "' contains a control character");
      if (!models.insert(std::string(id)).second) {
        return in.Error("model " + std::string(id) + " is listed in more than one class");
      }
      node.models.emplace_back(id);
    }
    seen_models += count;
    cla.classes.push_back(std::move(node));
  }
  if (seen_models != num_models) {
    return in.Error("the header declares " + std::to_string(num_models) + " models but the classes list " +
                    std::to_string(seen_models));
  }
  if (!in.AtEnd()) {
    (void)in.Next();
    return in.Error("unexpected data after the " + std::to_string(num_classes) + " classes declared in the header");
  }
  return cla;
}

Result<Classification> ReadClassificationFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::NotFound(path + ": cannot open: " + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return Status::IOError(path + ": read failed");
  return ParseClassification(text.str(), path);
}

std::string FormatClassification(const Classification& cla) {
  std::string s = "PSB 1\n" + std::to_string(cla.classes.size()) + " " + std::to_string(cla.model_count()) + "\n";
  for (const ClassNode& c : cla.classes) {
    s += "\n" + c.name + " " + (c.parent.empty() ? "0" : c.parent) + " " + std::to_string(c.models.size()) + "\n";
    for (const std::string& m : c.models) s += m + "\n";
  }
  return s;
}

}  // namespace shapedb
