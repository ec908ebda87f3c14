// shapedb._shapedb: the compiled half of the Python package shapedb. The package's Python
// half (python/shapedb/*.py) converts arguments, dispatches on what a caller passes and wraps
// the dicts returned here in record classes; the functions here call the C++ API with the
// GIL released and turn every non-OK Status into the exception class of its code.
#include <algorithm>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "convert.h"
#include "frontend/samples.h"

namespace shapedb::python {
namespace {

// A database handle. close() drops it; a call running in another thread keeps its own
// reference, so the database closes when the last running call returns. Every option
// argument is a dict of keyword arguments, read by the option struct's description
// (FromKwargs); every record returned is a dict keyed by its description (ToPy).
class PyDatabase {
 public:
  PyDatabase(std::shared_ptr<Database> db, std::string path) : db_(std::move(db)), path_(std::move(path)) {}

  static std::unique_ptr<PyDatabase> Open(const std::string& path, const py::dict& kwargs) {
    const Options options = FromKwargs<Options>(kwargs, "Database.open");
    Result<std::unique_ptr<Database>> db = WithoutGil([&] { return Database::Open(path, options); });
    return std::make_unique<PyDatabase>(std::shared_ptr<Database>(Value(std::move(db))), path);
  }

  void Close() {
    std::shared_ptr<Database> db = std::move(db_);
    db_.reset();
    // Closing flushes and joins RocksDB's threads.
    WithoutGil([&] {
      db.reset();
      return 0;
    });
  }
  [[nodiscard]] bool closed() const { return db_ == nullptr; }
  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] bool read_only() const { return Db()->read_only(); }

  MeshId Insert(const VertexArray& V, const FaceArray& F, const py::dict& kwargs) {
    auto db = Db();
    const Mesh mesh = ToMesh(V, F);
    const InsertOptions o = FromKwargs<InsertOptions>(kwargs, "insert");
    return Value(WithoutGil([&] { return db->Insert(mesh, o); }));
  }

  MeshId InsertFile(const std::string& path, const py::dict& kwargs) {
    auto db = Db();
    const InsertOptions o = FromKwargs<InsertOptions>(kwargs, "insert_file");
    return Value(WithoutGil([&] { return db->InsertFile(path, o); }));
  }

  py::object ImportCollection(const std::string& cla, const std::string& folder, py::object progress,
                              const py::dict& kwargs) {
    auto db = Db();
    PyProgress p(std::move(progress));
    ImportOptions o = FromKwargs<ImportOptions>(kwargs, "import_collection");
    o.progress = p.Callback();
    Result<ImportReport> r = WithoutGil([&] { return db->ImportCollection(cla, folder, o); });
    p.RethrowIfFailed();
    return ToPy(Value(std::move(r)));
  }

  py::object ImportFolder(const std::string& folder, py::object progress, const py::dict& kwargs) {
    auto db = Db();
    PyProgress p(std::move(progress));
    ImportFolderOptions o = FromKwargs<ImportFolderOptions>(kwargs, "import_folder");
    o.import.progress = p.Callback();
    Result<ImportReport> r = WithoutGil([&] { return db->ImportFolder(folder, o); });
    p.RethrowIfFailed();
    return ToPy(Value(std::move(r)));
  }

  py::object ImportClassification(const std::string& cla_path, const py::dict& kwargs) {
    auto db = Db();
    const ImportClassificationOptions w = FromKwargs<ImportClassificationOptions>(kwargs, "import_classification");
    Result<ClassificationReport> r = WithoutGil([&]() -> Result<ClassificationReport> {
      SHAPEDB_ASSIGN_OR_RETURN(const Classification cla, ReadClassificationFile(cla_path));
      return db->ImportClassification(cla, w);
    });
    return ToPy(Value(std::move(r)));
  }

  void Remove(MeshId id, const py::dict& kwargs) {
    auto db = Db();
    const WriteOptions w = FromKwargs<WriteOptions>(kwargs, "remove");
    Check(WithoutGil([&] { return db->Remove(id, w); }));
  }

  void SetClass(MeshId id, const std::string& cls, const py::dict& kwargs) {
    auto db = Db();
    const SetClassOptions o = FromKwargs<SetClassOptions>(kwargs, "set_class");
    Check(WithoutGil([&] { return db->SetClass(id, cls, o); }));
  }

  py::object Get(MeshId id) { return ToPy(Value(Db()->Get(id))); }

  py::tuple GetGeometry(MeshId id) {
    auto db = Db();
    return MeshTuple(Value(WithoutGil([&] { return db->GetGeometry(id); })));
  }

  MeshId Find(const std::string& name) { return Value(Db()->FindByName(name)); }

  py::object List(const py::dict& kwargs) {
    auto db = Db();
    const ListOptions o = FromKwargs<ListOptions>(kwargs, "list");
    return ToPy(Value(WithoutGil([&] { return db->List(o); })));
  }

  py::object Classes() { return ToPy(Value(Db()->Classes())); }

  std::vector<std::string> ClassSubtreeOf(const std::string& root) {
    return Value(ClassSubtree(Value(Db()->Classes()), root));
  }

  py::object GetClassification() { return ToPy(Value(Db()->GetClassification())); }

  py::object Build(const py::dict& kwargs, py::object progress) {
    auto db = Db();
    BuildOptions o = FromKwargs<BuildOptions>(kwargs, "build");
    PyProgress p(std::move(progress));
    o.progress = p.Callback();
    Result<BuildReport> r = WithoutGil([&] { return db->Build(o); });
    p.RethrowIfFailed();
    return ToPy(Value(std::move(r)));
  }

  py::object QueryMesh(const VertexArray& V, const FaceArray& F, const py::dict& kwargs) {
    auto db = Db();
    const QueryOptions o = FromKwargs<QueryOptions>(kwargs, "query");
    const Mesh mesh = ToMesh(V, F);
    return ToPy(Value(WithoutGil([&] { return db->Query(mesh, o); })));
  }

  py::object QueryFile(const std::string& path, const py::dict& kwargs) {
    auto db = Db();
    const QueryOptions o = FromKwargs<QueryOptions>(kwargs, "query");
    return ToPy(Value(WithoutGil([&] { return db->QueryFile(path, o); })));
  }

  py::object QueryId(MeshId id, const py::dict& kwargs) {
    auto db = Db();
    const QueryOptions o = FromKwargs<QueryOptions>(kwargs, "query");
    return ToPy(Value(WithoutGil([&] { return db->QueryById(id, o); })));
  }

  py::object ClassifyMesh(const VertexArray& V, const FaceArray& F, const py::dict& kwargs) {
    auto db = Db();
    const QueryOptions o = FromKwargs<QueryOptions>(kwargs, "classify");
    const Mesh mesh = ToMesh(V, F);
    return ToPy(Value(WithoutGil([&] { return db->Classify(mesh, o); })));
  }

  py::object ClassifyFile(const std::string& path, const py::dict& kwargs) {
    auto db = Db();
    const QueryOptions o = FromKwargs<QueryOptions>(kwargs, "classify");
    Result<ClassifyResult> r = WithoutGil([&]() -> Result<ClassifyResult> {
      SHAPEDB_ASSIGN_OR_RETURN(const ImportedMesh m, ReadMeshFile(path, db->read_options()));
      return db->Classify(m.mesh, o);
    });
    return ToPy(Value(std::move(r)));
  }

  py::object ClassifyId(MeshId id, const py::dict& kwargs) {
    auto db = Db();
    const QueryOptions o = FromKwargs<QueryOptions>(kwargs, "classify");
    return ToPy(Value(WithoutGil([&] { return db->ClassifyById(id, o); })));
  }

  py::object Describe(const VertexArray& V, const FaceArray& F, const py::dict& kwargs) {
    auto db = Db();
    // The database's configuration, with what the keywords change.
    DescriptorOptions o = db->descriptor_config();
    Kwargs kw(kwargs, "describe");
    FromKwargs(&kw, &o);
    kw.Finish();
    Mesh mesh = ToMesh(V, F);
    Result<ShapeDescription> d = WithoutGil([&]() -> Result<ShapeDescription> {
      SHAPEDB_RETURN_IF_ERROR(ValidateMesh(mesh, "mesh").status());
      return shapedb::Describe(mesh, o);
    });
    return ToPy(Value(std::move(d)));
  }

  py::object Descriptors(MeshId id) {
    auto db = Db();
    return ToPy(Value(WithoutGil([&] { return db->GetDescriptors(id); })));
  }

  py::object Distinction(MeshId id) {
    auto db = Db();
    return ToPy(Value(WithoutGil([&] { return db->GetDistinction(id); })));
  }

  // The scale a caller names, else the default of every front end (shapedb::DefaultDisplayScale).
  static double ScaleOr(const Database& db, std::optional<double> scale) {
    return scale.value_or(DefaultDisplayScale(db.descriptor_config().scales));
  }

  py::object SurfaceDistinctionOf(MeshId id, std::optional<double> scale) {
    auto db = Db();
    return ToPy(Value(WithoutGil([&] { return db->GetSurfaceDistinction(id, ScaleOr(*db, scale)); })));
  }

  py::object PredictSurfaceDistinction(const VertexArray& V, const FaceArray& F, std::optional<double> scale) {
    auto db = Db();
    const Mesh mesh = ToMesh(V, F);
    return ToPy(Value(WithoutGil([&] { return db->PredictSurfaceDistinction(mesh, ScaleOr(*db, scale)); })));
  }

  py::array DistanceMatrixOf(const std::vector<MeshId>& ids, const std::string& method) {
    auto db = Db();
    const std::vector<float> m = Value(WithoutGil([&] { return DistanceMatrix(*db, ids, method); }));
    const auto n = static_cast<py::ssize_t>(ids.size());
    py::array_t<float> out({n, n});
    std::copy(m.begin(), m.end(), out.mutable_data());
    return out;
  }

  void Export(MeshId id, const std::string& path, const std::string& format) {
    auto db = Db();
    const MeshFormat f = ParseFormat(format);
    Check(WithoutGil([&]() -> Status {
      SHAPEDB_ASSIGN_OR_RETURN(const Mesh mesh, db->GetGeometry(id));
      return WriteMeshFile(path, mesh, f);
    }));
  }

  // Chapter 8's applications (shapedb/applications.h). The scale of distinction is the front
  // ends' one default unless the caller names one.
  template <class O>
  O ApplicationOptions(const Database& db, const py::dict& kwargs, const char* what) {
    O o = FromKwargs<O>(kwargs, what);
    if (!kwargs.contains("scale")) o.scale = DefaultDisplayScale(db.descriptor_config().scales);
    return o;
  }

  py::object SimplifyStored(MeshId id, const py::dict& kwargs) {
    auto db = Db();
    const auto o = ApplicationOptions<SimplifyOptions>(*db, kwargs, "simplify");
    return ToPy(Value(WithoutGil([&] { return Simplify(*db, id, o); })));
  }

  py::object SimplifyMeshArrays(const VertexArray& V, const FaceArray& F, const py::dict& kwargs) {
    auto db = Db();
    const auto o = ApplicationOptions<SimplifyOptions>(*db, kwargs, "simplify");
    const Mesh mesh = ToMesh(V, F);
    return ToPy(Value(WithoutGil([&] { return Simplify(*db, mesh, o); })));
  }

  py::object IconStored(MeshId id, const std::string& path, const py::dict& kwargs) {
    auto db = Db();
    const auto o = ApplicationOptions<IconOptions>(*db, kwargs, "icon");
    IconReport report;
    Check(WithoutGil([&] { return WriteIcon(*db, id, path, o, &report); }));
    return ToPy(report);
  }

  py::object IconMeshArrays(const VertexArray& V, const FaceArray& F, const std::string& path, const py::dict& kwargs) {
    auto db = Db();
    const auto o = ApplicationOptions<IconOptions>(*db, kwargs, "icon");
    const Mesh mesh = ToMesh(V, F);
    IconReport report;
    Check(WithoutGil([&] { return WriteIcon(*db, mesh, path, o, &report); }));
    return ToPy(report);
  }

  void ExportHeatmap(MeshId id, const std::string& path, std::optional<double> scale) {
    auto db = Db();
    Check(WithoutGil([&] { return db->ExportHeatmap(id, ScaleOr(*db, scale), path); }));
  }

  py::object CheckStore(bool deep) {
    auto db = Db();
    CheckReport report;
    const Status s = WithoutGil([&] { return deep ? db->CheckDeep(&report) : db->Check(&report); });
    py::object d = ToPy(report);
    if (!s.ok()) {
      py::dict extra;
      extra["problems"] = d["problems"];
      extra["report"] = d;
      Raise(s, extra);
    }
    return d;
  }

  py::dict Info() {
    auto db = Db();
    py::dict d;
    d["path"] = db->path();
    d["read_only"] = db->read_only();
    d["descriptors"] = ToPy(db->descriptor_config());
    d["pca"] = ToPy(Value(db->GetPcaInfo()));
    d["distinction"] = ToPy(Value(db->GetDistinctionInfo()));
    return d;
  }

  py::dict Storage(MeshId id) {
    py::dict d;
    for (const StorageItem& item : Value(Db()->MeshStorage(id))) d[py::str(item.what)] = item.bytes;
    return d;
  }

  void Backup(const std::string& dir) {
    auto db = Db();
    Check(WithoutGil([&] { return db->Backup(dir); }));
  }

  void Compact() {
    auto db = Db();
    Check(WithoutGil([&] { return db->Compact(); }));
  }

  void Refresh() {
    auto db = Db();
    Check(WithoutGil([&] { return db->Refresh(); }));
  }

 private:
  // The format named `name` (empty: kUnknown, from the extension then the content).
  static MeshFormat ParseFormat(const std::string& name) {
    if (name.empty()) return MeshFormat::kUnknown;
    const std::optional<MeshFormat> f = fields::ParseEnum<MeshFormat>(name);
    if (!f) {
      Raise(Status::InvalidArgument("unknown mesh format '" + name + "' (known: " +
                                    fields::JoinNames(fields::NamesOf<MeshFormat>()) + ")"));
    }
    return *f;
  }

  [[nodiscard]] std::shared_ptr<Database> Db() const {
    if (db_ == nullptr) Raise(Status::FailedPrecondition("the database " + path_ + " is closed"));
    return db_;
  }

  std::shared_ptr<Database> db_;
  std::string path_;
};

}  // namespace
}  // namespace shapedb::python

PYBIND11_MODULE(_shapedb, m) {
  using namespace shapedb;          // NOLINT(google-build-using-namespace)
  using namespace shapedb::python;  // NOLINT(google-build-using-namespace)
  m.doc() =
      "The compiled half of the shapedb package: use `import shapedb`, whose functions convert "
      "their arguments and call these.";

  m.def("_set_error_classes", &SetErrorClasses, py::arg("classes"),
        "Registers the exception classes, a dict from Status code name to class.");
  m.def(
      "version", [] { return std::string(Version()); }, "The C++ library's version, 'major.minor.patch'.");
  m.attr("__version__") = SHAPEDB_PROJECT_VERSION;

  m.def("descriptions", &Descriptions, "Every record and option struct's fields, from the C++ descriptions.");
  // The contract's round trip (tests/python/test_contract.py): a struct with every field set
  // to other than its default, as this module returns it; and an option struct read from
  // keyword arguments, returned the same way.
  m.def(
      "_contract_sample",
      [](const std::string& name) {
        py::object out = py::none();
        fields::ForEachDescribed([&]<class S>(std::type_identity<S>) {
          if (fields::Description<S>::kName == name) out = ToPy(frontend::NonDefaultOf<S>());
        });
        if (out.is_none()) Raise(Status::NotFound("no struct " + name));
        return out;
      },
      py::arg("name"));
  m.def(
      "_contract_echo",
      [](const std::string& name, const py::dict& kwargs) {
        py::object out = py::none();
        fields::ForEachOptions([&]<class S>(std::type_identity<S>) {
          if (fields::Description<S>::kName == name) out = ToPy(FromKwargs<S>(kwargs, name));
        });
        if (out.is_none()) Raise(Status::NotFound("no struct " + name));
        return out;
      },
      py::arg("name"), py::arg("options"));
  m.def(
      "read_mesh",
      [](const std::string& path, const py::dict& kwargs) {
        const ReadMeshOptions o = FromKwargs<ReadMeshOptions>(kwargs, "read_mesh");
        ImportedMesh mesh = Value(WithoutGil([&] { return ReadMeshFile(path, o); }));
        py::tuple vf = MeshTuple(mesh.mesh);
        return py::make_tuple(vf[0], vf[1], ToPy(mesh.info));
      },
      py::arg("path"), py::arg("options"), "(V, F, info) of a mesh file.");
  m.def(
      "write_mesh",
      [](const std::string& path, const VertexArray& V, const FaceArray& F, const std::string& format) {
        const Mesh mesh = ToMesh(V, F);
        MeshFormat f = MeshFormat::kUnknown;
        if (!format.empty()) {
          const std::optional<MeshFormat> parsed = fields::ParseEnum<MeshFormat>(format);
          if (!parsed) Raise(Status::InvalidArgument("unknown mesh format '" + format + "'"));
          f = *parsed;
        }
        Check(WithoutGil([&] { return WriteMeshFile(path, mesh, f); }));
      },
      py::arg("path"), py::arg("vertices"), py::arg("faces"), py::arg("format"), "Writes a mesh file.");
  m.def(
      "validate_mesh",
      [](const VertexArray& V, const FaceArray& F) {
        Mesh mesh = ToMesh(V, F);
        const std::uint64_t dropped = Value(ValidateMesh(mesh, "mesh"));
        py::tuple vf = MeshTuple(mesh);
        return py::make_tuple(vf[0], vf[1], dropped);
      },
      py::arg("vertices"), py::arg("faces"), "(V, F, dropped): the mesh without its degenerate triangles.");
  m.def(
      "generate_procedural_set",
      [](const std::string& dir, int models_per_class, std::uint64_t seed, int classes, bool random_pose,
         std::int64_t first_id) {
        ProceduralOptions o;
        o.models_per_class = models_per_class;
        o.seed = seed;
        o.classes = classes;
        o.random_pose = random_pose;
        o.first_id = first_id;
        if (models_per_class < 1) Raise(Status::InvalidArgument("models_per_class must be at least 1"));
        if (classes < 1 || classes > ProceduralClassCount())
          Raise(Status::InvalidArgument("classes must be 1 to " + std::to_string(ProceduralClassCount())));
        return ToPy(Value(WithoutGil([&] { return WriteProceduralSet(dir, o); })));
      },
      py::arg("dir"), py::arg("models_per_class"), py::arg("seed"), py::arg("classes"), py::arg("random_pose"),
      py::arg("first_id"), "Writes a procedural set; returns its classification.");
  m.def(
      "generate_shape",
      [](const std::string& cls, std::uint64_t seed, bool random_pose) {
        return MeshTuple(Value(WithoutGil([&] { return GenerateShape(cls, seed, random_pose); })));
      },
      py::arg("cls"), py::arg("seed"), py::arg("random_pose"), "(V, F) of one procedural shape.");
  m.def("procedural_classes", &ProceduralClasses, py::arg("count"), "The first count procedural leaf classes.");
  m.def("distinction_metrics", &DistinctionMetricNames, "The metrics Database.build accepts.");
  m.def("procedural_class_count", &ProceduralClassCount, "How many procedural leaf classes there are.");
  m.def(
      "describe",
      [](const VertexArray& V, const FaceArray& F, const py::dict& kwargs) {
        const DescriptorOptions o = FromKwargs<DescriptorOptions>(kwargs, "describe");
        Mesh mesh = ToMesh(V, F);
        Result<ShapeDescription> d = WithoutGil([&]() -> Result<ShapeDescription> {
          SHAPEDB_RETURN_IF_ERROR(ValidateMesh(mesh, "mesh").status());
          return shapedb::Describe(mesh, o);
        });
        return ToPy(Value(std::move(d)));
      },
      py::arg("vertices"), py::arg("faces"), py::arg("options"), "Local descriptors of a mesh.");
  m.def(
      "describe_global",
      [](const VertexArray& V, const FaceArray& F, const py::dict& kwargs) {
        const GlobalDescriptorOptions o = FromKwargs<GlobalDescriptorOptions>(kwargs, "describe_global");
        Mesh mesh = ToMesh(V, F);
        Result<GlobalDescriptors> g = WithoutGil([&]() -> Result<GlobalDescriptors> {
          SHAPEDB_RETURN_IF_ERROR(ValidateMesh(mesh, "mesh").status());
          return DescribeGlobal(mesh, o);
        });
        return ToPy(Value(std::move(g)));
      },
      py::arg("vertices"), py::arg("faces"), py::arg("options"), "Global descriptors of a mesh.");

  py::class_<PyDatabase>(m, "_Database", "A database handle; use shapedb.Database.")
      .def_static("open", &PyDatabase::Open, py::arg("path"), py::arg("options"), "See shapedb.Database.open.")
      .def("close", &PyDatabase::Close, "See shapedb.Database.close.")
      .def_property_readonly("closed", &PyDatabase::closed, "See shapedb.Database.closed.")
      .def_property_readonly("path", &PyDatabase::path, "See shapedb.Database.path.")
      .def_property_readonly("read_only", &PyDatabase::read_only, "See shapedb.Database.read_only.")
      .def("insert", &PyDatabase::Insert, py::arg("vertices"), py::arg("faces"), py::arg("options"),
           "See shapedb.Database.insert.")
      .def("insert_file", &PyDatabase::InsertFile, py::arg("path"), py::arg("options"),
           "See shapedb.Database.insert_file.")
      .def("import_collection", &PyDatabase::ImportCollection, py::arg("cla"), py::arg("folder"), py::arg("progress"),
           py::arg("options"), "See shapedb.Database.import_collection.")
      .def("import_folder", &PyDatabase::ImportFolder, py::arg("folder"), py::arg("progress"), py::arg("options"),
           "See shapedb.Database.import_folder.")
      .def("import_classification", &PyDatabase::ImportClassification, py::arg("cla"), py::arg("options"),
           "See shapedb.Database.import_classification.")
      .def("remove", &PyDatabase::Remove, py::arg("id"), py::arg("options"), "See shapedb.Database.remove.")
      .def("set_class", &PyDatabase::SetClass, py::arg("id"), py::arg("cls"), py::arg("options"),
           "See shapedb.Database.set_class.")
      .def("get", &PyDatabase::Get, py::arg("id"), "See shapedb.Database.get.")
      .def("get_geometry", &PyDatabase::GetGeometry, py::arg("id"), "See shapedb.Database.get_geometry.")
      .def("find", &PyDatabase::Find, py::arg("name"), "See shapedb.Database.find.")
      .def("list", &PyDatabase::List, py::arg("options"), "See shapedb.Database.list.")
      .def("classes", &PyDatabase::Classes, "See shapedb.Database.classes.")
      .def("classification", &PyDatabase::GetClassification, "See shapedb.Database.classification.")
      .def("class_subtree", &PyDatabase::ClassSubtreeOf, py::arg("root"), "See shapedb.Database.class_subtree.")
      .def("build", &PyDatabase::Build, py::arg("options"), py::arg("progress"), "See shapedb.Database.build.")
      .def("query_mesh", &PyDatabase::QueryMesh, py::arg("vertices"), py::arg("faces"), py::arg("options"),
           "See shapedb.Database.query.")
      .def("query_file", &PyDatabase::QueryFile, py::arg("path"), py::arg("options"), "See shapedb.Database.query.")
      .def("query_id", &PyDatabase::QueryId, py::arg("id"), py::arg("options"), "See shapedb.Database.query.")
      .def("classify_mesh", &PyDatabase::ClassifyMesh, py::arg("vertices"), py::arg("faces"), py::arg("options"),
           "See shapedb.Database.classify.")
      .def("classify_file", &PyDatabase::ClassifyFile, py::arg("path"), py::arg("options"),
           "See shapedb.Database.classify.")
      .def("classify_id", &PyDatabase::ClassifyId, py::arg("id"), py::arg("options"), "See shapedb.Database.classify.")
      .def("describe", &PyDatabase::Describe, py::arg("vertices"), py::arg("faces"), py::arg("options"),
           "See shapedb.Database.describe.")
      .def("descriptors", &PyDatabase::Descriptors, py::arg("id"), "See shapedb.Database.descriptors.")
      .def("distinction", &PyDatabase::Distinction, py::arg("id"), "See shapedb.Database.distinction.")
      .def("surface_distinction", &PyDatabase::SurfaceDistinctionOf, py::arg("id"), py::arg("scale"),
           "See shapedb.Database.surface_distinction.")
      .def("predict_surface_distinction", &PyDatabase::PredictSurfaceDistinction, py::arg("vertices"), py::arg("faces"),
           py::arg("scale"), "See shapedb.Database.surface_distinction.")
      .def("distance_matrix", &PyDatabase::DistanceMatrixOf, py::arg("ids"), py::arg("method"),
           "See shapedb.Database.distance_matrix.")
      .def("export", &PyDatabase::Export, py::arg("id"), py::arg("path"), py::arg("format"),
           "See shapedb.Database.export.")
      .def("export_heatmap", &PyDatabase::ExportHeatmap, py::arg("id"), py::arg("path"), py::arg("scale"),
           "See shapedb.Database.export_heatmap.")
      .def("simplify_id", &PyDatabase::SimplifyStored, py::arg("id"), py::arg("options"),
           "See shapedb.Database.simplify.")
      .def("simplify_mesh", &PyDatabase::SimplifyMeshArrays, py::arg("vertices"), py::arg("faces"),
           py::arg("options"), "See shapedb.Database.simplify.")
      .def("icon_id", &PyDatabase::IconStored, py::arg("id"), py::arg("path"), py::arg("options"),
           "See shapedb.Database.icon.")
      .def("icon_mesh", &PyDatabase::IconMeshArrays, py::arg("vertices"), py::arg("faces"), py::arg("path"),
           py::arg("options"), "See shapedb.Database.icon.")
      .def("check", &PyDatabase::CheckStore, py::arg("deep"), "See shapedb.Database.check.")
      .def("info", &PyDatabase::Info, "See shapedb.Database.info.")
      .def("storage", &PyDatabase::Storage, py::arg("id"), "See shapedb.Database.storage.")
      .def("backup", &PyDatabase::Backup, py::arg("dir"), "See shapedb.Database.backup.")
      .def("compact", &PyDatabase::Compact, "See shapedb.Database.compact.")
      .def("refresh", &PyDatabase::Refresh);
}
