// skinfit.synth(), skinfit.bind() and skinfit.decompose(): the library's jobs on arrays.
#include <pybind11/stl.h>

#include <functional>
#include <limits>
#include <map>

#include "io/gltf_writer.h"
#include "io/load_examples.h"
#include "io/manifest.h"
#include "io/messages.h"
#include "pipeline/bind_job.h"
#include "pipeline/decompose_job.h"
#include "pipeline/decompose_options.h"
#include "pipeline/decompose_skeleton_job.h"
#include "pipeline/rig_job.h"
#include "pipeline/synth_job.h"
#include "python/py_common.h"

namespace skinfit {
namespace python_module {


// synth(rig, **options): the example set with its known answer, as arrays
// (pipeline/synth_job.h); nothing is written.
py::dict Synth(const PyRig& r, const py::kwargs& kw) {
  if (!r.asset) BadArgument(r.path + ": synth takes a skinned glTF rig (its weights are the known answer)");
  SynthJobOptions o;
  ApplyKeywords(kw, SynthOptionTable(), {}, &o);
  const std::string bvh = o.bvh;
  SynthJobResult result;
  Status s;
  {
    py::gil_scoped_release release;
    s = RunSynthJob(r.Source(), r.path, bvh, o, &result);
  }
  Check(s);
  const Rig& rig = r.rig;
  const py::ssize_t e_count = static_cast<py::ssize_t>(result.targets.size());
  const py::ssize_t v_count = rig.mesh.vertex_count();
  Array targets({e_count, v_count, static_cast<py::ssize_t>(3)});
  for (py::ssize_t e = 0; e < e_count; ++e)
    for (py::ssize_t v = 0; v < v_count; ++v)
      for (int c = 0; c < 3; ++c) targets.mutable_data()[(e * v_count + v) * 3 + c] = result.targets[e](c, v);
  // The held-out examples by the manifest's rule (LoadExamples' own).
  std::vector<int> holdout;
  std::vector<char> held;
  Check(HeldOut(result.manifest, r.asset.get(), r.path, &held));
  for (py::ssize_t e = 0; e < e_count; ++e)
    if (held[e]) holdout.push_back(static_cast<int>(e));
  std::vector<std::string> names;
  for (const ManifestExample& me : result.manifest.examples) names.push_back(me.name);
  const py::tuple truth = WeightsToArrays(result.truth.weights);
  py::dict out;
  out["names"] = names;
  out["poses"] = LocalPoseArray(rig, result.poses);
  out["targets"] = targets;
  out["holdout"] = holdout;
  out["truth_joint_names"] = result.truth.skeleton.names;
  out["truth_joints"] = truth[0];
  out["truth_weights"] = truth[1];
  out["truth_helpers"] = HelpersToList(result.truth);
  out["noise_sigma"] = result.noise_sigma;
  out["manifest"] = JsonToPython(result.ManifestJson());
  out["warnings"] = result.warnings;
  return out;
}

// bind(rig, **options): heat-diffusion weights and the glTF that holds them
// (pipeline/bind_job.h); nothing is written.
py::dict Bind(const PyRig& r, const py::kwargs& kw) {
  BindJobOptions o;
  ApplyKeywords(kw, BindOptionTable(), {"format"}, &o);
  const std::string format = kw.contains("format") ? py::cast<std::string>(kw["format"]) : "glb";
  if (format != "glb" && format != "gltf") BadArgument("format: expected 'glb' or 'gltf', got '" + format + "'");
  o.binary = format == "glb";
  RigSource source = r.Source();
  if (!r.asset) Check(RigSource::FromRig(r.rig, r.path, &source));
  BindJobResult result;
  Status s;
  {
    py::gil_scoped_release release;
    s = RunBindJob(source, o, &result);
  }
  Check(result.bound ? s : s.WithPrefix(r.path));
  const py::tuple w = WeightsToArrays(result.weights);
  py::dict out;
  out["joints"] = w[0];
  out["weights"] = w[1];
  out["gltf"] = py::bytes(result.gltf);
  ReportContext context;
  context.manifest = r.path;
  out["report"] = JsonToPython(BindReportJson(result, o, context));
  out["warnings"] = result.warnings;
  return out;
}

// rig(positions, triangles, template=..., **options): `skinfit rig` on
// arrays (pipeline/rig_job.h); nothing is written.
py::dict RigArrays(py::handle positions_in, py::handle triangles_in, const std::string& template_spec,
                   const py::kwargs& kw) {
  const std::string format = kw.contains("format") ? py::cast<std::string>(kw["format"]) : "glb";
  if (format != "glb" && format != "gltf") BadArgument("format: expected 'glb' or 'gltf', got '" + format + "'");
  RigJobOptions o;
  ApplyKeywords(kw, RigOptionTable(), {"format"}, &o);
  o.bind.binary = format == "glb";
  const Array positions = Expect(positions_in, "positions", {-1, 3});
  const py::ssize_t v_count = positions.shape(0);
  std::vector<py::ssize_t> shape;
  const std::vector<int> t = ExpectIndices(triangles_in, "triangles", {-1, 3}, v_count, &shape);
  Mesh mesh;
  mesh.positions.resize(3, v_count);
  for (py::ssize_t v = 0; v < v_count; ++v)
    for (int c = 0; c < 3; ++c) mesh.positions(c, v) = positions.data()[v * 3 + c];
  mesh.triangles.resize(3, shape[0]);
  for (py::ssize_t i = 0; i < shape[0]; ++i)
    for (int c = 0; c < 3; ++c) mesh.triangles(c, i) = t[i * 3 + c];
  Check(mesh.Validate());
  RigTemplate tmpl;
  Warnings warnings;
  Check(ResolveTemplate(template_spec, o, ExternalUris::kInsideAssetFolder, &tmpl, &warnings));
  RigJobResult result;
  Status s;
  {
    py::gil_scoped_release release;
    s = RunRigJob(mesh, tmpl, o, tmpl.name, &result);
  }
  Check(s.WithPrefix("<arrays>"));
  const Eigen::Matrix3Xd p = JointPositions(result.skeleton);
  Array joints({static_cast<py::ssize_t>(p.cols()), py::ssize_t{3}});
  for (int j = 0; j < p.cols(); ++j)
    for (int c = 0; c < 3; ++c) joints.mutable_data()[3 * j + c] = p(c, j);
  const py::tuple w = WeightsToArrays(result.bind.weights);
  py::dict out;
  out["names"] = result.skeleton.names;
  out["parents"] = result.skeleton.parents;
  out["positions"] = joints;
  out["joints"] = w[0];
  out["weights"] = w[1];
  out["gltf"] = py::bytes(result.bind.gltf);
  ReportContext context;
  context.manifest = "<arrays>";
  out["report"] = JsonToPython(RigReportJson(result, o, context, template_spec));
  for (const std::string& warning : result.bind.warnings) warnings.push_back(warning);
  out["warnings"] = warnings;
  return out;
}

const std::vector<std::string>& DecomposePythonKeywords() {
  static const std::vector<std::string> names = {"triangles", "holdout", "names", "fps", "format", "skeleton"};
  return names;
}

// Per frame in the input's order, every joint's global matrix: (F, J, 4, 4).
Array FrameMatrices(const Skeleton& skeleton, const LoadedSequence& in, const std::function<const Pose&(int)>& pose) {
  const py::ssize_t f_count = in.frames.size();
  std::vector<int> slot(f_count);
  for (py::ssize_t i = 0; i < f_count; ++i) slot[in.order[i]] = static_cast<int>(i);
  std::vector<Eigen::Affine3d> all;
  for (py::ssize_t f = 0; f < f_count; ++f) {
    std::vector<Eigen::Affine3d> g;
    ComputeGlobalTransforms(skeleton, pose(slot[f]), &g);
    all.insert(all.end(), g.begin(), g.end());
  }
  Array matrices = AffinesToArray(all);
  matrices.resize({f_count, static_cast<py::ssize_t>(skeleton.size()), static_cast<py::ssize_t>(4),
                   static_cast<py::ssize_t>(4)});
  return matrices;
}

// decompose(..., skeleton=True): `skinfit decompose --skeleton` on arrays.
py::dict DecomposeSkeletonArrays(const LoadedSequence& in, const DecomposeJobOptions& flat) {
  DecomposeSkeletonJobOptions o;
  o.flat = flat;
  DecomposeSkeletonJobResult result;
  Status s;
  {
    py::gil_scoped_release release;
    s = RunDecomposeSkeletonJob(in, o, &result);
  }
  Check(s);
  const FitJobResult& fit = result.rigged.fit;
  const Rig& rig = fit.stored;
  py::dict out;
  const py::tuple w = WeightsToArrays(rig.weights);
  out["joint_names"] = rig.skeleton.names;
  out["parents"] = rig.skeleton.parents;
  out["joints"] = w[0];
  out["weights"] = w[1];
  out["inverse_binds"] = AffinesToArray(rig.skeleton.inverse_bind);
  const ExampleSet& posed = result.rigged.input.examples;
  out["matrices"] = FrameMatrices(rig.skeleton, in, [&](int i) -> const Pose& { return posed.examples[i].pose; });
  out["gltf"] = py::bytes(fit.gltf);
  ReportContext context;
  context.manifest = "<arrays>";
  out["report"] = JsonToPython(DecomposeSkeletonReportJson(result, o, in, context));
  return out;
}

// decompose(rest, frames, bones=N, ...): `skinfit decompose` on arrays
// (pipeline/decompose_job.h); with skeleton=True, `decompose --skeleton`
// (pipeline/decompose_skeleton_job.h); nothing is written.
py::dict DecomposeArrays(py::handle rest_in, py::handle frames_in, const py::kwargs& kw) {
  auto keyword = [&](const char* name) { return kw.contains(name) ? py::object(kw[name]) : py::object(py::none()); };
  const py::object triangles_in = keyword("triangles"), holdout_in = keyword("holdout"), names_in = keyword("names");
  const double fps = kw.contains("fps") ? py::cast<double>(kw["fps"]) : 24.0;
  const std::string format = kw.contains("format") ? py::cast<std::string>(kw["format"]) : "glb";
  const Array rest = Expect(rest_in, "rest", {-1, 3});
  const py::ssize_t v_count = rest.shape(0);
  const Array frames = Expect(frames_in, "frames", {-1, v_count, 3});
  const py::ssize_t f_count = frames.shape(0);
  if (f_count < 1) BadArgument("frames: expected at least one frame");
  DecomposeJobOptions o;
  ApplyKeywords(kw, DecomposeOptionTable(), DecomposePythonKeywords(), &o);
  if (format != "glb" && format != "gltf") BadArgument("format: expected 'glb' or 'gltf', got '" + format + "'");
  o.binary = format == "glb";
  if (!(fps > 0)) BadArgument("fps: expected > 0");
  LoadedSequence in;
  in.file.frames.path = "<arrays>";
  in.name = "mesh";
  in.fps = fps;
  in.rest.positions.resize(3, v_count);
  for (py::ssize_t v = 0; v < v_count; ++v)
    for (int c = 0; c < 3; ++c) in.rest.positions(c, v) = rest.data()[v * 3 + c];
  if (!triangles_in.is_none()) {
    std::vector<py::ssize_t> shape;
    const std::vector<int> t = ExpectIndices(triangles_in, "triangles", {-1, 3}, v_count, &shape);
    in.rest.triangles.resize(3, shape[0]);
    for (py::ssize_t i = 0; i < shape[0]; ++i)
      for (int c = 0; c < 3; ++c) in.rest.triangles(c, i) = t[i * 3 + c];
  }
  Check(in.rest.Validate());
  std::vector<char> held(f_count, 0);
  if (!holdout_in.is_none()) {
    for (int h : holdout_in.cast<std::vector<int>>()) {
      if (h < 0 || h >= f_count) BadArgument("holdout: frame " + std::to_string(h) + " is out of range");
      held[h] = 1;
    }
  }
  std::vector<std::string> names;
  if (!names_in.is_none()) names = names_in.cast<std::vector<std::string>>();
  if (!names.empty() && static_cast<py::ssize_t>(names.size()) != f_count) {
    BadArgument("names: " + std::to_string(names.size()) + " names for " + std::to_string(f_count) + " frames");
  }
  std::map<std::string, size_t> first_use;
  for (size_t i = 0; i < names.size(); ++i) {
    const auto [it, fresh] = first_use.emplace(names[i], i);
    if (!fresh) {
      BadArgument("names: frame " + std::to_string(i) + " is named '" + PrintableText(names[i]) + "', as frame " +
                  std::to_string(it->second) + " is: frame names are unique");
    }
  }
  for (int pass = 0; pass < 2; ++pass) {
    for (py::ssize_t f = 0; f < f_count; ++f) {
      if (held[f] != pass) continue;
      in.order.push_back(static_cast<int>(f));
      Example e;
      e.name = names.empty() ? "frame" + std::to_string(f) : names[f];
      e.holdout = pass == 1;
      in.frames.examples.push_back(e);
    }
  }
  in.frames.training = static_cast<int>(std::count(held.begin(), held.end(), 0));
  if (in.frames.training == 0) BadArgument("holdout: every frame is held out");
  in.frames.targets.resize(3 * f_count, v_count);
  for (py::ssize_t i = 0; i < f_count; ++i) {
    const py::ssize_t f = in.order[i];
    for (py::ssize_t v = 0; v < v_count; ++v)
      for (int c = 0; c < 3; ++c) in.frames.targets(3 * i + c, v) = frames.data()[(f * v_count + v) * 3 + c];
  }
  if (kw.contains("skeleton") && py::cast<bool>(kw["skeleton"])) return DecomposeSkeletonArrays(in, o);
  DecomposeJobResult result;
  Status s;
  {
    py::gil_scoped_release release;
    s = RunDecomposeJob(in, o, &result);
  }
  Check(s);
  const Rig& rig = result.decomposition.rig;
  py::dict out;
  const py::tuple w = WeightsToArrays(rig.weights);
  out["joint_names"] = rig.skeleton.names;
  out["joints"] = w[0];
  out["weights"] = w[1];
  out["inverse_binds"] = AffinesToArray(rig.skeleton.inverse_bind);
  out["matrices"] = FrameMatrices(rig.skeleton, in, [&](int i) -> const Pose& { return result.decomposition.poses[i]; });
  out["gltf"] = py::bytes(result.gltf);
  ReportContext context;
  context.manifest = "<arrays>";
  out["report"] = JsonToPython(DecomposeReportJson(result, o, in, context));
  return out;
}

}  // namespace python_module
}  // namespace skinfit
