#include "io/gltf_schema.h"

#include <cmath>
#include <nlohmann/json.hpp>

namespace skinfit {

namespace {

using json = nlohmann::json;

class Checker {
 public:
  Checker(const json& root, const std::string& name) : root_(root), name_(name) {}

  size_t Count(const char* list) const {
    return root_.contains(list) && root_[list].is_array() ? root_[list].size() : 0;
  }

  // `o[key]`, when present, an integer index into the top-level `list`.
  Status Index(const json& o, const char* key, const char* list, const std::string& where) const {
    if (!o.is_object() || !o.contains(key)) return Status::Ok();
    return IndexValue(o[key], list, where + "." + key);
  }

  Status IndexValue(const json& v, const char* list, const std::string& field) const {
    const size_t n = Count(list);
    if (!v.is_number_integer() || v.get<long long>() < 0 || static_cast<unsigned long long>(v.get<long long>()) >= n) {
      return Status::BadInput(name_ + ": " + field + " is " + Short(v) + "; it must be an index of " + list + " (" +
                              std::to_string(n) + (n == 1 ? " element)" : " elements)"));
    }
    return Status::Ok();
  }

  // `o[key]`, when present, an array of indices into `list`.
  Status Indices(const json& o, const char* key, const char* list, const std::string& where) const {
    if (!o.is_object() || !o.contains(key)) return Status::Ok();
    const json& a = o[key];
    if (!a.is_array()) return Status::BadInput(name_ + ": " + where + "." + key + " must be an array of indices");
    for (size_t i = 0; i < a.size(); ++i) {
      Status s = IndexValue(a[i], list, where + "." + key + "[" + std::to_string(i) + "]");
      if (!s.ok()) return s;
    }
    return Status::Ok();
  }

  // `o[key]`, when present, an array of `n` finite numbers (n = 0: any length).
  Status Numbers(const json& o, const char* key, size_t n, const std::string& where) const {
    if (!o.is_object() || !o.contains(key)) return Status::Ok();
    const json& a = o[key];
    bool ok = a.is_array() && (n == 0 || a.size() == n);
    for (size_t i = 0; ok && i < a.size(); ++i) ok = a[i].is_number() && std::isfinite(a[i].get<double>());
    if (!ok) {
      return Status::BadInput(name_ + ": " + where + "." + key + " is " + Short(a) + "; it must be an array of " +
                              (n ? std::to_string(n) + " " : std::string()) + "finite numbers");
    }
    return Status::Ok();
  }

  Status Integer(const json& o, const char* key, const std::string& where) const {
    if (!o.is_object() || !o.contains(key)) return Status::Ok();
    const json& v = o[key];
    if (!v.is_number_integer() || v.get<long long>() < 0) {
      return Status::BadInput(name_ + ": " + where + "." + key + " is " + Short(v) + "; it must be an integer >= 0");
    }
    return Status::Ok();
  }

  static std::string Short(const json& v) {
    std::string text = v.dump();
    return text.size() > 40 ? text.substr(0, 37) + "..." : text;
  }

 private:
  const json& root_;
  const std::string& name_;
};

}  // namespace

Status CheckGltfJson(const std::string& json_text, const std::string& name) {
  const json root = json::parse(json_text, nullptr, false);
  if (root.is_discarded() || !root.is_object()) return Status::Ok();
  const Checker c(root, name);
  auto each = [&](const char* list, const auto& fn) -> Status {
    if (!root.contains(list)) return Status::Ok();
    if (!root[list].is_array()) return Status::BadInput(name + ": " + list + " must be an array");
    for (size_t i = 0; i < root[list].size(); ++i) {
      const std::string where = std::string(list) + "[" + std::to_string(i) + "]";
      if (!root[list][i].is_object()) return Status::BadInput(name + ": " + where + " must be an object");
      Status s = fn(root[list][i], where);
      if (!s.ok()) return s;
    }
    return Status::Ok();
  };
  Status s = root.contains("scene") ? c.IndexValue(root["scene"], "scenes", "scene") : Status::Ok();
  if (s.ok()) s = each("scenes", [&](const json& o, const std::string& w) { return c.Indices(o, "nodes", "nodes", w); });
  if (s.ok()) {
    s = each("nodes", [&](const json& o, const std::string& w) {
      Status r = c.Indices(o, "children", "nodes", w);
      if (r.ok()) r = c.Index(o, "mesh", "meshes", w);
      if (r.ok()) r = c.Index(o, "skin", "skins", w);
      if (r.ok()) r = c.Numbers(o, "translation", 3, w);
      if (r.ok()) r = c.Numbers(o, "rotation", 4, w);
      if (r.ok()) r = c.Numbers(o, "scale", 3, w);
      if (r.ok()) r = c.Numbers(o, "matrix", 16, w);
      if (r.ok()) r = c.Numbers(o, "weights", 0, w);
      return r;
    });
  }
  if (s.ok()) {
    s = each("meshes", [&](const json& o, const std::string& w) {
      Status r = c.Numbers(o, "weights", 0, w);
      if (!r.ok() || !o.contains("primitives")) return r;
      if (!o["primitives"].is_array()) return Status::BadInput(name + ": " + w + ".primitives must be an array");
      for (size_t p = 0; p < o["primitives"].size() && r.ok(); ++p) {
        const json& prim = o["primitives"][p];
        const std::string pw = w + ".primitives[" + std::to_string(p) + "]";
        if (!prim.is_object()) return Status::BadInput(name + ": " + pw + " must be an object");
        r = c.Index(prim, "indices", "accessors", pw);
        auto attributes = [&](const json& a, const std::string& aw) {
          if (!a.is_object()) return Status::BadInput(name + ": " + aw + " must be an object");
          for (const auto& item : a.items()) {
            Status t = c.IndexValue(item.value(), "accessors", aw + "." + item.key());
            if (!t.ok()) return t;
          }
          return Status::Ok();
        };
        if (r.ok() && prim.contains("attributes")) r = attributes(prim["attributes"], pw + ".attributes");
        if (r.ok() && prim.contains("targets")) {
          if (!prim["targets"].is_array()) return Status::BadInput(name + ": " + pw + ".targets must be an array");
          for (size_t t = 0; t < prim["targets"].size() && r.ok(); ++t)
            r = attributes(prim["targets"][t], pw + ".targets[" + std::to_string(t) + "]");
        }
      }
      return r;
    });
  }
  if (s.ok()) {
    s = each("skins", [&](const json& o, const std::string& w) {
      Status r = c.Indices(o, "joints", "nodes", w);
      if (r.ok()) r = c.Index(o, "inverseBindMatrices", "accessors", w);
      if (r.ok()) r = c.Index(o, "skeleton", "nodes", w);
      return r;
    });
  }
  if (s.ok()) {
    s = each("accessors", [&](const json& o, const std::string& w) {
      Status r = c.Index(o, "bufferView", "bufferViews", w);
      if (r.ok()) r = c.Integer(o, "count", w);
      if (r.ok()) r = c.Integer(o, "byteOffset", w);
      return r;
    });
  }
  if (s.ok()) {
    s = each("bufferViews", [&](const json& o, const std::string& w) {
      Status r = c.Index(o, "buffer", "buffers", w);
      if (r.ok()) r = c.Integer(o, "byteOffset", w);
      if (r.ok()) r = c.Integer(o, "byteLength", w);
      return r;
    });
  }
  if (s.ok()) {
    s = each("animations", [&](const json& o, const std::string& w) {
      const size_t samplers = o.contains("samplers") && o["samplers"].is_array() ? o["samplers"].size() : 0;
      if (o.contains("samplers")) {
        if (!o["samplers"].is_array()) return Status::BadInput(name + ": " + w + ".samplers must be an array");
        for (size_t k = 0; k < samplers; ++k) {
          const std::string sw = w + ".samplers[" + std::to_string(k) + "]";
          Status r = c.Index(o["samplers"][k], "input", "accessors", sw);
          if (r.ok()) r = c.Index(o["samplers"][k], "output", "accessors", sw);
          if (!r.ok()) return r;
        }
      }
      if (o.contains("channels")) {
        if (!o["channels"].is_array()) return Status::BadInput(name + ": " + w + ".channels must be an array");
        for (size_t k = 0; k < o["channels"].size(); ++k) {
          const json& ch = o["channels"][k];
          const std::string cw = w + ".channels[" + std::to_string(k) + "]";
          if (!ch.is_object()) return Status::BadInput(name + ": " + cw + " must be an object");
          if (ch.contains("sampler")) {
            const json& v = ch["sampler"];
            if (!v.is_number_integer() || v.get<long long>() < 0 ||
                static_cast<unsigned long long>(v.get<long long>()) >= samplers) {
              return Status::BadInput(name + ": " + cw + ".sampler is " + Checker::Short(v) +
                                      "; it must be an index of the animation's samplers (" +
                                      std::to_string(samplers) + ")");
            }
          }
          if (ch.contains("target")) {
            Status r = c.Index(ch["target"], "node", "nodes", cw + ".target");
            if (!r.ok()) return r;
          }
        }
      }
      return Status::Ok();
    });
  }
  return s;
}

}  // namespace skinfit
