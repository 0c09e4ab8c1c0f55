// The manifest's JSON: parsing with its checks (types, keys, one pose per
// example, the holdout rule), writing (synth), and the files it names.
#include <fnmatch.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "io/file_kind.h"
#include "io/manifest.h"
#include "io/messages.h"
#include "io/sequence.h"
#include "io/text_util.h"
#include "model/work_limits.h"

namespace skinfit {

namespace {

using json = nlohmann::json;

std::string Dir(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? "." : path.substr(0, slash);
}

// Reads a field that must be a string / number / integer; `where` names it.
Status GetString(const json& o, const char* key, const std::string& where, std::string* out, bool required) {
  if (!o.contains(key)) {
    return required ? Status::BadInput(where + ": missing field '" + key + "'") : Status::Ok();
  }
  if (!o[key].is_string()) return Status::BadInput(where + ": field '" + key + "' must be a string");
  *out = o[key].get<std::string>();
  return Status::Ok();
}

Status GetNumber(const json& o, const char* key, const std::string& where, double* out) {
  if (!o[key].is_number()) return Status::BadInput(where + ": field '" + key + "' must be a number");
  *out = o[key].get<double>();
  if (!std::isfinite(*out)) return Status::BadInput(where + ": field '" + key + "' is not finite");
  return Status::Ok();
}

// The field "fps" of `o`, if it has one: frames per second from 0.001 (a
// frame every 1000 s) to 1e6, so that every frame's time, frame / fps, is a
// number a glTF's float times resolve.
Status GetFps(const json& o, const std::string& where, double* fps) {
  if (!o.contains("fps")) return Status::Ok();
  Status s = GetNumber(o, "fps", where, fps);
  if (!s.ok()) return s;
  if (*fps >= 1e-3 && *fps <= 1e6) return Status::Ok();
  std::ostringstream m;
  m << where << ": field 'fps' is " << *fps << "; frames per second must be from 0.001 to 1e6";
  return Status::BadInput(m.str());
}

// A field holding a name or an index (kept as text: "Walk", "2").
Status GetNameOrIndex(const json& o, const char* key, const std::string& where, std::string* out) {
  const json& v = o[key];
  if (v.is_string()) {
    *out = v.get<std::string>();
  } else if (v.is_number_integer()) {
    *out = std::to_string(v.get<int>());
  } else {
    return Status::BadInput(where + ": field '" + key + "' must be a name or an index");
  }
  return Status::Ok();
}

Status GetVector(const json& v, size_t n, const std::string& where, std::vector<double>* out) {
  if (!v.is_array() || v.size() != n) {
    return Status::BadInput(where + " must be an array of " + std::to_string(n) + " numbers");
  }
  out->clear();
  for (const json& x : v) {
    if (!x.is_number() || !std::isfinite(x.get<double>())) {
      return Status::BadInput(where + " must be an array of " + std::to_string(n) + " finite numbers");
    }
    out->push_back(x.get<double>());
  }
  return Status::Ok();
}

// Unknown keys are errors, naming the key and the nearest known one (a
// typo like "holdout_evry" must not pass silently). "extras" (and a
// synth-made manifest's "synth") hold whatever the user or tool likes.
Status CheckKeys(const json& o, const std::vector<std::string>& known, const std::string& where) {
  for (const auto& item : o.items()) {
    const std::string& key = item.key();
    if (key == "extras" || std::find(known.begin(), known.end(), key) != known.end()) continue;
    std::string list;
    for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
    return Status::BadInput(where + ": unknown field '" + key + "'" + NearestKnown(key, known) + " (known: " + list +
                            ", extras)");
  }
  return Status::Ok();
}

}  // namespace

std::string Manifest::Resolve(const std::string& relative) const {
  if (relative.empty() || relative[0] == '/') return relative;
  return dir + "/" + relative;
}

namespace {

// The manifest's text as JSON; a syntax error names the line.
Status ParseJsonText(const std::string& text, const std::string& path, json* out) {
  json& j = *out;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    const size_t byte = std::min<size_t>(e.byte, text.size());
    const int line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + (byte > 0 ? byte - 1 : 0), '\n'));
    std::string what = e.what();
    const size_t colon = what.find("syntax error");
    return Status::BadInput(
        AtLine(path, line, "invalid JSON: " + (colon == std::string::npos ? what : what.substr(colon))));
  } catch (const json::exception& e) {
    // Numbers out of range (1e999) and other conversion errors.
    return Status::BadInput(path + ": invalid JSON: " + e.what());
  }
  return Status::Ok();
}

// The "rig" field: a glTF file, or {"skeleton": BVH, "mesh": OBJ}.
Status ParseRigField(const json& j, const std::string& path, Manifest* out) {
  Manifest& m = *out;
  if (!j.contains("rig")) return Status::BadInput(path + ": missing field 'rig'");
  if (j["rig"].is_string()) {
    m.rig_gltf = j["rig"].get<std::string>();
    if (!IsRigFile(m.rig_gltf)) {
      return Status::BadInput(path +
                              ": field 'rig' must name a .gltf, .glb, .fbx or .dae file, or be {\"skeleton\": BVH, \"mesh\": OBJ}");
    }
  } else if (j["rig"].is_object()) {
    Status s = CheckKeys(j["rig"], {"skeleton", "mesh"}, path + ": rig");
    if (!s.ok()) return s;
    s = GetString(j["rig"], "skeleton", path + ": rig", &m.rig_skeleton, true);
    if (!s.ok()) return s;
    s = GetString(j["rig"], "mesh", path + ": rig", &m.rig_mesh, true);
    if (!s.ok()) return s;
  } else {
    return Status::BadInput(path + ": field 'rig' must be a file name or {\"skeleton\": ..., \"mesh\": ...}");
  }
  return Status::Ok();
}

// An example's "pose": joint name -> rotation, translation, scale.
Status ParseJointPoses(const json& e, const std::string& where, ManifestExample* out) {
  ManifestExample& ex = *out;
  Status s;
  if (!e["pose"].is_object()) return Status::BadInput(where + ": field 'pose' must map joint names to transforms");
  for (const auto& [joint, t] : e["pose"].items()) {
    const std::string jw = where + ": pose of joint '" + joint + "'";
    if (!t.is_object()) return Status::BadInput(jw + " must be an object");
    JointOverride o;
    std::vector<double> v;
    for (const auto& [key, value] : t.items()) {
      if (key == "rotation") {
        s = GetVector(value, 4, jw + ": rotation", &v);
        if (!s.ok()) return s;
        Eigen::Quaterniond q(v[3], v[0], v[1], v[2]);
        if (!(q.norm() > 1e-9)) return Status::BadInput(jw + ": rotation is zero");
        o.rotation = q.normalized();
      } else if (key == "translation" || key == "scale") {
        s = GetVector(value, 3, jw + ": " + key, &v);
        if (!s.ok()) return s;
        (key == "translation" ? o.translation : o.scale) = Eigen::Vector3d(v[0], v[1], v[2]);
      } else {
        return Status::BadInput(jw + ": unknown field '" + key + "' (rotation, translation, scale)");
      }
    }
    ex.pose[joint] = o;
  }
  return Status::Ok();
}

// An example's pose: a clip and a time, a frame, or joint transforms.
Status ParseExamplePose(const json& e, const std::string& where, ManifestExample* out) {
  ManifestExample& ex = *out;
  Status s;
  const bool frame = e.contains("frame");
  const int kinds =
      ((e.contains("clip") && !frame) || e.contains("time") ? 1 : 0) + (frame ? 1 : 0) + (e.contains("pose") ? 1 : 0);
  if (kinds != 1) {
    return Status::BadInput(where +
                            ": give exactly one pose: \"clip\" and \"time\", \"frame\" (with \"clip\" and "
                            "\"fps\" for a glTF pose source), or \"pose\"");
  }
  if (!frame && (e.contains("clip") || e.contains("time"))) {
    if (!e.contains("time")) return Status::BadInput(where + ": a clip pose needs 'time'");
    if (e.contains("clip")) {
      s = GetNameOrIndex(e, "clip", where, &ex.clip);
      if (!s.ok()) return s;
    } else {
      ex.clip = "0";
    }
    s = GetNumber(e, "time", where, &ex.time);
    if (!s.ok()) return s;
  } else if (e.contains("frame")) {
    if (!e["frame"].is_number_integer() || e["frame"].get<long long>() < 0 ||
        e["frame"].get<long long>() > 1000000000) {
      return Status::BadInput(where + ": field 'frame' must be a frame number >= 0");
    }
    ex.frame = e["frame"].get<int>();
    if (e.contains("clip")) {
      s = GetNameOrIndex(e, "clip", where, &ex.clip);
      if (!s.ok()) return s;
    }
    s = GetFps(e, where, &ex.fps);
    if (!s.ok()) return s;
  } else {
    return ParseJointPoses(e, where, &ex);
  }
  return Status::Ok();
}

// examples[i] (or a sequence's frames[i], which have no pose): its name
// (unique among `names`), target and pose.
Status ParseExample(const json& j, size_t i, const std::string& path, const char* list, std::set<std::string>* names,
                    ManifestExample* out) {
  ManifestExample& ex = *out;
  const bool posed = std::string(list) == "examples";
  const json& e = j[list][i];
  std::string where = path + ": " + list + "[" + std::to_string(i) + "]";
  if (!e.is_object()) return Status::BadInput(where + " must be an object");
  Status s = GetString(e, "name", where, &ex.name, true);
  if (!s.ok()) return s;
  where += " '" + ex.name + "'";
  s = CheckKeys(e,
                posed ? std::vector<std::string>{"name", "pose_source", "clip", "time", "frame", "fps", "pose", "target",
                                                 "target_object", "target_index", "morph", "weight"}
                      : std::vector<std::string>{"name", "target", "target_object", "target_index", "weight"},
                where);
  if (!s.ok()) return s;
  if (ex.name.empty()) return Status::BadInput(where + ": empty name");
  if (!names->insert(ex.name).second) {
    return Status::BadInput(where + ": duplicate " + (posed ? "example" : "frame") + " name");
  }
  s = GetString(e, "pose_source", where, &ex.pose_source, false);
  if (!s.ok()) return s;
  if (e.contains("morph")) {
    s = GetNameOrIndex(e, "morph", where, &ex.morph);
    if (!s.ok()) return s;
  }
  s = GetString(e, "target", where, &ex.target, ex.morph.empty());
  if (!s.ok()) return s;
  s = GetString(e, "target_object", where, &ex.target_object, false);
  if (!s.ok()) return s;
  if (e.contains("target_index")) {
    const json& ti = e["target_index"];
    if (!ti.is_number_integer() || ti.get<long long>() < 0) {
      return Status::BadInput(where + ": 'target_index' must be an integer >= 0 (which target of a .npy array)");
    }
    if (KindOfFile(ex.target) != FileKind::kNpy) {
      return Status::BadInput(where + ": 'target_index' picks a target of a .npy array; the target is " +
                              (ex.target.empty() ? std::string("the rig's file") : ex.target));
    }
    ex.target_index = ti.get<long long>();
  }
  if (posed) {
    s = ParseExamplePose(e, where, &ex);
    if (!s.ok()) return s;
  }
  if (e.contains("weight")) {
    s = GetNumber(e, "weight", where, &ex.weight);
    if (!s.ok()) return s;
    if (!(ex.weight > 0)) return Status::BadInput(where + ": field 'weight' must be > 0");
  }
  return Status::Ok();
}

// The "holdout" rule (names checked against the examples' `names`).
Status ParseHoldout(const json& j, const std::string& path, const std::set<std::string>& names, Manifest* out) {
  Manifest& m = *out;
  Status s;
  const json& h = j["holdout"];
  const std::string where = path + ": holdout";
  if (!h.is_object() || h.size() == 0) return Status::BadInput(where + " must be an object");
  s = CheckKeys(h, {"names", "every", "fraction", "seed", "clips", "pattern"}, where);
  if (!s.ok()) return s;
  int rules = 0;
  for (const char* k : {"names", "every", "fraction", "clips", "pattern"}) rules += h.contains(k) ? 1 : 0;
  if (rules != 1) {
    return Status::BadInput(where + ": give exactly one of 'names', 'every', 'fraction', 'clips' or 'pattern'");
  }
  if (h.contains("seed") && !h.contains("fraction")) {
    return Status::BadInput(where + ": 'seed' goes with 'fraction'");
  }
  if (h.contains("names")) {
    if (!h["names"].is_array()) return Status::BadInput(where + ": 'names' must be an array of example names");
    m.holdout.kind = HoldoutRule::Kind::kNames;
    for (const json& n : h["names"]) {
      if (!n.is_string()) return Status::BadInput(where + ": 'names' must be an array of example names");
      if (!names.count(n.get<std::string>())) {
        return Status::BadInput(where + ": no example named '" + n.get<std::string>() + "'");
      }
      m.holdout.names.push_back(n.get<std::string>());
    }
  } else if (h.contains("every")) {
    if (!h["every"].is_number_integer() || h["every"].get<int>() < 1) {
      return Status::BadInput(where + ": 'every' must be a whole number >= 1");
    }
    m.holdout.kind = HoldoutRule::Kind::kEvery;
    m.holdout.every = h["every"].get<int>();
  } else if (h.contains("fraction")) {
    double f = 0;
    s = GetNumber(h, "fraction", where, &f);
    if (!s.ok()) return s;
    if (!(f > 0 && f < 1)) return Status::BadInput(where + ": 'fraction' must be between 0 and 1");
    m.holdout.kind = HoldoutRule::Kind::kFraction;
    m.holdout.fraction = f;
    if (h.contains("seed")) {
      if (!h["seed"].is_number_integer()) return Status::BadInput(where + ": 'seed' must be a whole number");
      m.holdout.seed = static_cast<unsigned>(h["seed"].get<long long>());
    }
  } else if (h.contains("clips")) {
    if (!h["clips"].is_array() || h["clips"].empty()) {
      return Status::BadInput(where + ": 'clips' must be a non-empty array of clip names or indices");
    }
    m.holdout.kind = HoldoutRule::Kind::kClips;
    for (const json& c : h["clips"]) {
      if (c.is_string()) {
        m.holdout.clips.push_back(c.get<std::string>());
      } else if (c.is_number_integer() && c.get<long long>() >= 0) {
        m.holdout.clips.push_back(std::to_string(c.get<long long>()));
      } else {
        return Status::BadInput(where + ": 'clips' must be a non-empty array of clip names or indices");
      }
    }
  } else if (h.contains("pattern")) {
    if (!h["pattern"].is_string() || h["pattern"].get<std::string>().empty()) {
      return Status::BadInput(where + ": 'pattern' must be a non-empty string (shell-style, e.g. \"walk_*\")");
    }
    m.holdout.kind = HoldoutRule::Kind::kPattern;
    m.holdout.pattern = h["pattern"].get<std::string>();
    bool any = false;
    for (const ManifestExample& e : m.examples)
      any = any || fnmatch(m.holdout.pattern.c_str(), e.name.c_str(), 0) == 0;
    if (!any) return Status::BadInput(where + ": no example name matches the pattern '" + m.holdout.pattern + "'");
  } else {
    return Status::BadInput(where + ": expected 'names', 'every', 'fraction', 'clips' or 'pattern'");
  }
  return Status::Ok();
}

}  // namespace

Status ParseManifest(const std::string& text, const std::string& path, Manifest* out) {
  Manifest m;
  m.path = path;
  m.dir = Dir(path);
  json j;
  Status s = ParseJsonText(text, path, &j);
  if (!s.ok()) return s;
  if (!j.is_object()) return Status::BadInput(path + ": the manifest must be a JSON object");
  Status keys = CheckKeys(j,
                          {"skinfit_examples", "rig", "mesh", "pose_source", "fps", "target_object", "target_rest",
                           "target_space", "examples", "helpers", "holdout", "synth"},
                          path);
  if (!keys.ok()) return keys;
  if (!j.contains("skinfit_examples") || !j["skinfit_examples"].is_number_integer()) {
    return Status::BadInput(path + ": missing field 'skinfit_examples' (the format version, 1)");
  }
  if (j["skinfit_examples"].get<int>() != 1) {
    return Status::BadInput(path + ": field 'skinfit_examples' is " + j["skinfit_examples"].dump() +
                            "; this skinfit reads version 1");
  }
  s = ParseRigField(j, path, &m);
  if (!s.ok()) return s;
  if (j.contains("mesh")) {
    Status s = GetNameOrIndex(j, "mesh", path, &m.mesh);
    if (!s.ok()) return s;
  }
  s = GetString(j, "pose_source", path, &m.pose_source, false);
  if (!s.ok()) return s;
  s = GetString(j, "target_object", path, &m.target_object, false);
  if (!s.ok()) return s;
  s = GetString(j, "target_rest", path, &m.target_rest, false);
  if (!s.ok()) return s;
  if (j.contains("target_space")) {
    s = ParseTargetSpace(j["target_space"], path + ": target_space", &m.target_space);
    if (!s.ok()) return s;
  }
  s = GetFps(j, path, &m.fps);
  if (!s.ok()) return s;
  if (!j.contains("examples") || !j["examples"].is_array() || j["examples"].empty()) {
    return Status::BadInput(path + ": field 'examples' must be a non-empty array");
  }
  std::set<std::string> names;
  for (size_t i = 0; i < j["examples"].size(); ++i) {
    ManifestExample ex;
    s = ParseExample(j, i, path, "examples", &names, &ex);
    if (!s.ok()) return s;
    m.examples.push_back(std::move(ex));
  }
  if (j.contains("helpers")) {
    if (!j["helpers"].is_array()) return Status::BadInput(path + ": field 'helpers' must be an array");
    if (j["helpers"].size() > static_cast<size_t>(kMaxHelpers)) {
      return Status::BadInput(path + ": field 'helpers' lists " + std::to_string(j["helpers"].size()) +
                              " helpers; a fit takes at most " + std::to_string(kMaxHelpers));
    }
    m.helpers = j["helpers"];
  }
  if (j.contains("holdout")) {
    s = ParseHoldout(j, path, names, &m);
    if (!s.ok()) return s;
  }
  *out = std::move(m);
  return Status::Ok();
}

Status ParseSequence(const std::string& text, const std::string& path, SequenceFile* out) {
  SequenceFile q;
  Manifest& m = q.frames;
  m.path = path;
  m.dir = Dir(path);
  json j;
  Status s = ParseJsonText(text, path, &j);
  if (!s.ok()) return s;
  if (!j.is_object()) return Status::BadInput(path + ": the sequence must be a JSON object");
  s = CheckKeys(j,
                {"skinfit_sequence", "rest", "rest_object", "fps", "frames", "holdout", "target_object",
                 "target_rest", "target_space"},
                path);
  if (!s.ok()) return s;
  if (!j.contains("skinfit_sequence") || !j["skinfit_sequence"].is_number_integer()) {
    return Status::BadInput(path + ": missing field 'skinfit_sequence' (the format version, 1)");
  }
  if (j["skinfit_sequence"].get<int>() != 1) {
    return Status::BadInput(path + ": field 'skinfit_sequence' is " + j["skinfit_sequence"].dump() +
                            "; this skinfit reads version 1");
  }
  s = GetString(j, "rest", path, &q.rest, true);
  if (!s.ok()) return s;
  if (q.rest.empty()) return Status::BadInput(path + ": field 'rest' is empty");
  if (j.contains("rest_object")) {
    s = GetNameOrIndex(j, "rest_object", path, &q.rest_object);
    if (!s.ok()) return s;
  }
  s = GetFps(j, path, &m.fps);
  if (!s.ok()) return s;
  for (const char* key : {"target_object", "target_rest"}) {
    s = GetString(j, key, path, key == std::string("target_object") ? &m.target_object : &m.target_rest, false);
    if (!s.ok()) return s;
  }
  if (j.contains("target_space")) {
    s = ParseTargetSpace(j["target_space"], path + ": target_space", &m.target_space);
    if (!s.ok()) return s;
  }
  if (!j.contains("frames") || !j["frames"].is_array() || j["frames"].empty()) {
    return Status::BadInput(path + ": field 'frames' must be a non-empty array");
  }
  std::set<std::string> names;
  for (size_t i = 0; i < j["frames"].size(); ++i) {
    ManifestExample ex;
    s = ParseExample(j, i, path, "frames", &names, &ex);
    if (!s.ok()) return s;
    m.examples.push_back(std::move(ex));
  }
  if (j.contains("holdout")) {
    if (j["holdout"].is_object() && j["holdout"].contains("clips")) {
      return Status::BadInput(path + ": holdout: a sequence has no clips; hold frames out by 'names', 'every', "
                              "'fraction' or 'pattern'");
    }
    s = ParseHoldout(j, path, names, &m);
    if (!s.ok()) return s;
  }
  *out = std::move(q);
  return Status::Ok();
}

std::vector<std::string> ManifestInputFiles(const Manifest& m) {
  std::vector<std::string> files;
  std::set<std::string> seen;
  auto add = [&](const std::string& rel) {
    if (rel.empty()) return;
    const std::string p = m.Resolve(rel);
    if (seen.insert(p).second) files.push_back(p);
  };
  add(m.rig_gltf);
  add(m.rig_skeleton);
  add(m.rig_mesh);
  add(m.pose_source);
  add(m.target_rest);
  for (const ManifestExample& e : m.examples) {
    add(e.pose_source);
    add(e.target);
  }
  return files;
}

json ManifestToJson(const Manifest& m) {
  json j;
  j["skinfit_examples"] = 1;
  if (!m.rig_gltf.empty()) {
    j["rig"] = m.rig_gltf;
  } else {
    j["rig"] = {{"skeleton", m.rig_skeleton}, {"mesh", m.rig_mesh}};
  }
  if (!m.mesh.empty()) j["mesh"] = m.mesh;
  if (!m.pose_source.empty()) j["pose_source"] = m.pose_source;
  if (m.fps != 24) j["fps"] = m.fps;
  if (!m.target_object.empty()) j["target_object"] = m.target_object;
  if (!m.target_rest.empty()) j["target_rest"] = m.target_rest;
  if (!m.target_space.IsIdentity()) j["target_space"] = m.target_space.ToJson();
  json examples = json::array();
  for (const ManifestExample& e : m.examples) {
    json x;
    x["name"] = e.name;
    if (!e.pose_source.empty()) x["pose_source"] = e.pose_source;
    if (!e.target_object.empty()) x["target_object"] = e.target_object;
    if (e.target_index >= 0) x["target_index"] = e.target_index;
    if (!e.clip.empty()) {
      int index = -1;
      if (ParseInt(e.clip, &index))
        x["clip"] = index;
      else
        x["clip"] = e.clip;
    }
    if (e.frame >= 0) {
      x["frame"] = e.frame;
      if (e.fps > 0) x["fps"] = e.fps;
    } else if (!e.clip.empty()) {
      x["time"] = e.time;
    } else {
      json pose = json::object();
      for (const auto& [joint, o] : e.pose) {
        json t = json::object();
        if (o.rotation) t["rotation"] = {o.rotation->x(), o.rotation->y(), o.rotation->z(), o.rotation->w()};
        if (o.translation) t["translation"] = {o.translation->x(), o.translation->y(), o.translation->z()};
        if (o.scale) t["scale"] = {o.scale->x(), o.scale->y(), o.scale->z()};
        pose[joint] = t;
      }
      x["pose"] = pose;
    }
    if (!e.target.empty()) x["target"] = e.target;
    if (!e.morph.empty()) {
      int index = -1;
      if (ParseInt(e.morph, &index))
        x["morph"] = index;
      else
        x["morph"] = e.morph;
    }
    if (e.weight != 1.0) x["weight"] = e.weight;
    examples.push_back(x);
  }
  j["examples"] = examples;
  if (!m.helpers.empty()) j["helpers"] = m.helpers;
  switch (m.holdout.kind) {
    case HoldoutRule::Kind::kNone:
      break;
    case HoldoutRule::Kind::kNames:
      j["holdout"] = {{"names", m.holdout.names}};
      break;
    case HoldoutRule::Kind::kEvery:
      j["holdout"] = {{"every", m.holdout.every}};
      break;
    case HoldoutRule::Kind::kFraction:
      j["holdout"] = {{"fraction", m.holdout.fraction}, {"seed", m.holdout.seed}};
      break;
    case HoldoutRule::Kind::kClips:
      j["holdout"] = {{"clips", m.holdout.clips}};
      break;
    case HoldoutRule::Kind::kPattern:
      j["holdout"] = {{"pattern", m.holdout.pattern}};
      break;
  }
  return j;
}

}  // namespace skinfit
