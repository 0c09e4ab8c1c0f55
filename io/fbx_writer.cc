#include "io/fbx_writer.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <set>
#include <vector>

#include "model/animation.h"
#include "model/pose.h"

namespace skinfit {

namespace {

constexpr int kVersion = 7400;
constexpr double kTicksPerSecond = 46186158000.0;
constexpr size_t kMaxNameBytes = 1024;

// One record of the binary format: a name, typed properties, children.
class Record {
 public:
  explicit Record(std::string name) : name_(std::move(name)) {}

  Record& I(int32_t v) { return Put('I', &v, 4); }
  Record& L(int64_t v) { return Put('L', &v, 8); }
  Record& D(double v) { return Put('D', &v, 8); }
  Record& S(const std::string& v) {
    props_.push_back('S');
    PutU32(static_cast<uint32_t>(v.size()));
    props_ += v;
    ++count_;
    return *this;
  }
  Record& Doubles(const std::vector<double>& v) { return Array('d', v.data(), v.size(), 8); }
  Record& Ints(const std::vector<int32_t>& v) { return Array('i', v.data(), v.size(), 4); }
  Record& Longs(const std::vector<int64_t>& v) { return Array('l', v.data(), v.size(), 8); }
  Record& Floats(const std::vector<float>& v) { return Array('f', v.data(), v.size(), 4); }

  // An empty nested list (its closing null record alone): readers require
  // one of some records (AnimationLayer) even when it holds nothing.
  Record& EmptyScope() {
    scope_ = true;
    return *this;
  }

  Record& Child(const std::string& name) {
    children_.push_back(std::make_unique<Record>(name));
    return *children_.back();
  }

  // Bytes of the record, children and their closing null record included.
  size_t Size() const {
    size_t n = 13 + name_.size() + props_.size();
    for (const auto& c : children_) n += c->Size();
    if (!children_.empty() || scope_) n += 13;
    return n;
  }

  void Write(std::string* out) const {
    const size_t end = out->size() + Size();
    AppendU32(out, static_cast<uint32_t>(end));
    AppendU32(out, count_);
    AppendU32(out, static_cast<uint32_t>(props_.size()));
    out->push_back(static_cast<char>(name_.size()));
    *out += name_;
    *out += props_;
    for (const auto& c : children_) c->Write(out);
    if (!children_.empty() || scope_) out->append(13, '\0');
  }

  static void AppendU32(std::string* out, uint32_t v) {
    for (int i = 0; i < 4; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
  }

 private:
  Record& Put(char type, const void* v, size_t n) {
    props_.push_back(type);
    props_.append(static_cast<const char*>(v), n);  // little-endian hosts (x86-64, arm64)
    ++count_;
    return *this;
  }
  Record& Array(char type, const void* data, size_t count, size_t size) {
    props_.push_back(type);
    PutU32(static_cast<uint32_t>(count));
    PutU32(0);  // not compressed
    PutU32(static_cast<uint32_t>(count * size));
    props_.append(static_cast<const char*>(data), count * size);
    ++count_;
    return *this;
  }
  void PutU32(uint32_t v) { AppendU32(&props_, v); }

  std::string name_;
  std::string props_;
  uint32_t count_ = 0;
  bool scope_ = false;
  std::vector<std::unique_ptr<Record>> children_;
};

// A Properties70 entry: P: name, type, label, flags, values.
Record& Prop(Record* props, const std::string& name, const std::string& type, const std::string& label,
             const std::string& flags) {
  return props->Child("P").S(name).S(type).S(label).S(flags);
}

std::string ObjectName(const std::string& name, const std::string& cls) {
  return name + std::string("\0\x01", 2) + cls;
}

std::vector<double> Matrix(const Eigen::Affine3d& a) {
  std::vector<double> m(16);
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) m[4 * c + r] = a.matrix()(r, c);  // column-major, as FBX stores it
  return m;
}

// Euler XYZ angles (degrees) of q, R = Rz * Ry * Rx, the solution closest to
// `near` (unwrapped by whole turns).
Eigen::Vector3d EulerXyz(const Eigen::Quaterniond& q, const Eigen::Vector3d& near) {
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  const double sy = std::clamp(-r(2, 0), -1.0, 1.0);
  Eigen::Vector3d a;
  a.y() = std::asin(sy);
  if (std::abs(sy) < 1 - 1e-12) {
    a.x() = std::atan2(r(2, 1), r(2, 2));
    a.z() = std::atan2(r(1, 0), r(0, 0));
  } else {  // gimbal lock: x and z turn about one axis
    a.x() = 0;
    a.z() = std::atan2(-r(0, 1), r(1, 1));
  }
  a *= 180 / M_PI;
  // The other solution of the same rotation, then whole turns towards `near`.
  const Eigen::Vector3d b(a.x() + 180, 180 - a.y(), a.z() + 180);
  auto unwrap = [&](Eigen::Vector3d v) {
    for (int i = 0; i < 3; ++i) v[i] += 360 * std::round((near[i] - v[i]) / 360);
    return v;
  };
  const Eigen::Vector3d ua = unwrap(a), ub = unwrap(b);
  return (ua - near).squaredNorm() <= (ub - near).squaredNorm() ? ua : ub;
}

struct Ids {
  int64_t next = 1000000;
  int64_t operator()() { return next++; }
};

struct Document {
  Record header{"FBXHeaderExtension"};
  Record settings{"GlobalSettings"};
  Record objects{"Objects"};
  Record connections{"Connections"};
  Ids id;

  void Connect(int64_t child, int64_t parent) { connections.Child("C").S("OO").L(child).L(parent); }
  void ConnectProperty(int64_t child, int64_t parent, const std::string& property) {
    connections.Child("C").S("OP").L(child).L(parent).S(property);
  }
};

void AddHeaderAndSettings(Document* doc) {
  doc->header.Child("FBXHeaderVersion").I(1003);
  doc->header.Child("FBXVersion").I(kVersion);
  doc->header.Child("Creator").S("skinfit");
  doc->settings.Child("Version").I(1000);
  Record& p = doc->settings.Child("Properties70");
  Prop(&p, "UpAxis", "int", "Integer", "").I(1);
  Prop(&p, "UpAxisSign", "int", "Integer", "").I(1);
  Prop(&p, "FrontAxis", "int", "Integer", "").I(2);
  Prop(&p, "FrontAxisSign", "int", "Integer", "").I(1);
  Prop(&p, "CoordAxis", "int", "Integer", "").I(0);
  Prop(&p, "CoordAxisSign", "int", "Integer", "").I(1);
  Prop(&p, "OriginalUpAxis", "int", "Integer", "").I(1);
  Prop(&p, "OriginalUpAxisSign", "int", "Integer", "").I(1);
  Prop(&p, "UnitScaleFactor", "double", "Number", "").D(100);
  Prop(&p, "OriginalUnitScaleFactor", "double", "Number", "").D(100);
  Prop(&p, "TimeMode", "enum", "", "").I(11);  // 24 frames per second
  Prop(&p, "CustomFrameRate", "double", "Number", "").D(24);
}

void AddTransformProps(Record* p, const Trs& t) {
  const Eigen::Vector3d e = EulerXyz(t.rotation, Eigen::Vector3d::Zero());
  Prop(p, "Lcl Translation", "Lcl Translation", "", "A").D(t.translation.x()).D(t.translation.y()).D(t.translation.z());
  Prop(p, "Lcl Rotation", "Lcl Rotation", "", "A").D(e.x()).D(e.y()).D(e.z());
  Prop(p, "Lcl Scaling", "Lcl Scaling", "", "A").D(t.scale.x()).D(t.scale.y()).D(t.scale.z());
  Prop(p, "InheritType", "enum", "", "").I(1);
}

// The skeleton's models (LimbNode) and their hierarchy; returns their ids.
std::vector<int64_t> AddSkeleton(const Skeleton& sk, Document* doc) {
  std::vector<int64_t> ids(sk.size());
  for (int j = 0; j < sk.size(); ++j) {
    ids[j] = doc->id();
    const int64_t attr = doc->id();
    Record& a = doc->objects.Child("NodeAttribute").L(attr).S(ObjectName(sk.names[j], "NodeAttribute")).S("LimbNode");
    a.Child("TypeFlags").S("Skeleton");
    Record& m = doc->objects.Child("Model").L(ids[j]).S(ObjectName(sk.names[j], "Model")).S("LimbNode");
    m.Child("Version").I(232);
    AddTransformProps(&m.Child("Properties70"), sk.rest[j]);
    m.Child("Culling").S("CullingOff");
    doc->Connect(attr, ids[j]);
    doc->Connect(ids[j], sk.parents[j] < 0 ? 0 : ids[sk.parents[j]]);
  }
  return ids;
}

// The mesh model, its geometry and its skin; returns the mesh model's id.
int64_t AddSkinnedMesh(const Rig& rig, const std::vector<int64_t>& joint_ids, Document* doc) {
  const Mesh& mesh = rig.mesh;
  const int64_t model = doc->id(), geometry = doc->id(), skin = doc->id();
  Record& m = doc->objects.Child("Model").L(model).S(ObjectName(rig.name, "Model")).S("Mesh");
  m.Child("Version").I(232);
  AddTransformProps(&m.Child("Properties70"), Trs());
  m.Child("Culling").S("CullingOff");
  Record& g = doc->objects.Child("Geometry").L(geometry).S(ObjectName(rig.name, "Geometry")).S("Mesh");
  // Control points: the DCC's vertices when the mesh records them (its
  // split copies joined again; a DCC reading the file back has its own
  // mesh vertex for vertex), else the vertices. A DCC vertex no vertex
  // records (a loose one the reader never saw) sits at vertex 0.
  const bool dcc = !mesh.source_vertex.empty();
  const int points = dcc ? mesh.source_count() : mesh.vertex_count();
  std::vector<int> first_vertex(points, -1);
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    const int cp = dcc ? mesh.source_vertex[v] : v;
    if (first_vertex[cp] < 0) first_vertex[cp] = v;
  }
  std::vector<double> xyz(3 * static_cast<size_t>(points));
  for (int cp = 0; cp < points; ++cp) {
    const int v = std::max(first_vertex[cp], 0);
    for (int r = 0; r < 3; ++r) xyz[3 * static_cast<size_t>(cp) + r] = mesh.positions(r, v);
  }
  g.Child("Vertices").Doubles(xyz);
  std::vector<int32_t> corners;
  std::vector<double> normals;
  for (int t = 0; t < mesh.triangles.cols(); ++t) {
    for (int c = 0; c < 3; ++c) {
      const int v = mesh.triangles(c, t);
      const int cp = dcc ? mesh.source_vertex[v] : v;
      corners.push_back(c == 2 ? -cp - 1 : cp);  // the polygon's last corner is negated
      if (mesh.has_normals()) {
        for (int r = 0; r < 3; ++r) normals.push_back(mesh.normals(r, v));
      }
    }
  }
  g.Child("PolygonVertexIndex").Ints(corners);
  g.Child("GeometryVersion").I(124);
  if (mesh.has_normals()) {
    Record& n = g.Child("LayerElementNormal").I(0);
    n.Child("Version").I(101);
    n.Child("Name").S("");
    n.Child("MappingInformationType").S("ByPolygonVertex");
    n.Child("ReferenceInformationType").S("Direct");
    n.Child("Normals").Doubles(normals);
    Record& layer = g.Child("Layer").I(0);
    layer.Child("Version").I(100);
    Record& e = layer.Child("LayerElement");
    e.Child("Type").S("LayerElementNormal");
    e.Child("TypedIndex").I(0);
  }
  doc->Connect(model, 0);
  doc->Connect(geometry, model);
  Record& s = doc->objects.Child("Deformer").L(skin).S(ObjectName(rig.name, "Deformer")).S("Skin");
  s.Child("Version").I(101);
  s.Child("Link_DeformAcuracy").D(50);
  doc->Connect(skin, geometry);
  // Per joint: its vertices and weights.
  const Skeleton& sk = rig.skeleton;
  std::vector<std::vector<int32_t>> indexes(sk.size());
  std::vector<std::vector<double>> weights(sk.size());
  const SkinWeights& w = rig.weights;
  for (int cp = 0; cp < points; ++cp) {
    const int v = std::max(first_vertex[cp], 0);  // a DCC vertex's weights: its first vertex's
    for (int k = 0; k < w.max_influences(); ++k) {
      const double x = w.weights(k, v);
      if (x <= 0) continue;
      indexes[w.joints(k, v)].push_back(cp);
      weights[w.joints(k, v)].push_back(x);
    }
  }
  for (int j = 0; j < sk.size(); ++j) {
    if (!sk.deforms[j]) continue;
    const int64_t cluster = doc->id();
    Record& c = doc->objects.Child("Deformer").L(cluster).S(ObjectName(sk.names[j], "SubDeformer")).S("Cluster");
    c.Child("Version").I(100);
    c.Child("UserData").S("").S("");
    c.Child("Indexes").Ints(indexes[j]);
    c.Child("Weights").Doubles(weights[j]);
    // Transform: the mesh's bind matrix in the joint's bind space (the
    // inverse bind matrix: the mesh's own matrix is the identity), as
    // exporters write it and readers take it; TransformLink: the joint's.
    c.Child("Transform").Doubles(Matrix(sk.inverse_bind[j]));
    c.Child("TransformLink").Doubles(Matrix(sk.inverse_bind[j].inverse()));
    doc->Connect(cluster, skin);
    doc->Connect(joint_ids[j], cluster);
  }
  return model;
}

void AddBindPose(const Skeleton& sk, const std::vector<int64_t>& joint_ids, int64_t mesh_model, Document* doc) {
  Record& p = doc->objects.Child("Pose").L(doc->id()).S(ObjectName("BindPose", "Pose")).S("BindPose");
  p.Child("Type").S("BindPose");
  p.Child("Version").I(100);
  int count = 1;
  for (int j = 0; j < sk.size(); ++j) count += sk.deforms[j] ? 1 : 0;
  p.Child("NbPoseNodes").I(count);
  Record& mesh = p.Child("PoseNode");
  mesh.Child("Node").L(mesh_model);
  mesh.Child("Matrix").Doubles(Matrix(Eigen::Affine3d::Identity()));
  for (int j = 0; j < sk.size(); ++j) {
    if (!sk.deforms[j]) continue;
    Record& n = p.Child("PoseNode");
    n.Child("Node").L(joint_ids[j]);
    n.Child("Matrix").Doubles(Matrix(sk.inverse_bind[j].inverse()));
  }
}

// One curve node (T, R or S) of a joint with its three curves.
void AddCurves(const std::string& what, const std::string& property, const std::vector<int64_t>& ticks,
               const std::vector<Eigen::Vector3d>& values, int64_t layer, int64_t model, Document* doc) {
  const int64_t node = doc->id();
  Record& n = doc->objects.Child("AnimationCurveNode").L(node).S(ObjectName(what, "AnimCurveNode")).S("");
  Record& p = n.Child("Properties70");
  const char* axes[3] = {"d|X", "d|Y", "d|Z"};
  for (int a = 0; a < 3; ++a) Prop(&p, axes[a], "Number", "", "A").D(values.front()[a]);
  doc->Connect(node, layer);
  doc->ConnectProperty(node, model, property);
  for (int a = 0; a < 3; ++a) {
    const int64_t curve = doc->id();
    std::vector<float> keys(values.size());
    for (size_t k = 0; k < values.size(); ++k) keys[k] = static_cast<float>(values[k][a]);
    Record& c = doc->objects.Child("AnimationCurve").L(curve).S(ObjectName("", "AnimCurve")).S("");
    c.Child("Default").D(values.front()[a]);
    c.Child("KeyVer").I(4009);
    c.Child("KeyTime").Longs(ticks);
    c.Child("KeyValueFloat").Floats(keys);
    c.Child("KeyAttrFlags").Ints({0x00000104});  // linear
    c.Child("KeyAttrDataFloat").Floats({0, 0, 0, 0});
    c.Child("KeyAttrRefCount").Ints({static_cast<int32_t>(values.size())});
    doc->ConnectProperty(curve, node, axes[a]);
  }
}

// A clip as an animation stack: every joint sampled at the clip's key times.
void AddClip(const Skeleton& sk, const Clip& clip, const std::vector<int64_t>& joint_ids, Document* doc) {
  std::set<double> time_set;
  std::vector<bool> animated(sk.size(), false);
  for (const Channel& ch : clip.channels) {
    time_set.insert(ch.times.begin(), ch.times.end());
    if (ch.joint >= 0 && ch.joint < sk.size()) animated[ch.joint] = true;
  }
  if (time_set.empty()) return;
  const std::vector<double> times(time_set.begin(), time_set.end());
  const double start = times.front();
  std::vector<int64_t> ticks(times.size());
  for (size_t k = 0; k < times.size(); ++k) ticks[k] = std::llround((times[k] - start) * kTicksPerSecond);
  const int64_t stack = doc->id(), layer = doc->id();
  const std::string name = clip.name.empty() ? "Take" : clip.name;
  Record& s = doc->objects.Child("AnimationStack").L(stack).S(ObjectName(name, "AnimStack")).S("");
  Record& sp = s.Child("Properties70");
  Prop(&sp, "LocalStart", "KTime", "Time", "").L(0);
  Prop(&sp, "LocalStop", "KTime", "Time", "").L(ticks.back());
  Prop(&sp, "ReferenceStart", "KTime", "Time", "").L(0);
  Prop(&sp, "ReferenceStop", "KTime", "Time", "").L(ticks.back());
  doc->objects.Child("AnimationLayer").L(layer).S(ObjectName("BaseLayer", "AnimLayer")).S("").EmptyScope();
  doc->Connect(layer, stack);
  std::vector<Pose> poses;
  for (double t : times) poses.push_back(PoseAt(sk, clip, t));
  for (int j = 0; j < sk.size(); ++j) {
    if (!animated[j]) continue;
    std::vector<Eigen::Vector3d> tr, rot, sc;
    Eigen::Vector3d last = EulerXyz(sk.rest[j].rotation, Eigen::Vector3d::Zero());
    for (const Pose& p : poses) {
      const Trs& local = p.local[j];
      tr.push_back(local.translation);
      last = EulerXyz(local.rotation, last);
      rot.push_back(last);
      sc.push_back(local.scale);
    }
    AddCurves("T", "Lcl Translation", ticks, tr, layer, joint_ids[j], doc);
    AddCurves("R", "Lcl Rotation", ticks, rot, layer, joint_ids[j], doc);
    AddCurves("S", "Lcl Scaling", ticks, sc, layer, joint_ids[j], doc);
  }
}

void AppendFooter(std::string* out) {
  // The closing null record of the top level, then the footer every binary
  // FBX ends with: a fixed id, padding to 16 bytes, the version, 120 zero
  // bytes and a fixed tail.
  out->append(13, '\0');
  static const unsigned char kFootId[16] = {0xfa, 0xbc, 0xab, 0x09, 0xd0, 0xc8, 0xd4, 0x66,
                                            0xb1, 0x76, 0xfb, 0x83, 0x1c, 0xf7, 0x26, 0x7e};
  static const unsigned char kTail[16] = {0xf8, 0x5a, 0x8c, 0x6a, 0xde, 0xf5, 0xd9, 0x7e,
                                          0xec, 0xe9, 0x0c, 0xe3, 0x75, 0x8f, 0x29, 0x0b};
  out->append(reinterpret_cast<const char*>(kFootId), 16);
  out->append(4, '\0');
  const size_t pad = 16 - out->size() % 16;
  out->append(pad, '\0');
  Record::AppendU32(out, kVersion);
  out->append(120, '\0');
  out->append(reinterpret_cast<const char*>(kTail), 16);
}

}  // namespace

Status FbxBytes(const GltfAsset& asset, int skinned_mesh, std::string* bytes) {
  if (skinned_mesh < 0 || skinned_mesh >= static_cast<int>(asset.skinned_meshes.size())) {
    return Status::BadInput("FBX output: no skinned mesh " + std::to_string(skinned_mesh));
  }
  const GltfSkinnedMesh& sm = asset.skinned_meshes[skinned_mesh];
  if (!sm.rig.mwe.empty()) {
    return Status::BadInput(
        "FBX output: multi-weight enveloping (--mode mwe) has 12 weights per joint and vertex; FBX skins hold one: "
        "write a .glb");
  }
  // Names FBX readers read back whole: no NUL (it ends the name) and fewer
  // than 1024 bytes (assimp's and others' name buffers).
  std::vector<std::pair<std::string, std::string>> names = {{"mesh", sm.rig.name}};
  for (const std::string& n : sm.rig.skeleton.names) names.emplace_back("joint", n);
  for (const Clip& clip : sm.clips) names.emplace_back("clip", clip.name);
  for (const auto& [what, name] : names) {
    if (name.find('\0') != std::string::npos || name.size() >= kMaxNameBytes) {
      return Status::BadInput("FBX output: " + what + " '" + name.substr(0, std::min<size_t>(name.find('\0'), 60)) +
                              (name.size() > 60 ? "...'" : "'") + " (" + std::to_string(name.size()) + " bytes" +
                              (name.find('\0') != std::string::npos ? ", with a NUL byte" : "") +
                              "): FBX readers keep names of at most " + std::to_string(kMaxNameBytes - 1) +
                              " bytes with no NUL; rename it, or write a .glb");
    }
  }
  Document doc;
  AddHeaderAndSettings(&doc);
  const std::vector<int64_t> joint_ids = AddSkeleton(sm.rig.skeleton, &doc);
  const int64_t mesh_model = AddSkinnedMesh(sm.rig, joint_ids, &doc);
  AddBindPose(sm.rig.skeleton, joint_ids, mesh_model, &doc);
  for (const Clip& clip : sm.clips) AddClip(sm.rig.skeleton, clip, joint_ids, &doc);
  std::string out("Kaydara FBX Binary  \0\x1a\0", 23);
  Record::AppendU32(&out, kVersion);
  for (const Record* r : {&doc.header, &doc.settings, &doc.objects, &doc.connections}) r->Write(&out);
  AppendFooter(&out);
  if (out.size() > 0xffffffffu) return Status::BadInput("FBX output: more than 4 GiB (FBX 7.4 offsets are 32-bit)");
  *bytes = std::move(out);
  return Status::Ok();
}

Status GltfBytesToFbx(const std::string& gltf, int skinned_mesh, std::string* fbx, Warnings* warnings) {
  GltfAsset asset;
  Status s = ParseGltf(gltf, "the fitted glTF", ".", &asset, warnings, ExternalUris::kAllow);  // our own output
  if (!s.ok()) return s;
  return FbxBytes(asset, skinned_mesh, fbx);
}

}  // namespace skinfit
