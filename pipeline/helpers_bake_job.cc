#include "pipeline/helpers_bake_job.h"

#include <algorithm>
#include <set>

#include "io/gltf_writer.h"
#include "io/rig_reader.h"

namespace skinfit {

namespace {

// `clip` (on `from`'s joints) on `to`'s joints by name, without the channels
// of joints `to` lacks (into *unmatched) or whose motion it computes
// (`skip`: its helper joints).
Clip OnJoints(const Clip& clip, const Skeleton& from, const Skeleton& to, const std::vector<char>& skip,
              std::set<std::string>* unmatched, std::set<int>* moved) {
  const std::vector<int> to_joint = JointsByName(from, to);
  Clip out;
  out.name = clip.name;
  for (const Channel& ch : clip.channels) {
    const int j = ch.joint >= 0 && ch.joint < from.size() ? to_joint[ch.joint] : -1;
    if (j < 0) {
      if (ch.joint >= 0 && ch.joint < from.size()) unmatched->insert(from.names[ch.joint]);
      continue;
    }
    if (skip[j]) continue;
    Channel c = ch;
    c.joint = j;
    out.channels.push_back(std::move(c));
    moved->insert(j);
  }
  return out;
}

}  // namespace

Status RunHelpersBakeJob(const RigSource& fitted_source, const RigSource* anim_source, const Bvh* bvh,
                         const std::string& bvh_path, const std::string& bvh_clip,
                         const std::vector<std::string>& clip_names, bool binary, HelpersBakeResult* result) {
  HelpersBakeResult& r = *result;
  r = HelpersBakeResult();
  if (Status v = fitted_source.Validate(); !v.ok()) return v;
  if (!bvh) {
    if (!anim_source) return Status::BadInput("helpers-bake: no animation");
    if (Status v = anim_source->Validate(); !v.ok()) {
      return Status::BadInput(anim_source->path + ": no skinned mesh to take the animation's joints from");
    }
  }
  const Rig& fitted = fitted_source.rig();
  const std::string& rig_label = fitted_source.path;
  const std::string& anim_label = bvh ? bvh_path : anim_source->path;
  const GltfAsset* anim = bvh ? nullptr : anim_source->asset.get();
  const int anim_mesh = bvh ? -1 : anim_source->skinned_mesh;
  if (fitted.helpers.empty()) {
    return Status::BadInput(rig_label + ": the rig has no helper bones (a fit with --helpers or a manifest's "
                            "\"helpers\" writes them); there is nothing to bake");
  }
  const Skeleton& sk = fitted.skeleton;
  std::vector<char> helper(sk.size(), 0);
  for (const HelperBone& h : fitted.helpers) helper[h.helper_joint] = 1;
  std::set<std::string> unmatched;
  std::set<int> moved;
  if (bvh) {
    if (!clip_names.empty()) return Status::BadInput(anim_label + ": a BVH has one motion; --clip is for glTF or FBX");
    if (bvh->frame_count == 0) return Status::BadInput(anim_label + ": the BVH has no frames");
    std::vector<Pose> poses;
    std::vector<double> times;
    for (int f = 0; f < bvh->frame_count; ++f) {
      poses.push_back(BvhFramePoseFor(*bvh, f, sk, nullptr));
      times.push_back(f * bvh->frame_time);
    }
    // Every joint the BVH names, as keys of the fitted skeleton (its
    // helpers left to the bake).
    const Clip all = ClipFromPoses(bvh_clip, poses, times, 0, sk.size());
    const std::vector<int> to_bvh = JointsByName(sk, bvh->skeleton);
    Clip named;
    named.name = all.name;
    for (const Channel& ch : all.channels) {
      if (to_bvh[ch.joint] < 0 || helper[ch.joint]) continue;
      named.channels.push_back(ch);
      moved.insert(ch.joint);
    }
    const std::vector<int> to_rig = JointsByName(bvh->skeleton, sk);
    for (int j = 0; j < bvh->skeleton.size(); ++j) {
      if (to_rig[j] < 0 && !bvh->channels[j].empty()) unmatched.insert(bvh->skeleton.names[j]);
    }
    r.clips.push_back(std::move(named));
  } else {
    if (!anim || anim_mesh < 0 || anim_mesh >= static_cast<int>(anim->skinned_meshes.size())) {
      return Status::BadInput(anim_label + ": no skinned mesh to take the animation's joints from");
    }
    const GltfSkinnedMesh& sm = anim->skinned_meshes[anim_mesh];
    std::vector<int> picked;
    for (const std::string& name : clip_names) {
      const int c = anim->FindClip(name);
      if (c < 0 || c >= static_cast<int>(sm.clips.size())) {
        return Status::BadInput(anim_label + ": no animation '" + name + "'" + anim->ClipList());
      }
      picked.push_back(c);
    }
    if (clip_names.empty())
      for (size_t c = 0; c < sm.clips.size(); ++c) picked.push_back(static_cast<int>(c));
    if (picked.empty()) return Status::BadInput(anim_label + ": the file has no animation");
    for (int c : picked) {
      Clip clip = OnJoints(sm.clips[c], sm.rig.skeleton, sk, helper, &unmatched, &moved);
      if (clip.name.empty()) clip.name = std::to_string(c);
      r.clips.push_back(std::move(clip));
    }
  }
  r.unmatched.assign(unmatched.begin(), unmatched.end());
  r.matched_joints = static_cast<int>(moved.size());
  std::string some;
  for (size_t i = 0; i < r.unmatched.size() && i < 8; ++i) some += (i ? ", " : "") + r.unmatched[i];
  if (r.unmatched.size() > 8) some += ", ...";
  if (moved.empty()) {
    return Status::BadInput(anim_label + ": no joint it animates is a joint of " + rig_label +
                            (some.empty() ? std::string(" (it animates none)") : " (it animates " + some + ")") +
                            ": the animation must name the rig's joints");
  }
  if (!r.unmatched.empty()) {
    r.warnings.push_back(anim_label + ": " + std::to_string(r.unmatched.size()) + " animated joints are not joints of " +
                         rig_label + " (" + some + "); their motion is left out");
  }
  for (const Clip& clip : r.clips) {
    Status s = clip.Validate(sk.size());
    if (!s.ok()) return s.WithPrefix(anim_label + ": animation '" + clip.name + "'");
  }
  Status s = MakeGltfAsset(fitted, &r.asset, r.clips);
  if (!s.ok()) return s.WithPrefix(rig_label);
  return WriteGltfToString(r.asset, binary, GltfWriteOptions(), &r.gltf, &r.warnings);
}

}  // namespace skinfit
