// The one description of every public record and option struct: each field's name, type,
// bounds and one-line help, in the order the struct declares them. Every front end derives
// from these descriptions: the command line's flags and JSON, the server's parameters and JSON,
// the Python module's keywords and records, and the messages that carry calls between the
// ranks of a sharded database. A field added to a struct without its description fails to
// compile (api/fields.cc checks that each description covers every member), and one added to a
// description reaches every front end, whose round-trip tests set every field.
//
// Names. A field's name is its member's name, except that a class name (`class_name`) is
// "class" everywhere it is presented. The command line spells a name as --name with '_'
// turned to '-'; Python spells a name that is a keyword with a trailing '_' ("class_").
//
// Nesting. A record's JSON nests the records it holds ({"stats": {...}}). Options nested in
// options (InsertOptions::write) are presented flat where options are words (flags, request
// parameters, Python keywords): --sync, sync=1, sync=True.
//
// Defaults are the structs' own member initializers; they are stated once, in the struct.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "shapedb/applications.h"
#include "shapedb/database.h"
#include "shapedb/export.h"

SHAPEDB_API_BEGIN
namespace shapedb::fields {

inline constexpr double kUnbounded = std::numeric_limits<double>::infinity();
// The largest finite double: a bound that refuses infinity.
inline constexpr double kFinite = std::numeric_limits<double>::max();

// Where a field is presented; a front end skips a field whose flags exclude it.
enum Presentation : unsigned {
  kEverywhere = 0,
  // Set by programs only (a callback): no flag, parameter, keyword, JSON or message.
  kProgramOnly = 1u << 0,
  // Not a command-line flag: the command line sets it itself (a positional argument, a fixed
  // choice such as syncing the last of many inserts).
  kNoFlag = 1u << 1,
  // Not a request parameter of the server, which sets it itself (durability, a source path).
  kNoParameter = 1u << 2,
  // Left out of JSON while empty: present only when a request asked for it (QueryOptions::pairs).
  kOmittedWhenEmpty = 1u << 3,
  // A string that is null in JSON (None in Python) while empty: a class or parent that is none.
  kNullWhenEmpty = 1u << 4,
};

// One field of struct S: its member of type M.
template <class S, class M>
struct Field {
  using Struct = S;
  using Member = M;
  std::string_view name;
  M S::*member = nullptr;
  std::string_view help;
  // Inclusive bounds of a number, or of every number of a list of numbers.
  double min = -kUnbounded;
  double max = kUnbounded;
  unsigned presentation = kEverywhere;
  // The names a string field takes (null: any string).
  std::vector<std::string> (*choices)() = nullptr;

  [[nodiscard]] constexpr bool Has(Presentation p) const { return (presentation & p) != 0; }
  [[nodiscard]] constexpr bool bounded() const { return min != -kUnbounded || max != kUnbounded; }
};

template <class S, class M>
constexpr Field<S, M> F(std::string_view name, M S::*member, std::string_view help, double min = -kUnbounded,
                        double max = kUnbounded, unsigned presentation = kEverywhere) {
  Field<S, M> f;
  f.name = name;
  f.member = member;
  f.help = help;
  f.min = min;
  f.max = max;
  f.presentation = presentation;
  return f;
}

template <class S, class M>
constexpr Field<S, M> Choice(std::string_view name, M S::*member, std::string_view help,
                             std::vector<std::string> (*choices)(), unsigned presentation = kEverywhere) {
  Field<S, M> f = F(name, member, help, -kUnbounded, kUnbounded, presentation);
  f.choices = choices;
  return f;
}

// ---- enums: one table of names each --------------------------------------------------------

template <class E>
struct EnumNames;

template <class E>
concept NamedEnum = std::is_enum_v<E> && requires {
  EnumNames<E>::kNames;
};

template <NamedEnum E>
[[nodiscard]] constexpr std::string_view NameOf(E value) {
  for (const auto& [v, name] : EnumNames<E>::kNames) {
    if (v == value) return name;
  }
  return "unknown";
}

template <NamedEnum E>
[[nodiscard]] constexpr std::optional<E> ParseEnum(std::string_view name) {
  for (const auto& [v, n] : EnumNames<E>::kNames) {
    if (n == name) return v;
  }
  return std::nullopt;
}

// Every name of E, in the table's order.
template <NamedEnum E>
[[nodiscard]] std::vector<std::string> NamesOf() {
  std::vector<std::string> out;
  for (const auto& [v, n] : EnumNames<E>::kNames) out.emplace_back(n);
  return out;
}

// "a, b or c".
[[nodiscard]] std::string JoinNames(const std::vector<std::string>& names);

template <>
struct EnumNames<DescriptorType> {
  static constexpr std::array<std::pair<DescriptorType, std::string_view>, 3> kNames = {
      {{DescriptorType::kSd, "sd"}, {DescriptorType::kHsd, "hsd"}, {DescriptorType::kFsd, "fsd"}}};
};
template <>
struct EnumNames<DescriptorFrame> {
  static constexpr std::array<std::pair<DescriptorFrame, std::string_view>, 2> kNames = {
      {{DescriptorFrame::kPrincipalAxes, "principal-axes"}, {DescriptorFrame::kGrid, "grid"}}};
};
template <>
struct EnumNames<BuildMode> {
  static constexpr std::array<std::pair<BuildMode, std::string_view>, 3> kNames = {
      {{BuildMode::kKeep, "keep"}, {BuildMode::kMaintained, "maintained"}, {BuildMode::kExact, "exact"}}};
};
template <>
struct EnumNames<MeshFormat> {
  static constexpr std::array<std::pair<MeshFormat, std::string_view>, 12> kNames = {
      {{MeshFormat::kUnknown, "unknown"},
       {MeshFormat::kOff, "off"},
       {MeshFormat::kObj, "obj"},
       {MeshFormat::kPlyAscii, "ply-ascii"},
       {MeshFormat::kPlyBinary, "ply-binary"},
       {MeshFormat::kStlAscii, "stl-ascii"},
       {MeshFormat::kStlBinary, "stl-binary"},
       {MeshFormat::kGltf, "gltf"},
       {MeshFormat::kGlb, "glb"},
       {MeshFormat::k3mf, "3mf"},
       {MeshFormat::kCollada, "dae"},
       {MeshFormat::kFbx, "fbx"}}};
};
template <>
struct EnumNames<SimplifyWeighting> {
  static constexpr std::array<std::pair<SimplifyWeighting, std::string_view>, 2> kNames = {
      {{SimplifyWeighting::kDistinction, "distinction"}, {SimplifyWeighting::kNone, "none"}}};
};

namespace internal {

template <class T>
struct IsVector : std::false_type {};
template <class T, class A>
struct IsVector<std::vector<T, A>> : std::true_type {};
template <class T>
struct IsOptional : std::false_type {};
template <class T>
struct IsOptional<std::optional<T>> : std::true_type {};
// A callback (kProgramOnly): what no front end presents.
template <class T>
struct IsCallback : std::false_type {};
template <class R, class... A>
struct IsCallback<std::function<R(A...)>> : std::true_type {};
template <class T>
struct IsStdArray : std::false_type {};
template <class T, std::size_t N>
struct IsStdArray<std::array<T, N>> : std::true_type {};
// An Eigen vector or matrix (positions, descriptors, geometry).
template <class T>
concept EigenDense = std::is_base_of_v<Eigen::EigenBase<T>, T>;

}  // namespace internal

// ---- descriptions ------------------------------------------------------------------------

// Description<S>: kName (the struct's name), kWhat (what its fields are called in messages) and
// Fields(v), which calls v with each Field in declaration order.
template <class S>
struct Description;

template <class T>
concept Described = requires {
  Description<T>::kName;
};

// The number of fields a description lists.
template <Described S>
[[nodiscard]] constexpr std::size_t FieldCount() {
  std::size_t n = 0;
  Description<S>::Fields([&n](const auto&) { ++n; });
  return n;
}

// Options.

template <>
struct Description<WriteOptions> {
  static constexpr std::string_view kName = "WriteOptions", kWhat = "write option";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("sync", &WriteOptions::sync, "Wait until the write is on stable storage (survives power loss)"));
  }
};

template <>
struct Description<InsertOptions> {
  static constexpr std::string_view kName = "InsertOptions", kWhat = "insert option";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("name", &InsertOptions::name, "Unique name (default: the file's stem, or mesh<id>)"));
    v(F("class", &InsertOptions::class_name, "Leaf class (an existing one unless create_class; empty: unclassified)"));
    v(F("create_class", &InsertOptions::create_class, "Create the class at top level if it does not exist"));
    v(F("source_path", &InsertOptions::source_path, "Recorded as the mesh's source (default: the file's path)",
        -kUnbounded, kUnbounded, kNoParameter));
    v(F("write", &InsertOptions::write, "Durability"));
  }
};

template <>
struct Description<SetClassOptions> {
  static constexpr std::string_view kName = "SetClassOptions", kWhat = "set-class option";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("create_class", &SetClassOptions::create_class, "Create the class at top level if it does not exist"));
    v(F("write", &SetClassOptions::write, "Durability"));
  }
};

template <>
struct Description<ListOptions> {
  static constexpr std::string_view kName = "ListOptions", kWhat = "list option";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("class", &ListOptions::class_name, "Only meshes of this class or of a class below it"));
    v(F("after", &ListOptions::after, "Only meshes with a larger id (the last id of the previous page)"));
    v(F("limit", &ListOptions::limit, "At most this many meshes (at least 1; default all)", 1, kUnbounded));
  }
};

template <>
struct Description<ImportOptions> {
  static constexpr std::string_view kName = "ImportOptions", kWhat = "import option";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("progress", &ImportOptions::progress, "Progress and cancellation", -kUnbounded, kUnbounded, kProgramOnly));
    v(F("skip_existing", &ImportOptions::skip_existing,
        "Skip models whose name is already stored, so an interrupted import can be rerun"));
    v(F("threads", &ImportOptions::threads, "Threads that read and describe models (0: every core)", 0, 1024));
    v(F("sync", &ImportOptions::sync, "Sync the last write to stable storage"));
    v(F("fit_bases_from", &ImportOptions::fit_bases_from,
        "Files from which an import into an empty database fits the PCA bases itself (0: never)", 0, 1e9));
  }
};

template <>
struct Description<ImportFolderOptions> {
  static constexpr std::string_view kName = "ImportFolderOptions", kWhat = "import-folder option";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("import", &ImportFolderOptions::import, "How files are imported"));
    v(F("classes_from_folders", &ImportFolderOptions::classes_from_folders,
        "Each file's class is its folder's name, the folders above it its ancestors"));
  }
};

template <>
struct Description<ImportClassificationOptions> {
  static constexpr std::string_view kName = "ImportClassificationOptions", kWhat = "import-classification option";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("replace", &ImportClassificationOptions::replace,
        "Replace the stored classification (meshes it does not name become unclassified) instead of merging"));
    v(F("write", &ImportClassificationOptions::write, "Durability"));
  }
};

template <>
struct Description<BuildOptions> {
  static constexpr std::string_view kName = "BuildOptions", kWhat = "build option";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("progress", &BuildOptions::progress, "Progress and cancellation", -kUnbounded, kUnbounded, kProgramOnly));
    v(F("refit", &BuildOptions::refit, "Fit new PCA bases (otherwise the stored ones are kept, or a fit resumed)"));
    v(F("max_fit_rows", &BuildOptions::max_fit_rows, "Descriptors the SD and HSD bases are fitted on", 16,
        std::numeric_limits<int>::max()));
    v(F("max_fsd_fit_rows", &BuildOptions::max_fsd_fit_rows, "Descriptors the FSD bases are fitted on", 16,
        std::numeric_limits<int>::max()));
    v(Choice("distinction_metric", &BuildOptions::distinction_metric, "Retrieval metric that scores distinction",
             &DistinctionMetricNames));
    v(F("mode", &BuildOptions::mode,
        "keep (the database's; a first build maintains), maintained (every later write keeps distinction "
        "current) or exact (full lists; stale after a write)"));
    v(F("truncation", &BuildOptions::truncation,
        "R: score only the first R meshes of each list (0: the mode's own: 128 when maintained, full when exact)", 0,
        std::numeric_limits<int>::max()));
    v(F("min_length", &BuildOptions::min_length, "Spacing of the selected features, x the mesh's RAVG", 0, kFinite));
    v(F("max_features", &BuildOptions::max_features, "Selected features per mesh and scale (0: as the spacing allows)",
        0, 65536));
    v(F("descriptor", &BuildOptions::descriptor,
        "Descriptors distinction and search use, hsd or fsd (default: the database's own; a first build takes fsd "
        "where FSDs are described)"));
    v(F("predict_classes", &BuildOptions::predict_classes,
        "Predict a class for each unclassified mesh beside labels from its lists, and measure its distinction against it"));
    v(F("approximate_lists_from", &BuildOptions::approximate_lists_from,
        "Meshes in the lists from which a maintained build finds lists through an HNSW graph (approximate "
        "membership, exact distances; 0: always exact)",
        0, std::numeric_limits<int>::max()));
  }
};

template <>
struct Description<QueryOptions> {
  static constexpr std::string_view kName = "QueryOptions", kWhat = "query option";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("top", &QueryOptions::top, "Best matches to return", 1, 10000));
    v(F("k", &QueryOptions::k, "Feature correspondences of a complete match", 1, 16));
    v(F("scales", &QueryOptions::scales, "Scales to match at (default: all of the database's)", 0, kFinite));
    v(F("scale_weights", &QueryOptions::scale_weights,
        "Weight of each of the database's scales in a target's tally, in their order (default: 1 each)", 0, kFinite));
    v(F("fast", &QueryOptions::fast, "Match only the query's most distinctive features (predicted distinction)"));
    v(F("fast_features", &QueryOptions::fast_features, "Query features per scale in fast mode", 1, 65536));
    v(F("use_rank", &QueryOptions::use_rank, "Rank cost of a correspondence (false: its L2 descriptor distance)"));
    v(F("distinct", &QueryOptions::distinct, "Targets bring their selected features (false: all their points)"));
    v(F("max_target_features", &QueryOptions::max_target_features,
        "Select each target's features again with this cap (-1: the stored selection; 0: as the spacing allows)", -1,
        65536));
    v(F("max_rank", &QueryOptions::max_rank, "Threshold on a correspondence's rank sum (0: none)", 0, kUnbounded));
    v(F("alpha_rank", &QueryOptions::alpha_rank, "Weight of the rank cost", 0, 1000));
    v(F("gamma_rank", &QueryOptions::gamma_rank, "Exponent of the rank cost", 0, 16));
    v(F("distinction_weight", &QueryOptions::distinction_weight,
        "Distinction weight beta: a correspondence costs 1 - beta x D of itself", 0, 1));
    v(F("missing_cost", &QueryOptions::missing_cost,
        "What a target pays per correspondence its matches lack (0: most matched first, then cost)", 0, 1e6));
    v(F("max_radius", &QueryOptions::max_radius, "Threshold of the radius-ratio term", 0, kUnbounded));
    v(F("max_normal", &QueryOptions::max_normal, "Threshold of the radial-normal term", 0, kUnbounded));
    v(F("max_length", &QueryOptions::max_length, "Threshold of the chord-length term", 0, kUnbounded));
    v(F("max_orientation", &QueryOptions::max_orientation, "Threshold of the chord-orientation term", 0, kUnbounded));
    v(F("min_length", &QueryOptions::min_length,
        "Least distance of a match's features, x the object's RAVG (and fast mode's spacing)", 0, kUnbounded));
    v(F("exhaustive", &QueryOptions::exhaustive, "Search every target instead of the candidates an index proposes"));
    v(F("candidates", &QueryOptions::candidates, "Targets the candidate stage proposes", 1, 1 << 30));
    v(F("candidate_neighbors", &QueryOptions::candidate_neighbors, "Targets each query feature votes for", 1, 1 << 20));
    v(F("candidate_probes", &QueryOptions::candidate_probes, "Index groups each query feature looks into (0: all)", 0,
        1 << 20));
    v(F("rtd_sample_from", &QueryOptions::rtd_sample_from,
        "Population above which a new query's RTDs are sampled (its candidates exactly, rtd_sample others)", 0,
        1 << 30));
    v(F("rtd_sample", &QueryOptions::rtd_sample,
        "Meshes spread over the rest that a sampled RTD measures (0: always every mesh)", 0, 1 << 30));
    v(F("within_class", &QueryOptions::within_class, "Only targets of this class or of a class below it"));
    v(F("within_ids", &QueryOptions::within_ids, "Only these targets (ids)"));
    v(F("pairs", &QueryOptions::pairs, "Return each match's matched feature pairs"));
  }
};

template <>
struct Description<ReadMeshOptions> {
  static constexpr std::string_view kName = "ReadMeshOptions", kWhat = "read option";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("max_file_bytes", &ReadMeshOptions::max_file_bytes, "Largest mesh file read", 1, kUnbounded));
    v(F("max_elements", &ReadMeshOptions::max_elements, "Largest vertex or face count a file may declare", 1,
        kUnbounded));
    v(F("format", &ReadMeshOptions::format, "Format to read as (unknown: from the extension, then the content)"));
    v(F("read_sibling_files", &ReadMeshOptions::read_sibling_files,
        "Let an Assimp-format model open the files it names in its own folder"));
  }
};

template <>
struct Description<DescriptorOptions> {
  static constexpr std::string_view kName = "DescriptorOptions", kWhat = "descriptor option";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("points", &DescriptorOptions::points, "Sample points (region centres) per mesh", 16, 4096));
    v(F("scales", &DescriptorOptions::scales, "Region radii as multiples of the mesh radius R", 0, 8));
    v(F("seed", &DescriptorOptions::seed, "Sampling seed (combined with a hash of the geometry)"));
    v(F("sigma_voxels", &DescriptorOptions::sigma_voxels, "Gaussian width of the GEDT in voxels", 0, 64));
    v(F("frame", &DescriptorOptions::frame, "Axes of the spherical grids: principal-axes or grid (the file's own)"));
    v(F("sd", &DescriptorOptions::sd, "Compute SDs"));
    v(F("hsd", &DescriptorOptions::hsd, "Compute HSDs"));
    v(F("fsd", &DescriptorOptions::fsd, "Compute FSDs"));
  }
};

template <>
struct Description<Options> {
  static constexpr std::string_view kName = "Options", kWhat = "open option";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("create_if_missing", &Options::create_if_missing, "Create the database if it does not exist"));
    v(F("error_if_exists", &Options::error_if_exists, "Fail if a database is already there"));
    v(F("read_only", &Options::read_only, "Open as a reader beside the database's writer"));
    v(F("lock_wait_seconds", &Options::lock_wait_seconds, "How long the writer's open waits for another writer", 0,
        1e7));
    v(F("read", &Options::read, "Limits of the mesh files read"));
    v(F("descriptors", &Options::descriptors,
        "How meshes are described (a new database's; an existing one must match)"));
    v(F("min_list_recall", &Options::min_list_recall,
        "CheckDeep: the mean recall@R below which a sample of approximate lists is a problem", 0, 1));
  }
};

template <>
struct Description<GlobalDescriptorOptions> {
  static constexpr std::string_view kName = "GlobalDescriptorOptions", kWhat = "global descriptor option";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("seed", &GlobalDescriptorOptions::seed, "Sampling seed (combined with a hash of the geometry)"));
    v(F("surface_samples", &GlobalDescriptorOptions::surface_samples, "Points for D2 and Shells", 1, 1 << 24));
    v(F("d2_pairs", &GlobalDescriptorOptions::d2_pairs, "Random point pairs for D2", 1, 1 << 28));
    v(F("sigma_voxels", &GlobalDescriptorOptions::sigma_voxels, "GEDT width for GHSD in voxels", 0, 64));
  }
};

template <>
struct Description<SimplifyOptions> {
  static constexpr std::string_view kName = "SimplifyOptions", kWhat = "simplify option";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("faces", &SimplifyOptions::faces, "The most faces the result may have (0: use ratio)"));
    v(F("ratio", &SimplifyOptions::ratio, "The target as a share of the mesh's faces, when faces is 0", 0, 1));
    v(F("weighting", &SimplifyOptions::weighting, "distinction (quadrics weighted by distinction) or none"));
    v(F("scale", &SimplifyOptions::scale, "The scale whose distinction weights the quadrics", 0, 8));
  }
};

template <>
struct Description<IconOptions> {
  static constexpr std::string_view kName = "IconOptions", kWhat = "icon option";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("size", &IconOptions::size, "Pixels on a side", 16, 4096));
    v(F("heatmap", &IconOptions::heatmap, "Colour the surface by distinction (red distinctive, blue not)"));
    v(F("whole", &IconOptions::whole, "The whole mesh instead of its most distinctive region"));
    v(F("scale", &IconOptions::scale, "The scale whose most distinctive region is shown", 0, 8));
  }
};

// Records.

template <>
struct Description<Mesh> {
  static constexpr std::string_view kName = "Mesh", kWhat = "mesh";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("V", &Mesh::V, "#V by 3 vertex positions"));
    v(F("F", &Mesh::F, "#F by 3 vertex indices of the triangles"));
  }
};

template <>
struct Description<MeshStats> {
  static constexpr std::string_view kName = "MeshStats", kWhat = "mesh statistic";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("area", &MeshStats::area, "Total surface area"));
    v(F("center", &MeshStats::center, "Area-weighted centre of mass of the surface"));
    v(F("radius", &MeshStats::radius, "R: largest distance from the centre to the surface"));
    v(F("axes", &MeshStats::axes, "Principal axes (columns), in order of decreasing variance"));
    v(F("axis_variances", &MeshStats::axis_variances, "Variance along each axis"));
    v(F("bbox_min", &MeshStats::bbox_min, "Lower corner of the axis-aligned bounding box"));
    v(F("bbox_max", &MeshStats::bbox_max, "Upper corner of the axis-aligned bounding box"));
  }
};

template <>
struct Description<MeshInfo> {
  static constexpr std::string_view kName = "MeshInfo", kWhat = "mesh record field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("id", &MeshInfo::id, "Id (increasing with every insert, never reused)"));
    v(F("name", &MeshInfo::name, "Unique name"));
    v(F("source_path", &MeshInfo::source_path, "The file it came from (empty for an in-memory mesh)"));
    v(F("class", &MeshInfo::class_name, "Leaf class (null when unclassified)", -kUnbounded, kUnbounded,
        kNullWhenEmpty));
    v(F("stats", &MeshInfo::stats, "Normalization statistics"));
    v(F("vertex_count", &MeshInfo::vertex_count, "Vertices after validation"));
    v(F("triangle_count", &MeshInfo::triangle_count, "Triangles after validation"));
    v(F("dropped_degenerate", &MeshInfo::dropped_degenerate, "Degenerate triangles dropped on insert"));
    v(F("source_format", &MeshInfo::source_format, "off, ply-binary, ..., or memory"));
    v(F("inserted_unix_ms", &MeshInfo::inserted_unix_ms, "When it was inserted (ms since 1970)"));
  }
};

template <>
struct Description<StorageItem> {
  static constexpr std::string_view kName = "StorageItem", kWhat = "storage item field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("what", &StorageItem::what, "Kind of record: geometry, samples, raw-hsd, ..."));
    v(F("bytes", &StorageItem::bytes, "Bytes of its keys and values"));
  }
};

template <>
struct Description<CheckReport> {
  static constexpr std::string_view kName = "CheckReport", kWhat = "check report field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("meshes", &CheckReport::meshes, "Meshes checked"));
    v(F("classes", &CheckReport::classes, "Classes checked"));
    v(F("records", &CheckReport::records, "Records decoded"));
    v(F("problems", &CheckReport::problems, "Every problem found (empty: consistent)"));
    v(F("deep", &CheckReport::deep, "A deep check"));
    v(F("deep_recomputed", &CheckReport::deep_recomputed, "Distinction was recomputed and compared"));
    v(F("deep_records", &CheckReport::deep_records, "Distinction records compared with the recomputation"));
    v(F("lists_sampled", &CheckReport::lists_sampled, "Approximate lists sampled and compared with exact ones"));
    v(F("list_recall", &CheckReport::list_recall, "Mean recall@R of the sampled approximate lists"));
  }
};

template <>
struct Description<ClassInfo> {
  static constexpr std::string_view kName = "ClassInfo", kWhat = "class field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("name", &ClassInfo::name, "Class name"));
    v(F("parent", &ClassInfo::parent, "Parent class (null at top level)", -kUnbounded, kUnbounded, kNullWhenEmpty));
    v(F("member_count", &ClassInfo::member_count, "Meshes whose leaf class this is"));
  }
};

template <>
struct Description<ClassNode> {
  static constexpr std::string_view kName = "ClassNode", kWhat = "classification field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("name", &ClassNode::name, "Class name"));
    v(F("parent", &ClassNode::parent, "Parent class (null at top level)", -kUnbounded, kUnbounded, kNullWhenEmpty));
    v(F("models", &ClassNode::models, "Model ids, in file order"));
  }
};

template <>
struct Description<Classification> {
  static constexpr std::string_view kName = "Classification", kWhat = "classification field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("classes", &Classification::classes, "Classes in file order, parents first"));
  }
};

template <>
struct Description<ClassificationReport> {
  static constexpr std::string_view kName = "ClassificationReport", kWhat = "classification report field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("classified", &ClassificationReport::classified, "Stored meshes that now have a class"));
    v(F("unclassified", &ClassificationReport::unclassified, "Stored meshes that now have none"));
    v(F("reclassified", &ClassificationReport::reclassified, "Meshes whose class the import changed"));
    v(F("created_classes", &ClassificationReport::created_classes, "Classes the import added, in its order"));
  }
};

template <>
struct Description<ImportFailure> {
  static constexpr std::string_view kName = "ImportFailure", kWhat = "import failure field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("source", &ImportFailure::source, "The model id or the file"));
    v(F("error", &ImportFailure::error, "Why it was not stored"));
  }
};

template <>
struct Description<ImportReport> {
  static constexpr std::string_view kName = "ImportReport", kWhat = "import report field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("inserted", &ImportReport::inserted, "Meshes stored"));
    v(F("skipped_existing", &ImportReport::skipped_existing, "Meshes skipped because their name was stored"));
    v(F("failures", &ImportReport::failures, "Models or files not stored, and why"));
    v(F("bases_fitted_on", &ImportReport::bases_fitted_on, "Meshes of the import the PCA bases were fitted on"));
  }
};

template <>
struct Description<StoredDescriptors> {
  static constexpr std::string_view kName = "StoredDescriptors", kWhat = "descriptor field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("positions", &StoredDescriptors::positions, "#P by 3 sample points"));
    v(F("normals", &StoredDescriptors::normals, "#P by 3 unit normals"));
    v(F("mean_distance", &StoredDescriptors::mean_distance, "RAVG"));
    v(F("radius", &StoredDescriptors::radius, "R"));
    v(F("scales", &StoredDescriptors::scales, "The database's scales"));
    v(F("hsd", &StoredDescriptors::hsd, "Per scale, #P by 512 uncompressed HSDs"));
    v(F("sd", &StoredDescriptors::sd, "Per scale, #P by 32 SDs"));
    v(F("compressed", &StoredDescriptors::compressed, "Per type (sd, hsd, fsd) and scale, #P by k PCA coordinates"));
    v(F("pca_generation", &StoredDescriptors::pca_generation, "The basis that compressed them (0: none)"));
    v(F("ghsd", &StoredDescriptors::ghsd, "Global HSD"));
    v(F("d2", &StoredDescriptors::d2, "D2 shape distribution"));
    v(F("shells", &StoredDescriptors::shells, "Shells histogram"));
  }
};

template <>
struct Description<PcaBasisInfo> {
  static constexpr std::string_view kName = "PcaBasisInfo", kWhat = "PCA basis field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("type", &PcaBasisInfo::type, "Descriptor type"));
    v(F("scale", &PcaBasisInfo::scale, "Scale"));
    v(F("input_dim", &PcaBasisInfo::input_dim, "Dimensions in"));
    v(F("output_dim", &PcaBasisInfo::output_dim, "Dimensions kept"));
    v(F("explained_variance", &PcaBasisInfo::explained_variance, "Fraction of the variance kept"));
    v(F("fitted_rows", &PcaBasisInfo::fitted_rows, "Descriptors fitted on"));
    v(F("fitted_meshes", &PcaBasisInfo::fitted_meshes, "Meshes fitted on"));
  }
};

template <>
struct Description<PcaInfo> {
  static constexpr std::string_view kName = "PcaInfo", kWhat = "PCA field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("generation", &PcaInfo::generation, "Generation of the bases (0: never built)"));
    v(F("complete", &PcaInfo::complete, "Every mesh is compressed with them"));
    v(F("bases", &PcaInfo::bases, "One per type and scale"));
  }
};

template <>
struct Description<BuildReport> {
  static constexpr std::string_view kName = "BuildReport", kWhat = "build report field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("pca_generation", &BuildReport::pca_generation, "PCA generation"));
    v(F("resumed", &BuildReport::resumed, "Continued an interrupted build"));
    v(F("meshes_compressed", &BuildReport::meshes_compressed, "Meshes compressed"));
    v(F("fit_seconds", &BuildReport::fit_seconds, "Seconds fitting the bases"));
    v(F("compress_seconds", &BuildReport::compress_seconds, "Seconds compressing"));
    v(F("distinction_generation", &BuildReport::distinction_generation, "Distinction generation (0: none)"));
    v(F("classified_meshes", &BuildReport::classified_meshes, "Classified meshes"));
    v(F("unsupervised", &BuildReport::unsupervised,
        "Measured against pseudo-classes of global shape (fewer than 2 classified meshes)"));
    v(F("pseudo_classes", &BuildReport::pseudo_classes, "Pseudo-classes (0: labeled)"));
    v(F("predicted_classes", &BuildReport::predicted_classes,
        "Unclassified meshes measured against a class predicted from the labeled meshes their lists retrieve"));
    v(F("maintained", &BuildReport::maintained, "The mode the build left: maintained (true) or exact"));
    v(F("truncation", &BuildReport::truncation, "R of the lists scored (0: full lists)"));
    v(F("descriptor", &BuildReport::descriptor, "What distinction was (or would have been) computed on"));
    v(F("distinction_seconds", &BuildReport::distinction_seconds, "Seconds of lists, scores and RTDs"));
    v(F("model_seconds", &BuildReport::model_seconds, "Seconds of likelihood models, predictions and selections"));
    v(F("write_seconds", &BuildReport::write_seconds, "Seconds writing"));
  }
};

template <>
struct Description<ScaleDistinction> {
  static constexpr std::string_view kName = "ScaleDistinction", kWhat = "distinction field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("scale", &ScaleDistinction::scale, "Scale"));
    v(F("scores", &ScaleDistinction::scores, "Per descriptor its distinction (null when unclassified)"));
    v(F("likelihood", &ScaleDistinction::likelihood, "Log-likelihood under the scale's Gaussian"));
    v(F("predicted", &ScaleDistinction::predicted, "Distinction predicted from likelihood"));
    v(F("selected", &ScaleDistinction::selected, "Selected features, in order of choice"));
    v(F("selected_by_prediction", &ScaleDistinction::selected_by_prediction, "Selected without a measured distinction (least likely first)"));
    v(F("rtd_ranks", &ScaleDistinction::rtd_ranks, "Ranks of the RTD: 1, 2, 4, ..."));
    v(F("rtd", &ScaleDistinction::rtd, "#P by ranks: distance at each rank of each descriptor's list"));
  }
};

template <>
struct Description<MeshDistinction> {
  static constexpr std::string_view kName = "MeshDistinction", kWhat = "distinction field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("generation", &MeshDistinction::generation, "Distinction generation"));
    v(F("scales", &MeshDistinction::scales, "Per scale"));
    v(F("distinction_class", &MeshDistinction::distinction_class,
        "The class its distinction is measured against: its own, predicted at the build, or a pseudo-class"));
  }
};

template <>
struct Description<SurfaceDistinction> {
  static constexpr std::string_view kName = "SurfaceDistinction", kWhat = "surface distinction field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("scale", &SurfaceDistinction::scale, "Regions' radius as a multiple of R"));
    v(F("radius", &SurfaceDistinction::radius, "R of the mesh"));
    v(F("points", &SurfaceDistinction::points, "#P by 3 sample points"));
    v(F("point_scores", &SurfaceDistinction::point_scores, "Per point its distinction"));
    v(F("predicted", &SurfaceDistinction::predicted, "The scores are predicted"));
    v(F("vertex_scores", &SurfaceDistinction::vertex_scores, "Per vertex its distinction"));
  }
};

template <>
struct Description<DistinctionInfo> {
  static constexpr std::string_view kName = "DistinctionInfo", kWhat = "distinction state field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("generation", &DistinctionInfo::generation, "Generation (0: never built)"));
    v(F("complete", &DistinctionInfo::complete, "Current for every mesh"));
    v(F("metric", &DistinctionInfo::metric, "Retrieval metric"));
    v(F("truncation", &DistinctionInfo::truncation, "R (0: full lists)"));
    v(F("classified_meshes", &DistinctionInfo::classified_meshes, "Classified meshes at the last build"));
    v(F("unsupervised", &DistinctionInfo::unsupervised,
        "Measured against pseudo-classes of global shape (built with fewer than 2 classified meshes)"));
    v(F("pseudo_classes", &DistinctionInfo::pseudo_classes, "Pseudo-classes (0: labeled)"));
    v(F("predicted_classes", &DistinctionInfo::predicted_classes,
        "Unclassified meshes measured against a class the last build predicted for them"));
    v(F("seconds", &DistinctionInfo::seconds, "Seconds of the last distinction computation"));
    v(F("descriptor", &DistinctionInfo::descriptor, "Descriptor distinction and search use (or a first build would)"));
    v(F("maintained", &DistinctionInfo::maintained, "Kept current by every write"));
    v(F("approximate_lists", &DistinctionInfo::approximate_lists,
        "The last build found its lists' meshes through an HNSW graph (approximate membership, exact distances)"));
    v(F("load_seconds", &DistinctionInfo::load_seconds, "Seconds this process took to load the maintained state"));
  }
};

template <>
struct Description<MatchedPair> {
  static constexpr std::string_view kName = "MatchedPair", kWhat = "matched pair field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("scale", &MatchedPair::scale, "Scale"));
    v(F("query_point", &MatchedPair::query_point, "Index among the query's sample points"));
    v(F("target_point", &MatchedPair::target_point, "Index among the target's sample points"));
    v(F("query_position", &MatchedPair::query_position, "Position of the query's point"));
    v(F("target_position", &MatchedPair::target_position, "Position of the target's point"));
    v(F("cost", &MatchedPair::cost, "Cost of the correspondence"));
  }
};

template <>
struct Description<QueryMatch> {
  static constexpr std::string_view kName = "QueryMatch", kWhat = "match field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("id", &QueryMatch::id, "Id of the target"));
    v(F("name", &QueryMatch::name, "Name of the target"));
    v(F("class", &QueryMatch::class_name, "Class of the target (null when unclassified)", -kUnbounded, kUnbounded,
        kNullWhenEmpty));
    v(F("rank", &QueryMatch::rank, "Place in the results, 1 for the best"));
    v(F("score", &QueryMatch::score,
        "What the results are ordered by: cost plus missing_cost per missing correspondence"));
    v(F("cost", &QueryMatch::cost, "Summed cost of the best match at each scale"));
    v(F("matched", &QueryMatch::matched, "Feature correspondences of those matches"));
    v(F("complete_scales", &QueryMatch::complete_scales, "Scales with a complete match"));
    v(F("pairs", &QueryMatch::pairs, "The matched feature pairs (with QueryOptions::pairs)", -kUnbounded, kUnbounded,
        kOmittedWhenEmpty));
  }
};

template <>
struct Description<QueryResult> {
  static constexpr std::string_view kName = "QueryResult", kWhat = "query result field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("matches", &QueryResult::matches, "The best matches, best first"));
    v(F("stale", &QueryResult::stale, "Distinction is older than the last change (run build)"));
    v(F("targets", &QueryResult::targets, "Meshes that could match"));
    v(F("candidates", &QueryResult::candidates, "Of those, the ones the candidate stage proposed"));
    v(F("searched", &QueryResult::searched, "Of those, the ones priority-driven search ran on"));
    v(F("seconds", &QueryResult::seconds, "Search time"));
    v(F("describe_seconds", &QueryResult::describe_seconds, "Time describing the query (0 for a stored mesh)"));
  }
};

template <>
struct Description<ClassVote> {
  static constexpr std::string_view kName = "ClassVote", kWhat = "class vote field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("class", &ClassVote::class_name, "Class"));
    v(F("score", &ClassVote::score, "Share of the rank-weighted votes"));
  }
};

template <>
struct Description<ClassifyResult> {
  static constexpr std::string_view kName = "ClassifyResult", kWhat = "classification result field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("class", &ClassifyResult::class_name, "The predicted class"));
    v(F("score", &ClassifyResult::score, "Its share of the votes"));
    v(F("classes", &ClassifyResult::classes, "The classes voted for, best first"));
    v(F("query", &ClassifyResult::query, "The query the votes came from"));
  }
};

template <>
struct Description<ImportInfo> {
  static constexpr std::string_view kName = "ImportInfo", kWhat = "import info field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("format", &ImportInfo::format, "The format the file was read as"));
    v(F("polygons", &ImportInfo::polygons, "Polygons in the file"));
    v(F("triangles", &ImportInfo::triangles, "Triangles kept"));
    v(F("dropped_degenerate", &ImportInfo::dropped_degenerate, "Triangles dropped"));
  }
};

template <>
struct Description<DescribeTiming> {
  static constexpr std::string_view kName = "DescribeTiming", kWhat = "timing field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("normalize", &DescribeTiming::normalize, "Seconds normalizing"));
    v(F("rasterize", &DescribeTiming::rasterize, "Seconds rasterizing"));
    v(F("edt", &DescribeTiming::edt, "Seconds of the distance transform"));
    v(F("gaussian", &DescribeTiming::gaussian, "Seconds of the Gaussian"));
    v(F("sampling", &DescribeTiming::sampling, "CPU seconds sampling shells"));
    v(F("transform", &DescribeTiming::transform, "CPU seconds of spherical transforms"));
    v(F("total", &DescribeTiming::total, "Wall-clock seconds of the whole call"));
  }
};

template <>
struct Description<ShapeDescription> {
  static constexpr std::string_view kName = "ShapeDescription", kWhat = "description field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("positions", &ShapeDescription::positions, "#P by 3 sample points"));
    v(F("normals", &ShapeDescription::normals, "#P by 3 unit normals"));
    v(F("radius", &ShapeDescription::radius, "R"));
    v(F("mean_distance", &ShapeDescription::mean_distance, "RAVG"));
    v(F("center", &ShapeDescription::center, "Centre of mass"));
    v(F("scales", &ShapeDescription::scales, "Scales"));
    v(F("sd", &ShapeDescription::sd, "Per scale #P by 32 SDs"));
    v(F("hsd", &ShapeDescription::hsd, "Per scale #P by 512 HSDs"));
    v(F("fsd", &ShapeDescription::fsd, "Per scale #P by 4352 FSDs"));
    v(F("timing", &ShapeDescription::timing, "Seconds per stage"));
  }
};

template <>
struct Description<GlobalDescriptors> {
  static constexpr std::string_view kName = "GlobalDescriptors", kWhat = "global descriptor field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("ghsd", &GlobalDescriptors::ghsd, "512 numbers: one HSD at the centre of mass, radius R"));
    v(F("d2", &GlobalDescriptors::d2, "64 bins of point-pair distances"));
    v(F("shells", &GlobalDescriptors::shells, "64 bins of distances from the centre"));
    v(F("seconds", &GlobalDescriptors::seconds, "Seconds"));
  }
};

template <>
struct Description<SimplifyReport> {
  static constexpr std::string_view kName = "SimplifyReport", kWhat = "simplification report field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("input_faces", &SimplifyReport::input_faces, "Faces of the input"));
    v(F("target_faces", &SimplifyReport::target_faces, "The target"));
    v(F("output_faces", &SimplifyReport::output_faces, "Faces of the result"));
    v(F("output_vertices", &SimplifyReport::output_vertices, "Vertices of the result"));
    v(F("collapses", &SimplifyReport::collapses, "Edge collapses made"));
    v(F("split_vertices", &SimplifyReport::split_vertices, "Vertex copies that let non-manifold faces in"));
    v(F("relaxed_flip_guard", &SimplifyReport::relaxed_flip_guard, "Faces may turn by up to 170 degrees"));
    v(F("freed_seams", &SimplifyReport::freed_seams, "Non-manifold seams may move"));
    v(F("dropped_components", &SimplifyReport::dropped_components, "Pieces removed to reach the target"));
    v(F("dropped_faces", &SimplifyReport::dropped_faces, "Faces of those pieces"));
    v(F("boundary_edges_before", &SimplifyReport::boundary_edges_before, "Boundary edges before"));
    v(F("boundary_edges_after", &SimplifyReport::boundary_edges_after, "Boundary edges after"));
    v(F("nonmanifold_edges_before", &SimplifyReport::nonmanifold_edges_before, "Non-manifold edges before"));
    v(F("nonmanifold_edges_after", &SimplifyReport::nonmanifold_edges_after, "Non-manifold edges after"));
    v(F("predicted", &SimplifyReport::predicted, "The weights came from predicted distinction"));
    v(F("seconds", &SimplifyReport::seconds, "Seconds of the simplification"));
  }
};

template <>
struct Description<SimplifyResult> {
  static constexpr std::string_view kName = "SimplifyResult", kWhat = "simplification result field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("mesh", &SimplifyResult::mesh, "The simplified mesh"));
    v(F("vertex_distinction", &SimplifyResult::vertex_distinction, "Its vertices' distinction"));
    v(F("report", &SimplifyResult::report, "What the simplification did"));
  }
};

template <>
struct Description<IconReport> {
  static constexpr std::string_view kName = "IconReport", kWhat = "icon report field";
  template <class V>
  static constexpr void Fields(V&& v) {
    v(F("region_center", &IconReport::region_center, "The most distinctive point that can be seen"));
    v(F("region_radius", &IconReport::region_radius, "scale x R: what the image spans"));
    v(F("region_rank", &IconReport::region_rank, "Its place by distinction (0: the most distinctive)"));
    v(F("view_direction", &IconReport::view_direction, "From the region toward the camera"));
    v(F("visible_fraction", &IconReport::visible_fraction, "Of the region's vertices, those seen"));
    v(F("predicted", &IconReport::predicted, "Chosen by predicted distinction"));
  }
};

// ---- every described struct ---------------------------------------------------------------

// Calls fn(std::type_identity<S>{}) for every option struct with a description (what goes in as
// flags, request parameters and keyword arguments).
template <class Fn>
constexpr void ForEachOptions(Fn&& fn) {
  const auto each = [&]<class... S>() { (fn(std::type_identity<S>{}), ...); };
  each.template
  operator()<WriteOptions, InsertOptions, SetClassOptions, ListOptions, ImportOptions, ImportFolderOptions,
             ImportClassificationOptions, BuildOptions, QueryOptions,
             ReadMeshOptions, DescriptorOptions, Options, GlobalDescriptorOptions, SimplifyOptions, IconOptions>();
}

// Calls fn(std::type_identity<S>{}) for every record struct with a description (what comes out).
template <class Fn>
constexpr void ForEachRecord(Fn&& fn) {
  const auto each = [&]<class... S>() { (fn(std::type_identity<S>{}), ...); };
  each.template operator()<Mesh, MeshStats, MeshInfo, StorageItem, CheckReport, ClassInfo, ClassNode, Classification,
                           ClassificationReport, ImportFailure, ImportReport, StoredDescriptors, PcaBasisInfo, PcaInfo,
                           BuildReport, ScaleDistinction, MeshDistinction, SurfaceDistinction, DistinctionInfo,
                           MatchedPair, QueryMatch, QueryResult, ClassVote, ClassifyResult, ImportInfo, DescribeTiming,
                           ShapeDescription, GlobalDescriptors, SimplifyReport, SimplifyResult, IconReport>();
}

// Every struct with a description, options first, then records: what a front end that lists
// the descriptions (Python's records, the server's OpenAPI document) walks.
template <class Fn>
constexpr void ForEachDescribed(Fn&& fn) {
  ForEachOptions(fn);
  ForEachRecord(fn);
}

// How many structs have a description.
[[nodiscard]] constexpr std::size_t DescribedCount() {
  std::size_t n = 0;
  ForEachDescribed([&n](auto) { ++n; });
  return n;
}

// ---- options as words: nested option structs flattened ------------------------------------

namespace internal {

template <class S, class Get, class Fn>
void ForEachLeafOf(const Get& get, unsigned inherited, Fn& fn);

}  // namespace internal

// Calls fn(field, get, presentation) for every field of S that holds a value rather than
// options (options nested in S, such as InsertOptions::write or Options::descriptors, are
// flattened into S's words): `get()` returns the member in *s, engaging an optional nested
// struct when called, and `presentation` is the field's flags with those of the fields that hold
// it. What command-line flags, request parameters and Python keywords are made of.
template <Described S, class Fn>
void ForEachLeaf(S* s, Fn&& fn) {
  const auto get = [s]() -> S& { return *s; };
  internal::ForEachLeafOf<S>(get, kEverywhere, fn);
}

namespace internal {

template <class S, class Get, class Fn>
void ForEachLeafOf(const Get& get, unsigned inherited, Fn& fn) {
  Description<S>::Fields([&](const auto& f) {
    using M = typename std::decay_t<decltype(f)>::Member;
    const unsigned presentation = inherited | f.presentation;
    const auto member = [get, f]() -> M& { return get().*f.member; };
    if constexpr (Described<M>) {
      ForEachLeafOf<M>(member, presentation, fn);
    } else if constexpr (IsOptional<M>::value) {
      if constexpr (Described<typename M::value_type>) {
        using In = typename M::value_type;
        const auto engaged = [member]() -> In& {
          M& o = member();
          if (!o) o.emplace();
          return *o;
        };
        ForEachLeafOf<In>(engaged, presentation, fn);
      } else {
        fn(f, member, presentation);
      }
    } else {
      fn(f, member, presentation);
    }
  });
}

}  // namespace internal

// The name of the first field in which a and b differ (fields compared with ==), or nullopt.
template <Described S>
[[nodiscard]] std::optional<std::string_view> FirstDifference(const S& a, const S& b) {
  std::optional<std::string_view> out;
  Description<S>::Fields([&](const auto& f) {
    if (!out && !(a.*f.member == b.*f.member)) out = f.name;
  });
  return out;
}

// ---- validation: the one check of every bound ----------------------------------------------

// The shortest decimal text that reads back as v.
[[nodiscard]] std::string NumberText(double v);

namespace internal {

template <class F>
Status CheckNumber(std::string_view what, const F& f, double v) {
  if (std::isnan(v) || v < f.min || v > f.max) {
    std::string range;
    if (f.max == kUnbounded || f.max == kFinite) {
      range = "at least " + NumberText(f.min);
    } else if (f.min == -kUnbounded) {
      range = "at most " + NumberText(f.max);
    } else {
      range = NumberText(f.min) + " to " + NumberText(f.max);
    }
    if (f.max == kFinite) range += " and finite";
    return Status::InvalidArgument(std::string(what) + " " + std::string(f.name) + " must be " + range + ", not " +
                                   NumberText(v));
  }
  return Status::OK();
}

template <class F, class M>
Status CheckValue(std::string_view what, const F& f, const M& value);

}  // namespace internal

// InvalidArgument naming the first field of s (or of a struct it holds) out of its bounds, or a
// string field not among its choices.
template <Described S>
[[nodiscard]] Status Validate(const S& s) {
  Status out;
  Description<S>::Fields([&](const auto& f) {
    if (!out.ok()) return;
    out = internal::CheckValue(Description<S>::kWhat, f, s.*f.member);
  });
  return out;
}

namespace internal {

template <class F, class M>
Status CheckValue(std::string_view what, const F& f, const M& value) {
  if constexpr (std::is_arithmetic_v<M> && !std::is_same_v<M, bool>) {
    if (f.bounded()) return CheckNumber(what, f, static_cast<double>(value));
  } else if constexpr (IsVector<M>::value) {
    using E = typename M::value_type;
    if constexpr (std::is_arithmetic_v<E>) {
      if (f.bounded()) {
        for (const E& e : value) SHAPEDB_RETURN_IF_ERROR(CheckNumber(what, f, static_cast<double>(e)));
      }
    } else if constexpr (Described<E>) {
      for (const E& e : value) SHAPEDB_RETURN_IF_ERROR(Validate(e));
    }
  } else if constexpr (IsOptional<M>::value) {
    if (value) return CheckValue(what, f, *value);
  } else if constexpr (std::is_same_v<M, std::string>) {
    if (f.choices != nullptr && !value.empty()) {
      const std::vector<std::string> names = f.choices();
      bool known = false;
      for (const std::string& n : names) known = known || n == value;
      if (!known) {
        return Status::InvalidArgument(std::string(what) + " " + std::string(f.name) + " must be " + JoinNames(names) +
                                       ", not '" + value + "'");
      }
    }
  } else if constexpr (Described<M>) {
    return Validate(value);
  }
  return Status::OK();
}

}  // namespace internal

}  // namespace shapedb::fields
SHAPEDB_API_END
