#include "io/uri_rule.h"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <climits>
#include <cstdlib>
#include <nlohmann/json.hpp>

namespace skinfit {

namespace {

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// The canonical absolute path of an existing file or folder, or "".
std::string RealPath(const std::string& path) {
  char buffer[PATH_MAX];
  return realpath(path.c_str(), buffer) ? std::string(buffer) : std::string();
}

const char* const kRule =
    "an asset may reference only files inside its own folder (--allow-external-uris lifts this rule for trusted "
    "assets)";

}  // namespace

bool PercentDecode(const std::string& uri, std::string* decoded) {
  decoded->clear();
  for (size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] != '%') {
      *decoded += uri[i];
      continue;
    }
    if (i + 2 >= uri.size() || HexValue(uri[i + 1]) < 0 || HexValue(uri[i + 2]) < 0) return false;
    *decoded += static_cast<char>(HexValue(uri[i + 1]) * 16 + HexValue(uri[i + 2]));
    i += 2;
  }
  return true;
}

Status CheckAssetUri(const std::string& asset_name, const std::string& folder, const std::string& field,
                     const std::string& uri, ExternalUris rule) {
  if (rule == ExternalUris::kAllow || uri.rfind("data:", 0) == 0) return Status::Ok();
  auto refuse = [&](const std::string& why) {
    return Status::BadInput(asset_name + ": " + field + " '" + uri + "' " + why + ": " + kRule);
  };
  std::string path;
  if (!PercentDecode(uri, &path)) return refuse("has a % not followed by two hex digits");
  if (path.find('\0') != std::string::npos) return refuse("holds a NUL character");
  // A scheme (file:, http:, C: on Windows): RFC 3986's letter, then letters,
  // digits, + - . up to a colon.
  size_t i = 0;
  while (i < path.size() && (std::isalnum(static_cast<unsigned char>(path[i])) || path[i] == '+' ||
                             path[i] == '-' || path[i] == '.')) {
    ++i;
  }
  if (i > 0 && i < path.size() && path[i] == ':' && std::isalpha(static_cast<unsigned char>(path[0]))) {
    return refuse("is a '" + path.substr(0, i + 1) + "' uri");
  }
  if (!path.empty() && (path[0] == '/' || path[0] == '\\')) return refuse("is an absolute path");
  // `..` that climbs above the folder, in the path as written.
  int depth = 0;
  size_t start = 0;
  while (start <= path.size()) {
    size_t end = path.find_first_of("/\\", start);
    if (end == std::string::npos) end = path.size();
    const std::string part = path.substr(start, end - start);
    if (part == "..") {
      if (--depth < 0) return refuse("leaves the asset's folder");
    } else if (!part.empty() && part != ".") {
      ++depth;
    }
    start = end + 1;
  }
  // Symbolic links: where the file really is.
  const std::string root = RealPath(folder.empty() ? "." : folder);
  const std::string target = RealPath((folder.empty() ? "." : folder) + "/" + path);
  if (path.empty() || (!root.empty() && target == root)) return refuse("names the asset's folder, not a file");
  if (!root.empty() && !target.empty() && target.rfind(root + "/", 0) != 0) {
    return refuse("resolves through a symbolic link to " + target + ", outside the asset's folder");
  }
  return Status::Ok();
}

Status CheckGltfUris(const std::string& json, const std::string& asset_name, const std::string& folder,
                     ExternalUris rule) {
  if (rule == ExternalUris::kAllow) return Status::Ok();
  const nlohmann::json j = nlohmann::json::parse(json, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return Status::Ok();
  for (const char* list : {"buffers", "images"}) {
    if (!j.contains(list) || !j[list].is_array()) continue;
    const nlohmann::json& items = j[list];
    for (size_t k = 0; k < items.size(); ++k) {
      if (!items[k].is_object() || !items[k].contains("uri") || !items[k]["uri"].is_string()) continue;
      const std::string field = std::string(list) + "[" + std::to_string(k) + "].uri";
      Status s = CheckAssetUri(asset_name, folder, field, items[k]["uri"].get<std::string>(), rule);
      if (!s.ok()) return s;
    }
  }
  return Status::Ok();
}

std::string GltfJsonText(const std::string& data) {
  if (data.size() < 20 || data.compare(0, 4, "glTF") != 0) return data;
  uint32_t length = 0;
  for (int i = 0; i < 4; ++i) length |= static_cast<uint32_t>(static_cast<unsigned char>(data[12 + i])) << (8 * i);
  return data.substr(20, std::min<size_t>(length, data.size() - 20));
}

std::vector<std::string> GltfReferencedFiles(const std::string& json, const std::string& folder) {
  std::vector<std::string> files;
  const nlohmann::json j = nlohmann::json::parse(json, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return files;
  for (const char* list : {"buffers", "images"}) {
    if (!j.contains(list) || !j[list].is_array()) continue;
    for (const nlohmann::json& item : j[list]) {
      if (!item.is_object() || !item.contains("uri") || !item["uri"].is_string()) continue;
      const std::string uri = item["uri"].get<std::string>();
      std::string path;
      if (uri.rfind("data:", 0) == 0 || !PercentDecode(uri, &path) || path.empty()) continue;
      const std::string file = path[0] == '/' ? path : (folder.empty() ? "." : folder) + "/" + path;
      if (std::find(files.begin(), files.end(), file) == files.end()) files.push_back(file);
    }
  }
  return files;
}

}  // namespace skinfit
