#include "io/file_kind.h"

#include <cctype>

namespace skinfit {

FileKind KindOfFile(const std::string& path) {
  const size_t dot = path.find_last_of("./");
  if (dot == std::string::npos || path[dot] != '.') return FileKind::kUnknown;
  std::string ext;
  for (size_t i = dot + 1; i < path.size(); ++i)
    ext += static_cast<char>(std::tolower(static_cast<unsigned char>(path[i])));
  if (ext == "gltf") return FileKind::kGltfText;
  if (ext == "glb") return FileKind::kGltfBinary;
  if (ext == "bvh") return FileKind::kBvh;
  if (ext == "obj") return FileKind::kObj;
  if (ext == "json") return FileKind::kJson;
  if (ext == "npy") return FileKind::kNpy;
  if (ext == "fbx") return FileKind::kFbx;
  if (ext == "dae") return FileKind::kCollada;
  if (ext == "html" || ext == "htm") return FileKind::kHtml;
  return FileKind::kUnknown;
}

bool IsGltfFile(const std::string& path) {
  const FileKind k = KindOfFile(path);
  return k == FileKind::kGltfText || k == FileKind::kGltfBinary;
}

bool IsRigFile(const std::string& path) {
  const FileKind k = KindOfFile(path);
  return IsGltfFile(path) || k == FileKind::kFbx || k == FileKind::kCollada;
}

bool IsHtmlFile(const std::string& path) { return KindOfFile(path) == FileKind::kHtml; }

}  // namespace skinfit
