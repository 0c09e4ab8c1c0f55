// The glTF JSON's own structure, checked before tinygltf reads it: tinygltf
// lets a field of the wrong type or an index out of range pass as if it
// were absent ("scene": 9 reads the first scene, "indices": -3 no indices,
// "translation": "abc" no translation), which would fit another asset than
// the file describes. Errors name the file, the field and what it holds.
#ifndef SKINFIT_IO_GLTF_SCHEMA_H_
#define SKINFIT_IO_GLTF_SCHEMA_H_

#include <string>

#include "model/status.h"

namespace skinfit {

// Checks the fields skinfit reads (scene, scenes[].nodes, nodes[] children,
// mesh, skin, translation, rotation, scale, matrix, weights; meshes[]
// primitives' attributes, indices and targets; skins[] joints,
// inverseBindMatrices and skeleton; accessors[] bufferView, byteOffset and
// count; bufferViews[] buffer, byteOffset and byteLength; animations[]
// channels and samplers; sparse accessors are the reader's): index
// fields must be integers naming an existing element, number arrays must
// be arrays of finite numbers of their length. Text that is not JSON is left
// to tinygltf to refuse.
Status CheckGltfJson(const std::string& json_text, const std::string& name);

}  // namespace skinfit

#endif  // SKINFIT_IO_GLTF_SCHEMA_H_
