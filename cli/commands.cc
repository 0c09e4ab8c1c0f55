#include "cli/commands.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <map>
#include <ostream>
#include <sstream>

#include "io/atomic_file.h"
#include "io/bvh_reader.h"
#include "io/fbx_writer.h"
#include "io/file_kind.h"
#include "io/gltf_reader.h"
#include "io/input_files.h"
#include "io/obj_io.h"
#include "io/reference_json.h"
#include "io/rig_reader.h"
#include "io/text_util.h"
#include "model/animation.h"
#include "model/deformer.h"
#include "model/dqs.h"
#include "model/lbs.h"
#include "model/pose.h"

namespace skinfit {

namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool HasKind(const std::string& path, FileKind kind) { return KindOfFile(path) == kind; }

// "1,2.5,3" -> numbers.
bool ParseList(const std::string& text, std::vector<double>* values) {
  values->clear();
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    std::vector<std::string_view> tok = SplitWhitespace(item);
    double v;
    if (tok.size() != 1 || !ParseDouble(tok[0], &v)) return false;
    values->push_back(v);
  }
  return !values->empty();
}

// Union of the clip's key times.
std::vector<double> KeyTimes(const Clip& clip) {
  std::vector<double> t;
  for (const Channel& ch : clip.channels) t.insert(t.end(), ch.times.begin(), ch.times.end());
  std::sort(t.begin(), t.end());
  t.erase(std::unique(t.begin(), t.end()), t.end());
  return t;
}

std::string Histogram(const SkinWeights& w) {
  std::map<int, int> h;
  for (int v = 0; v < w.vertex_count(); ++v) h[w.InfluenceCount(v)]++;
  std::ostringstream ss;
  for (const auto& [k, n] : h) ss << " " << k << ":" << n;
  return ss.str();
}

int InspectGltf(const InspectArgs& args, std::ostream& out, std::ostream& err) {
  GltfAsset asset;
  Warnings warnings;
  Status s = ReadRigAsset(args.file, &asset, &warnings, args.common.Uris());
  PrintWarnings(warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  if (args.json) {
    nlohmann::json j;
    j["file"] = args.file;
    j["format"] = asset.conversion.empty() ? "gltf" : KindOfFile(args.file) == FileKind::kFbx ? "fbx" : "collada";
    if (!asset.conversion.empty()) j["conversion"] = asset.conversion;
    j["nodes"] = asset.node_count;
    j["meshes"] = asset.mesh_count;
    j["skins"] = asset.skin_count;
    j["scene"] = asset.scene;
    nlohmann::json sms = nlohmann::json::array();
    for (const GltfSkinnedMesh& sm : asset.skinned_meshes) {
      const Rig& r = sm.rig;
      int deforming = 0;
      for (bool d : r.skeleton.deforms) deforming += d ? 1 : 0;
      nlohmann::json hist = nlohmann::json::object();
      for (int v = 0; v < r.weights.vertex_count(); ++v) {
        const std::string k = std::to_string(r.weights.InfluenceCount(v));
        hist[k] = hist.value(k, 0) + 1;
      }
      nlohmann::json joints = nlohmann::json::array();
      for (int jt = 0; jt < r.skeleton.size(); ++jt) {
        joints.push_back({{"name", r.skeleton.names[jt]},
                          {"parent", r.skeleton.parents[jt]},
                          {"deforms", static_cast<bool>(r.skeleton.deforms[jt])},
                          {"gltf_node", sm.joint_nodes[jt]}});
      }
      sms.push_back({{"name", r.name},
                     {"gltf_node", sm.node},
                     {"gltf_mesh", sm.mesh},
                     {"gltf_skin", sm.skin},
                     {"vertices", r.mesh.vertex_count()},
                     {"dcc_vertices", r.mesh.source_vertex.empty() ? nlohmann::json(nullptr)
                                                                   : nlohmann::json(r.mesh.source_count())},
                     {"triangles", r.mesh.triangles.cols()},
                     {"primitives", r.mesh.parts.size()},
                     {"normals", r.mesh.has_normals()},
                     {"deforming_joints", deforming},
                     {"joints", joints},
                     {"influence_slots", sm.source_influences},
                     {"influence_histogram", hist},
                     {"weight_sum_min", sm.weight_stats.min_sum},
                     {"weight_sum_max", sm.weight_stats.max_sum},
                     {"bbox_diagonal", r.mesh.BoundingBoxDiagonal()}});
    }
    j["skinned_meshes"] = sms;
    nlohmann::json clips = nlohmann::json::array();
    for (const GltfClipInfo& c : asset.clips) {
      clips.push_back({{"name", c.name},
                       {"start", c.start},
                       {"end", c.end},
                       {"duration", c.end - c.start},
                       {"channels", c.channel_count},
                       {"max_keys", c.max_keys}});
    }
    j["clips"] = clips;
    j["warnings"] = warnings;
    out << j.dump(2) << "\n";
    return kExitOk;
  }
  out << args.file << ": " << (asset.conversion.empty() ? "glTF 2.0" : asset.conversion) << ", " << asset.node_count << " nodes, " << asset.mesh_count << " meshes, "
      << asset.skin_count << " skins, " << asset.skinned_meshes.size() << " skinned mesh nodes, " << asset.clips.size()
      << " animations\n";
  for (const GltfSkinnedMesh& sm : asset.skinned_meshes) {
    const Rig& r = sm.rig;
    int deforming = 0;
    for (bool d : r.skeleton.deforms) deforming += d ? 1 : 0;
    out << "skinned mesh '" << r.name << "' (node " << sm.node << ", mesh " << sm.mesh << ", skin " << sm.skin
        << "): " << r.mesh.vertex_count() << " vertices, " << r.mesh.triangles.cols() << " triangles, "
        << r.mesh.parts.size() << " primitives, normals " << (r.mesh.has_normals() ? "yes" : "no") << "\n";
    if (!r.mesh.source_vertex.empty()) {
      out << "  DCC vertices: " << r.mesh.source_count()
          << (r.mesh.source_is_identity() ? " (vertex i is the DCC's vertex i)"
                                          : " (targets in the DCC's vertex order are mapped; docs/reference.md)")
          << "\n";
    }
    out << "  bounding box diagonal " << r.mesh.BoundingBoxDiagonal() << "\n";
    out << "  joints: " << deforming << " in the skin, " << (r.skeleton.size() - deforming)
        << " ancestors (structural)\n";
    out << "  influences per vertex (count:vertices):" << Histogram(r.weights) << "  (" << sm.source_influences
        << " slots in the file)\n";
    out << "  weight sums in the file: " << sm.weight_stats.min_sum << " to " << sm.weight_stats.max_sum << "\n";
    for (int j = 0; j < r.skeleton.size(); ++j) {
      out << "    " << std::setw(3) << j << " " << r.skeleton.names[j] << "  parent "
          << (r.skeleton.parents[j] < 0 ? std::string("-") : r.skeleton.names[r.skeleton.parents[j]])
          << (r.skeleton.deforms[j] ? "" : "  (structural)") << "\n";
    }
  }
  for (size_t c = 0; c < asset.clips.size(); ++c) {
    const GltfClipInfo& info = asset.clips[c];
    out << "animation " << c << " '" << info.name << "': " << info.start << " to " << info.end << " s ("
        << info.end - info.start << " s), " << info.channel_count << " channels, up to " << info.max_keys << " keys\n";
  }
  return kExitOk;
}

const char* ChannelName(BvhChannel c) {
  switch (c) {
    case BvhChannel::kXposition:
      return "Xposition";
    case BvhChannel::kYposition:
      return "Yposition";
    case BvhChannel::kZposition:
      return "Zposition";
    case BvhChannel::kXrotation:
      return "Xrotation";
    case BvhChannel::kYrotation:
      return "Yrotation";
    case BvhChannel::kZrotation:
      return "Zrotation";
  }
  return "?";
}

int InspectBvh(const InspectArgs& args, std::ostream& out, std::ostream& err) {
  Bvh bvh;
  Warnings warnings;
  Status s = ReadBvh(args.file, &bvh, &warnings);
  PrintWarnings(warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  int end_sites = 0;
  for (bool e : bvh.end_site) end_sites += e ? 1 : 0;
  if (args.json) {
    nlohmann::json joints = nlohmann::json::array();
    for (int j = 0; j < bvh.skeleton.size(); ++j) {
      nlohmann::json ch = nlohmann::json::array();
      for (BvhChannel c : bvh.channels[j]) ch.push_back(ChannelName(c));
      joints.push_back({{"name", bvh.skeleton.names[j]},
                        {"parent", bvh.skeleton.parents[j]},
                        {"endsite", static_cast<bool>(bvh.end_site[j])},
                        {"channels", ch}});
    }
    nlohmann::json j = {{"file", args.file},
                        {"format", "bvh"},
                        {"joints", joints},
                        {"joint_count", bvh.skeleton.size() - end_sites},
                        {"end_sites", end_sites},
                        {"channels", bvh.channel_count},
                        {"frames", bvh.frame_count},
                        {"frame_time", bvh.frame_time},
                        {"duration", bvh.frame_count * bvh.frame_time},
                        {"warnings", warnings}};
    out << j.dump(2) << "\n";
    return kExitOk;
  }
  out << args.file << ": BVH, " << bvh.skeleton.size() - end_sites << " joints + " << end_sites << " end sites, "
      << bvh.channel_count << " channels, " << bvh.frame_count << " frames at " << bvh.frame_time << " s ("
      << bvh.frame_count * bvh.frame_time << " s)\n";
  for (int j = 0; j < bvh.skeleton.size(); ++j) {
    out << "  " << std::setw(3) << j << " " << bvh.skeleton.names[j] << "  parent "
        << (bvh.skeleton.parents[j] < 0 ? std::string("-") : bvh.skeleton.names[bvh.skeleton.parents[j]]);
    if (bvh.end_site[j]) out << "  (end site)";
    for (BvhChannel c : bvh.channels[j]) out << " " << ChannelName(c);
    out << "\n";
  }
  return kExitOk;
}

int InspectObj(const InspectArgs& args, std::ostream& out, std::ostream& err) {
  Mesh mesh;
  Warnings warnings;
  Status s = ReadObj(args.file, &mesh, &warnings);
  PrintWarnings(warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  if (args.json) {
    nlohmann::json j = {{"file", args.file},
                        {"format", "obj"},
                        {"vertices", mesh.vertex_count()},
                        {"triangles", mesh.triangles.cols()},
                        {"normals", mesh.has_normals()},
                        {"bbox_diagonal", mesh.BoundingBoxDiagonal()},
                        {"warnings", warnings}};
    out << j.dump(2) << "\n";
    return kExitOk;
  }
  out << args.file << ": OBJ, " << mesh.vertex_count() << " vertices, " << mesh.triangles.cols()
      << " triangles, normals " << (mesh.has_normals() ? "yes" : "no") << ", bounding box diagonal "
      << mesh.BoundingBoxDiagonal() << "\n";
  return kExitOk;
}

int PoseBvh(const PoseArgs& args, std::ostream& out, std::ostream& err) {
  if (!args.times.empty() || !args.clip.empty() || !args.mesh.empty()) {
    return Usage("--times, --clip and --mesh are for glTF rigs; a BVH takes --frames", err);
  }
  if (!HasKind(args.out, FileKind::kJson))
    return Usage("a BVH is posed into joint positions: --out must be .json", err);
  Bvh bvh;
  Warnings warnings;
  Status s = ReadBvh(args.rig, &bvh, &warnings);
  PrintWarnings(warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  std::vector<int> chosen;
  if (args.frames.empty()) {
    for (int f = 0; f < bvh.frame_count; ++f) chosen.push_back(f);
  } else {
    s = BvhFrameRange(args.frames, bvh.frame_count, args.rig, &chosen);
    if (!s.ok()) return Fail(s, err);
  }
  std::vector<JointInfo> joints;
  for (int j = 0; j < bvh.skeleton.size(); ++j) {
    joints.push_back({bvh.skeleton.names[j], bvh.skeleton.parents[j], static_cast<bool>(bvh.end_site[j])});
  }
  std::vector<JointFrame> frames;
  std::vector<Eigen::Affine3d> global;
  for (int f : chosen) {
    ComputeGlobalTransforms(bvh.skeleton, bvh.FramePose(f), &global);
    JointFrame jf;
    jf.frame = f;
    jf.t = f * bvh.frame_time;
    jf.positions.resize(3, bvh.skeleton.size());
    for (int j = 0; j < bvh.skeleton.size(); ++j) jf.positions.col(j) = global[j].translation();
    frames.push_back(std::move(jf));
  }
  s = WriteFileAtomically(args.out, JointFramesJson(args.rig, bvh.frame_time, bvh.frame_count, joints, frames).dump());
  if (!s.ok()) return Fail(s, err);
  if (!args.common.quiet) err << "posed " << frames.size() << " frames of " << args.rig << " -> " << args.out << "\n";
  return kExitOk;
}

// The skinned meshes `pose` evaluates: all, or the one named or numbered.
Status ChooseMeshes(const PoseArgs& args, const GltfAsset& asset, std::vector<const GltfSkinnedMesh*>* chosen) {
  if (args.mesh.empty()) {
    for (const GltfSkinnedMesh& sm : asset.skinned_meshes) chosen->push_back(&sm);
    if (!chosen->empty()) return Status::Ok();
  }
  int index = -1;
  const Status s = ChooseSkinnedMesh(asset, args.mesh, args.rig, &index);
  if (s.ok()) chosen->push_back(&asset.skinned_meshes[index]);
  return s;
}

// Every chosen mesh has what `deformer` needs.
Status CheckDeformable(const PoseArgs& args, const std::vector<const GltfSkinnedMesh*>& chosen, Deformer deformer) {
  for (const GltfSkinnedMesh* sm : chosen) {
    if (deformer == Deformer::kMwe && sm->rig.mwe.empty()) {
      return Status::BadInput(args.rig + ": skinned mesh '" + sm->rig.name +
                              "' has no multi-weight coefficients (fit it with --mode mwe)");
    }
  }
  return Status::Ok();
}

int PoseGltf(const PoseArgs& args, std::ostream& out, std::ostream& err) {
  if (!args.frames.empty()) return Usage("--frames is for BVH files; a glTF rig takes --clip and --times", err);
  const bool to_obj = HasKind(args.out, FileKind::kObj);
  if (!to_obj && !HasKind(args.out, FileKind::kJson)) return Usage("--out must end in .json or .obj", err);
  Deformer deformer;
  if (!ParseDeformer(args.deform, &deformer))
    return Usage("--deform must be lbs, dqs or mwe, got '" + args.deform + "'", err);
  GltfAsset asset;
  Warnings warnings;
  Status s = ReadRigAsset(args.rig, &asset, &warnings, args.common.Uris());
  PrintWarnings(warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  if (asset.skinned_meshes.empty()) return Fail(Status::BadInput(args.rig + ": has no skinned mesh"), err);
  std::vector<const GltfSkinnedMesh*> chosen;
  s = ChooseMeshes(args, asset, &chosen);
  if (!s.ok()) return Fail(s, err);
  int clip = -1;
  if (!args.clip.empty()) {
    if (Lower(args.clip) != "none") {
      clip = asset.FindClip(args.clip);
      if (clip < 0) return Fail(Status::BadInput(args.rig + ": no animation '" + args.clip + "'" + asset.ClipList()), err);
    }
  } else if (!asset.clips.empty()) {
    clip = 0;
  }
  std::vector<double> times;
  if (!args.times.empty()) {
    if (!ParseList(args.times, &times)) {
      return Usage("--times must be a comma-separated list of numbers, got '" + args.times + "'", err);
    }
  } else if (clip >= 0) {
    times = KeyTimes(chosen.front()->clips[clip]);
    if (times.empty()) times = {0.0};
  } else {
    times = {0.0};
  }
  if (to_obj && times.size() != 1) return Usage("an .obj output holds one pose: give exactly one --times value", err);
  s = CheckDeformable(args, chosen, deformer);
  if (!s.ok()) return Fail(s, err);
  std::vector<PosedSample> samples;
  for (double t : times) {
    PosedSample sample;
    sample.t = t;
    for (const GltfSkinnedMesh* sm : chosen) {
      const Pose pose = clip >= 0 ? PoseAt(sm->rig.skeleton, sm->clips[clip], t) : RestPose(sm->rig.skeleton);
      const Eigen::Matrix3Xd world = Deform(sm->rig, pose, deformer);
      for (const MeshPart& part : sm->rig.mesh.parts) {
        PosedPart p;
        p.name = part.name;
        p.gltf_node = part.source_node;
        p.gltf_mesh = part.source_mesh;
        p.gltf_primitive = part.source_primitive;
        p.positions = world.middleCols(part.first_vertex, part.vertex_count);
        sample.meshes.push_back(std::move(p));
      }
    }
    samples.push_back(std::move(sample));
  }
  if (to_obj) {
    int total = 0, tris = 0;
    for (const GltfSkinnedMesh* sm : chosen) {
      total += sm->rig.mesh.vertex_count();
      tris += static_cast<int>(sm->rig.mesh.triangles.cols());
    }
    Eigen::Matrix3Xd pos(3, total);
    Eigen::Matrix3Xi tri(3, tris);
    int v0 = 0, t0 = 0, k = 0;
    for (const GltfSkinnedMesh* sm : chosen) {
      for (const MeshPart& part : sm->rig.mesh.parts) {
        pos.middleCols(v0 + part.first_vertex, part.vertex_count) = samples[0].meshes[k++].positions;
      }
      const Eigen::Matrix3Xi& st = sm->rig.mesh.triangles;
      tri.middleCols(t0, st.cols()) = st.array() + v0;
      v0 += sm->rig.mesh.vertex_count();
      t0 += static_cast<int>(st.cols());
    }
    s = WriteObj(args.out, pos, Eigen::Matrix3Xd(3, 0), tri, 9);
  } else {
    const std::string clip_name = clip >= 0 ? asset.clips[clip].name : "";
    const double duration = clip >= 0 ? asset.clips[clip].end : 0.0;
    s = WriteFileAtomically(args.out, SkinSamplesJson(args.rig, clip, clip_name, duration, samples).dump());
  }
  if (!s.ok()) return Fail(s, err);
  if (!args.common.quiet) {
    err << "posed " << chosen.size() << " skinned mesh(es) at " << times.size() << " time(s) -> " << args.out << "\n";
  }
  return kExitOk;
}

}  // namespace

std::string ApplyCommonFlags(const CommonFlags& common) {
  if (common.max_input_mb == 0) return "";
  if (!(common.max_input_mb >= 1 && common.max_input_mb <= 1048576)) {
    return "--max-input-mb must be from 1 to 1048576 (MiB)";
  }
  InputLimits limits;
  limits.text_bytes = static_cast<uint64_t>(common.max_input_mb * 1048576.0);
  limits.binary_bytes = std::max(limits.binary_bytes, limits.text_bytes);
  SetInputLimits(limits);
  return "";
}

void PrintWarnings(const Warnings& warnings, const CommonFlags& common, std::ostream& err) {
  if (common.quiet) return;
  for (const std::string& w : warnings) err << "warning: " << w << "\n";
}

int Fail(const Status& s, std::ostream& err) {
  err << "error: " << s.message() << "\n";
  return ExitCodeFor(s);
}

int Usage(const std::string& message, std::ostream& err) {
  err << "error: " << message << "\n";
  return kExitUsage;
}

int ExitCodeFor(const Status& status) {
  switch (status.code()) {
    case StatusCode::kOk:
      return kExitOk;
    case StatusCode::kBadInput:
      return kExitBadInput;
    case StatusCode::kFitFailed:
      return kExitFitFailed;
    case StatusCode::kCancelled:
      return kExitFitFailed;
    case StatusCode::kWriteFailed:
      return kExitWriteFailed;
  }
  return kExitFitFailed;
}

int ReadRigSource(const std::string& rig, const std::string& mesh, const CommonFlags& common, RigSource* source,
                  std::ostream& err) {
  Warnings warnings;
  const Status s = source->Read(rig, mesh, common.Uris(), &warnings);
  PrintWarnings(warnings, common, err);
  if (s.ok()) return kExitOk;
  // Several meshes and no --mesh: the command line is incomplete (exit 1).
  const bool several = s.code() == StatusCode::kBadInput && source->asset && mesh.empty() &&
                       source->asset->skinned_meshes.size() > 1;
  return several ? Usage(s.message(), err) : Fail(s, err);
}

int RunInspect(const InspectArgs& args, std::ostream& out, std::ostream& err) {
  switch (KindOfFile(args.file)) {
    case FileKind::kGltfText:
    case FileKind::kGltfBinary:
    case FileKind::kFbx:
    case FileKind::kCollada:
      return InspectGltf(args, out, err);
    case FileKind::kBvh:
      return InspectBvh(args, out, err);
    case FileKind::kObj:
      return InspectObj(args, out, err);
    default:
      break;
  }
  return Fail(Status::BadInput(args.file + ": unknown file type (expected .gltf, .glb, .fbx, .dae, .bvh or .obj)"), err);
}

int RunPose(const PoseArgs& args, std::ostream& out, std::ostream& err) {
  switch (KindOfFile(args.rig)) {
    case FileKind::kGltfText:
    case FileKind::kGltfBinary:
    case FileKind::kFbx:
    case FileKind::kCollada:
      return PoseGltf(args, out, err);
    case FileKind::kBvh:
      return PoseBvh(args, out, err);
    default:
      break;
  }
  return Fail(Status::BadInput(args.rig + ": a rig to pose must be .gltf, .glb or .bvh"), err);
}

}  // namespace skinfit
