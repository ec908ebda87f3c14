// The checks that the field descriptions (shapedb/fields.h) cover their structs, and the
// descriptions' helpers.
//
// Each check binds a struct to exactly as many names as its description has fields: a member
// added to a struct without a field in its description (or a field without a member) fails to
// compile here, naming the struct.
#include "shapedb/fields.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace shapedb {
namespace fields {

std::string JoinNames(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i > 0) out += i + 1 == names.size() ? " or " : ", ";
    out += names[i];
  }
  return out;
}

std::string NumberText(double v) {
  char buf[40];
  // Whole numbers as integers (10000, not 1e+04).
  if (std::isfinite(v) && v == std::trunc(v) && std::abs(v) < 1e15) {
    std::snprintf(buf, sizeof buf, "%.0f", v);
    return buf;
  }
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

}  // namespace fields

namespace {

#define SHAPEDB_NAMES_1 m1
#define SHAPEDB_NAMES_2 m1, m2
#define SHAPEDB_NAMES_3 m1, m2, m3
#define SHAPEDB_NAMES_4 m1, m2, m3, m4
#define SHAPEDB_NAMES_5 m1, m2, m3, m4, m5
#define SHAPEDB_NAMES_6 m1, m2, m3, m4, m5, m6
#define SHAPEDB_NAMES_7 m1, m2, m3, m4, m5, m6, m7
#define SHAPEDB_NAMES_8 m1, m2, m3, m4, m5, m6, m7, m8
#define SHAPEDB_NAMES_9 m1, m2, m3, m4, m5, m6, m7, m8, m9
#define SHAPEDB_NAMES_10 m1, m2, m3, m4, m5, m6, m7, m8, m9, m10
#define SHAPEDB_NAMES_11 m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11
#define SHAPEDB_NAMES_12 m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12
#define SHAPEDB_NAMES_13 m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13
#define SHAPEDB_NAMES_14 m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14
#define SHAPEDB_NAMES_15 m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15
#define SHAPEDB_NAMES_16 m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16
#define SHAPEDB_NAMES_17 m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17
#define SHAPEDB_NAMES_18 m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18
#define SHAPEDB_NAMES_19 m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19
#define SHAPEDB_NAMES_20 m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20
#define SHAPEDB_NAMES_21 m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21
#define SHAPEDB_NAMES_22 m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22
#define SHAPEDB_NAMES_23 m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23
#define SHAPEDB_NAMES_24 m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24
#define SHAPEDB_NAMES_25 m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24, m25
#define SHAPEDB_NAMES_26 m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24, m25, m26
#define SHAPEDB_NAMES_27 m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24, m25, m26, m27
#define SHAPEDB_NAMES_28 m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24, m25, m26, m27, m28

// A description of S with N fields, and S bound to N names.
#define SHAPEDB_COVERED(S, N)                                                                        \
  static_assert(fields::FieldCount<S>() == N, "the description of " #S " does not have " #N " fields"); \
  [[maybe_unused]] void Covers##S(S& s) {                                                            \
    [[maybe_unused]] auto& [SHAPEDB_NAMES_##N] = s;                                                  \
  }

SHAPEDB_COVERED(WriteOptions, 1)
SHAPEDB_COVERED(InsertOptions, 5)
SHAPEDB_COVERED(SetClassOptions, 2)
SHAPEDB_COVERED(ListOptions, 3)
SHAPEDB_COVERED(ImportOptions, 5)
SHAPEDB_COVERED(ImportFolderOptions, 2)
SHAPEDB_COVERED(ImportClassificationOptions, 2)
SHAPEDB_COVERED(BuildOptions, 12)
SHAPEDB_COVERED(QueryOptions, 28)
SHAPEDB_COVERED(ReadMeshOptions, 4)
SHAPEDB_COVERED(DescriptorOptions, 8)
SHAPEDB_COVERED(Options, 7)
SHAPEDB_COVERED(GlobalDescriptorOptions, 4)
SHAPEDB_COVERED(SimplifyOptions, 4)
SHAPEDB_COVERED(IconOptions, 4)
SHAPEDB_COVERED(Mesh, 2)
SHAPEDB_COVERED(MeshStats, 7)
SHAPEDB_COVERED(MeshInfo, 10)
SHAPEDB_COVERED(StorageItem, 2)
SHAPEDB_COVERED(CheckReport, 9)
SHAPEDB_COVERED(ClassInfo, 3)
SHAPEDB_COVERED(ClassNode, 3)
SHAPEDB_COVERED(Classification, 1)
SHAPEDB_COVERED(ClassificationReport, 4)
SHAPEDB_COVERED(ImportFailure, 2)
SHAPEDB_COVERED(ImportReport, 4)
SHAPEDB_COVERED(StoredDescriptors, 12)
SHAPEDB_COVERED(PcaBasisInfo, 7)
SHAPEDB_COVERED(PcaInfo, 3)
SHAPEDB_COVERED(BuildReport, 16)
SHAPEDB_COVERED(ScaleDistinction, 8)
SHAPEDB_COVERED(MeshDistinction, 3)
SHAPEDB_COVERED(SurfaceDistinction, 6)
SHAPEDB_COVERED(DistinctionInfo, 13)
SHAPEDB_COVERED(MatchedPair, 6)
SHAPEDB_COVERED(QueryMatch, 9)
SHAPEDB_COVERED(QueryResult, 7)
SHAPEDB_COVERED(ClassVote, 2)
SHAPEDB_COVERED(ClassifyResult, 4)
SHAPEDB_COVERED(ImportInfo, 4)
SHAPEDB_COVERED(DescribeTiming, 7)
SHAPEDB_COVERED(ShapeDescription, 10)
SHAPEDB_COVERED(GlobalDescriptors, 4)
SHAPEDB_COVERED(SimplifyReport, 16)
SHAPEDB_COVERED(SimplifyResult, 3)
SHAPEDB_COVERED(IconReport, 6)

// Every struct ForEachDescribed walks is checked above.
static_assert(fields::DescribedCount() == 46, "a described struct is missing from the checks above");

}  // namespace
}  // namespace shapedb
