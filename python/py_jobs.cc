// skinfit.synth() and skinfit.bind(): the library's jobs on arrays.
#include <pybind11/stl.h>

#include "io/gltf_writer.h"
#include "io/manifest.h"
#include "pipeline/bind_job.h"
#include "pipeline/synth_job.h"
#include "python/py_common.h"

namespace skinfit {
namespace python_module {


// synth(rig, clip=, count=, ...): the example set with its known answer, as
// arrays (pipeline/synth_job.h); nothing is written.
py::dict Synth(const PyRig& r, const std::string& clip, int count, const std::vector<std::string>& holdout_clips,
               const std::string& bvh, const std::string& frames, int random, double max_angle, uint64_t seed,
               const std::string& deform, const std::string& helper_joint, double noise, int holdout_every) {
  if (!r.asset) BadArgument(r.path + ": synth takes a skinned glTF rig (its weights are the known answer)");
  SynthJobOptions o;
  o.clip = clip;
  o.count = count;
  o.holdout_clips = holdout_clips;
  o.bvh = bvh;
  o.frames = frames;
  o.random = random;
  o.max_angle = max_angle;
  o.seed = seed;
  o.deform = deform;
  o.helper_joint = helper_joint;
  o.noise = noise;
  o.holdout_every = holdout_every;
  std::string error;
  if (!o.IsValid(&error)) BadArgument(error);
  SynthJobResult result;
  Status s;
  {
    py::gil_scoped_release release;
    s = RunSynthJob(*r.asset, r.skinned_mesh, r.path, r.path, bvh, o, &result);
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

// bind(rig, max_influences=4, heat=1.0, ...): heat-diffusion weights and the
// glTF that holds them (pipeline/bind_job.h); nothing is written.
py::dict Bind(const PyRig& r, int max_influences, double heat, const std::string& weights_format,
              const std::string& format) {
  BindJobOptions o;
  o.bind.max_influences = max_influences;
  o.bind.heat = heat;
  if (!ParseWeightsFormat(weights_format, &o.write.weights_format)) {
    BadArgument("weights_format: expected 'float', 'u16' or 'u8', got '" + weights_format + "'");
  }
  if (format != "glb" && format != "gltf") BadArgument("format: expected 'glb' or 'gltf', got '" + format + "'");
  o.binary = format == "glb";
  std::string error;
  if (!o.IsValid(&error)) BadArgument(error);
  BindJobResult result;
  Status s;
  {
    py::gil_scoped_release release;
    s = RunBindJob(r.rig, r.asset.get(), r.skinned_mesh, o, &result);
  }
  Check(result.bound ? s : s.WithPrefix(r.path));
  const py::tuple w = WeightsToArrays(result.weights);
  py::dict out;
  out["joints"] = w[0];
  out["weights"] = w[1];
  out["gltf"] = py::bytes(result.gltf);
  out["report"] = JsonToPython(BindReportJson(result, o, r.path, ""));
  out["warnings"] = result.warnings;
  return out;
}

}  // namespace python_module
}  // namespace skinfit
