// The JSON layouts of the reference outputs (fixtures/reference/README): posed
// skinned positions per glTF primitive, and BVH joint world positions. `skinfit
// pose` writes them so that its output can be diffed with the three.js and
// Blender files.
#ifndef SKINFIT_IO_REFERENCE_JSON_H_
#define SKINFIT_IO_REFERENCE_JSON_H_

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "model/status.h"

namespace skinfit {

// World positions of one glTF primitive at one time.
struct PosedPart {
  std::string name;
  int gltf_node = -1;
  int gltf_mesh = -1;
  int gltf_primitive = -1;
  Eigen::Matrix3Xd positions;  // 3 x vertex count
};

struct PosedSample {
  double t = 0;
  std::vector<PosedPart> meshes;
};

// {"source", "generator", "clip": {index, name, duration} | null,
//  "samples": [{"t", "meshes": [{name, gltf_node, gltf_mesh, gltf_primitive,
//  vertex_count, positions}]}]}. clip_index < 0 writes "clip": null.
nlohmann::json SkinSamplesJson(const std::string& source, int clip_index, const std::string& clip_name, double duration,
                               const std::vector<PosedSample>& samples);

struct JointFrame {
  int frame = 0;
  double t = 0;
  Eigen::Matrix3Xd positions;  // 3 x joint count
};

struct JointInfo {
  std::string name;
  int parent = -1;
  bool endsite = false;
};

// {"source", "generator", "frame_time", "frame_count", "joints": [{name, parent,
// endsite}], "frames": [{"frame", "t", "positions"}]}
nlohmann::json JointFramesJson(const std::string& source, double frame_time, int frame_count,
                               const std::vector<JointInfo>& joints, const std::vector<JointFrame>& frames);

// Parsed back (for tests): samples of a skin file, by (node, mesh, primitive).
Status ParseSkinSamplesJson(const std::string& text, const std::string& name, std::vector<PosedSample>* samples);

// Parsed back (for tests): joints and frames of a BVH joint file. Null
// positions become NaN.
Status ParseJointFramesJson(const std::string& text, const std::string& name, std::vector<JointInfo>* joints,
                            std::vector<JointFrame>* frames);

}  // namespace skinfit

#endif  // SKINFIT_IO_REFERENCE_JSON_H_
