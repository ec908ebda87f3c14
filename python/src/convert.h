// Conversions between shapedb's values and Python's for the extension module _shapedb:
// Status to exceptions, numpy arrays to meshes and back, API structs to dicts.
// Everything here runs with the GIL held.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "shapedb/shapedb.h"

namespace shapedb::python {

namespace py = pybind11;

// ---- errors ---------------------------------------------------------------

// Registers the Python exception classes, a dict from Status code name ("NotFound", ...)
// to class; python/shapedb/_errors.py defines them and __init__.py registers them.
void SetErrorClasses(const py::dict& classes);

// Raises the exception class of status's code (shapedb.Error's subclass) with .code and
// .message set, plus every item of extra as an attribute. status must not be OK.
[[noreturn]] void Raise(const Status& status, const py::dict& extra = py::dict());

// Raises on a non-OK status.
inline void Check(const Status& status) {
  if (!status.ok()) Raise(status);
}

// The value of a result, or raises its status.
template <typename T>
T Value(Result<T>&& result) {
  if (!result.ok()) Raise(result.status());
  return std::move(result).value();
}

// Runs f with the GIL released and returns what it returns (Result, Status, ...).
template <typename F>
auto WithoutGil(F&& f) {
  py::gil_scoped_release release;
  return f();
}

// ---- progress callbacks -----------------------------------------------------

// A Python callable (done, total) -> bool | None behind a ProgressCallback. The callback may be
// called from any thread while the GIL is released: it takes the GIL, calls Python, and turns
// a False return into cancellation. An exception raised by the callable (or a pending
// KeyboardInterrupt) also cancels, and RethrowIfFailed raises it once the call is over.
class PyProgress {
 public:
  explicit PyProgress(py::object callable) : callable_(std::move(callable)) {}
  PyProgress(const PyProgress&) = delete;
  PyProgress& operator=(const PyProgress&) = delete;

  // Holds only a pointer to this object, so it may be copied without the GIL; this object
  // must outlive the call the callback is given to.
  [[nodiscard]] ProgressCallback Callback();
  // With the GIL held, after the call: raises what the callable raised, if it did.
  void RethrowIfFailed();

 private:
  bool Call(std::uint64_t done, std::uint64_t total);
  py::object callable_;  // None: only Ctrl-C is checked
  std::optional<py::error_already_set> error_;
};

// ---- meshes and arrays -------------------------------------------------------

using VertexArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using FaceArray = py::array_t<std::int32_t, py::array::c_style | py::array::forcecast>;

// A mesh of a #V by 3 float64 array and a #F by 3 int32 array (shapedb/_mesh.py converts
// what callers pass to these); InvalidArgumentError for other shapes.
[[nodiscard]] Mesh ToMesh(const VertexArray& vertices, const FaceArray& faces);
// (V, F) as numpy arrays.
[[nodiscard]] py::tuple MeshTuple(const Mesh& mesh);

// A copy of a matrix as a 2-D numpy array of its scalar type.
template <typename Derived>
py::array ToArray(const Eigen::DenseBase<Derived>& m) {
  using Scalar = typename Derived::Scalar;
  py::array_t<Scalar> out({static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(m.cols())});
  auto view = out.template mutable_unchecked<2>();
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j) view(i, j) = m(i, j);
  return out;
}

// A copy of a vector as a 1-D numpy array.
template <typename Derived>
py::array ToVector(const Eigen::DenseBase<Derived>& v) {
  using Scalar = typename Derived::Scalar;
  py::array_t<Scalar> out(static_cast<py::ssize_t>(v.size()));
  auto view = out.template mutable_unchecked<1>();
  for (Eigen::Index i = 0; i < v.size(); ++i) view(i) = v(i);
  return out;
}

template <typename T>
py::array ToVector(const std::vector<T>& v) {
  py::array_t<T> out(static_cast<py::ssize_t>(v.size()));
  auto view = out.template mutable_unchecked<1>();
  for (std::size_t i = 0; i < v.size(); ++i) view(static_cast<py::ssize_t>(i)) = v[i];
  return out;
}

// Descriptor matrices of one type, one per scale and all #P by dim, as one #scales by #P
// by dim float32 array.
[[nodiscard]] py::array StackDescriptors(const std::vector<DescriptorMatrix>& per_scale);

// ---- options from dicts ------------------------------------------------------

// Reads the keys of a dict of keyword arguments, None meaning "the default"; Finish raises
// TypeError naming any key no Get asked for.
class Kwargs {
 public:
  Kwargs(py::dict d, std::string what) : d_(std::move(d)), what_(std::move(what)) {}
  template <typename T>
  void Get(const char* key, T* out) {
    used_.emplace_back(key);
    if (!d_.contains(key)) return;
    py::object v = d_[key];
    if (v.is_none()) return;
    try {
      *out = v.cast<T>();
    } catch (const py::cast_error&) {
      throw py::type_error(what_ + ": " + key + " has the wrong type (" +
                           py::str(py::type::handle_of(v).attr("__name__")).cast<std::string>() + ")");
    }
  }
  [[nodiscard]] py::object Raw(const char* key) {
    used_.emplace_back(key);
    return d_.contains(key) ? py::object(d_[key]) : py::object(py::none());
  }
  void Finish() const;

 private:
  py::dict d_;
  std::string what_;
  std::vector<std::string> used_;
};

[[nodiscard]] Options ParseOpenOptions(const py::dict& kwargs);
[[nodiscard]] QueryOptions ParseQueryOptions(const py::dict& kwargs, bool* pairs);
[[nodiscard]] DescriptorOptions ParseDescriptorOptions(const py::dict& kwargs, DescriptorOptions base);
[[nodiscard]] DescriptorType ParseDescriptorType(const std::string& name);

// ---- results as dicts ----------------------------------------------------------

[[nodiscard]] py::dict MeshInfoDict(const MeshInfo& info);
[[nodiscard]] py::dict QueryDict(const QueryResult& result, bool pairs);
[[nodiscard]] py::dict ClassifyDict(const ClassifyResult& result, bool pairs);
[[nodiscard]] py::dict BuildDict(const BuildReport& report);
[[nodiscard]] py::dict ImportDict(const ImportReport& report);
[[nodiscard]] py::dict CheckDict(const CheckReport& report);
[[nodiscard]] py::dict DescriptorConfigDict(const DescriptorOptions& options);
[[nodiscard]] py::dict PcaInfoDict(const PcaInfo& info);
[[nodiscard]] py::dict DistinctionInfoDict(const DistinctionInfo& info);
[[nodiscard]] py::dict DescriptionDict(const ShapeDescription& d);
[[nodiscard]] py::dict StoredDescriptorsDict(const StoredDescriptors& d);
[[nodiscard]] py::dict SurfaceDistinctionDict(const SurfaceDistinction& d);
[[nodiscard]] py::dict MeshDistinctionDict(const MeshDistinction& d);
[[nodiscard]] py::list ClassificationList(const Classification& cla);

}  // namespace shapedb::python
