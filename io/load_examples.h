// Loading a manifest's examples: the rig, every pose and every target read
// and checked (LoadExamples), or a set built in memory (LoadedExamples), and
// which examples the holdout rule holds out.
#ifndef SKINFIT_IO_LOAD_EXAMPLES_H_
#define SKINFIT_IO_LOAD_EXAMPLES_H_

#include <memory>
#include <string>
#include <vector>

#include "io/bvh_reader.h"
#include "io/gltf_reader.h"
#include "io/manifest.h"
#include "io/uri_rule.h"
#include "model/example_set.h"
#include "model/rig.h"
#include "model/status.h"

namespace skinfit {

// A manifest with everything loaded: LoadExamples' result, or one a caller
// builds in memory (the Python module does) for RunFitJob / RunEvalJob.
struct LoadedExamples {
  // Optional: path (the report's), helpers (fitted with the rest), rig_gltf
  // (the report's), holdout (already applied to `examples`).
  Manifest manifest;
  // Required: the rig (its weights are the input weights, if any).
  Rig rig;
  // Optional: the rig's glTF asset, which the fitted file then extends (its
  // materials, animations, other nodes); skinned_mesh is the rig's index in
  // asset->skinned_meshes, with the rig's vertex count.
  std::shared_ptr<GltfAsset> asset;
  int skinned_mesh = -1;
  std::shared_ptr<Bvh> rig_bvh;  // optional: the rig's BVH, when the rig is BVH + OBJ
  // Required: at least one example, training first, then held out; targets
  // 3E x V for the rig's V vertices, finite; poses of the rig's skeleton;
  // weights > 0.
  ExampleSet examples;
  std::vector<int> manifest_index;  // optional: empty or, per example, its index in manifest.examples

  // Checks all of the above (the rig by Rig::Validate); the first problem
  // found, naming the example or the field.
  Status Validate() const;
};

// Per example of `manifest`, whether its holdout rule holds it out (clips
// are matched against `rig_asset`'s, when given, for examples posed from
// the rig's own file). BadInput naming manifest_path when a holdout clip
// poses no example.
Status HeldOut(const Manifest& manifest, const GltfAsset* rig_asset, const std::string& manifest_path,
               std::vector<char>* held_out);

// Reads the manifest, the rig, every pose source and every target. With
// `rig_override` non-empty, that glTF file is the rig instead of the
// manifest's (`skinfit eval --rig FITTED.glb`): poses are resolved against it
// by joint name. Every mismatch (vertex count, unknown joint, missing clip,
// frame or time out of range, duplicate name, bad file) is an error naming the
// example and the file.
//
// Paths in the manifest are the user's own words and are read as written;
// the glTF files they name may reference external files only inside their
// own folders (io/uri_rule.h) unless `uris` is ExternalUris::kAllow.
Status LoadExamples(const std::string& manifest_path, const std::string& rig_override, LoadedExamples* out,
                    Warnings* warnings, ExternalUris uris = ExternalUris::kInsideAssetFolder);

// LoadExamples on a manifest already parsed (manifest.path and dir set) and
// a rig already made, which its examples pose: the frames of a sequence
// (io/sequence.h) are examples at the rest pose of a one-joint rig. Errors
// call an example `item` ("frame").
Status LoadExamplesForRig(const Manifest& manifest, Rig rig, const std::string& item, LoadedExamples* out,
                          Warnings* warnings, ExternalUris uris = ExternalUris::kInsideAssetFolder);

}  // namespace skinfit

#endif  // SKINFIT_IO_LOAD_EXAMPLES_H_
