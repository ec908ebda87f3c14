// Conversions between shapedb's values and Python's for the extension module _shapedb:
// Status to exceptions, numpy arrays to meshes and back, API structs to dicts.
// Everything here runs with the GIL held.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "shapedb/fields.h"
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

// ---- records and options: from their descriptions (shapedb/fields.h) -----------------

// The Python keyword and attribute of a field: its name, with a trailing '_' when that is a
// Python keyword ("class" -> "class_").
[[nodiscard]] std::string PythonName(std::string_view field);

// A value as Python sees it: a record a dict keyed by its fields' names (python/shapedb/_records.py
// makes record objects of them), a list of records a list, numbers a numpy array when a list
// (a matrix a 2-D array, a list of matrices of one shape a 3-D array), an enum its name, an
// empty optional None, a Status {"code", "message"} (None when OK).
template <class T>
py::object ToPy(const T& value);

// Reads the keys of a dict of keyword arguments, None meaning "the default"; Finish raises
// TypeError naming any key nothing asked for.
class Kwargs {
 public:
  Kwargs(py::dict d, std::string what) : d_(std::move(d)), what_(std::move(what)) {}
  // The value of `key` (not None), or nothing; the key counts as known either way.
  [[nodiscard]] std::optional<py::object> Take(const std::string& key) {
    used_.push_back(key);
    if (!d_.contains(key)) return std::nullopt;
    py::object v = d_[py::str(key)];
    if (v.is_none()) return std::nullopt;
    return v;
  }
  [[nodiscard]] const std::string& what() const { return what_; }
  void Finish() const;

 private:
  py::dict d_;
  std::string what_;
  std::vector<std::string> used_;
};

// The option struct S from keyword arguments named by its fields (fields::ForEachLeaf: nested
// options flat), checked as the C++ API checks it (fields::Validate): TypeError for an
// unknown keyword or a value of the wrong type, InvalidArgumentError for one out of bounds.
// Keywords in kwargs that `also` names are left for the caller (kw.Take them before Finish).
template <fields::Described S>
void FromKwargs(Kwargs* kw, S* out);
template <fields::Described S>
[[nodiscard]] S FromKwargs(const py::dict& kwargs, const std::string& what) {
  Kwargs kw(kwargs, what);
  S out{};
  FromKwargs(&kw, &out);
  kw.Finish();
  return out;
}

// Every record and option struct's description, for the Python side: {struct name: [{"name",
// "python", "help", "record" (the struct a field holds, or None), "list" (whether it holds a
// list of them)}]}.
[[nodiscard]] py::dict Descriptions();

namespace convert_internal {

using fields::internal::EigenDense;
using fields::internal::IsStdArray;

[[noreturn]] void TypeError(const std::string& what, const std::string& key, const char* expected,
                            const py::handle& got);

template <class T>
T Cast(const std::string& what, const std::string& key, const py::handle& v) {
  using fields::internal::IsOptional;
  using fields::internal::IsVector;
  if constexpr (std::is_same_v<T, bool>) {
    if (!py::isinstance<py::bool_>(v) && !py::isinstance(v, py::module_::import("numpy").attr("bool_"))) {
      TypeError(what, key, "a bool", v);
    }
    return v.cast<bool>();
  } else if constexpr (std::is_integral_v<T>) {
    if (py::isinstance<py::bool_>(v) || !PyIndex_Check(v.ptr())) TypeError(what, key, "an int", v);
    const py::int_ i = py::reinterpret_steal<py::int_>(PyNumber_Index(v.ptr()));
    if constexpr (std::is_unsigned_v<T>) {
      if (PyObject_RichCompareBool(i.ptr(), py::int_(0).ptr(), Py_LT) == 1 ||
          PyObject_RichCompareBool(i.ptr(), py::int_(std::numeric_limits<T>::max()).ptr(), Py_GT) == 1) {
        Raise(Status::InvalidArgument(what + ": " + key + " is out of range"));
      }
    } else {
      if (PyObject_RichCompareBool(i.ptr(), py::int_(std::numeric_limits<T>::min()).ptr(), Py_LT) == 1 ||
          PyObject_RichCompareBool(i.ptr(), py::int_(std::numeric_limits<T>::max()).ptr(), Py_GT) == 1) {
        Raise(Status::InvalidArgument(what + ": " + key + " is out of range"));
      }
    }
    return i.cast<T>();
  } else if constexpr (std::is_floating_point_v<T>) {
    if (py::isinstance<py::bool_>(v) || !(PyFloat_Check(v.ptr()) || PyIndex_Check(v.ptr()) ||
                                          py::isinstance(v, py::module_::import("numpy").attr("floating")))) {
      TypeError(what, key, "a number", v);
    }
    return v.cast<T>();
  } else if constexpr (fields::NamedEnum<T>) {
    if (!py::isinstance<py::str>(v)) TypeError(what, key, "a str", v);
    const std::string name = v.cast<std::string>();
    const std::optional<T> e = fields::ParseEnum<T>(name);
    if (!e) {
      Raise(Status::InvalidArgument(what + ": " + key + " must be " + fields::JoinNames(fields::NamesOf<T>()) +
                                    ", not '" + name + "'"));
    }
    return *e;
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!py::isinstance<py::str>(v)) TypeError(what, key, "a str", v);
    return v.cast<std::string>();
  } else if constexpr (IsOptional<T>::value) {
    return Cast<typename T::value_type>(what, key, v);
  } else if constexpr (IsVector<T>::value) {
    if (py::isinstance<py::str>(v) || py::isinstance<py::bytes>(v) || !py::hasattr(v, "__iter__")) {
      TypeError(what, key, "an iterable", v);
    }
    T out;
    for (py::handle e : v) out.push_back(Cast<typename T::value_type>(what, key, e));
    return out;
  } else {
    static_assert(sizeof(T) == 0, "no Python keyword form for this type");
  }
}

}  // namespace convert_internal

template <class T>
py::object ToPy(const T& v) {
  using convert_internal::EigenDense;
  using convert_internal::IsStdArray;
  using fields::internal::IsOptional;
  using fields::internal::IsVector;
  if constexpr (std::is_same_v<T, bool>) {
    return py::bool_(v);
  } else if constexpr (std::is_integral_v<T>) {
    return py::int_(v);
  } else if constexpr (std::is_floating_point_v<T>) {
    return py::float_(static_cast<double>(v));
  } else if constexpr (fields::NamedEnum<T>) {
    return py::str(std::string(fields::NameOf(v)));
  } else if constexpr (std::is_same_v<T, std::string>) {
    return py::str(v);
  } else if constexpr (std::is_same_v<T, Status>) {
    if (v.ok()) return py::none();
    py::dict d;
    d["code"] = Status::CodeName(v.code());
    d["message"] = v.message();
    return d;
  } else if constexpr (IsOptional<T>::value) {
    return v ? ToPy(*v) : py::object(py::none());
  } else if constexpr (IsVector<T>::value) {
    using E = typename T::value_type;
    if constexpr (std::is_arithmetic_v<E> && !std::is_same_v<E, bool>) {
      return ToVector(v);
    } else if constexpr (EigenDense<E>) {
      // Matrices of one shape stack into one array; others stay a list.
      bool same = !v.empty();
      for (const auto& m : v) same = same && m.rows() == v.front().rows() && m.cols() == v.front().cols();
      if (same && v.front().size() > 0) return StackDescriptors(v);
      py::list out;
      for (const auto& m : v) out.append(ToPy(m));
      return out;
    } else {
      py::list out;
      for (const auto& e : v) out.append(ToPy(e));
      return out;
    }
  } else if constexpr (IsStdArray<T>::value) {
    py::list out;
    for (const auto& e : v) out.append(ToPy(e));
    return out;
  } else if constexpr (EigenDense<T>) {
    if constexpr (T::RowsAtCompileTime == 1 || T::ColsAtCompileTime == 1) {
      return ToVector(v);
    } else {
      return ToArray(v);
    }
  } else if constexpr (fields::Described<T>) {
    py::dict d;
    fields::Description<T>::Fields([&](const auto& f) {
      using M = typename std::decay_t<decltype(f)>::Member;
      if constexpr (!fields::internal::IsCallback<M>::value) {
        const auto& value = v.*f.member;
        if constexpr (std::is_same_v<M, std::string>) {
          if (f.Has(fields::kNullWhenEmpty) && value.empty()) {
            d[py::str(std::string(f.name))] = py::none();
            return;
          }
        }
        d[py::str(std::string(f.name))] = ToPy(value);
      }
    });
    return d;
  } else {
    static_assert(sizeof(T) == 0, "no Python form for this type");
  }
}

template <fields::Described S>
void FromKwargs(Kwargs* kw, S* out) {
  fields::ForEachLeaf(out, [&](const auto& f, const auto& get, unsigned presentation) {
    using M = typename std::decay_t<decltype(f)>::Member;
    if ((presentation & fields::kProgramOnly) != 0) return;
    if constexpr (!std::is_same_v<M, ProgressCallback>) {
      const std::string key = PythonName(f.name);
      if (std::optional<py::object> v = kw->Take(key)) get() = convert_internal::Cast<M>(kw->what(), key, *v);
    }
  });
  Check(fields::Validate(*out));
}

}  // namespace shapedb::python
