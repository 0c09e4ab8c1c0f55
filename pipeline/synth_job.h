// An example set with a known answer, as one library call: a skinned glTF
// rig in; poses (from a clip, BVH frames or random turns), the targets a
// known deformer makes from them, the manifest that describes them and the
// known answer out. Nothing is written: `skinfit synth` writes the files
// (manifest.json, targets/*.obj, truth_weights.json), Python's
// skinfit.synth() returns the arrays.
#ifndef SKINFIT_PIPELINE_SYNTH_JOB_H_
#define SKINFIT_PIPELINE_SYNTH_JOB_H_

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "io/gltf_reader.h"
#include "io/manifest.h"
#include "io/rig_reader.h"
#include "model/pose.h"
#include "model/rig.h"
#include "model/status.h"
#include "pipeline/option_table.h"
#include "solver/stage_summary.h"

namespace skinfit {

struct SynthJobOptions {
  // The poses: exactly one of a clip (name or index; `count` evenly spaced
  // times, and as many of each holdout clip, all held out), BVH frames
  // `frames` ("FIRST:LAST[:STEP]", inclusive) of the file `bvh` (joints matched by name), or
  // `random` poses turning every joint by up to max_angle degrees.
  std::string clip;
  int count = 20;
  std::vector<std::string> holdout_clips;
  std::string bvh;
  std::string frames;
  int random = 0;
  double max_angle = 45;
  // Random poses: these joints and every joint under them turn by up to
  // still_angle degrees only (a narrow motion, like an idle: the legs still
  // while the arms move). Names of the rig's joints.
  std::vector<std::string> still_joints;
  double still_angle = 2;
  uint64_t seed = 1;  // of the random poses and the noise
  // lbs | dqs | twist | bulge (LBS plus a known helper bone) | spread-twist |
  // muscle | arm | own-twist | one-sided-muscle | slide | arm3 (LBS plus
  // deformations no helper models; solver/synthesis.h).
  std::string deform = "lbs";
  std::string helper_joint;  // twist / bulge: the joint; the others: the elbow-like joint ("" = chosen)
  double noise = 0;          // Gaussian noise per coordinate, as a fraction of the bounding-box diagonal
  int holdout_every = 5;     // every N-th example held out (0 = none); not with holdout clips

  // True if the options make sense; otherwise false with *error naming the
  // fields as `name` spells them (default: as here, "holdout_every must
  // be ..."; the command line: "--holdout-every must be ...").
  bool IsValid(std::string* error,
               const std::function<std::string(const std::string& field)>& name = nullptr) const;
};

// synth's options (pipeline/option_table.h): `skinfit synth`'s flags and
// help, Python's synth() keywords and the reference's list come from it.
const OptionTable<SynthJobOptions>& SynthOptionTable();

struct SynthJobResult {
  // The examples as a manifest describes them: names, poses (clip times,
  // BVH frames or joint rotations), targets "targets/NAME.obj", holdout.
  // Its rig is what the caller passed as the rig's path.
  Manifest manifest;
  std::vector<Pose> poses;         // per example, on the rig's skeleton
  std::vector<Eigen::Matrix3Xd> targets;  // per example, the rig's vertices
  Rig truth;                       // the known answer (with its helper for twist / bulge)
  double noise_sigma = 0;          // in scene units
  nlohmann::json synth;            // the manifest's "synth" block (what made the set)
  Warnings warnings;

  // manifest.json's content: the manifest with its "synth" block.
  nlohmann::json ManifestJson() const;
  // truth_weights.json's content: the known answer's joints, weights, helpers.
  nlohmann::json TruthJson(const std::string& deform) const;
};

// Makes the example set of `asset`'s skinned mesh `skinned_mesh`, whose file
// the manifest names as `rig_path` (relative to where the manifest will be).
// bvh_path_in_manifest: how the manifest names options.bvh. Errors name
// options.bvh or `rig_label` (the rig's file, for messages).
Status RunSynthJob(const RigSource& rig, const std::string& rig_path, const std::string& bvh_path_in_manifest,
                   const SynthJobOptions& options, SynthJobResult* result, const ProgressCallback& progress = nullptr);

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_SYNTH_JOB_H_
