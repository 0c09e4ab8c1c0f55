// The one translation unit that compiles tinygltf. Image codecs are left out
// (TINYGLTF_NO_STB_IMAGE etc. are set for every user of the header in
// CMakeLists.txt): skinfit carries images through unchanged.
#define TINYGLTF_IMPLEMENTATION
#include <tiny_gltf.h>
