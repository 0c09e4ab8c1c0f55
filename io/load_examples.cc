#include "io/load_examples.h"

#include <fnmatch.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <new>
#include <numeric>
#include <random>
#include <set>
#include <sstream>
#include <system_error>
#include <thread>
#include <tuple>

#include "io/assimp_reader.h"
#include "io/correspondence.h"
#include "io/file_kind.h"
#include "io/gltf_target.h"
#include "io/input_files.h"
#include "io/npy.h"
#include "io/obj_io.h"
#include "io/rig_reader.h"
#include "io/target_map.h"
#include "model/animation.h"
#include "model/lbs.h"
#include "model/weld.h"
#include "model/work_limits.h"

namespace skinfit {

namespace {

using json = nlohmann::json;

// When a target's vertex count is that of the rig's mesh with coincident
// rest vertices welded, says so and what to do.
std::string WeldHint(const Mesh& mesh, long long target_vertices) {
  const std::vector<int> rep = WeldRepresentatives(mesh.positions, TargetMatchTolerance(mesh.BoundingBoxDiagonal()));
  long long distinct = 0;
  for (int v = 0; v < mesh.vertex_count(); ++v) distinct += rep[v] == v ? 1 : 0;
  if (distinct != target_vertices || target_vertices == mesh.vertex_count()) return "";
  return " at " + std::to_string(distinct) +
         " distinct rest positions: the target looks welded; give the welded rest mesh as \"target_rest\" to map "
         "it onto the rig's vertices";
}

// A target whose positions are not finite, or so far from the rig's mesh
// (over 1e6 of its diagonals) that it cannot be a pose of it: squared
// distances would overflow, and no unit or axis convention explains it.
Status CheckTargetRange(const Mesh& mesh, const Eigen::Matrix3Xd& target, const std::string& what) {
  const Eigen::Vector3d center = 0.5 * (mesh.positions.rowwise().minCoeff() + mesh.positions.rowwise().maxCoeff());
  const double reach = 1e6 * std::max(mesh.BoundingBoxDiagonal(), 1e-300);
  for (Eigen::Index v = 0; v < target.cols(); ++v) {
    const Eigen::Vector3d p = target.col(v);
    if (!p.allFinite()) return Status::BadInput(what + ": vertex " + std::to_string(v) + " is not finite");
    if ((p - center).cwiseAbs().maxCoeff() > reach) {
      std::ostringstream o;
      o << what << ": vertex " << v << " is at (" << p.x() << ", " << p.y() << ", " << p.z()
        << "), more than 1e6 times the rig's size from it: not a pose of this rig";
      return Status::BadInput(o.str());
    }
  }
  return Status::Ok();
}

constexpr int kTargetSpaceSample = 256;

// The rig's mesh as an example's pose shows it: skinned by the input
// weights, or its rest where it has none. What a target is compared with.
Eigen::Matrix3Xd PosedReference(const Rig& rig, const Pose& pose) {
  if (!rig.has_weights()) return rig.mesh.positions;
  Eigen::Matrix3Xd posed;
  SkinLbs(SkinningMatrices(rig.skeleton, rig.CompletePose(pose)), rig.weights, rig.mesh.positions, &posed);
  return posed;
}

// A target far from the rig's posed mesh (`posed`, by the input weights)
// that an axis swap or a unit scale brings close is refused with the
// "target_space" to set; one far off that nothing explains is warned about
// (once per kind).
Status CheckTargetSpace(const Rig& rig, const Eigen::Matrix3Xd& posed_mesh, const Eigen::Matrix3Xd& target,
                        const std::string& what, std::map<std::string, std::pair<std::string, int>>* warned) {
  if (!rig.has_weights()) return Status::Ok();
  // On at most kTargetSpaceSample vertices (256), evenly spaced through the mesh:
  // an axis swap or a unit shows on any of them, and the search over axes
  // and units stays that of a small mesh per example.
  const int v_count = rig.mesh.vertex_count();
  const int n = std::min(v_count, kTargetSpaceSample);
  Eigen::Matrix3Xd posed(3, n), sample(3, n);
  for (int i = 0; i < n; ++i) {
    const int v = static_cast<int>(static_cast<long long>(i) * v_count / n);
    posed.col(i) = posed_mesh.col(v);
    sample.col(i) = target.col(v);
  }
  const double diagonal = rig.mesh.BoundingBoxDiagonal();
  TargetSpace space;
  double before = 0, after = 0;
  const bool found = DetectTargetSpace(sample, posed, diagonal, &space, &before, &after);
  std::ostringstream far;
  far << what << " is far from the rig's posed mesh (RMS distance " << before << ", " << 100 * before / diagonal
      << "% of the diagonal)";
  if (found) {
    const bool z_up = space.axes == (Eigen::Matrix3d() << 1, 0, 0, 0, 0, 1, 0, -1, 0).finished();
    std::ostringstream fix;
    fix << far.str() << "; it "
        << (z_up                      ? "looks Z-up"
            : space.axes.isIdentity() ? "looks like other units"
                                      : "looks like other axes")
        << (space.scale != 1 && !space.axes.isIdentity() ? " and units" : "")
        << ": with \"target_space\": " << space.ToJson().dump() << " it comes within " << after
        << "; set that in the manifest";
    return Status::BadInput(fix.str());
  }
  if (before > 0.1 * diagonal) {
    auto& [first, count] = (*warned)["far from the posed rig"];
    if (count++ == 0) first = far.str() + ": is it in the rig's space, posed as its example says?";
  }
  return Status::Ok();
}

// One target file, OBJ or glTF: its part chosen by `object`, the rig's mesh
// name, then `count` vertices (< 0: any; io/target_pick.h); a glTF's morph
// target when `morph` is not empty.
// An OBJ target read ahead of the examples' loop (the files are read in
// parallel; the loop takes them in example order, so errors and warnings
// come out as a sequential read gives them).
struct ReadObjTarget {
  Status status;
  Mesh mesh;  // positions only (the faces are not needed)
  std::vector<ObjObject> objects;
  Warnings warnings;
};
using ObjTargetCache = std::map<std::string, ReadObjTarget>;

void ReadObjTargetsInParallel(const std::vector<std::string>& paths, ObjTargetCache* cache) {
  std::vector<ReadObjTarget> read(paths.size());
  std::atomic<size_t> next{0};
  auto work = [&] {
    for (size_t i; (i = next++) < paths.size();) {
      try {
        read[i].status = ReadObj(paths[i], &read[i].mesh, &read[i].warnings, &read[i].objects);
        read[i].mesh.triangles.resize(3, 0);
      } catch (const std::bad_alloc&) {
        read[i] = ReadObjTarget();
        read[i].status = Status::FitFailed(paths[i] + ": out of memory reading the target");
      }
    }
  };
  const size_t threads = std::min<size_t>({paths.size(), std::max(1u, std::thread::hardware_concurrency()), 8});
  std::vector<std::thread> pool;
  for (size_t t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  for (size_t i = 0; i < paths.size(); ++i) (*cache)[paths[i]] = std::move(read[i]);
}

Status ReadTargetFile(const std::string& path, const std::string& object, const std::string& rig_name, long long count,
                      const std::string& morph, ExternalUris uris, GltfTarget* out, Warnings* warnings,
                      const ObjTargetCache* cache) {
  if (IsRigFile(path)) {
    GltfTargetQuery query;
    query.wanted = object;
    query.rig_name = rig_name;
    query.vertex_count = count;
    query.morph = morph;
    query.uris = uris;
    return ReadGltfTarget(path, query, out, warnings);
  }
  if (!morph.empty()) {
    return Status::BadInput(path + ": morph target '" + morph + "': morph targets are read from glTF files");
  }
  const auto cached = cache ? cache->find(path) : ObjTargetCache::const_iterator();
  if (cache && cached != cache->end()) {
    const ReadObjTarget& r = cached->second;
    if (warnings) warnings->insert(warnings->end(), r.warnings.begin(), r.warnings.end());
    if (!r.status.ok()) return r.status;
    out->bind_space = false;
    return ChooseObjObject(path, r.mesh, r.objects, object, rig_name, static_cast<int>(std::max(count, -1LL)),
                           &out->positions);
  }
  Mesh mesh;
  std::vector<ObjObject> objects;
  Status s = ReadObj(path, &mesh, warnings, &objects);
  if (!s.ok()) return s;
  out->bind_space = false;
  return ChooseObjObject(path, mesh, objects, object, rig_name, static_cast<int>(std::max(count, -1LL)),
                         &out->positions);
}

// A clip of a glTF pose source retargeted to the rig's joints by name.
Clip Retarget(const GltfAsset& source, int clip, const Skeleton& rig) {
  Clip out;
  out.name = source.node_clips[clip].name;
  const std::vector<int> to_rig = JointsByName(source.node_names, rig);
  for (const Channel& ch : source.node_clips[clip].channels) {
    const int j = to_rig[ch.joint];
    if (j < 0) continue;
    Channel c = ch;
    c.joint = j;
    out.channels.push_back(std::move(c));
  }
  return out;
}

// Deterministic across standard libraries: Fisher-Yates on raw mt19937 output.
std::vector<int> SeededPermutation(int n, unsigned seed) {
  std::vector<int> p(n);
  for (int i = 0; i < n; ++i) p[i] = i;
  std::mt19937 rng(seed);
  for (int i = n - 1; i > 0; --i) {
    const int j = static_cast<int>(rng() % static_cast<unsigned>(i + 1));
    std::swap(p[i], p[j]);
  }
  return p;
}

}  // namespace

Status LoadedExamples::Validate() const {
  const LoadedExamples& in = *this;
  Status s = in.rig.Validate();
  if (!s.ok()) return s.WithPrefix("rig");
  const int v_count = in.rig.mesh.vertex_count();
  s = CheckRestMesh(in.rig.mesh);
  if (!s.ok()) return s.WithPrefix("rig");
  if (in.asset) {
    if (in.skinned_mesh < 0 || in.skinned_mesh >= static_cast<int>(in.asset->skinned_meshes.size())) {
      return Status::BadInput("skinned_mesh " + std::to_string(in.skinned_mesh) + " is not a skinned mesh of the asset (" +
                              std::to_string(in.asset->skinned_meshes.size()) + ")");
    }
    if (in.asset->skinned_meshes[in.skinned_mesh].rig.mesh.vertex_count() != v_count) {
      return Status::BadInput("the asset's skinned mesh has " +
                              std::to_string(in.asset->skinned_meshes[in.skinned_mesh].rig.mesh.vertex_count()) +
                              " vertices, the rig " + std::to_string(v_count));
    }
  }
  const ExampleSet& ex = in.examples;
  if (ex.size() == 0) return Status::BadInput("no examples");
  if (ex.targets.rows() != 3 * ex.size() || ex.targets.cols() != v_count) {
    return Status::BadInput("example targets are " + std::to_string(ex.targets.rows()) + " x " +
                            std::to_string(ex.targets.cols()) + ", not 3E x V = " + std::to_string(3 * ex.size()) +
                            " x " + std::to_string(v_count));
  }
  if (ex.training < 1 || ex.training > ex.size()) {
    return Status::BadInput("training is " + std::to_string(ex.training) + " of " + std::to_string(ex.size()) +
                            " examples; at least one must train");
  }
  for (int e = 0; e < ex.size(); ++e) {
    const Example& x = ex.examples[e];
    if (x.holdout != (e >= ex.training)) {
      return Status::BadInput("example '" + x.name + "': training examples must come first, then the held-out ones");
    }
    if (!(x.weight > 0) || !std::isfinite(x.weight)) {
      return Status::BadInput("example '" + x.name + "' has a weight that is not positive");
    }
    if (static_cast<int>(x.pose.local.size()) > in.rig.skeleton.size()) {
      return Status::BadInput("example '" + x.name + "' has a pose of " + std::to_string(x.pose.local.size()) +
                              " joints; the rig has " + std::to_string(in.rig.skeleton.size()));
    }
    for (const Trs& t : x.pose.local) {
      if (!t.translation.allFinite() || !t.scale.allFinite() || !t.rotation.coeffs().allFinite()) {
        return Status::BadInput("example '" + x.name + "' has a pose that is not finite");
      }
    }
  }
  if (!ex.targets.allFinite()) return Status::BadInput("example targets are not finite");
  if (!in.manifest_index.empty() && in.manifest_index.size() != static_cast<size_t>(ex.size())) {
    return Status::BadInput("manifest_index has " + std::to_string(in.manifest_index.size()) + " entries for " +
                            std::to_string(ex.size()) + " examples");
  }
  return Status::Ok();
}

namespace {

// holdout {"clips": [...]}: the examples posed from a listed clip. A clip
// matches as written, or, for examples posed from the rig's own glTF, when
// both name the same animation (by name or index).
Status HeldOutClips(const Manifest& m, const GltfAsset* rig_asset, const std::string& manifest_path,
                    std::vector<char>* held) {
  auto same_clip = [&](const ManifestExample& e, const std::string& c) {
    if (e.clip == c) return true;
    const bool from_rig = e.pose_source.empty() && (m.pose_source.empty() || m.pose_source == m.rig_gltf);
    if (!from_rig || !rig_asset) return false;
    const int a = rig_asset->FindClip(e.clip), b = rig_asset->FindClip(c);
    return a >= 0 && a == b;
  };
  for (const std::string& c : m.holdout.clips) {
    bool used = false;
    for (size_t e = 0; e < m.examples.size(); ++e) {
      if (m.examples[e].clip.empty() || !same_clip(m.examples[e], c)) continue;
      (*held)[e] = 1;
      used = true;
    }
    if (!used) {
      std::string names;
      if (rig_asset) names = rig_asset->ClipList("the rig has ");
      return Status::BadInput(manifest_path + ": holdout: no example is posed from clip '" + c + "'" + names);
    }
  }
  return Status::Ok();
}

}  // namespace

namespace {

// What loading the examples keeps between its stages: the files read once
// (pose sources, .npy arrays, OBJ targets read ahead), the retargeted clips,
// the target map and the warnings gathered by kind.
struct Loader {
  std::string manifest_path;
  std::string item = "example";  // what errors call an example ("frame" in a sequence)
  ExternalUris uris = ExternalUris::kInsideAssetFolder;
  Warnings* warnings = nullptr;
  LoadedExamples le;
  std::map<std::string, std::shared_ptr<GltfAsset>> gltf_sources;
  std::map<std::string, std::shared_ptr<Bvh>> bvh_sources;
  std::map<std::pair<std::string, int>, Clip> clips;  // (source, clip) -> retargeted
  int unmatched_warned = 0;
  TargetMap target_map;  // targets of another topology map through its rest mesh
  bool mapped = false;
  std::map<std::string, std::pair<std::string, int>> target_warnings;  // kind -> (first warning, targets)
  std::map<std::string, std::shared_ptr<NpyArray>> npy_targets;
  ObjTargetCache obj_targets;
  std::vector<std::pair<int, int>> rig_edges;  // the rig's triangle edges (io/correspondence.h), made once
};

// The rig file: the override, or the manifest's glTF, FBX or Collada file
// ("" for a BVH + OBJ rig).
std::string RigFile(const std::string& rig_override, const Manifest& m) {
  return !rig_override.empty() ? rig_override : (m.rig_gltf.empty() ? "" : m.Resolve(m.rig_gltf));
}

// The rig: the override, the manifest's glTF, or its BVH + OBJ.
Status LoadRig(const std::string& rig_override, Loader* ld) {
  const Manifest& m = ld->le.manifest;
  LoadedExamples& le = ld->le;
  const std::string rig_gltf = RigFile(rig_override, m);
  Status s;
  if (!rig_gltf.empty()) {
    auto asset = std::make_shared<GltfAsset>();
    s = ReadRigAsset(rig_gltf, asset.get(), ld->warnings, ld->uris);
    if (!s.ok()) return s.WithPrefix(ld->manifest_path + ": rig");
    s = ChooseSkinnedMesh(*asset, m.mesh, rig_gltf, &le.skinned_mesh);
    if (!s.ok()) return s.WithPrefix(ld->manifest_path + ": rig");
    le.rig = asset->skinned_meshes[le.skinned_mesh].rig;
    le.asset = asset;
    if (rig_override.empty()) ld->gltf_sources[rig_gltf] = asset;
  } else {
    auto bvh = std::make_shared<Bvh>();
    s = ReadBvhObjRig(m.Resolve(m.rig_skeleton), m.Resolve(m.rig_mesh), &le.rig, bvh.get(), ld->warnings);
    if (!s.ok()) return s.WithPrefix(ld->manifest_path + ": rig");
    le.rig_bvh = bvh;
    ld->bvh_sources[m.Resolve(m.rig_skeleton)] = bvh;
  }
  return Status::Ok();
}


// The map of targets of another topology onto the rig (manifest target_rest).
Status LoadTargetMap(Loader* ld) {
  const Manifest& m = ld->le.manifest;
  const Rig& rig = ld->le.rig;
  const Skeleton& sk = rig.skeleton;
  ld->mapped = !m.target_rest.empty();
  if (!ld->mapped) return Status::Ok();
  const std::string rest_path = m.Resolve(m.target_rest);
  GltfTarget rest;
  Status s = ReadTargetFile(rest_path, m.target_object, rig.name, -1, "", ld->uris, &rest, ld->warnings, nullptr);
  if (s.ok()) {
    // The rig's mesh as its rest pose shows it (what the DCC's rest mesh
    // is): a glTF's bind-space positions skinned at the rest pose, which
    // is not the identity when the skin's bind matrices hold a transform
    // (CesiumMan's are Z-up).
    Eigen::Matrix3Xd rig_rest = rig.mesh.positions;
    if (rig.has_weights()) {
      SkinLbs(SkinningMatrices(sk, rig.CompletePose(RestPose(sk))), rig.weights, rig.mesh.positions, &rig_rest);
    }
    s = MakeTargetMap(rig_rest, rest.positions, TargetMatchTolerance(rig.mesh.BoundingBoxDiagonal()), rest_path,
                      &ld->target_map);
  }
  return s.ok() ? s : s.WithPrefix(ld->manifest_path + ": target_rest");
}

// The examples' OBJ targets, read ahead in parallel.
void ReadAheadObjTargets(const std::vector<int>& order, Loader* ld) {
  const Manifest& m = ld->le.manifest;
  std::vector<std::string> paths;
  std::set<std::string> seen;
  for (int mi : order) {
    const ManifestExample& me = m.examples[mi];
    if (!me.morph.empty() || me.target.empty()) continue;
    const std::string target = m.Resolve(me.target);
    if (KindOfFile(target) == FileKind::kObj && seen.insert(target).second) paths.push_back(target);
  }
  ReadObjTargetsInParallel(paths, &ld->obj_targets);
}

// The pose at `time` of clip `clip` of the glTF `source` (read once).
Status ClipPose(const std::string& source, const std::string& clip, double time, const std::string& frame_note,
                const std::string& where, Loader* ld, Pose* pose) {
  const Skeleton& sk = ld->le.rig.skeleton;
  if (!IsRigFile(source)) {
    return Status::BadInput(where + ": a clip pose needs a glTF, FBX or Collada pose source, not " + source);
  }
  auto& asset = ld->gltf_sources[source];
  if (!asset) {
    asset = std::make_shared<GltfAsset>();
    Status s = ReadRigAsset(source, asset.get(), ld->warnings, ld->uris);
    if (!s.ok()) return s.WithPrefix(where);
  }
  const int c = asset->FindClip(clip);
  if (c < 0) return Status::BadInput(where + ": " + source + " has no animation '" + clip + "'" + asset->ClipList());
  const GltfClipInfo& info = asset->clips[c];
  if (time < info.start - 1e-6 || time > info.end + 1e-6) {
    return Status::BadInput(where + ": time " + std::to_string(time) + frame_note + " is outside animation '" +
                            info.name + "' (" + std::to_string(info.start) + " to " + std::to_string(info.end) +
                            " s)");
  }
  auto key = std::make_pair(source, c);
  if (!ld->clips.count(key)) {
    ld->clips[key] = Retarget(*asset, c, sk);
    if (ld->clips[key].channels.empty() && !asset->node_clips[c].channels.empty() && ld->unmatched_warned++ == 0 &&
        ld->warnings) {
      ld->warnings->push_back(where + ": no joint of animation '" + info.name + "' in " + source +
                              " has the name of a rig joint; the pose is the rest pose");
    }
  }
  SampleClip(ld->clips[key], time, pose);
  return Status::Ok();
}

// The pose of frame `frame` of the BVH `source` (read once).
Status BvhPose(const std::string& source, int frame, const std::string& where, Loader* ld, Pose* pose) {
  if (!(KindOfFile(source) == FileKind::kBvh))
    return Status::BadInput(where + ": a frame pose needs a BVH pose source, not " + source);
  auto& bvh = ld->bvh_sources[source];
  if (!bvh) {
    bvh = std::make_shared<Bvh>();
    Status s = ReadBvh(source, bvh.get(), ld->warnings);
    if (!s.ok()) return s.WithPrefix(where);
  }
  if (frame >= bvh->frame_count) {
    return Status::BadInput(where + ": frame " + std::to_string(frame) + " is out of range (" + source + " has " +
                            std::to_string(bvh->frame_count) + " frames)");
  }
  int matched = 0;
  *pose = BvhFramePoseFor(*bvh, frame, ld->le.rig.skeleton, &matched);
  if (matched == 0) return Status::BadInput(where + ": no joint of " + source + " has the name of a rig joint");
  return Status::Ok();
}

// An example's pose: a clip at a time (or frame), a BVH frame, or joint
// rotations, translations and scales given in the manifest.
Status ExamplePose(const ManifestExample& me, const std::string& where, Loader* ld, Pose* pose) {
  const Manifest& m = ld->le.manifest;
  const Skeleton& sk = ld->le.rig.skeleton;
  *pose = RestPose(sk);
  if (me.clip.empty() && me.frame < 0) {
    for (const auto& [joint, o] : me.pose) {
      const int j = sk.Find(joint);
      if (j < 0) return Status::BadInput(where + ": unknown joint '" + joint + "'");
      if (o.rotation) pose->local[j].rotation = *o.rotation;
      if (o.translation) pose->local[j].translation = *o.translation;
      if (o.scale) pose->local[j].scale = *o.scale;
    }
    return Status::Ok();
  }
  const std::string source_rel = !me.pose_source.empty() ? me.pose_source : m.pose_source;
  std::string clip = me.clip;
  double time = me.time;
  std::string source = source_rel.empty() ? "" : m.Resolve(source_rel);
  if (source.empty()) {
    // Default: the manifest's own rig file (also when evaluating another
    // rig: its joints are matched by name).
    source = m.rig_gltf.empty() ? m.Resolve(m.rig_skeleton) : m.Resolve(m.rig_gltf);
  }
  std::string frame_note;  // how a glTF frame became a time, for errors
  if (me.frame >= 0 && IsRigFile(source)) {
    const double fps = me.fps > 0 ? me.fps : m.fps;
    if (clip.empty()) clip = "0";
    time = me.frame / fps;
    std::ostringstream rate;
    rate << fps;
    frame_note = " (frame " + std::to_string(me.frame) + " at " + rate.str() + " fps" +
                 (me.fps > 0 || m.fps != 24 ? "" : ", the default; set \"fps\"") + ")";
  } else if (me.frame >= 0 && !me.clip.empty()) {
    return Status::BadInput(where + ": 'clip' is for glTF pose sources; " + source +
                            " is a BVH, whose frames need no clip");
  }
  if (!clip.empty()) return ClipPose(source, clip, time, frame_note, where, ld, pose);
  return BvhPose(source, me.frame, where, ld, pose);
}

// The positions of an example's target file as read: a .npy row, or an OBJ
// or glTF (mesh, morph target) read by ReadTargetFile; mapped onto the rig
// when the manifest has a target_rest.
Status ReadExampleTarget(const ManifestExample& me, const std::string& target, const std::string& where, Loader* ld,
                         GltfTarget* read, Warnings* read_warnings) {
  const Manifest& m = ld->le.manifest;
  const bool morph = !me.morph.empty();
  const std::string object = !me.target_object.empty() ? me.target_object : m.target_object;
  const int wanted_count = ld->mapped && !morph ? ld->target_map.target_vertices : ld->le.rig.mesh.vertex_count();
  Status s;
  if (KindOfFile(target) == FileKind::kNpy && !morph) {
    auto& array = ld->npy_targets[target];
    if (!array) {
      array = std::make_shared<NpyArray>();
      s = ReadNpy(target, array.get());
      if (!s.ok()) return s.WithPrefix(where);
    }
    long long index = me.target_index;
    if (index < 0) {
      if (array->targets() > 1) {
        return Status::BadInput(where + ": " + target + " holds " + std::to_string(array->targets()) +
                                " targets: give 'target_index'");
      }
      index = 0;
    }
    s = NpyTarget(*array, target, index, &read->positions);
  } else {
    s = ReadTargetFile(target, object, ld->le.rig.name, wanted_count, me.morph, ld->uris, read, read_warnings,
                       &ld->obj_targets);
  }
  if (s.ok() && ld->mapped && !morph) {
    Eigen::Matrix3Xd on_rig;
    s = ld->target_map.Apply(read->positions, target, &on_rig);
    read->positions = std::move(on_rig);
  }
  return s.ok() ? s : s.WithPrefix(where);
}

// A target of the rig's DCC vertices (model/mesh.h source_count()) on the
// rig's vertices.
Eigen::Matrix3Xd MapFromSource(const Mesh& mesh, const Eigen::Matrix3Xd& dcc) {
  Eigen::Matrix3Xd out(3, mesh.vertex_count());
  for (int v = 0; v < mesh.vertex_count(); ++v) out.col(v) = dcc.col(mesh.source_vertex[v]);
  return out;
}

// A target that is not the rig's mesh vertex for vertex is refused
// (io/correspondence.h); `reference`: PosedReference. `either_order`: the rig's vertex count is also its
// DCC vertex count in another order; the order whose edges hold is taken.
Status CheckCorrespondence(const Mesh& mesh, const Eigen::Matrix3Xd& reference, const std::string& what,
                           bool either_order, Loader* ld, Eigen::Matrix3Xd* positions) {
  if (mesh.triangles.cols() == 0) return Status::Ok();
  if (ld->rig_edges.empty()) ld->rig_edges = MeshEdges(mesh.triangles);
  const double diagonal = BoundingBoxDiagonal(reference);
  const Correspondence direct = MeasureCorrespondence(ld->rig_edges, reference, *positions, diagonal);
  if (direct.torn_fraction() <= kMaxTornFraction) return Status::Ok();
  if (either_order) {
    // The same count in the DCC's order: the target's vertex i is DCC vertex i.
    Eigen::Matrix3Xd mapped = MapFromSource(mesh, *positions);
    if (MeasureCorrespondence(ld->rig_edges, reference, mapped, diagonal).torn_fraction() <= kMaxTornFraction) {
      *positions = std::move(mapped);
      return Status::Ok();
    }
  }
  return Status::BadInput(what + " is not the rig's mesh vertex for vertex: " +
                          CorrespondenceFinding(direct, reference, *positions) +
                          ": its vertices look like another order or another mesh. Export the rig and the targets "
                          "from the same mesh (an FBX or Collada rig's vertex i is its control point i, as the DCC's "
                          "OBJ export writes them), or give that mesh's rest as \"target_rest\" (its vertices are "
                          "matched to the rig's by rest position)");
}

// An example's target on the rig's vertices, in the rig's space, checked.
Status ExampleTarget(const ManifestExample& me, const Pose& pose, const std::string& where, Loader* ld,
                     Eigen::Matrix3Xd* out) {
  const Manifest& m = ld->le.manifest;
  const Rig& rig = ld->le.rig;
  const int v_count = rig.mesh.vertex_count();
  // A morph target is of the rig's mesh (its topology), in the rig's file
  // unless the example names another.
  const bool morph = !me.morph.empty();
  const std::string target =
      !me.target.empty() ? m.Resolve(me.target) : m.Resolve(!m.rig_gltf.empty() ? m.rig_gltf : m.rig_mesh);
  Warnings read_warnings;
  GltfTarget read;
  Status s = ReadExampleTarget(me, target, where, ld, &read, &read_warnings);
  if (!s.ok()) return s;
  Eigen::Matrix3Xd& positions = read.positions;
  if (morph && positions.cols() != v_count) {
    return Status::BadInput(where + ": morph target '" + me.morph + "' of " + target + " is of a mesh with " +
                            std::to_string(positions.cols()) + " vertices, the rig has " + std::to_string(v_count) +
                            ": a morph target must be of the rig's mesh");
  }
  if (read.bind_space) {
    // The blend shape at full weight, posed as the rig's own skin poses it.
    if (!rig.has_weights()) {
      return Status::BadInput(where + ": morph target '" + me.morph + "' is of a skinned mesh, and the rig has no " +
                              "skin weights to pose it with");
    }
    Eigen::Matrix3Xd posed;
    SkinLbs(SkinningMatrices(rig.skeleton, rig.CompletePose(pose)), rig.weights, positions, &posed);
    positions = std::move(posed);
  }
  for (const std::string& w : read_warnings) {
    // One line per kind of warning, not per file: "FILE: what" -> what.
    const std::string kind = w.rfind(target + ": ", 0) == 0 ? w.substr(target.size() + 2) : w;
    auto& [first, count] = ld->target_warnings[kind];
    if (count++ == 0) first = w;
  }
  // A target in the DCC's vertex order (the rig's source vertices) takes
  // each rig vertex's DCC vertex.
  const Mesh& mesh = rig.mesh;
  const bool dcc_order = !ld->mapped && !morph && !mesh.source_vertex.empty() && !mesh.source_is_identity();
  if (positions.cols() != v_count) {
    if (!(dcc_order && positions.cols() == mesh.source_count())) {
      const std::string dcc = mesh.source_vertex.empty() || mesh.source_count() == v_count
                                  ? ""
                                  : " (" + std::to_string(mesh.source_count()) + " in the DCC's own order)";
      return Status::BadInput(where + ": target " + target + " has " + std::to_string(positions.cols()) +
                              " vertices, the rig has " + std::to_string(v_count) + dcc +
                              WeldHint(rig.mesh, positions.cols()));
    }
    positions = MapFromSource(mesh, positions);
  }
  if (!read.bind_space) m.target_space.Apply(&positions);
  s = CheckTargetRange(rig.mesh, positions, where + ": target " + target);
  if (!s.ok()) return s;
  const Eigen::Matrix3Xd reference = PosedReference(rig, pose);
  s = CheckTargetSpace(rig, reference, positions, where + ": target " + target, &ld->target_warnings);
  if (!s.ok()) return s;
  s = CheckCorrespondence(mesh, reference, where + ": target " + target, dcc_order && mesh.source_count() == v_count,
                          ld, &positions);
  if (!s.ok()) return s;
  *out = std::move(positions);
  return Status::Ok();
}

}  // namespace

Status HeldOut(const Manifest& m, const GltfAsset* rig_asset, const std::string& manifest_path,
               std::vector<char>* held_out) {
  const int e_count = static_cast<int>(m.examples.size());
  std::vector<char>& held = *held_out;
  held.assign(e_count, 0);
  switch (m.holdout.kind) {
    case HoldoutRule::Kind::kNone:
      break;
    case HoldoutRule::Kind::kNames:
      for (int e = 0; e < e_count; ++e) {
        held[e] =
            std::find(m.holdout.names.begin(), m.holdout.names.end(), m.examples[e].name) != m.holdout.names.end();
      }
      break;
    case HoldoutRule::Kind::kEvery:
      for (int e = m.holdout.every - 1; e < e_count; e += m.holdout.every) held[e] = 1;
      break;
    case HoldoutRule::Kind::kFraction: {
      const int n = static_cast<int>(std::lround(m.holdout.fraction * e_count));
      const std::vector<int> perm = SeededPermutation(e_count, m.holdout.seed);
      for (int i = 0; i < n; ++i) held[perm[i]] = 1;
      break;
    }
    case HoldoutRule::Kind::kClips:
      return HeldOutClips(m, rig_asset, manifest_path, &held);
    case HoldoutRule::Kind::kPattern:
      for (int e = 0; e < e_count; ++e)
        held[e] = fnmatch(m.holdout.pattern.c_str(), m.examples[e].name.c_str(), 0) == 0;
      break;
  }
  return Status::Ok();
}

namespace {

// The examples' poses and targets, training first (the manifest and rig loaded).
Status LoadPosesAndTargets(Loader* loader) {
  Loader& ld = *loader;
  LoadedExamples& le = ld.le;
  const std::string& manifest_path = ld.manifest_path;
  Status s;
  const Manifest& m = le.manifest;
  // Training examples first, then the held-out ones.
  const int e_count = static_cast<int>(m.examples.size());
  std::vector<char> held;
  s = HeldOut(m, le.asset.get(), manifest_path, &held);
  if (!s.ok()) return s;
  std::vector<int> order;
  for (int e = 0; e < e_count; ++e)
    if (!held[e]) order.push_back(e);
  const int training = static_cast<int>(order.size());
  for (int e = 0; e < e_count; ++e)
    if (held[e]) order.push_back(e);
  if (training == 0) return Status::BadInput(manifest_path + ": the holdout rule leaves no training example");
  // Poses and targets.
  ExampleSet& set = le.examples;
  set.training = training;
  set.targets.resize(3 * e_count, le.rig.mesh.vertex_count());
  s = LoadTargetMap(&ld);
  if (!s.ok()) return s;
  for (int i = 0; i < e_count; ++i) {
    const int mi = order[i];
    const ManifestExample& me = m.examples[mi];
    const std::string where = manifest_path + ": " + ld.item + " '" + me.name + "'";
    Example ex;
    ex.name = me.name;
    ex.weight = me.weight;
    ex.holdout = held[mi];
    Eigen::Matrix3Xd positions;
    s = ExamplePose(me, where, &ld, &ex.pose);
    if (s.ok()) s = ExampleTarget(me, ex.pose, where, &ld, &positions);
    if (!s.ok()) return s;
    set.Target(i) = positions;
    set.examples.push_back(std::move(ex));
    le.manifest_index.push_back(mi);
  }
  if (ld.warnings) {
    for (const auto& [kind, first_count] : ld.target_warnings) {
      const auto& [first, count] = first_count;
      ld.warnings->push_back(count > 1 ? first + " (and in " + std::to_string(count - 1) + " more targets)" : first);
    }
  }
  return Status::Ok();
}

}  // namespace

Status LoadExamples(const std::string& manifest_path, const std::string& rig_override, LoadedExamples* out,
                    Warnings* warnings, ExternalUris uris) {
  Loader ld;
  ld.manifest_path = manifest_path;
  ld.uris = uris;
  ld.warnings = warnings;
  LoadedExamples& le = ld.le;
  std::string text;
  Status s = ReadFileToString(manifest_path, &text);
  if (!s.ok()) return s;
  s = ParseManifest(text, manifest_path, &le.manifest);
  if (!s.ok()) return s;
  {
    // The OBJ targets are read while a glTF rig loads: the read-ahead only
    // fills a cache of its own (files, their warnings and errors), which the
    // examples' loop below takes in example order. An FBX or Collada rig is
    // parsed in a forked child (io/isolated_call.h), which must not be forked
    // while other threads run (a lock one of them holds, the allocator's,
    // would stay locked in the child): its targets are read after it.
    std::vector<int> every(le.manifest.examples.size());
    std::iota(every.begin(), every.end(), 0);
    const bool forks = IsAssimpFile(RigFile(rig_override, le.manifest));
    std::thread ahead;
    if (!forks) {
      try {
        ahead = std::thread([&] { ReadAheadObjTargets(every, &ld); });
      } catch (const std::system_error&) {
        ReadAheadObjTargets(every, &ld);  // no thread to spare: one after the other
      }
    }
    s = LoadRig(rig_override, &ld);
    if (ahead.joinable()) {
      ahead.join();
    } else if (s.ok() && forks) {
      ReadAheadObjTargets(every, &ld);
    }
  }
  if (!s.ok()) return s;
  s = LoadPosesAndTargets(&ld);
  if (!s.ok()) return s;
  *out = std::move(le);
  return Status::Ok();
}

Status LoadExamplesForRig(const Manifest& manifest, Rig rig, const std::string& item, LoadedExamples* out,
                          Warnings* warnings, ExternalUris uris) {
  Loader ld;
  ld.manifest_path = manifest.path;
  ld.uris = uris;
  ld.warnings = warnings;
  ld.le.manifest = manifest;
  ld.le.rig = std::move(rig);
  ld.item = item;
  std::vector<int> every(manifest.examples.size());
  std::iota(every.begin(), every.end(), 0);
  ReadAheadObjTargets(every, &ld);
  Status s = LoadPosesAndTargets(&ld);
  if (!s.ok()) return s;
  *out = std::move(ld.le);
  return Status::Ok();
}

}  // namespace skinfit
