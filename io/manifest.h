// The examples manifest (JSON, version 1; docs/architecture.md "File formats"): which
// rig, which poses, which target meshes, which examples are held out.
#ifndef SKINFIT_IO_MANIFEST_H_
#define SKINFIT_IO_MANIFEST_H_

#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "io/bvh_reader.h"
#include "io/gltf_reader.h"
#include "io/target_space.h"
#include "io/uri_rule.h"
#include "model/example_set.h"
#include "model/rig.h"
#include "model/status.h"

namespace skinfit {

// An explicit local transform for one joint; absent parts keep the rest value.
struct JointOverride {
  std::optional<Eigen::Quaterniond> rotation;  // (x, y, z, w) in the file
  std::optional<Eigen::Vector3d> translation;
  std::optional<Eigen::Vector3d> scale;
};

struct ManifestExample {
  std::string name;
  std::string pose_source;  // path as written (relative to the manifest); "" = the manifest's
  std::string clip;         // glTF pose source: name or index ("" when not a clip pose)
  double time = 0;
  // 0-based frame (-1 when not a frame pose): of a BVH pose source, or of a
  // glTF one's clip (`clip`, default the first) at `fps` frames per second
  // (0 = the manifest's fps).
  int frame = -1;
  double fps = 0;
  std::map<std::string, JointOverride> pose;  // explicit pose (when neither clip nor frame)
  std::string target;                         // OBJ, glTF or .npy path as written ("" with `morph`: the rig's file)
  std::string target_object;                  // the object or mesh node to read ("" = the manifest's)
  // A morph target (blend shape) of the rig's mesh, by name or index: the
  // target is the mesh with it at full weight, posed by the rig's own skin.
  std::string morph;
  // A .npy target holding several (shape (N, V, 3)): which one, 0-based
  // (-1 when not given).
  long long target_index = -1;
  double weight = 1.0;
};

// Which examples are held out: by name, every N-th, a seeded random
// fraction, every example posed from one of the listed clips (a whole motion
// the fit never sees), or every example whose name matches a shell-style
// pattern ("walk_*", "run_??").
struct HoldoutRule {
  enum class Kind { kNone, kNames, kEvery, kFraction, kClips, kPattern } kind = Kind::kNone;
  std::vector<std::string> names;
  std::vector<std::string> clips;  // kClips: clip names or indices, as examples write them
  std::string pattern;             // kPattern: fnmatch(3) pattern on example names
  int every = 0;
  double fraction = 0;
  unsigned seed = 0;
};

struct Manifest {
  std::string path;  // of the manifest file
  std::string dir;   // its folder, for relative paths
  // The rig: a glTF file, or a BVH skeleton with an OBJ rest mesh.
  std::string rig_gltf;
  std::string rig_skeleton, rig_mesh;
  std::string mesh;         // skinned mesh node name or index ("" = the only one)
  std::string pose_source;  // default pose source
  double fps = 24;          // frames per second of glTF frame poses ("fps"; default 24)
  // The object of multi-object target OBJs ("" = the one named like the
  // rig's mesh, else the only one with the rig's vertex count).
  std::string target_object;
  // The rest mesh of the targets' topology (OBJ or glTF), when it is not the rig's
  // (welded seams, another vertex order): targets map onto the rig's
  // vertices by rest position (io/target_map.h).
  std::string target_rest;
  // A known difference between the targets' space and the rig's
  // ("target_space": {"axes": [...], "scale": s}); applied to every target.
  TargetSpace target_space;
  std::vector<ManifestExample> examples;
  HoldoutRule holdout;
  // Explicit helper bones to fit (io/helper_json.h), as written.
  nlohmann::json helpers = nlohmann::json::array();

  // `relative` resolved against the manifest's folder (absolute paths kept).
  std::string Resolve(const std::string& relative) const;
};

// Parses and checks a manifest (structure and field types, unique example
// names, one pose kind per example, positive weights, a valid holdout rule).
// Errors name the file and the field or example (and the line for JSON syntax).
Status ParseManifest(const std::string& text, const std::string& path, Manifest* manifest);

// Every file a manifest reads (rig, pose sources, targets, target rest
// mesh), resolved, each once; a glTF's external buffers and images are
// listed by GltfReferencedFiles (io/uri_rule.h).
std::vector<std::string> ManifestInputFiles(const Manifest& manifest);

// The manifest as JSON (for `skinfit synth`).
nlohmann::json ManifestToJson(const Manifest& manifest);

}  // namespace skinfit

#endif  // SKINFIT_IO_MANIFEST_H_
