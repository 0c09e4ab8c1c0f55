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
#include "model/pose.h"
#include "model/rig.h"
#include "model/status.h"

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
  std::shared_ptr<GltfAsset> asset;
  int skinned_mesh = -1;
  std::string path;
  Warnings warnings;
};

// synth(rig, ...) and bind(rig, ...) (python/py_jobs.cc).
py::dict Synth(const PyRig& r, const std::string& clip, int count, const std::vector<std::string>& holdout_clips,
               const std::string& bvh, const std::string& frames, int random, double max_angle, uint64_t seed,
               const std::string& deform, const std::string& helper_joint, double noise, int holdout_every);
py::dict DecomposeArrays(py::handle rest, py::handle frames, py::object bones, py::object max_influences,
                         py::object triangles, py::object holdout, py::object names, double fps,
                         py::object max_iterations, double tolerance, py::object restarts, double smoothness,
                         double anchor, const std::string& start, py::object seed, py::object max_bones,
                         py::object threads, const std::string& weights_format, const std::string& format);
py::dict Bind(const PyRig& r, int max_influences, double heat, const std::string& weights_format,
              const std::string& format);

}  // namespace python_module
}  // namespace skinfit

#endif  // SKINFIT_PYTHON_PY_COMMON_H_
