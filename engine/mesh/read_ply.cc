// Stanford PLY, ASCII and binary in either byte order. Reads the "vertex" element's x, y, z
// and the "face" element's vertex_indices (or vertex_index) list; every other element and
// property is parsed and skipped.
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "engine/mesh/mesh_builder.h"
#include "engine/mesh/readers.h"
#include "engine/mesh/text_scanner.h"

namespace shapedb::engine {
namespace {

enum class Type : unsigned char { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };

bool ParseType(std::string_view name, Type* t) {
  struct Entry {
    const char* name;
    Type type;
  };
  static constexpr Entry kTypes[] = {
      {"char", Type::kInt8},     {"int8", Type::kInt8},       {"uchar", Type::kUInt8},    {"uint8", Type::kUInt8},
      {"short", Type::kInt16},   {"int16", Type::kInt16},     {"ushort", Type::kUInt16},  {"uint16", Type::kUInt16},
      {"int", Type::kInt32},     {"int32", Type::kInt32},     {"uint", Type::kUInt32},    {"uint32", Type::kUInt32},
      {"float", Type::kFloat32}, {"float32", Type::kFloat32}, {"double", Type::kFloat64}, {"float64", Type::kFloat64}};
  for (const Entry& e : kTypes) {
    if (name == e.name) {
      *t = e.type;
      return true;
    }
  }
  return false;
}

std::size_t SizeOf(Type t) {
  switch (t) {
    case Type::kInt8:
    case Type::kUInt8: return 1;
    case Type::kInt16:
    case Type::kUInt16: return 2;
    case Type::kInt32:
    case Type::kUInt32:
    case Type::kFloat32: return 4;
    case Type::kFloat64: return 8;
  }
  return 1;
}

bool IsInteger(Type t) { return t != Type::kFloat32 && t != Type::kFloat64; }

struct Property {
  std::string name;
  bool is_list = false;
  Type count_type = Type::kUInt8;  // lists only
  Type type = Type::kFloat32;      // scalar type, or the list's item type
};

struct Element {
  std::string name;
  std::int64_t count = 0;
  std::vector<Property> properties;
  std::size_t header_line = 0;
};

enum class Encoding : unsigned char { kAscii, kLittle, kBig };

// Bounds-checked reader of binary values; every read fails cleanly past the end.
class BinaryCursor {
 public:
  BinaryCursor(std::string_view data, std::size_t offset, bool swap) : data_(data), pos_(offset), swap_(swap) {}
  bool Read(Type t, double* out) {
    const std::size_t n = SizeOf(t);
    if (data_.size() - pos_ < n) return false;
    unsigned char b[8];
    std::memcpy(b, data_.data() + pos_, n);
    pos_ += n;
    if (swap_) {
      for (std::size_t i = 0; i < n / 2; ++i) std::swap(b[i], b[n - 1 - i]);
    }
    switch (t) {
      case Type::kInt8: {
        std::int8_t v;
        std::memcpy(&v, b, 1);
        *out = v;
        break;
      }
      case Type::kUInt8: *out = b[0]; break;
      case Type::kInt16: {
        std::int16_t v;
        std::memcpy(&v, b, 2);
        *out = v;
        break;
      }
      case Type::kUInt16: {
        std::uint16_t v;
        std::memcpy(&v, b, 2);
        *out = v;
        break;
      }
      case Type::kInt32: {
        std::int32_t v;
        std::memcpy(&v, b, 4);
        *out = v;
        break;
      }
      case Type::kUInt32: {
        std::uint32_t v;
        std::memcpy(&v, b, 4);
        *out = v;
        break;
      }
      case Type::kFloat32: {
        float v;
        std::memcpy(&v, b, 4);
        *out = v;
        break;
      }
      case Type::kFloat64: {
        double v;
        std::memcpy(&v, b, 8);
        *out = v;
        break;
      }
    }
    return true;
  }
  [[nodiscard]] std::size_t position() const { return pos_; }
  [[nodiscard]] std::size_t remaining() const { return data_.size() - pos_; }

 private:
  std::string_view data_;
  std::size_t pos_;
  bool swap_;
};

// Reads one value of the body, ASCII or binary, with errors naming element, item and byte.
class BodyReader {
 public:
  BodyReader(std::string_view bytes, std::string_view source, TextScanner* text, Encoding enc, std::size_t data_offset)
      : source_(source),
        text_(text),
        enc_(enc),
        bin_(bytes, data_offset, (enc == Encoding::kBig) == (std::endian::native == std::endian::little)) {}

  // Reads one value; `describe` names it, and is called only to build an error message.
  template <typename Describe>
  Status Read(Type t, double* out, const Describe& describe) {
    if (enc_ == Encoding::kAscii) {
      const std::string_view tok = text_->Next();
      if (tok.empty()) return text_->Truncated("expected " + describe());
      if (IsInteger(t)) {
        std::int64_t v = 0;
        if (!ParseInt(tok, &v)) return text_->Error(describe() + " is not an integer");
        *out = static_cast<double>(v);
        return Status::OK();
      }
      // NaN is accepted here and refused by the caller where it matters (coordinates).
      if (!ParseDouble(tok, out)) return text_->Error(describe() + " is not a number");
      return Status::OK();
    }
    if (!bin_.Read(t, out)) {
      return Status::InvalidArgument(source_ + ": byte " + std::to_string(bin_.position()) +
                                     ": unexpected end of file: expected " + describe());
    }
    return Status::OK();
  }

  Status Error(const std::string& what) const {
    if (enc_ == Encoding::kAscii) return text_->Error(what);
    return Status::InvalidArgument(source_ + ": byte " + std::to_string(bin_.position()) + ": " + what);
  }

  // Fails unless the body ends exactly after the last element.
  Status CheckEnd() {
    if (enc_ == Encoding::kAscii) {
      if (text_->AtEnd()) return Status::OK();
      (void)text_->Next();
      return text_->Error("unexpected data after the last element: the counts do not match the file");
    }
    if (bin_.remaining() == 0) return Status::OK();
    return Error(std::to_string(bin_.remaining()) + " bytes after the last element: the counts do not match the file");
  }

  [[nodiscard]] std::size_t remaining() const {
    return enc_ == Encoding::kAscii ? text_->remaining() : bin_.remaining();
  }

 private:
  std::string source_;
  TextScanner* text_;
  Encoding enc_;
  BinaryCursor bin_;
};

}  // namespace

Result<ImportedMesh> ReadPly(std::string_view bytes, std::string_view source, const ReadMeshOptions& options) {
  TextScanner in(bytes, source, /*comment=*/'\0');
  if (in.Next() != "ply" || !in.AtEndOfLine()) {
    return in.Error("not a PLY file: the first line must be 'ply'");
  }
  in.SkipLine();
  Encoding enc = Encoding::kAscii;
  bool have_format = false;
  std::vector<Element> elements;
  const auto max_elements = static_cast<std::int64_t>(options.max_elements);
  for (;;) {
    const std::string_view keyword = in.Next();
    if (keyword.empty()) return in.Truncated("the header has no 'end_header' line");
    if (keyword == "end_header") break;
    if (keyword == "comment" || keyword == "obj_info") {
      in.SkipLine();
      continue;
    }
    if (keyword == "format") {
      const std::string_view f = in.Next(true);
      if (f == "ascii")
        enc = Encoding::kAscii;
      else if (f == "binary_little_endian")
        enc = Encoding::kLittle;
      else if (f == "binary_big_endian")
        enc = Encoding::kBig;
      else
        return in.Error("unknown PLY format '" + std::string(f) + "'");
      if (const std::string_view version = in.Next(true); version != "1.0") {
        return in.Error("unsupported PLY version '" + std::string(version) + "' (expected 1.0)");
      }
      have_format = true;
    } else if (keyword == "element") {
      Element e;
      e.name = std::string(in.Next(true));
      e.header_line = in.line();
      if (e.name.empty()) return in.Error("element without a name");
      SHAPEDB_RETURN_IF_ERROR(in.ReadInt(&e.count, 0, max_elements, "count of element '" + e.name + "'", true));
      elements.push_back(std::move(e));
    } else if (keyword == "property") {
      if (elements.empty()) return in.Error("property before any element");
      Property p;
      std::string_view t = in.Next(true);
      if (t == "list") {
        p.is_list = true;
        if (!ParseType(in.Next(true), &p.count_type) || !IsInteger(p.count_type)) {
          return in.Error("list count type must be an integer type");
        }
        t = in.Next(true);
      }
      if (!ParseType(t, &p.type)) return in.Error("unknown property type '" + std::string(t) + "'");
      p.name = std::string(in.Next(true));
      if (p.name.empty()) return in.Error("property without a name");
      elements.back().properties.push_back(std::move(p));
    } else {
      return in.Error("unknown header keyword '" + std::string(keyword.substr(0, 40)) + "'");
    }
    if (!in.AtEndOfLine()) return in.Error("unexpected text at the end of a header line");
    in.SkipLine();
  }
  if (!have_format) return in.Error("the header has no 'format' line");
  in.SkipLine();  // the body starts right after the newline of end_header
  const std::size_t data_offset = in.position();

  // Locate the vertex coordinates and the face index list.
  std::int64_t nv = -1;
  for (const Element& e : elements) {
    // Refuse counts the rest of the file cannot hold before allocating anything.
    std::size_t min_bytes = 0;
    for (const Property& p : e.properties) {
      min_bytes += enc == Encoding::kAscii ? 2 : SizeOf(p.is_list ? p.count_type : p.type);
    }
    if (static_cast<double>(e.count) * static_cast<double>(min_bytes) >
        static_cast<double>(bytes.size() - data_offset) + 1) {
      return Status::InvalidArgument(std::string(source) + ":" + std::to_string(e.header_line) + ": element '" +
                                     e.name + "' declares " + std::to_string(e.count) + " items, more than the " +
                                     std::to_string(bytes.size() - data_offset) + " bytes of data can hold");
    }
    if (e.name == "vertex") nv = e.count;
  }
  if (nv < 0) return Status::InvalidArgument(std::string(source) + ": the PLY header has no 'vertex' element");

  MeshBuilder builder(source);
  BodyReader body(bytes, source, &in, enc, data_offset);
  std::vector<double> values;
  std::vector<std::int32_t> polygon;
  for (const Element& e : elements) {
    int ix = -1, iy = -1, iz = -1, ilist = -1;
    for (int i = 0; i < static_cast<int>(e.properties.size()); ++i) {
      const Property& p = e.properties[static_cast<std::size_t>(i)];
      if (e.name == "vertex" && !p.is_list) {
        if (p.name == "x") ix = i;
        if (p.name == "y") iy = i;
        if (p.name == "z") iz = i;
      }
      if (e.name == "face" && p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index")) {
        ilist = i;
      }
    }
    if (e.name == "vertex" && (ix < 0 || iy < 0 || iz < 0)) {
      return Status::InvalidArgument(std::string(source) + ":" + std::to_string(e.header_line) +
                                     ": the vertex element lacks an x, y or z property");
    }
    if (e.name == "vertex") builder.ReserveVertices(static_cast<std::size_t>(e.count));
    if (ilist >= 0) builder.ReserveTriangles(static_cast<std::size_t>(e.count));
    values.resize(e.properties.size());
    for (std::int64_t item = 0; item < e.count; ++item) {
      for (std::size_t i = 0; i < e.properties.size(); ++i) {
        const Property& p = e.properties[i];
        const auto what = [&] { return "property '" + p.name + "' of " + e.name + " " + std::to_string(item); };
        if (!p.is_list) {
          SHAPEDB_RETURN_IF_ERROR(body.Read(p.type, &values[i], what));
          continue;
        }
        double count = 0;
        SHAPEDB_RETURN_IF_ERROR(body.Read(p.count_type, &count, [&] { return "list length of " + what(); }));
        const bool is_faces = static_cast<int>(i) == ilist;
        if (count < 0 || count > static_cast<double>(body.remaining())) {
          return body.Error("list length " + std::to_string(static_cast<std::int64_t>(count)) + " of " + what() +
                            " is impossible");
        }
        if (is_faces && count < 3) {
          return body.Error("face " + std::to_string(item) + " has " +
                            std::to_string(static_cast<std::int64_t>(count)) + " vertices; a face needs at least 3");
        }
        if (is_faces) polygon.clear();
        for (std::int64_t k = 0; k < static_cast<std::int64_t>(count); ++k) {
          double v = 0;
          SHAPEDB_RETURN_IF_ERROR(body.Read(p.type, &v, [&] { return "item " + std::to_string(k) + " of " + what(); }));
          if (!is_faces) continue;
          if (!(v >= 0 && v < static_cast<double>(nv)) || v != std::floor(v)) {
            return body.Error("vertex index " + std::to_string(k) + " of face " + std::to_string(item) + " is " +
                              std::to_string(v) + ", out of range [0, " + std::to_string(nv - 1) + "]");
          }
          polygon.push_back(static_cast<std::int32_t>(v));
        }
        if (is_faces) builder.AddPolygon(polygon);
      }
      if (e.name == "vertex") {
        const int axes[3] = {ix, iy, iz};
        for (int a = 0; a < 3; ++a) {
          if (!std::isfinite(values[static_cast<std::size_t>(axes[a])])) {
            return body.Error(std::string(1, static_cast<char>('x' + a)) + " of vertex " + std::to_string(item) +
                              " is not finite");
          }
        }
        builder.AddVertex(values[static_cast<std::size_t>(ix)], values[static_cast<std::size_t>(iy)],
                          values[static_cast<std::size_t>(iz)]);
      }
    }
  }
  SHAPEDB_RETURN_IF_ERROR(body.CheckEnd());
  return builder.Finish(enc == Encoding::kAscii ? MeshFormat::kPlyAscii : MeshFormat::kPlyBinary);
}

}  // namespace shapedb::engine
