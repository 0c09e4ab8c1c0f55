// libFuzzer harness: OBJ text through skinfit's reader and writer.
#include <cstdint>
#include <string>

#include "io/obj_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  skinfit::Mesh mesh;
  skinfit::Warnings warnings;
  if (skinfit::ParseObj(std::string(reinterpret_cast<const char*>(data), size), "fuzz.obj", &mesh, &warnings).ok()) {
    (void)mesh.Validate();
    (void)skinfit::FormatObj(mesh.positions, mesh.normals, mesh.triangles);
  }
  return 0;
}
