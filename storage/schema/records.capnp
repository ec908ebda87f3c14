# shapedb's stored records. Rules: explicit ordinals; new fields only at higher ordinals;
# every record carries schemaVersion, the version of the code that wrote it; a reader refuses
# records newer than it understands. Keys are not here: see storage/keys.h.
@0xf14224818a72a85c;

using Cxx = import "/capnp/c++.capnp";
$Cxx.namespace("shapedb::storage::schema");

# The version written into every record by this code. A record or database of a higher
# version is refused (NotSupported).
#   1: the first release.
#   2: R-lists in family `reverse` may carry RListEdit merge operands, which libraries of
#      version 1 cannot read ("merge operator not initialized").
const currentSchemaVersion :UInt16 = 2;

struct Vec3 {
  x @0 :Float64;
  y @1 :Float64;
  z @2 :Float64;
}

# Column family "meta", key "db": one per database.
struct DatabaseMeta {
  schemaVersion @0 :UInt16;
  format @1 :Text;              # always "shapedb"
  nextMeshId @2 :UInt64;        # ids below this have been handed out; never reused
  createdUnixMs @3 :Int64;
  libraryVersion @4 :Text;      # version of the library that created the database
}

struct MeshStats {
  area @0 :Float64;
  center @1 :Vec3;              # area-weighted centre of mass of the surface
  radius @2 :Float64;           # largest distance from center to the surface
  axes @3 :List(Float64);       # 3x3 principal axes, column-major, decreasing variance
  axisVariances @4 :Vec3;
  bboxMin @5 :Vec3;
  bboxMax @6 :Vec3;
}

# Column family "meshes", key = mesh id (8 bytes big-endian).
struct MeshRecord {
  schemaVersion @0 :UInt16;
  id @1 :UInt64;
  name @2 :Text;                # unique; also the key of column family "names"
  sourcePath @3 :Text;          # the file it was imported from, empty for in-memory meshes
  className @4 :Text;           # leaf class; empty when unclassified
  stats @5 :MeshStats;
  vertexCount @6 :UInt64;
  triangleCount @7 :UInt64;
  droppedDegenerate @8 :UInt64; # degenerate triangles dropped on import
  sourceFormat @9 :Text;        # "off", "ply-binary", ... or "memory"
  insertedUnixMs @10 :Int64;
}

# Column family "geometry", key = mesh id.
struct GeometryRecord {
  schemaVersion @0 :UInt16;
  vertices @1 :List(Float64);   # x, y, z per vertex
  triangles @2 :List(UInt32);   # 3 vertex indices per triangle
}

# Column family "classes", key = class name.
struct ClassRecord {
  schemaVersion @0 :UInt16;
  name @1 :Text;
  parent @2 :Text;              # empty for a top-level class
  order @3 :UInt32;             # position in the classification, for writing it back in order
}

# Column family "models", key "config/descriptors": how this database describes meshes,
# fixed when the database is created.
struct DescriptorConfig {
  schemaVersion @0 :UInt16;
  points @1 :UInt32;            # sample points per mesh
  scales @2 :List(Float64);     # region radii as multiples of R
  seed @3 :UInt64;              # combined with each mesh's geometry hash
  sigmaVoxels @4 :Float64;      # GEDT Gaussian width; a voxel is the shell spacing
  shells @5 :UInt16;            # 32
  bandwidth @6 :UInt16;         # 16: degrees 0..15
  normalization @7 :Text;       # "unit-l2-hsd": SD, HSD, FSD of a region divided by its HSD norm
  pcaFraction @8 :Float64;      # fraction of dimensions PCA keeps (0.1)
  frame @9 :Text;               # axes of the spherical grids: "grid" (also when empty, as
                                # databases written before it read) or "principal-axes"
}

# Column family "samples", key = mesh id.
struct SampleRecord {
  schemaVersion @0 :UInt16;
  positions @1 :Data;           # float32 x, y, z per point, little-endian
  normals @2 :Data;             # float32 unit normal per point
  meanDistance @3 :Float64;     # RAVG
  radius @4 :Float64;           # R
}

# Column family "descriptors", key = kind (1 byte), scale index (1 byte), mesh id (8 bytes).
struct DescriptorRecord {
  schemaVersion @0 :UInt16;
  rows @1 :UInt32;
  cols @2 :UInt32;
  encoding @3 :Encoding;
  data @4 :Data;                # row-major, little-endian
  pcaGeneration @5 :UInt64;     # the PCA basis that compressed it; 0 when uncompressed

  enum Encoding {
    float32 @0;
    float16 @1;
  }
}

# Column family "models", key "pca/<type>/<scale index>".
struct PcaRecord {
  schemaVersion @0 :UInt16;
  generation @1 :UInt64;
  descriptorType @2 :UInt8;     # 0 SD, 1 HSD, 2 FSD
  scaleIndex @3 :UInt8;
  inputDim @4 :UInt32;
  outputDim @5 :UInt32;
  mean @6 :Data;                # float32 x inputDim
  components @7 :Data;          # float32 outputDim x inputDim, row-major
  variances @8 :Data;           # float32 x outputDim
  totalVariance @9 :Float64;
  fittedRows @10 :UInt64;       # descriptors the basis was fitted on
  fittedMeshes @11 :UInt64;
}

# Column family "models", key "pca/state".
struct PcaState {
  schemaVersion @0 :UInt16;
  generation @1 :UInt64;        # the current (or, while building, the next) basis
  complete @2 :Bool;            # every mesh has descriptors compressed with this generation
  startedUnixMs @3 :Int64;
  completedUnixMs @4 :Int64;
}

# Column family "distinction", key = scale index (1 byte), mesh id (8 bytes).
struct DistinctionRecord {
  schemaVersion @0 :UInt16;
  generation @1 :UInt64;        # the distinction build that wrote it
  scores @2 :Data;              # float32 per descriptor; NaN when the mesh is unclassified; the
                                # score's gain where the state's scoreGains (normalized when read)
  likelihood @3 :Data;          # float32 log-likelihood per descriptor under the scale's Gaussian
  predicted @4 :Data;           # float32 predicted distinction per descriptor
}

# Column family "rtd", key = scale index, mesh id.
struct RtdRecord {
  schemaVersion @0 :UInt16;
  generation @1 :UInt64;
  ranks @2 :List(UInt32);       # 1, 2, 4, ..., n
  distances @3 :Data;           # float32, descriptors x ranks, row-major
}

# Column family "features", key = scale index, mesh id: the selected target features.
struct FeatureRecord {
  schemaVersion @0 :UInt16;
  generation @1 :UInt64;
  indices @2 :List(UInt16);     # descriptor indices in the order chosen
  minLength @3 :Float64;        # the spacing used (0.3 RAVG)
  byPrediction @4 :Bool;        # chosen by predicted distinction (unclassified mesh)
}

# Column family "models", key "likelihood/<scale index>".
struct LikelihoodRecord {
  schemaVersion @0 :UInt16;
  generation @1 :UInt64;
  dim @2 :UInt32;
  mean @3 :Data;                # float64 x dim
  covariance @4 :Data;          # float64 dim x dim, regularized
  regularization @5 :Float64;
  binEdges @6 :Data;            # float64: likelihood bin edges, ascending; below the first is the low tail
  binMeans @7 :Data;            # float64: mean distinction per bin (edges + 1 bins, the first the tail)
  binCounts @8 :Data;           # uint64 descriptors per bin
}

# Column family "models", key "distinction/state".
struct DistinctionState {
  schemaVersion @0 :UInt16;
  generation @1 :UInt64;
  complete @2 :Bool;            # every mesh has current records; cleared by any change to the meshes
  metric @3 :Text;              # "dcg", ...
  truncation @4 :UInt32;        # 0: exact over the full lists
  descriptorType @5 :UInt8;     # descriptors the lists are built from (1: HSD, 2: FSD)
  pcaGeneration @6 :UInt64;
  classifiedMeshes @7 :UInt64;
  builtUnixMs @8 :Int64;
  seconds @9 :Float64;          # time of the distinction computation
  maintained @10 :Bool;         # R-truncated lists (truncation = R) stored in "reverse" and kept
                                # exact by every insert, remove and reclassification
  minLength @11 :Float64;       # feature spacing of the selections, x RAVG
  maxFeatures @12 :UInt32;      # feature cap of the selections (0: none)
  pseudoClasses @13 :Data;      # float32, #k x pseudoClassColumns, row-major: built with fewer than
                                # two classified meshes, every mesh's distinction class is the
                                # nearest of these GHSD centroids (engine/distinction/pseudo_classes.h);
                                # empty: distinction is measured against the meshes' own classes
  pseudoClassColumns @14 :UInt32;
  listsUnclassified @15 :Bool;  # every mesh has lists and an RTD, the unclassified ones too (ranked
                                # in the lists, not scored; a classified descriptor's score ranks
                                # the classified meshes of its list); false (states built before
                                # it): only classified meshes are in the lists
  predictedMeshes @16 :List(UInt64);  # ascending ids of unclassified meshes whose distinction is
                                      # measured against a class predicted at the build from the
                                      # labeled meshes their lists retrieve (one class each, in
  predictedClasses @17 :List(Text);   # predictedClasses); empty in an unsupervised state
  approximateListsFrom @18 :UInt64;   # the build's size from which lists are approximate (0: never)
  listSearchBreadth @19 :UInt32;      # > 0: the build's lists were approximate, their meshes proposed
  listSearchStride @20 :UInt32;       # by an HNSW graph (index/approximate_lists.h) with this
                                      # search breadth and stride; 0: every list is exact
  scoreGains @21 :Bool;               # maintained states: every DistinctionRecord's scores are the
                                      # metric's gain over the first R (engine::RankGain), which no
                                      # class's size changes, and a reader divides by the ideal of
                                      # the class's size (engine::NormalizeGain); false (states
                                      # stored before it, or a metric with no gain): the scores
                                      # themselves, every class rescored when its size changes
}

# Column family "reverse", key = scale index (1 byte), mesh id (8), point (2, big-endian): the
# maintained R-list of one descriptor of a classified mesh (maintained mode only): its exact
# first L meshes by (distance, mesh), R <= L <= R + R/2 (the spare entries let most removals
# shorten a list instead of searching again, also right after a reopen), or every other mesh
# when fewer; one record per descriptor, so that an insert rewrites only the lists it changes.
struct RListRecord {
  schemaVersion @0 :UInt16;
  generation @1 :UInt64;        # the distinction build the lists descend from
  meshes @2 :Data;              # uint64 per entry (first encoding; empty when `packed` is used)
  points @3 :Data;              # uint16 per entry: which descriptor of that mesh is the nearest
  packed @4 :Data;              # the entries as LEB128 varints, mesh then point: about 3 bytes
                                # an entry instead of 10, and an insert rewrites thousands of
                                # lists (what this code writes; readers accept both encodings)
}

# An edit of one maintained R-list, written as a RocksDB merge operand on the list's "reverse"
# key instead of the whole list: an insert or removal changes tens of thousands of lists by one
# entry each, and writing them whole made one insert's batch ~80 MB at R = 128 on the PSB set.
# The store's merge operator applies edits in order to the stored RListRecord:
#   entries = (entries[0, position) ++ inserted ++ entries[position + erase, end))[0, length)
# An edit that does not fit its list (or has no list under it) makes the read report Corruption.
struct RListEdit {
  schemaVersion @0 :UInt16;
  generation @1 :UInt64;        # must equal the list's generation
  position @2 :UInt32;          # where entries are erased and inserted
  erase @3 :UInt32;             # entries of the list removed at position
  inserted @4 :Data;            # entries inserted at position, packed as RListRecord.packed
  length @5 :UInt32;            # entries the list keeps afterwards (at most what it then has)
}
