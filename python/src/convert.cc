#include "convert.h"

#include <algorithm>
#include <cstring>

namespace shapedb::python {

// ---- errors ---------------------------------------------------------------

namespace {

// Leaked on purpose: a static py::object would be destroyed after the interpreter is gone.
py::dict* error_classes = nullptr;

}  // namespace

void SetErrorClasses(const py::dict& classes) {
  if (error_classes == nullptr) error_classes = new py::dict();
  error_classes->clear();
  for (auto item : classes) (*error_classes)[item.first] = item.second;
}

void Raise(const Status& status, const py::dict& extra) {
  const char* code = Status::CodeName(status.code());
  py::object cls;
  if (error_classes != nullptr && error_classes->contains(code)) {
    cls = (*error_classes)[code];
  } else {
    cls = py::reinterpret_borrow<py::object>(PyExc_RuntimeError);
  }
  py::object error = error_classes != nullptr && error_classes->contains(code)
                         ? cls(py::str(status.message()), py::arg("code") = code)
                         : cls(py::str(status.ToString()));
  for (auto item : extra) py::setattr(error, item.first, item.second);
  PyErr_SetObject(cls.ptr(), error.ptr());
  throw py::error_already_set();
}

// ---- progress callbacks -----------------------------------------------------

ProgressCallback PyProgress::Callback() {
  return [this](std::uint64_t done, std::uint64_t total) { return Call(done, total); };
}

bool PyProgress::Call(std::uint64_t done, std::uint64_t total) {
  py::gil_scoped_acquire gil;
  if (error_) return false;
  try {
    // Ctrl-C lands here (signal handlers run on the main thread only).
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();
    if (callable_.is_none()) return true;
    py::object keep = callable_(done, total);
    if (keep.is_none()) return true;
    const int truth = PyObject_IsTrue(keep.ptr());
    if (truth < 0) throw py::error_already_set();
    return truth == 1;
  } catch (py::error_already_set& e) {
    error_.emplace(std::move(e));
    return false;
  } catch (const std::exception& e) {
    // Nothing may unwind into the library's worker threads: a C++ failure on the way to or
    // from Python (a cast, an allocation) becomes a Python RuntimeError raised after the call.
    PyErr_SetString(PyExc_RuntimeError, (std::string("progress callback: ") + e.what()).c_str());
    error_.emplace();
    return false;
  } catch (...) {
    PyErr_SetString(PyExc_RuntimeError, "progress callback: unknown C++ exception");
    error_.emplace();
    return false;
  }
}

void PyProgress::RethrowIfFailed() {
  if (!error_) return;
  py::error_already_set e = std::move(*error_);
  error_.reset();
  throw e;
}

// ---- meshes and arrays -------------------------------------------------------

Mesh ToMesh(const VertexArray& vertices, const FaceArray& faces) {
  if (vertices.ndim() != 2 || vertices.shape(1) != 3)
    Raise(Status::InvalidArgument("vertices must be a #V by 3 array"));
  if (faces.ndim() != 2 || faces.shape(1) != 3) Raise(Status::InvalidArgument("faces must be a #F by 3 array"));
  Mesh m;
  m.V.resize(vertices.shape(0), 3);
  m.F.resize(faces.shape(0), 3);
  if (m.V.size() > 0) std::memcpy(m.V.data(), vertices.data(), sizeof(double) * static_cast<std::size_t>(m.V.size()));
  if (m.F.size() > 0)
    std::memcpy(m.F.data(), faces.data(), sizeof(std::int32_t) * static_cast<std::size_t>(m.F.size()));
  return m;
}

py::tuple MeshTuple(const Mesh& mesh) { return py::make_tuple(ToArray(mesh.V), ToArray(mesh.F)); }

py::array StackDescriptors(const std::vector<DescriptorMatrix>& per_scale) {
  const py::ssize_t scales = static_cast<py::ssize_t>(per_scale.size());
  const py::ssize_t rows = per_scale.empty() ? 0 : per_scale[0].rows();
  const py::ssize_t cols = per_scale.empty() ? 0 : per_scale[0].cols();
  py::array_t<float> out({scales, rows, cols});
  float* dst = out.mutable_data();
  for (const DescriptorMatrix& m : per_scale) {
    if (m.rows() != rows || m.cols() != cols) Raise(Status::Internal("descriptor matrices of different shapes"));
    std::memcpy(dst, m.data(), sizeof(float) * static_cast<std::size_t>(m.size()));
    dst += m.size();
  }
  return out;
}

// ---- options from dicts ------------------------------------------------------

void Kwargs::Finish() const {
  for (auto item : d_) {
    const std::string key = py::str(item.first);
    if (std::find(used_.begin(), used_.end(), key) == used_.end())
      throw py::type_error(what_ + ": unexpected keyword argument '" + key + "'");
  }
}

DescriptorOptions ParseDescriptorOptions(const py::dict& kwargs, DescriptorOptions o) {
  Kwargs k(kwargs, "descriptor options");
  k.Get("points", &o.points);
  k.Get("scales", &o.scales);
  k.Get("seed", &o.seed);
  k.Get("sigma_voxels", &o.sigma_voxels);
  std::string frame;
  k.Get("frame", &frame);
  if (!frame.empty()) {
    const std::optional<DescriptorFrame> f = ParseDescriptorFrame(frame);
    if (!f) Raise(Status::InvalidArgument("frame must be 'principal-axes' or 'grid', not '" + frame + "'"));
    o.frame = *f;
  }
  k.Get("sd", &o.sd);
  k.Get("hsd", &o.hsd);
  k.Get("fsd", &o.fsd);
  k.Finish();
  Check(ValidateDescriptorOptions(o));
  return o;
}

Options ParseOpenOptions(const py::dict& kwargs) {
  Options o;
  py::dict descriptors;
  Kwargs k(kwargs, "Database.open");
  k.Get("create", &o.create_if_missing);
  k.Get("error_if_exists", &o.error_if_exists);
  k.Get("read_only", &o.read_only);
  k.Get("lock_wait_seconds", &o.lock_wait_seconds);
  k.Get("max_file_bytes", &o.read.max_file_bytes);
  k.Get("max_elements", &o.read.max_elements);
  for (const char* key : {"points", "scales", "seed", "sigma_voxels", "frame"}) {
    py::object v = k.Raw(key);
    if (!v.is_none()) descriptors[key] = v;
  }
  k.Finish();
  o.descriptors = ParseDescriptorOptions(descriptors, o.descriptors);
  return o;
}

DescriptorType ParseDescriptorType(const std::string& name) {
  if (name == "sd") return DescriptorType::kSd;
  if (name == "hsd") return DescriptorType::kHsd;
  if (name == "fsd") return DescriptorType::kFsd;
  Raise(Status::InvalidArgument("descriptor type must be 'sd', 'hsd' or 'fsd', not '" + name + "'"));
}

QueryOptions ParseQueryOptions(const py::dict& kwargs, bool* pairs) {
  QueryOptions o;
  Kwargs k(kwargs, "query options");
  k.Get("top", &o.top);
  k.Get("k", &o.k);
  k.Get("scales", &o.scales);
  k.Get("scale_weights", &o.scale_weights);
  k.Get("fast", &o.fast);
  k.Get("fast_features", &o.fast_features);
  k.Get("use_rank", &o.use_rank);
  k.Get("distinct", &o.distinct);
  k.Get("max_target_features", &o.max_target_features);
  k.Get("max_rank", &o.max_rank);
  k.Get("alpha_rank", &o.alpha_rank);
  k.Get("gamma_rank", &o.gamma_rank);
  k.Get("distinction_weight", &o.distinction_weight);
  k.Get("missing_cost", &o.missing_cost);
  k.Get("max_radius", &o.max_radius);
  k.Get("max_normal", &o.max_normal);
  k.Get("max_length", &o.max_length);
  k.Get("max_orientation", &o.max_orientation);
  k.Get("min_length", &o.min_length);
  k.Get("exhaustive", &o.exhaustive);
  k.Get("candidates", &o.candidates);
  k.Get("candidate_neighbors", &o.candidate_neighbors);
  k.Get("candidate_probes", &o.candidate_probes);
  k.Get("within_class", &o.within_class);
  k.Get("within_ids", &o.within_ids);
  *pairs = false;
  k.Get("pairs", pairs);
  k.Finish();
  if (o.top < 1) Raise(Status::InvalidArgument("top must be at least 1, not " + std::to_string(o.top)));
  return o;
}

// ---- results as dicts ----------------------------------------------------------

namespace {

// Types not computed come as one empty matrix per scale, or none.
bool Computed(const std::vector<DescriptorMatrix>& per_scale) {
  return !per_scale.empty() && per_scale.front().size() > 0;
}

py::object ClassOrNone(const std::string& name) {
  return name.empty() ? py::object(py::none()) : py::object(py::str(name));
}

}  // namespace

py::dict MeshInfoDict(const MeshInfo& m) {
  py::dict d;
  d["id"] = m.id;
  d["name"] = m.name;
  d["cls"] = ClassOrNone(m.class_name);
  d["source_path"] = m.source_path;
  d["source_format"] = m.source_format;
  d["vertex_count"] = m.vertex_count;
  d["triangle_count"] = m.triangle_count;
  d["dropped_degenerate"] = m.dropped_degenerate;
  d["area"] = m.stats.area;
  d["center"] = ToVector(m.stats.center);
  d["radius"] = m.stats.radius;
  d["axes"] = ToArray(m.stats.axes);
  d["axis_variances"] = ToVector(m.stats.axis_variances);
  d["bbox_min"] = ToVector(m.stats.bbox_min);
  d["bbox_max"] = ToVector(m.stats.bbox_max);
  d["inserted_unix_ms"] = m.inserted_unix_ms;
  return d;
}

py::dict QueryDict(const QueryResult& r, bool pairs) {
  py::list matches;
  for (const QueryMatch& m : r.matches) {
    py::dict d;
    d["id"] = m.id;
    d["name"] = m.name;
    d["cls"] = ClassOrNone(m.class_name);
    d["cost"] = m.cost;
    d["matched"] = m.matched;
    d["complete_scales"] = m.complete_scales;
    if (pairs) {
      py::list ps;
      for (const MatchedPair& p : m.pairs) {
        py::dict pd;
        pd["scale"] = p.scale;
        pd["query_point"] = p.query_point;
        pd["target_point"] = p.target_point;
        pd["query_position"] = ToVector(p.query_position);
        pd["target_position"] = ToVector(p.target_position);
        pd["cost"] = p.cost;
        ps.append(pd);
      }
      d["pairs"] = ps;
    } else {
      d["pairs"] = py::none();
    }
    matches.append(d);
  }
  py::dict d;
  d["matches"] = matches;
  d["stale"] = r.stale;
  d["targets"] = r.targets;
  d["candidates"] = r.candidates;
  d["searched"] = r.searched;
  d["seconds"] = r.seconds;
  d["describe_seconds"] = r.describe_seconds;
  return d;
}

py::dict ClassifyDict(const ClassifyResult& r, bool pairs) {
  py::list votes;
  for (const ClassVote& v : r.classes) votes.append(py::make_tuple(v.class_name, v.score));
  py::dict d;
  d["cls"] = r.class_name;
  d["score"] = r.score;
  d["votes"] = votes;
  d["query"] = QueryDict(r.query, pairs);
  return d;
}

py::dict BuildDict(const BuildReport& r) {
  py::dict d;
  d["pca_generation"] = r.pca_generation;
  d["resumed"] = r.resumed;
  d["meshes_compressed"] = r.meshes_compressed;
  d["fit_seconds"] = r.fit_seconds;
  d["compress_seconds"] = r.compress_seconds;
  d["distinction_generation"] = r.distinction_generation;
  d["classified_meshes"] = r.classified_meshes;
  d["maintained"] = r.maintained;
  d["truncation"] = r.truncation;
  d["descriptor"] = DescriptorTypeName(r.descriptor);
  d["distinction_seconds"] = r.distinction_seconds;
  d["model_seconds"] = r.model_seconds;
  d["write_seconds"] = r.write_seconds;
  return d;
}

py::dict ImportDict(const ImportReport& r) {
  py::list failures;
  for (const auto& [model, error] : r.failures) failures.append(py::make_tuple(model, error));
  py::dict d;
  d["inserted"] = r.inserted;
  d["skipped_existing"] = r.skipped_existing;
  d["failures"] = failures;
  return d;
}

py::dict CheckDict(const CheckReport& r) {
  py::dict d;
  d["meshes"] = r.meshes;
  d["classes"] = r.classes;
  d["records"] = r.records;
  d["problems"] = py::cast(r.problems);
  d["deep"] = r.deep;
  d["deep_recomputed"] = r.deep_recomputed;
  d["deep_records"] = r.deep_records;
  return d;
}

py::dict DescriptorConfigDict(const DescriptorOptions& o) {
  py::dict d;
  d["points"] = o.points;
  d["scales"] = py::cast(o.scales);
  d["seed"] = o.seed;
  d["sigma_voxels"] = o.sigma_voxels;
  d["frame"] = DescriptorFrameName(o.frame);
  d["sd"] = o.sd;
  d["hsd"] = o.hsd;
  d["fsd"] = o.fsd;
  return d;
}

py::dict PcaInfoDict(const PcaInfo& info) {
  py::list bases;
  for (const PcaBasisInfo& b : info.bases) {
    py::dict bd;
    bd["type"] = DescriptorTypeName(b.type);
    bd["scale"] = b.scale;
    bd["input_dim"] = b.input_dim;
    bd["output_dim"] = b.output_dim;
    bd["explained_variance"] = b.explained_variance;
    bd["fitted_rows"] = b.fitted_rows;
    bd["fitted_meshes"] = b.fitted_meshes;
    bases.append(bd);
  }
  py::dict d;
  d["generation"] = info.generation;
  d["complete"] = info.complete;
  d["bases"] = bases;
  return d;
}

py::dict DistinctionInfoDict(const DistinctionInfo& i) {
  py::dict d;
  d["generation"] = i.generation;
  d["complete"] = i.complete;
  d["metric"] = i.metric;
  d["truncation"] = i.truncation;
  d["classified_meshes"] = i.classified_meshes;
  d["seconds"] = i.seconds;
  d["descriptor"] = DescriptorTypeName(i.descriptor);
  d["maintained"] = i.maintained;
  d["load_seconds"] = i.load_seconds;
  return d;
}

py::dict DescriptionDict(const ShapeDescription& s) {
  py::dict d;
  d["points"] = ToArray(s.positions);
  d["normals"] = ToArray(s.normals);
  d["radius"] = s.radius;
  d["mean_distance"] = s.mean_distance;
  d["center"] = ToVector(s.center);
  d["scales"] = ToVector(s.scales);
  if (Computed(s.sd)) d["sd"] = StackDescriptors(s.sd);
  if (Computed(s.hsd)) d["hsd"] = StackDescriptors(s.hsd);
  if (Computed(s.fsd)) d["fsd"] = StackDescriptors(s.fsd);
  py::dict t;
  t["normalize"] = s.timing.normalize;
  t["rasterize"] = s.timing.rasterize;
  t["edt"] = s.timing.edt;
  t["gaussian"] = s.timing.gaussian;
  t["sampling"] = s.timing.sampling;
  t["transform"] = s.timing.transform;
  t["total"] = s.timing.total;
  d["timing"] = t;
  return d;
}

py::dict StoredDescriptorsDict(const StoredDescriptors& s) {
  py::dict d;
  d["points"] = ToArray(s.positions);
  d["normals"] = ToArray(s.normals);
  d["radius"] = s.radius;
  d["mean_distance"] = s.mean_distance;
  d["scales"] = ToVector(s.scales);
  if (Computed(s.sd)) d["sd"] = StackDescriptors(s.sd);
  if (Computed(s.hsd)) d["hsd"] = StackDescriptors(s.hsd);
  py::dict compressed;
  for (int t = 0; t < kDescriptorTypeCount; ++t) {
    if (!Computed(s.compressed[t])) continue;
    py::list per_scale;  // k may differ between scales, so no stacking
    for (const DescriptorMatrix& m : s.compressed[t]) per_scale.append(ToArray(m));
    compressed[DescriptorTypeName(static_cast<DescriptorType>(t))] = per_scale;
  }
  d["compressed"] = compressed;
  d["pca_generation"] = s.pca_generation;
  d["ghsd"] = ToVector(s.ghsd);
  d["d2"] = ToVector(s.d2);
  d["shells"] = ToVector(s.shells);
  return d;
}

py::dict SurfaceDistinctionDict(const SurfaceDistinction& s) {
  py::dict d;
  d["scale"] = s.scale;
  d["radius"] = s.radius;
  d["points"] = ToArray(s.points);
  d["point_scores"] = ToVector(s.point_scores);
  d["predicted"] = s.predicted;
  d["vertex_scores"] = ToVector(s.vertex_scores);
  return d;
}

py::dict MeshDistinctionDict(const MeshDistinction& m) {
  py::list scales;
  for (const ScaleDistinction& s : m.scales) {
    py::dict d;
    d["scale"] = s.scale;
    d["scores"] = ToVector(s.scores);
    d["likelihood"] = ToVector(s.likelihood);
    d["predicted"] = ToVector(s.predicted);
    d["selected"] = ToVector(s.selected);
    d["selected_by_prediction"] = s.selected_by_prediction;
    d["rtd_ranks"] = ToVector(s.rtd_ranks);
    d["rtd"] = ToArray(s.rtd);
    scales.append(d);
  }
  py::dict d;
  d["generation"] = m.generation;
  d["scales"] = scales;
  return d;
}

py::list ClassificationList(const Classification& cla) {
  py::list out;
  for (const ClassNode& c : cla.classes) {
    py::dict d;
    d["name"] = c.name;
    d["parent"] = ClassOrNone(c.parent);
    d["models"] = py::cast(c.models);
    out.append(d);
  }
  return out;
}

}  // namespace shapedb::python
