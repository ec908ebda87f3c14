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

// ---- records and options ------------------------------------------------------

std::string PythonName(std::string_view field) {
  static const char* const kKeywords[] = {"False",  "None",   "True",    "and",      "as",       "assert", "async",
                                          "await",  "break",  "class",   "continue", "def",      "del",    "elif",
                                          "else",   "except", "finally", "for",      "from",     "global", "if",
                                          "import", "in",     "is",      "lambda",   "nonlocal", "not",    "or",
                                          "pass",   "raise",  "return",  "try",      "while",    "with",   "yield"};
  for (const char* k : kKeywords) {
    if (field == k) return std::string(field) + "_";
  }
  return std::string(field);
}

void Kwargs::Finish() const {
  for (auto item : d_) {
    const std::string key = py::str(item.first);
    if (std::find(used_.begin(), used_.end(), key) == used_.end())
      throw py::type_error(what_ + ": unexpected keyword argument '" + key + "'");
  }
}

namespace convert_internal {

void TypeError(const std::string& what, const std::string& key, const char* expected, const py::handle& got) {
  throw py::type_error(what + ": " + key + " must be " + expected + ", not " +
                       py::str(py::type::handle_of(got).attr("__name__")).cast<std::string>());
}

}  // namespace convert_internal

namespace {

template <class T>
struct Held {
  using type = void;
};
template <fields::Described T>
struct Held<T> {
  using type = T;
};
template <fields::Described T>
struct Held<std::vector<T>> {
  using type = T;
};
template <fields::Described T>
struct Held<std::optional<T>> {
  using type = T;
};

template <fields::Described S>
void Describe(py::dict* out) {
  py::list fields_of;
  fields::Description<S>::Fields([&](const auto& f) {
    if (f.Has(fields::kProgramOnly)) return;
    using M = typename std::decay_t<decltype(f)>::Member;
    using H = typename Held<M>::type;
    py::dict d;
    d["name"] = std::string(f.name);
    d["python"] = PythonName(f.name);
    d["help"] = std::string(f.help);
    if constexpr (std::is_void_v<H>) {
      d["record"] = py::none();
    } else {
      d["record"] = std::string(fields::Description<H>::kName);
    }
    d["list"] = fields::internal::IsVector<M>::value;
    fields_of.append(d);
  });
  (*out)[py::str(std::string(fields::Description<S>::kName))] = fields_of;
}

}  // namespace

py::dict Descriptions() {
  py::dict out;
  fields::ForEachDescribed([&]<class S>(std::type_identity<S>) { Describe<S>(&out); });
  return out;
}

}  // namespace shapedb::python
