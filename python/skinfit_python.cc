// The `skinfit` Python module: rigs, poses, skinning and the whole fit from
// numpy arrays, through the same library calls as the command line
// (pipeline/fit_job.h, cli/commands.h for the options). See docs/python.md.
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Geometry>
#include <atomic>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "io/atomic_file.h"
#include "io/file_kind.h"
#include "io/gltf_reader.h"
#include "io/helper_json.h"
#include "io/load_examples.h"
#include "io/rig_reader.h"
#include "model/animation.h"
#include "model/dqs.h"
#include "model/lbs.h"
#include "model/pose.h"
#include "model/work_limits.h"
#include "pipeline/bind_job.h"
#include "pipeline/rig_job.h"
#include "pipeline/decompose_options.h"
#include "pipeline/fit_job.h"
#include "pipeline/fit_options.h"
#include "pipeline/job_pages.h"
#include "pipeline/report.h"
#include "pipeline/synth_job.h"
#include "pipeline/version.h"

#include "python/py_common.h"

namespace py = pybind11;

namespace skinfit {
namespace python_module {
namespace {

// The module's exceptions (set in the module init).
PyObject* g_bad_input = nullptr;
PyObject* g_fit_failed = nullptr;
PyObject* g_cancelled = nullptr;

ExternalUris Uris(bool allow) { return allow ? ExternalUris::kAllow : ExternalUris::kInsideAssetFolder; }

std::shared_ptr<PyRig> LoadRig(const std::string& path, const std::string& mesh, bool allow_external_uris) {
  auto r = std::make_shared<PyRig>();
  r->path = path;
  r->asset = std::make_shared<GltfAsset>();
  Check(ReadRigAsset(path, r->asset.get(), &r->warnings, Uris(allow_external_uris)));
  int chosen = -1;
  Check(ChooseSkinnedMesh(*r->asset, mesh, path, &chosen, "name one with mesh="));
  r->skinned_mesh = chosen;
  r->rig = r->asset->skinned_meshes[chosen].rig;
  return r;
}

int FindClipIndex(const PyRig& r, py::handle clip) {
  if (!r.asset) {
    BadArgument(r.path + ": the rig is a BVH skeleton with an OBJ mesh: it has no glTF animations (pose it with "
                "matrices and skin(), or by BVH frames in a manifest)");
  }
  const std::string name =
      py::isinstance<py::int_>(clip) ? std::to_string(py::cast<int>(clip)) : py::cast<std::string>(clip);
  const int c = r.asset->FindClip(name);
  if (c < 0) BadArgument(r.path + ": no animation '" + name + "'" + r.asset->ClipList());
  return c;
}

// Global joint matrices (J, 4, 4) of a clip at a time (clip=None: the rest pose).
// "local" or "global" (the space of joint matrices), else BadInput naming `what`.
bool IsGlobalSpace(const std::string& space, const char* what) {
  if (space != "local" && space != "global") {
    BadArgument(std::string(what) + ": expected 'local' or 'global', got '" + space + "'");
  }
  return space == "global";
}

// Global joint matrices from local ones: g[j] = g[parent(j)] m[j].
std::vector<Eigen::Affine3d> GlobalFromLocal(const Skeleton& sk, std::vector<Eigen::Affine3d> m) {
  for (int j = 0; j < sk.size(); ++j)
    if (sk.parents[j] >= 0) m[j] = m[sk.parents[j]] * m[j];
  return m;
}

Array PoseMatrices(const PyRig& r, py::object clip, double time, const std::string& space) {
  if (!std::isfinite(time)) BadArgument("time: must be a finite number of seconds");
  const bool global = IsGlobalSpace(space, "space");
  Pose pose = RestPose(r.rig.skeleton);
  if (!clip.is_none()) {
    const int c = FindClipIndex(r, clip);
    pose = PoseAt(r.rig.skeleton, r.asset->skinned_meshes[r.skinned_mesh].clips[c], time);
  }
  const Pose complete = r.rig.CompletePose(pose);
  std::vector<Eigen::Affine3d> g;
  if (global) {
    ComputeGlobalTransforms(r.rig.skeleton, complete, &g);
  } else {
    for (const Trs& t : complete.local) g.push_back(t.ToAffine());
  }
  return AffinesToArray(g);
}

// skin(rig, matrices, deformer, space): joint matrices (J, 4, 4) -> (V, 3).
Array Skin(py::object rig_or_arrays, py::handle matrices, const std::string& deformer, const std::string& space) {
  if (deformer != "lbs" && deformer != "dqs") BadArgument("deformer: expected 'lbs' or 'dqs', got '" + deformer + "'");
  const bool global = IsGlobalSpace(space, "space");
  Rig rig;
  std::vector<Eigen::Affine3d> inverse_bind;
  if (py::isinstance<PyRig>(rig_or_arrays)) {
    rig = py::cast<PyRig&>(rig_or_arrays).rig;
    inverse_bind = rig.skeleton.inverse_bind;
  } else if (py::isinstance<py::dict>(rig_or_arrays)) {
    py::dict d = rig_or_arrays;
    if (!global) BadArgument("space: a rig given as a dict has no skeleton: give global matrices (space='global')");
    for (const char* key : {"rest", "joints", "weights"})
      if (!d.contains(key)) BadArgument(std::string("rig: a dict needs '") + key + "'");
    const Array rest = Expect(d["rest"], "rig['rest']", {-1, 3});
    const py::ssize_t v = rest.shape(0);
    const Array w = Expect(d["weights"], "rig['weights']", {v, -1});
    const std::vector<int> jf = ExpectIndices(d["joints"], "rig['joints']", {v, w.shape(1)}, kMaxJointsCeiling);
    rig.mesh.positions.resize(3, v);
    for (py::ssize_t i = 0; i < v; ++i)
      for (int c = 0; c < 3; ++c) rig.mesh.positions(c, i) = rest.data()[3 * i + c];
    const int k = static_cast<int>(w.shape(1));
    rig.weights.joints.resize(k, v);
    rig.weights.weights.resize(k, v);
    for (py::ssize_t i = 0; i < v; ++i)
      for (int s = 0; s < k; ++s) {
        rig.weights.joints(s, i) = jf[k * i + s];
        rig.weights.weights(s, i) = w.data()[k * i + s];
      }
    if (d.contains("inverse_binds")) {
      const Array ib = Expect(d["inverse_binds"], "rig['inverse_binds']", {-1, 4, 4});
      inverse_bind = ArrayToAffines(ib, 0, ib.shape(0));
    }
  } else {
    BadArgument("rig: expected a skinfit.Rig or a dict of arrays (rest, joints, weights, inverse_binds)");
  }
  const Array m = Expect(matrices, "matrices", {-1, 4, 4});
  const size_t j_count = m.shape(0);
  if (inverse_bind.empty()) inverse_bind.assign(j_count, Eigen::Affine3d::Identity());
  if (inverse_bind.size() != j_count) {
    BadArgument("matrices: " + std::to_string(j_count) + " joints, the rig has " + std::to_string(inverse_bind.size()));
  }
  if (rig.weights.empty()) BadArgument("rig: has no skin weights");
  for (Eigen::Index i = 0; i < rig.weights.joints.size(); ++i) {
    const int jj = rig.weights.joints.data()[i];
    if (jj < 0 || jj >= static_cast<int>(j_count)) {
      BadArgument("rig: weight slot " + std::to_string(i) + " names joint " + std::to_string(jj) + " of " +
                  std::to_string(j_count));
    }
  }
  std::vector<Eigen::Affine3d> skinning = ArrayToAffines(m, 0, j_count);
  if (!global) skinning = GlobalFromLocal(rig.skeleton, std::move(skinning));
  for (size_t j = 0; j < j_count; ++j) skinning[j] = skinning[j] * inverse_bind[j];
  Eigen::Matrix3Xd out;
  {
    py::gil_scoped_release release;
    if (deformer == "lbs")
      SkinLbs(skinning, rig.weights, rig.mesh.positions, &out);
    else
      SkinDqs(skinning, rig.weights, rig.mesh.positions, &out);
  }
  return Matrix3XToArray(out);
}

// ---------------------------------------------------------------------------

struct PyExamples {
  LoadedExamples loaded;
  std::shared_ptr<PyRig> rig;
};

std::shared_ptr<PyExamples> LoadManifest(const std::string& path, bool allow_external_uris) {
  auto e = std::make_shared<PyExamples>();
  Warnings warnings;
  {
    py::gil_scoped_release release;
    Check(LoadExamples(path, "", &e->loaded, &warnings, Uris(allow_external_uris)));
  }
  e->rig = std::make_shared<PyRig>();
  e->rig->rig = e->loaded.rig;
  e->rig->asset = e->loaded.asset;
  e->rig->skinned_mesh = e->loaded.skinned_mesh;
  e->rig->path = e->loaded.manifest.path;
  e->rig->warnings = warnings;
  return e;
}

// ---------------------------------------------------------------------------

struct PyFitResult {
  FitJobResult result;
  FitJobOptions options;
  std::shared_ptr<PyExamples> input;
  nlohmann::json report;
};

// The keywords of fit() that are not fit options.
bool PythonOnlyKeyword(const std::string& key) {
  return key == "format" || key == "progress" || key == "holdout" || key == "names" || key == "poses_are";
}

// **options -> FitJobOptions by the option table; messages name the keyword.
// *helpers_mode: the helpers option as given (the report's helpers.mode).
FitJobOptions OptionsFromKwargs(const py::kwargs& kw, py::object* progress_fn, std::string* helpers_mode) {
  std::vector<std::pair<std::string, OptionValue>> values;
  FitJobOptions o;
  for (auto item : kw) {
    const std::string key = py::cast<std::string>(item.first);
    py::handle v = item.second;
    if (key == "format") {
      const std::string f = py::isinstance<py::str>(v) ? py::cast<std::string>(v) : "";
      if (f != "glb" && f != "gltf") BadArgument("format: expected 'glb' or 'gltf', got " + py::cast<std::string>(py::repr(v)));
      o.binary = f == "glb";
    } else if (key == "progress") {
      if (!v.is_none() && !PyCallable_Check(v.ptr())) BadArgument("progress: expected a callable(stage, fraction)");
      *progress_fn = py::reinterpret_borrow<py::object>(v);
    } else if (!PythonOnlyKeyword(key)) {
      values.emplace_back(key, ValueFromPython(v));
    }
  }
  const std::string error = FitOptionTable().Apply(values, [](const std::string& key) { return key; }, &o);
  if (!error.empty()) {
    // An unknown keyword: the list names the Python-only ones too.
    const bool unknown = error.rfind("unknown option", 0) == 0;
    BadArgument(unknown ? error.substr(0, error.size() - 1) + ", format, progress, holdout, names, poses_are)" : error);
  }
  *helpers_mode = FitOptionTable().GivenText(values, "helpers", "none");
  return o;
}

// Runs the fit with the GIL released; the progress callback (if any) and
// Ctrl-C can cancel it.
std::shared_ptr<PyFitResult> RunFit(std::shared_ptr<PyExamples> input, FitJobOptions o, py::object progress_fn,
                                    const std::string& helpers_mode) {
  auto r = std::make_shared<PyFitResult>();
  r->input = input;
  std::atomic<bool> interrupted{false};
  py::object error;  // an exception the callback raised
  o.progress = [&](const std::string& stage, double fraction) {
    py::gil_scoped_acquire acquire;
    if (PyErr_CheckSignals() != 0) {
      interrupted = true;
      PyErr_Clear();
      return false;
    }
    if (progress_fn.is_none()) return true;
    try {
      py::object ret = progress_fn(stage, fraction);
      return ret.is_none() || py::cast<bool>(ret);
    } catch (py::error_already_set& e) {
      error = e.value();
      return false;
    }
  };
  Status s;
  {
    py::gil_scoped_release release;
    s = RunFitJob(input->loaded, o, &r->result);
  }
  o.progress = nullptr;
  if (interrupted) {
    PyErr_SetNone(PyExc_KeyboardInterrupt);
    throw py::error_already_set();
  }
  if (error) {
    PyErr_SetObject(reinterpret_cast<PyObject*>(Py_TYPE(error.ptr())), error.ptr());
    throw py::error_already_set();
  }
  Check(s);
  r->options = o;
  ReportContext context;
  context.manifest = input->loaded.manifest.path;
  context.helpers_mode = helpers_mode;
  context.load_warnings = input->rig->warnings;
  r->report = FitReportJson(r->result, o, input->loaded, context);
  return r;
}

std::shared_ptr<PyFitResult> FitManifest(const std::string& path, py::kwargs kw) {
  bool allow = false;
  if (kw.contains("allow_external_uris")) {
    allow = py::cast<bool>(kw["allow_external_uris"]);
    PyDict_DelItemString(kw.ptr(), "allow_external_uris");
  }
  py::object progress = py::none();
  std::string helpers_mode;
  FitJobOptions o = OptionsFromKwargs(kw, &progress, &helpers_mode);
  return RunFit(LoadManifest(path, allow), o, progress, helpers_mode);
}

// fit(rig, poses, targets, poses_are="local", holdout=None, names=None, **options).
std::shared_ptr<PyFitResult> FitArrays(std::shared_ptr<PyRig> rig, py::handle poses_in, py::handle targets_in,
                                       py::kwargs kw) {
  py::object progress = py::none();
  std::string helpers_mode;
  FitJobOptions o = OptionsFromKwargs(kw, &progress, &helpers_mode);
  const Skeleton& sk = rig->rig.skeleton;
  const int j_count = sk.size();
  const int v_count = rig->rig.mesh.vertex_count();
  const Array poses = Expect(poses_in, "poses", {-1, j_count, 4, 4});
  const py::ssize_t e_count = poses.shape(0);
  if (e_count == 0) BadArgument("poses: no examples");
  const Array targets = Expect(targets_in, "targets", {e_count, v_count, 3});
  const std::string poses_are = kw.contains("poses_are") ? py::cast<std::string>(kw["poses_are"]) : "local";
  IsGlobalSpace(poses_are, "poses_are");
  std::vector<std::string> names;
  if (kw.contains("names") && !kw["names"].is_none()) names = py::cast<std::vector<std::string>>(kw["names"]);
  if (!names.empty() && static_cast<py::ssize_t>(names.size()) != e_count) {
    BadArgument("names: " + std::to_string(names.size()) + " names for " + std::to_string(e_count) + " examples");
  }
  std::vector<char> held(e_count, 0);
  if (kw.contains("holdout") && !kw["holdout"].is_none()) {
    for (auto h : kw["holdout"]) {
      const int i = py::cast<int>(h);
      if (i < 0 || i >= e_count) BadArgument("holdout: index " + std::to_string(i) + " is not an example");
      held[i] = 1;
    }
  }
  auto input = std::make_shared<PyExamples>();
  input->rig = rig;
  LoadedExamples& le = input->loaded;
  le.rig = rig->rig;
  le.asset = rig->asset;
  le.skinned_mesh = rig->skinned_mesh;
  le.manifest.rig_gltf = rig->path;
  std::vector<int> order;
  for (int pass = 0; pass < 2; ++pass)
    for (py::ssize_t e = 0; e < e_count; ++e)
      if (held[e] == pass) order.push_back(static_cast<int>(e));
  ExampleSet& ex = le.examples;
  ex.targets.resize(3 * e_count, v_count);
  for (size_t i = 0; i < order.size(); ++i) {
    const int e = order[i];
    Example x;
    x.name = names.empty() ? "example" + std::to_string(e) : names[e];
    x.holdout = held[e];
    std::vector<Eigen::Affine3d> m = ArrayToAffines(poses, static_cast<size_t>(e) * j_count, j_count);
    x.pose = RestPose(sk);
    for (int j = 0; j < j_count; ++j) {
      Eigen::Affine3d local = m[j];
      if (poses_are == "global" && sk.parents[j] >= 0) local = m[sk.parents[j]].inverse() * m[j];
      x.pose.local[j] = MatrixToTrs(local.matrix());
    }
    ex.examples.push_back(x);
    const double* t = targets.data() + static_cast<size_t>(e) * v_count * 3;
    for (int v = 0; v < v_count; ++v)
      for (int c = 0; c < 3; ++c) ex.targets(3 * i + c, v) = t[3 * v + c];
    le.manifest_index.push_back(e);
  }
  ex.training = static_cast<int>(std::count(held.begin(), held.end(), 0));
  if (ex.training == 0) BadArgument("holdout: no training example left");
  return RunFit(input, o, progress, helpers_mode);
}

}  // namespace
}  // namespace python_module
}  // namespace skinfit

PYBIND11_MODULE(skinfit, m) {
  using namespace skinfit;
  using namespace skinfit::python_module;
  m.doc() = "skinfit: example-based skin fitting (LBS weights, helper bones, MWE) from numpy arrays";
  g_bad_input = PyErr_NewExceptionWithDoc("skinfit.BadInput", "Malformed or inconsistent input (a file, an argument).",
                                          PyExc_ValueError, nullptr);
  g_fit_failed = PyErr_NewExceptionWithDoc("skinfit.FitFailed", "The solver could not produce a result.",
                                           PyExc_RuntimeError, nullptr);
  g_cancelled = PyErr_NewExceptionWithDoc("skinfit.Cancelled", "The progress callback stopped the fit.",
                                          PyExc_RuntimeError, nullptr);
  m.attr("__version__") = Version();
  m.attr("BadInput") = py::handle(g_bad_input);
  m.attr("FitFailed") = py::handle(g_fit_failed);
  m.attr("Cancelled") = py::handle(g_cancelled);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const StatusError& e) {
      PyObject* type = e.status.code() == StatusCode::kBadInput    ? g_bad_input
                       : e.status.code() == StatusCode::kCancelled ? g_cancelled
                       : e.status.code() == StatusCode::kFitFailed ? g_fit_failed
                                                                   : PyExc_OSError;
      PyErr_SetString(type, e.status.message().c_str());
    } catch (const py::cast_error& e) {
      // An argument pybind11 could not convert (a Python int beyond C++'s
      // int, a str for a number): the caller's input, not skinfit's failure.
      PyErr_SetString(g_bad_input, (std::string("an argument is of the wrong type or out of range: ") + e.what()).c_str());
    }
  });

  py::class_<PyRig, std::shared_ptr<PyRig>>(m, "Rig", "A skinned rig read from a glTF file.")
      .def_property_readonly("path", [](const PyRig& r) { return r.path; })
      .def_property_readonly("name", [](const PyRig& r) { return r.rig.name; })
      .def_property_readonly(
          "rest_positions", [](const PyRig& r) { return Matrix3XToArray(r.rig.mesh.positions); },
          "(V, 3) float64: bind-space rest positions")
      .def_property_readonly(
          "triangles",
          [](const PyRig& r) {
            const Eigen::Matrix3Xi& t = r.rig.mesh.triangles;
            IntArray out({static_cast<py::ssize_t>(t.cols()), static_cast<py::ssize_t>(3)});
            for (Eigen::Index i = 0; i < t.cols(); ++i)
              for (int c = 0; c < 3; ++c) out.mutable_data()[3 * i + c] = t(c, i);
            return out;
          },
          "(T, 3) int32")
      .def_property_readonly("joint_names", [](const PyRig& r) { return r.rig.skeleton.names; })
      .def_property_readonly(
          "parents",
          [](const PyRig& r) {
            IntArray out(static_cast<py::ssize_t>(r.rig.skeleton.size()));
            for (int j = 0; j < r.rig.skeleton.size(); ++j) out.mutable_data()[j] = r.rig.skeleton.parents[j];
            return out;
          },
          "(J,) int32: parent index, -1 for roots")
      .def_property_readonly(
          "inverse_binds", [](const PyRig& r) { return AffinesToArray(r.rig.skeleton.inverse_bind); },
          "(J, 4, 4) float64")
      .def_property_readonly(
          "rest_local",
          [](const PyRig& r) {
            std::vector<Eigen::Affine3d> m;
            for (const Trs& t : r.rig.skeleton.rest) m.push_back(t.ToAffine());
            return AffinesToArray(m);
          },
          "(J, 4, 4) float64: each joint's rest transform in its parent's space")
      .def_property_readonly(
          "joints", [](const PyRig& r) { return py::object(WeightsToArrays(r.rig.weights)[0]); },
          "(V, K) int32: joint of each weight slot")
      .def_property_readonly(
          "weights", [](const PyRig& r) { return py::object(WeightsToArrays(r.rig.weights)[1]); },
          "(V, K) float64: skin weights (rows sum to 1)")
      .def_property_readonly("clips",
                             [](const PyRig& r) {
                               std::vector<std::string> names;  // none for a BVH + OBJ rig
                               if (r.asset)
                                 for (const GltfClipInfo& c : r.asset->clips) names.push_back(c.name);
                               return names;
                             })
      .def_property_readonly("helpers", [](const PyRig& r) { return HelpersToList(r.rig); })
      .def_property_readonly("warnings", [](const PyRig& r) { return r.warnings; })
      .def("__repr__", [](const PyRig& r) {
        return "<skinfit.Rig '" + r.rig.name + "': " + std::to_string(r.rig.mesh.vertex_count()) + " vertices, " +
               std::to_string(r.rig.skeleton.size()) + " joints>";
      });

  py::class_<PyExamples, std::shared_ptr<PyExamples>>(m, "Examples", "A manifest with everything loaded.")
      .def_property_readonly("rig", [](const PyExamples& e) { return e.rig; })
      .def_property_readonly("names",
                             [](const PyExamples& e) {
                               std::vector<std::string> n;
                               for (const Example& x : e.loaded.examples.examples) n.push_back(x.name);
                               return n;
                             })
      .def_property_readonly(
          "training", [](const PyExamples& e) { return e.loaded.examples.training; },
          "the number of training examples (they come first)")
      .def_property_readonly(
          "holdout",
          [](const PyExamples& e) {
            std::vector<int> idx;
            for (int i = 0; i < e.loaded.examples.size(); ++i)
              if (e.loaded.examples.examples[i].holdout) idx.push_back(i);
            return idx;
          },
          "indices of the held-out examples")
      .def_property_readonly(
          "targets",
          [](const PyExamples& e) {
            const ExampleSet& ex = e.loaded.examples;
            Array out({static_cast<py::ssize_t>(ex.size()), static_cast<py::ssize_t>(ex.vertex_count()),
                       static_cast<py::ssize_t>(3)});
            for (int i = 0; i < ex.size(); ++i)
              for (int v = 0; v < ex.vertex_count(); ++v)
                for (int c = 0; c < 3; ++c)
                  out.mutable_data()[(static_cast<size_t>(i) * ex.vertex_count() + v) * 3 + c] =
                      ex.targets(3 * i + c, v);
            return out;
          },
          "(E, V, 3) float64")
      .def_property_readonly(
          "poses",
          [](const PyExamples& e) {
            std::vector<Pose> poses;
            for (const Example& x : e.loaded.examples.examples) poses.push_back(x.pose);
            return LocalPoseArray(e.loaded.rig, poses);
          },
          "(E, J, 4, 4) float64: local joint matrices of each example's pose");

  py::class_<PyFitResult, std::shared_ptr<PyFitResult>>(m, "FitResult", "What fit() and fit_manifest() return.")
      .def_property_readonly(
          "joints", [](const PyFitResult& r) { return py::object(WeightsToArrays(r.result.stored.weights)[0]); },
          "(V, K) int32: the fitted weights' joints (as written to the glTF)")
      .def_property_readonly(
          "weights", [](const PyFitResult& r) { return py::object(WeightsToArrays(r.result.stored.weights)[1]); },
          "(V, K) float64: the fitted weights (as written to the glTF)")
      .def_property_readonly("joint_names", [](const PyFitResult& r) { return r.result.fitted.skeleton.names; })
      .def_property_readonly("helpers", [](const PyFitResult& r) { return HelpersToList(r.result.fitted); })
      .def_property_readonly("has_mwe", [](const PyFitResult& r) { return !r.result.fitted.mwe.empty(); })
      .def_property_readonly(
          "report", [](const PyFitResult& r) { return JsonToPython(r.report); },
          "the same dict as `skinfit fit --report`")
      .def_property_readonly("metrics",
                             [](const PyFitResult& r) {
                               return JsonToPython(r.report.contains("fitted") ? r.report["fitted"] : nlohmann::json());
                             })
      .def_property_readonly(
          "gltf", [](const PyFitResult& r) { return py::bytes(r.result.gltf); }, "the fitted glTF file's bytes")
      .def(
          "write_gltf",
          [](const PyFitResult& r, const std::string& path) {
            const bool glb = path.size() >= 4 && path.compare(path.size() - 4, 4, ".glb") == 0;
            const bool gltf = path.size() >= 5 && path.compare(path.size() - 5, 5, ".gltf") == 0;
            if (!glb && !gltf) BadArgument("path: must end in .glb or .gltf");
            if (glb != r.options.binary) {
              BadArgument(path + ": the fit made a " + (r.options.binary ? ".glb" : ".gltf") + " (pass format='" +
                          (glb ? "glb" : "gltf") + "' to fit)");
            }
            Check(WriteFileAtomically(path, r.result.gltf));
          },
          py::arg("path"), "writes the fitted glTF (atomically)")
      .def(
          "write_html",
          [](const PyFitResult& r, const std::string& path, const std::string& gltf_path) {
            if (!IsHtmlFile(path)) BadArgument("path: must end in .html");
            std::string html;
            Check(MakeFitPage(r.result, r.input->loaded, r.report, path,
                              gltf_path.empty() ? "fitted.glb" : gltf_path, gltf_path.empty(), &html));
            Check(WriteFileAtomically(path, html));
          },
          py::arg("path"), py::arg("gltf_path") = "",
          "writes the fit's HTML report (as `skinfit fit --html`), atomically: the page links to gltf_path "
          "(where write_gltf wrote it), or embeds the fitted glTF when it is not given");

  m.def("load_rig", &LoadRig, py::arg("path"), py::arg("mesh") = "", py::arg("allow_external_uris") = false,
        "Reads a skinned glTF (.glb / .gltf); its buffers and images must lie in its folder unless "
        "allow_external_uris.");
  m.def("load_manifest", &LoadManifest, py::arg("path"), py::arg("allow_external_uris") = false,
        "Reads a manifest with its rig, poses and targets.");
  m.def("pose", &PoseMatrices, py::arg("rig"), py::arg("clip") = py::none(), py::arg("time") = 0.0,
        py::arg("space") = "local",
        "Joint matrices (J, 4, 4) of a clip (name or index) at a time; clip=None: the rest pose. space: 'local' "
        "(each joint in its parent's frame: what fit() and skin() take by default) or 'global'.");
  m.def("skin", &Skin, py::arg("rig"), py::arg("matrices"), py::arg("deformer") = "lbs", py::arg("space") = "local",
        "Skinned positions (V, 3) for joint matrices (J, 4, 4), local (default) or space='global'. rig: a "
        "skinfit.Rig, or a dict with rest (V, 3), joints (V, K), weights (V, K) and optionally inverse_binds "
        "(J, 4, 4), which takes global matrices only. deformer: 'lbs' or 'dqs'.");
  m.def("fit", &FitArrays, py::arg("rig"), py::arg("poses"), py::arg("targets"),
        "The whole fit on arrays: poses (E, J, 4, 4) local joint matrices (poses_are='global' for global ones), "
        "targets (E, V, 3); holdout=[indices], names=[...]; every `skinfit fit` option as a keyword (k, smooth, "
        "prior_strength, prior_threshold, helpers, mode, threads, weights_format, rom, ...); progress=callable(stage, "
        "fraction) returning False cancels. Returns a FitResult.");
  m.def("fit_manifest", &FitManifest, py::arg("path"), "The whole fit of a manifest; options as for fit().");
  static const std::string synth_doc = KeywordDoc(
      "An example set with a known answer from a skinned glTF rig, as `skinfit synth` makes it, without files: "
      "a dict of names, poses (E, J, 4, 4 local), targets (E, V, 3), holdout (indices), the known answer "
      "(truth_joint_names, truth_joints / truth_weights (V, K), truth_helpers), noise_sigma and the manifest "
      "(a dict).",
      SynthOptionTable());
  m.def("synth", &Synth, py::arg("rig"), synth_doc.c_str());
  // decompose's keywords and their defaults are its option table's.
  static const std::string decompose_doc = KeywordDoc(
      "Bones and LBS weights that play a mesh sequence, as `skinfit decompose` finds them, without files: rest "
      "(V, 3), frames (F, V, 3); triangles (T, 3) for smoothing, holdout (frame indices), names, fps (24), "
      "format ('glb' or 'gltf'); a dict of joint_names, joints / weights (V, K), inverse_binds (N+1, 4, 4), "
      "matrices (F, N+1, 4, 4: every joint's global matrix per frame, the input's order), gltf (the file's "
      "bytes) and report. skeleton=True: `decompose --skeleton`, a skeleton made of the bones (joints at their "
      "pivots, a hierarchy, fit's weights): the dict then has its joint_names and parents, joints / weights, "
      "inverse_binds (N, 4, 4) and matrices (F, N, 4, 4).",
      DecomposeOptionTable());
  m.def("decompose", &DecomposeArrays, py::arg("rest"), py::arg("frames"), decompose_doc.c_str());
  static const std::string bind_doc = KeywordDoc(
      "Initial weights from the skeleton and rest mesh alone (heat diffusion), as `skinfit bind` makes them, "
      "without files: format ('glb' or 'gltf'); a dict of joints / weights (V, K), gltf (the file's bytes) and "
      "report.",
      BindOptionTable());
  m.def("bind", &Bind, py::arg("rig"), bind_doc.c_str());
  static const std::string rig_doc = KeywordDoc(
      "Automatic rigging, as `skinfit rig` makes it, without files: positions (V, 3) and triangles (T, 3) of a "
      "closed mesh of one piece, template ('biped', 'quadruped' or a skinned glTF's path), format ('glb' or "
      "'gltf'); a dict of names, parents, positions (J, 3: the embedded joints), joints / weights (V, K), gltf "
      "(the file's bytes), report and warnings.",
      RigOptionTable());
  m.def("rig", &RigArrays, py::arg("positions"), py::arg("triangles"), py::arg("template") = "biped",
        rig_doc.c_str());
}
