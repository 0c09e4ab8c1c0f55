// What a file is, by its name: the one rule (case-insensitive extension) that
// every command and reader uses to tell glTF, FBX, Collada, BVH, OBJ and JSON
// files apart.
#ifndef SKINFIT_IO_FILE_KIND_H_
#define SKINFIT_IO_FILE_KIND_H_

#include <string>

namespace skinfit {

enum class FileKind {
  kGltfText,    // .gltf
  kGltfBinary,  // .glb
  kBvh,         // .bvh
  kObj,         // .obj
  kJson,        // .json
  kNpy,         // .npy
  kFbx,         // .fbx (read through assimp)
  kCollada,     // .dae (read through assimp)
  kHtml,        // .html, .htm (written only: the HTML report)
  kUnknown,
};

// The kind of `path` by its extension, ignoring case ("A.GLB" is kGltfBinary).
FileKind KindOfFile(const std::string& path);

// kGltfText or kGltfBinary.
bool IsGltfFile(const std::string& path);

// A rig file the rig readers take: glTF, FBX or Collada (io/assimp_reader.h).
bool IsRigFile(const std::string& path);

// .html or .htm.
bool IsHtmlFile(const std::string& path);

}  // namespace skinfit

#endif  // SKINFIT_IO_FILE_KIND_H_
