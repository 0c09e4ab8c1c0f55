// Builds small glTF files in memory for reader tests, with every binary
// detail under the test's control.
#ifndef SKINFIT_TESTS_IO_GLTF_BUILDER_H_
#define SKINFIT_TESTS_IO_GLTF_BUILDER_H_

#include <cstdint>
#include <cstring>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace skinfit {
namespace testing {

class GltfBuilder {
 public:
  GltfBuilder() {
    json["asset"] = {{"version", "2.0"}};
    json["buffers"] = nlohmann::json::array();
    json["bufferViews"] = nlohmann::json::array();
    json["accessors"] = nlohmann::json::array();
  }

  // A builder holding an existing .glb (its JSON and its BIN chunk), to
  // extend it; false if the bytes are not a GLB with one buffer.
  bool FromGlb(const std::string& glb) {
    uint32_t json_length = 0, bin_length = 0;
    if (glb.size() < 20 || glb.compare(0, 4, "glTF") != 0) return false;
    std::memcpy(&json_length, glb.data() + 12, 4);
    if (glb.size() < 20 + json_length) return false;
    json = nlohmann::json::parse(glb.substr(20, json_length));
    const size_t bin_at = 20 + json_length;
    bin.clear();
    if (glb.size() >= bin_at + 8) {
      std::memcpy(&bin_length, glb.data() + bin_at, 4);
      if (glb.size() < bin_at + 8 + bin_length) return false;
      bin.assign(glb.begin() + static_cast<long>(bin_at + 8), glb.begin() + static_cast<long>(bin_at + 8 + bin_length));
    }
    return json.contains("buffers") && json["buffers"].size() == 1;
  }

  // Appends raw bytes as a bufferView (4-byte aligned); returns its index.
  int AddView(const void* data, size_t bytes) {
    while (bin.size() % 4) bin.push_back(0);
    const size_t offset = bin.size();
    const uint8_t* p = static_cast<const uint8_t*>(data);
    bin.insert(bin.end(), p, p + bytes);
    json["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}});
    return static_cast<int>(json["bufferViews"].size()) - 1;
  }

  // component: 5120 byte, 5121 ubyte, 5122 short, 5123 ushort, 5125 uint, 5126 float.
  template <typename T>
  int AddAccessor(const std::vector<T>& data, int component, const std::string& type, size_t count,
                  bool normalized = false) {
    const int view = AddView(data.data(), data.size() * sizeof(T));
    nlohmann::json a = {{"bufferView", view}, {"componentType", component}, {"type", type}, {"count", count}};
    if (normalized) a["normalized"] = true;
    if (type == "VEC3" && component == 5126) {  // POSITION needs min/max
      std::vector<double> mn(3, 1e300), mx(3, -1e300);
      for (size_t i = 0; i < count; ++i)
        for (int c = 0; c < 3; ++c) {
          mn[c] = std::min<double>(mn[c], data[3 * i + c]);
          mx[c] = std::max<double>(mx[c], data[3 * i + c]);
        }
      a["min"] = mn;
      a["max"] = mx;
    }
    json["accessors"].push_back(a);
    return static_cast<int>(json["accessors"].size()) - 1;
  }

  int AddFloats(const std::vector<float>& data, const std::string& type, size_t count) {
    return AddAccessor(data, 5126, type, count);
  }

  // The .gltf text with the buffer embedded as a data URI.
  std::string Gltf() const {
    nlohmann::json j = json;
    j["buffers"] = nlohmann::json::array(
        {{{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + Base64(bin)}}});
    return j.dump();
  }

  // The .glb bytes.
  std::string Glb() const {
    nlohmann::json j = json;
    j["buffers"] = nlohmann::json::array({{{"byteLength", bin.size()}}});
    std::string js = j.dump();
    while (js.size() % 4) js += ' ';
    std::vector<uint8_t> b = bin;
    while (b.size() % 4) b.push_back(0);
    std::string out;
    auto u32 = [&](uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };
    u32(0x46546C67);
    u32(2);
    u32(static_cast<uint32_t>(12 + 8 + js.size() + 8 + b.size()));
    u32(static_cast<uint32_t>(js.size()));
    u32(0x4E4F534A);
    out += js;
    u32(static_cast<uint32_t>(b.size()));
    u32(0x004E4942);
    out.append(reinterpret_cast<const char*>(b.data()), b.size());
    return out;
  }

  static std::string Base64(const std::vector<uint8_t>& in) {
    static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    size_t i = 0;
    for (; i + 2 < in.size(); i += 3) {
      const uint32_t v = (in[i] << 16) | (in[i + 1] << 8) | in[i + 2];
      out += k[v >> 18];
      out += k[(v >> 12) & 63];
      out += k[(v >> 6) & 63];
      out += k[v & 63];
    }
    if (i + 1 == in.size()) {
      const uint32_t v = in[i] << 16;
      out += k[v >> 18];
      out += k[(v >> 12) & 63];
      out += "==";
    } else if (i + 2 == in.size()) {
      const uint32_t v = (in[i] << 16) | (in[i + 1] << 8);
      out += k[v >> 18];
      out += k[(v >> 12) & 63];
      out += k[(v >> 6) & 63];
      out += '=';
    }
    return out;
  }

  nlohmann::json json;
  std::vector<uint8_t> bin;
};

}  // namespace testing
}  // namespace skinfit

#endif  // SKINFIT_TESTS_IO_GLTF_BUILDER_H_
