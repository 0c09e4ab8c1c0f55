// Reading a mesh sequence (`skinfit decompose`): the rest mesh and every
// frame's positions on its vertices, checked as a manifest's targets are.
#ifndef SKINFIT_IO_SEQUENCE_H_
#define SKINFIT_IO_SEQUENCE_H_

#include <string>
#include <vector>

#include "io/manifest.h"
#include "model/example_set.h"
#include "model/mesh.h"
#include "model/status.h"
#include "model/work_limits.h"

namespace skinfit {

// A mesh sequence (`skinfit decompose`; docs/reference.md "Sequence"): the
// rest mesh and frames whose targets are read as a manifest's (OBJ, glTF,
// FBX or .npy, target_rest, target_space, holdout).
struct SequenceFile {
  std::string rest;         // OBJ, glTF / FBX / Collada (a skinned mesh or mesh node), or .npy
  std::string rest_object;  // which object, mesh node or skinned mesh ("" = the only one)
  // The frames as a manifest's examples (no poses), with the file's path
  // and folder, fps, holdout, target_object, target_rest and target_space.
  Manifest frames;
};

// Parses and checks a sequence file; errors name the file and the field or
// frame (and the line for JSON syntax).
Status ParseSequence(const std::string& text, const std::string& path, SequenceFile* out);

struct LoadedSequence {
  SequenceFile file;
  // The rest mesh in world space (a skinned glTF's mesh at its rest pose);
  // no triangles when it came from a .npy or a glTF mesh node without them.
  Mesh rest;
  std::string name;  // of the rest mesh: its object or rig ("mesh" when it has none)
  // The frames' targets (poses unused), training first, then held out.
  ExampleSet frames;
  // Per frame of `frames`, its index in the file's list (the animation's
  // order: frame i is keyed at i / fps).
  std::vector<int> order;
  double fps = 24;
};

// Reads the sequence file, its rest mesh and every frame's target. Errors
// name the file and the field or frame; the rules for external files are
// the manifest's (io/uri_rule.h). A sequence of more than max_vertex_frames
// frames x vertices is refused before its frames are read
// (model/work_limits.h); memory that runs out while they are read is
// FitFailed naming the stage.
Status LoadSequence(const std::string& path, LoadedSequence* out, Warnings* warnings,
                    ExternalUris uris = ExternalUris::kInsideAssetFolder,
                    long long max_vertex_frames = kDefaultMaxVertexFrames);

// The rest mesh of a sequence file (its "rest" and "rest_object").
Status LoadRestMesh(const SequenceFile& file, Mesh* rest, std::string* name, Warnings* warnings, ExternalUris uris);

}  // namespace skinfit

#endif  // SKINFIT_IO_SEQUENCE_H_
