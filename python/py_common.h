// The Python module's shared pieces (python/skinfit_python.cc): numpy
// conversions, the error type the module turns into its exceptions, the rig
// as read. Internal to the module.
#ifndef SKINFIT_PYTHON_PY_COMMON_H_
#define SKINFIT_PYTHON_PY_COMMON_H_

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Geometry>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "io/gltf_reader.h"
#include "io/rig_reader.h"
#include "model/pose.h"
#include "model/rig.h"
#include "model/status.h"
#include "pipeline/option_table.h"

namespace skinfit {
namespace python_module {

namespace py = pybind11;

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
using IntArray = py::array_t<int32_t, py::array::c_style | py::array::forcecast>;

// A Status the module raises as skinfit.BadInput, FitFailed or Cancelled.
struct StatusError : std::exception {
  Status status;
  explicit StatusError(Status s) : status(std::move(s)) {}
  const char* what() const noexcept override { return status.message().c_str(); }
};

void Check(const Status& s);
[[noreturn]] void BadArgument(const std::string& message);

// A float64 array of exactly `shape` (-1: any extent), or BadInput naming
// `name` and what it got.
Array Expect(py::handle value, const std::string& name, const std::vector<py::ssize_t>& shape);
// An array of indices (triangle corners, joint slots) of exactly `shape`:
// every element a whole number from 0 to upper - 1, else BadInput naming
// `name`, the element and its value (an int64 2**33 or a float 1.5 is not
// cut to an int). Row-major.
std::vector<int> ExpectIndices(py::handle value, const std::string& name, const std::vector<py::ssize_t>& shape,
                               long long upper, std::vector<py::ssize_t>* got_shape = nullptr);
// A Python value as an option's value (pipeline/option_table.h): bool
// before int (a bool is an int in Python), a sequence as a list.
OptionValue ValueFromPython(py::handle v);
std::string KeywordList(const std::vector<std::string>& names);

// The keywords of `kw` that `table` has, checked and set onto *o (a
// message names the keyword); the others must be in `python_only`, else
// BadInput listing every keyword the call takes.
template <typename O>
void ApplyKeywords(const py::kwargs& kw, const OptionTable<O>& table, const std::vector<std::string>& python_only,
                   O* o) {
  OptionValues values;
  for (auto item : kw) {
    const std::string key = py::cast<std::string>(item.first);
    bool own = false;
    for (const std::string& p : python_only) own = own || p == key;
    if (own) continue;
    if (!table.Find(key)) {
      std::vector<std::string> names = table.Names();
      names.insert(names.end(), python_only.begin(), python_only.end());
      BadArgument(UnknownOptionMessage(key, names));
    }
    values.emplace_back(key, ValueFromPython(item.second));
  }
  const std::string error = table.Apply(values, [](const std::string& key) { return key; }, o);
  if (!error.empty()) BadArgument(error);
}

// A function's docstring: `intro`, then "Options:" and each option of
// `table` with its help, what it accepts and its default.
template <typename O>
std::string KeywordDoc(const std::string& intro, const OptionTable<O>& table) {
  std::string d = intro + " Options:";
  for (const auto& o : table.options()) d += "\n  " + o.name + ": " + o.HelpWithDefault();
  return d;
}

// A Python int argument from lo to hi, else BadInput naming it (not the
// TypeError of a C++ int's overflow).
long long IntArgument(py::handle value, const std::string& name, long long lo, long long hi);
Array Matrix3XToArray(const Eigen::Matrix3Xd& m);
Array AffinesToArray(const std::vector<Eigen::Affine3d>& m);
std::vector<Eigen::Affine3d> ArrayToAffines(const Array& a, size_t first = 0, size_t count = 0);
// A local 4x4 matrix as translation, rotation and scale (scale = column
// lengths; the rotation the nearest to what is left).
Trs MatrixToTrs(const Eigen::Matrix4d& m);
py::object JsonToPython(const nlohmann::json& j);
// (V, K) joints and weights.
py::tuple WeightsToArrays(const SkinWeights& w);
// The helpers' definitions (io/helper_json.h) as dicts.
py::list HelpersToList(const Rig& rig);
// (E, J, 4, 4) local joint matrices of poses on `rig` (helpers completed).
Array LocalPoseArray(const Rig& rig, const std::vector<Pose>& poses);

// A rig as read from a file: the rig, and the glTF asset it came from (the
// fit's output extends it).
struct PyRig {
  Rig rig;
  std::shared_ptr<GltfAsset> asset;  // null for a BVH skeleton with an OBJ mesh
  int skinned_mesh = -1;
  std::string path;
  Warnings warnings;
  // As the jobs take it (io/rig_reader.h; the asset shared, not copied).
  RigSource Source() const { return {path, asset, skinned_mesh}; }
};

// synth(rig, ...) and bind(rig, ...) (python/py_jobs.cc).
py::dict Synth(const PyRig& r, const py::kwargs& kw);
// decompose(rest, frames, **options): the Python-only keywords, then the
// job's options by its table (pipeline/decompose_options.h).
py::dict DecomposeArrays(py::handle rest, py::handle frames, const py::kwargs& kw);
// The decompose keywords that are not in the option table.
const std::vector<std::string>& DecomposePythonKeywords();
py::dict Bind(const PyRig& r, const py::kwargs& kw);
py::dict RigArrays(py::handle positions, py::handle triangles, const std::string& template_spec,
                   const py::kwargs& kw);

}  // namespace python_module
}  // namespace skinfit

#endif  // SKINFIT_PYTHON_PY_COMMON_H_
