#include "pipeline/synth_job.h"

#include <cstdio>

#include "io/bvh_reader.h"
#include "io/helper_json.h"
#include "io/rig_reader.h"
#include "model/animation.h"
#include "model/work_limits.h"
#include "solver/stage_summary.h"
#include "solver/synthesis.h"

namespace skinfit {

namespace {

// deform twist|bulge: LBS of the rig with one known helper.
bool WithKnownHelper(const SynthJobOptions& o) { return o.deform == "twist" || o.deform == "bulge"; }

// deform spread-twist|muscle|arm: LBS of the rig plus deformations no helper
// models (solver/synthesis.h).
// own-twist|one-sided-muscle|slide|arm3: the laws made apart from the
// helper types (the joint's own twist spread down its segment, a one-sided
// muscle linear in the bend, skin sliding along the bone; arm3 the first two).
bool WithSegmentEffects(const SynthJobOptions& o) {
  for (const char* d : {"spread-twist", "muscle", "arm", "own-twist", "one-sided-muscle", "slide", "arm3"})
    if (o.deform == d) return true;
  return false;
}

// The skin's slide at a right-angle bend, as a fraction of the parent bone.
constexpr double kSynthSlide = 0.08;

// The swell of the muscle at a right-angle bend.
constexpr double kSynthMuscle = 0.3;

// The deformer that makes the targets.
bool SynthDeformer(const SynthJobOptions& o, Deformer* deformer) {
  if (WithKnownHelper(o) || WithSegmentEffects(o)) {
    *deformer = Deformer::kLbs;
    return true;
  }
  return ParseDeformer(o.deform, deformer) && *deformer != Deformer::kMwe;
}

// The deformer with the known answer: the rig itself, or with a helper.
Status KnownAnswerRig(const SynthJobOptions& o, const Rig& rig, const std::string& rig_label, Rig* truth) {
  *truth = rig;
  if (!WithKnownHelper(o)) return Status::Ok();
  int j = -1;
  if (!o.helper_joint.empty() && (j = rig.skeleton.Find(o.helper_joint)) < 0) {
    return Status::BadInput(rig_label + ": no joint '" + o.helper_joint + "'");
  }
  const Status s = AddKnownHelper(truth, o.deform == "twist" ? HelperType::kTwist : HelperType::kBulge, j);
  return s.WithPrefix(rig_label);
}

std::string NumberedName(const char* format, int a, int b) {
  char name[64];
  std::snprintf(name, sizeof name, format, a, b);
  return name;
}

// Poses from a clip at evenly spaced times (and from each holdout clip).
Status ClipPoses(const SynthJobOptions& o, const GltfAsset& asset, int smi, const std::string& rig_label,
                 SynthJobResult* r) {
  const GltfSkinnedMesh& sm = asset.skinned_meshes[smi];
  std::vector<std::string> clips = {o.clip};
  for (const std::string& c : o.holdout_clips) clips.push_back(c);
  for (size_t k = 0; k < clips.size(); ++k) {
    const int c = asset.FindClip(clips[k]);
    if (c < 0) return Status::BadInput(rig_label + ": no animation '" + clips[k] + "'" + asset.ClipList());
    if (k > 0) r->manifest.holdout.clips.push_back(std::to_string(c));
    const GltfClipInfo& info = asset.clips[c];
    for (int i = 0; i < o.count; ++i) {
      ManifestExample e;
      e.name = NumberedName("clip%d_%03d", c, i);
      e.clip = std::to_string(c);
      e.time = o.count == 1 ? info.start : info.start + (info.end - info.start) * i / (o.count - 1);
      r->manifest.examples.push_back(e);
      r->poses.push_back(PoseAt(sm.rig.skeleton, sm.clips[c], e.time));
    }
  }
  return Status::Ok();
}

// Poses from the BVH frames `frames` names (inclusive, io/bvh_reader.h).
Status BvhPoses(const SynthJobOptions& o, const Skeleton& sk, const std::string& bvh_in_manifest, SynthJobResult* r) {
  Bvh bvh;
  Status s = ReadBvh(o.bvh, &bvh, &r->warnings);
  if (!s.ok()) return s;
  std::vector<int> frames;
  s = BvhFrameRange(o.frames, bvh.frame_count, o.bvh, &frames);
  if (!s.ok()) return s;
  for (int f : frames) {
    ManifestExample e;
    e.name = "frame" + std::to_string(f);
    e.pose_source = bvh_in_manifest;
    e.frame = f;
    r->manifest.examples.push_back(e);
    r->poses.push_back(BvhFramePoseFor(bvh, f, sk, nullptr));
  }
  return Status::Ok();
}

// Random poses, written into the manifest joint by joint.
Status RandomExamplePoses(const SynthJobOptions& o, const Skeleton& sk, SynthJobResult* r) {
  r->poses = RandomPoses(sk, o.random, o.max_angle, o.seed);
  // Still joints: each turn scaled to still_angle / max_angle of itself.
  std::vector<char> still(sk.size(), 0);
  for (const std::string& name : o.still_joints) {
    const int j = sk.Find(name);
    if (j < 0) return Status::BadInput("still joint '" + name + "' is not a joint of the rig");
    still[j] = 1;
  }
  for (int j = 0; j < sk.size(); ++j)
    if (sk.parents[j] >= 0 && still[sk.parents[j]]) still[j] = 1;
  const double fraction = std::min(1.0, o.still_angle / o.max_angle);
  for (Pose& p : r->poses) {
    for (int j = 0; j < sk.size(); ++j) {
      if (!still[j]) continue;
      p.local[j].rotation = sk.rest[j].rotation.slerp(fraction, p.local[j].rotation).normalized();
    }
  }
  for (int i = 0; i < o.random; ++i) {
    ManifestExample e;
    e.name = NumberedName("random_%03d", i, 0);
    for (int j = 0; j < sk.size(); ++j) {
      if (!sk.deforms[j]) continue;
      JointOverride jo;
      jo.rotation = r->poses[i].local[j].rotation;
      e.pose[sk.names[j]] = jo;
    }
    r->manifest.examples.push_back(e);
  }
  return Status::Ok();
}

// The targets: the known deformer on every pose, with noise (and the
// segment effects on top of LBS).
Status SynthTargets(const SynthJobOptions& o, const Rig& rig, const std::string& rig_label,
                    const ProgressCallback& progress, SynthJobResult* r) {
  r->noise_sigma = o.noise * rig.mesh.BoundingBoxDiagonal();
  SeededRandom random(o.seed ^ 0x5EEDull);
  Deformer deformer = Deformer::kLbs;
  SynthDeformer(o, &deformer);
  SegmentEffects effects;
  if (WithSegmentEffects(o)) {
    effects.joint = o.helper_joint.empty() ? -1 : rig.skeleton.Find(o.helper_joint);
    if (!o.helper_joint.empty() && effects.joint < 0) {
      return Status::BadInput(rig_label + ": no joint '" + o.helper_joint + "'");
    }
    const std::string& d = o.deform;
    effects.spread_twist = d == "spread-twist" || d == "arm";
    effects.own_twist = d == "own-twist" || d == "arm3";
    effects.muscle = d == "muscle" || d == "arm" || d == "one-sided-muscle" || d == "arm3" ? kSynthMuscle : 0;
    effects.muscle_one_sided = d == "one-sided-muscle" || d == "arm3";
    effects.slide = d == "slide" ? kSynthSlide : 0;
    Status s = PrepareSegmentEffects(rig, &effects);
    if (!s.ok()) return s.WithPrefix(rig_label);
    r->synth["effects"] = {{"joint", rig.skeleton.names[effects.joint]},
                           {"spread_twist", effects.spread_twist},
                           {"muscle", effects.muscle}};
    if (effects.own_twist) r->synth["effects"]["own_twist"] = true;
    if (effects.muscle_one_sided) {
      r->synth["effects"]["muscle_one_sided"] = true;
      const Eigen::Vector3d& side = effects.muscle_side;
      r->synth["effects"]["muscle_side"] = {side.x(), side.y(), side.z()};
    }
    if (effects.slide > 0) r->synth["effects"]["slide"] = effects.slide;
  }
  const size_t n = r->manifest.examples.size();
  for (size_t i = 0; i < n; ++i) {
    Eigen::Matrix3Xd target = SynthesizeTarget(r->truth, r->poses[i], deformer, r->noise_sigma, &random);
    if (WithSegmentEffects(o)) {
      const Eigen::Matrix3Xd noise = target - Deform(r->truth, r->poses[i], deformer);
      target = SynthesizeSegmentEffects(rig, r->poses[i], effects) + noise;
    }
    r->manifest.examples[i].target = "targets/" + r->manifest.examples[i].name + ".obj";
    r->targets.push_back(std::move(target));
    if (progress && !progress("targets", static_cast<double>(i + 1) / n)) return Status::Cancelled("synth cancelled");
  }
  return Status::Ok();
}

}  // namespace

const OptionTable<SynthJobOptions>& SynthOptionTable() {
  using O = SynthJobOptions;
  using T = OptionType;
  static const OptionTable<O> table([] {
    std::vector<JobOption<O>> t;
    auto text = [&](const char* name, const char* help, std::string O::*field) {
      t.push_back({{name, "", T::kText, 0, 0, {}, help}, [field](const O& o) { return o.*field; },
                   [field](const OptionValue& v, O* o) { o->*field = v.text; }});
    };
    auto names = [&](const char* name, const char* help, std::vector<std::string> O::*field) {
      t.push_back(NamesOption<O>(name, help, [field](auto& o) -> auto& { return o.*field; }));
    };
    auto integer = [&](const char* name, double lo, double hi, const char* help, int O::*field) {
      t.push_back({{name, "", T::kInteger, lo, hi, {}, help}, [field](const O& o) { return std::to_string(o.*field); },
                   [field](const OptionValue& v, O* o) { o->*field = static_cast<int>(OptionInteger(v)); }});
    };
    auto number = [&](const char* name, T type, double lo, double hi, const char* help, double O::*field) {
      t.push_back({{name, "", type, lo, hi, {}, help}, [field](const O& o) { return NumberText(o.*field); },
                   [field](const OptionValue& v, O* o) { o->*field = OptionNumber(v); }});
    };
    text("clip", "Poses from this animation of the rig (name or index) ...", &O::clip);
    integer("count", 1, kMaxSynthExamples, "... at this many evenly spaced times", &O::count);
    names("holdout_clips",
          "With clip: also this many examples of each of these clips, held out instead of every N-th: a test on "
          "motions the fit never sees",
          &O::holdout_clips);
    text("bvh", "Or poses from this BVH (joints matched by name) ...", &O::bvh);
    text("frames", "... its frames FIRST:LAST[:STEP] (0-based, inclusive)", &O::frames);
    integer("random", 0, kMaxSynthExamples, "Or this many random poses ...", &O::random);
    number("max_angle", T::kNumberAbove, 0, 180, "... turning every joint by up to this many degrees", &O::max_angle);
    names("still_joints",
          "... except these joints and those under them, which turn by up to still_angle only: a narrow motion, "
          "like an idle",
          &O::still_joints);
    number("still_angle", T::kNumber, 0, 180, "... degrees", &O::still_angle);
    t.push_back({{"seed", "", T::kInteger, 0, 9007199254740991.0, {}, "Seed of the random poses and the noise"},
                 [](const O& o) { return std::to_string(o.seed); },
                 [](const OptionValue& v, O* o) { o->seed = static_cast<uint64_t>(OptionInteger(v)); }});
    t.push_back({{"deform", "", T::kChoice, 0, 0,
                  {"lbs", "dqs", "twist", "bulge", "spread-twist", "muscle", "arm", "own-twist", "one-sided-muscle",
                   "slide", "arm3"},
                  "The deformer that makes the targets: LBS or DQS; twist / bulge: LBS plus a known helper bone that "
                  "LBS alone cannot reach; spread-twist / muscle / arm (no helper model: the child's twist spread along the joint's bone, the parent "
                  "segment swelling with the joint's bend, or both); own-twist / one-sided-muscle / slide / arm3 (the "
                  "joint's own twist spread down its bone, the swelling on one side and linear in the bend, the skin "
                  "sliding along the parent bone with the bend; arm3: the first two)"},
                 [](const O& o) { return o.deform; }, [](const OptionValue& v, O* o) { o->deform = v.text; }});
    text("helper_joint",
         "twist / bulge: the joint; the others: the elbow-like joint (default: the one with most weight)",
         &O::helper_joint);
    number("noise", T::kNumber, 0, 1, "Gaussian noise per coordinate, as a fraction of the bounding-box diagonal",
           &O::noise);
    integer("holdout_every", 0, kMaxSynthExamples, "Hold out every N-th example (0 = none)", &O::holdout_every);
    return t;
  }());
  return table;
}

bool SynthJobOptions::IsValid(std::string* error,
                              const std::function<std::string(const std::string& field)>& name) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  auto n = [&](const std::string& field) { return name ? name(field) : field; };
  const int modes = (!clip.empty() ? 1 : 0) + (!bvh.empty() ? 1 : 0) + (random > 0 ? 1 : 0);
  if (modes != 1) return fail("give exactly one of " + n("clip") + ", " + n("bvh") + " or " + n("random"));
  Deformer deformer;
  if (!SynthDeformer(*this, &deformer)) {
    return fail(n("deform") +
                " must be lbs, dqs, twist, bulge, spread-twist, muscle, arm, own-twist, one-sided-muscle, slide or arm3, "
                "got '" +
                deform + "'");
  }
  if (!(noise >= 0)) return fail(n("noise") + " must be >= 0 (a fraction of the bounding-box diagonal)");
  if (count < 1 || count > kMaxSynthExamples) {
    return fail(n("count") + " must be 1 to " + std::to_string(kMaxSynthExamples));
  }
  if (random < 0 || random > kMaxSynthExamples) {
    return fail(n("random") + " must be 0 to " + std::to_string(kMaxSynthExamples));
  }
  if (holdout_every < 0 || holdout_every > kMaxSynthExamples) {
    return fail(n("holdout_every") + " must be 0 to " + std::to_string(kMaxSynthExamples));
  }
  if (!bvh.empty() && frames.empty()) return fail(n("bvh") + " needs " + n("frames") + " FIRST:LAST");
  if (!holdout_clips.empty() && clip.empty()) return fail(n("holdout_clips") + " goes with " + n("clip"));
  if (!(max_angle > 0) || !std::isfinite(max_angle)) return fail(n("max_angle") + " must be > 0");
  if (!(still_angle >= 0) || !std::isfinite(still_angle)) return fail(n("still_angle") + " must be >= 0");
  if (!still_joints.empty() && random <= 0) return fail(n("still_joints") + " goes with " + n("random"));
  return true;
}

nlohmann::json SynthJobResult::ManifestJson() const {
  nlohmann::json mj = ManifestToJson(manifest);
  mj["synth"] = synth;
  return mj;
}

nlohmann::json SynthJobResult::TruthJson(const std::string& deform) const {
  nlohmann::json t;
  t["skinfit_weights"] = 1;
  t["joints"] = truth.skeleton.names;
  t["max_influences"] = truth.weights.max_influences();
  nlohmann::json helpers = nlohmann::json::array();
  for (const HelperBone& h : truth.helpers) helpers.push_back(HelperToJson(h, truth.skeleton));
  t["helpers"] = helpers;
  nlohmann::json idx = nlohmann::json::array(), wts = nlohmann::json::array();
  for (int v = 0; v < truth.weights.vertex_count(); ++v) {
    nlohmann::json iv = nlohmann::json::array(), wv = nlohmann::json::array();
    for (int k = 0; k < truth.weights.max_influences(); ++k) {
      if (truth.weights.weights(k, v) <= 0) continue;
      iv.push_back(truth.weights.joints(k, v));
      wv.push_back(truth.weights.weights(k, v));
    }
    idx.push_back(iv);
    wts.push_back(wv);
  }
  t["indices"] = idx;
  t["weights"] = wts;
  t["deformer"] = deform;
  t["noise_sigma"] = noise_sigma;
  return t;
}

Status RunSynthJob(const RigSource& source, const std::string& rig_path, const std::string& bvh_path_in_manifest,
                   const SynthJobOptions& options, SynthJobResult* result, const ProgressCallback& progress) {
  *result = SynthJobResult();
  std::string error;
  if (!options.IsValid(&error)) return Status::BadInput("synth options: " + error);
  if (Status v = source.Validate(); !v.ok()) return v;
  const std::string& rig_label = source.path;
  const Rig& rig = source.rig();
  SynthJobResult& r = *result;
  Status s = KnownAnswerRig(options, rig, rig_label, &r.truth);
  if (!s.ok()) return s;
  r.manifest.rig_gltf = rig_path;
  if (!options.clip.empty()) {
    s = ClipPoses(options, *source.asset, source.skinned_mesh, rig_label, &r);
  } else if (!options.bvh.empty()) {
    s = BvhPoses(options, rig.skeleton, bvh_path_in_manifest, &r);
  } else {
    s = RandomExamplePoses(options, rig.skeleton, &r);
  }
  if (!s.ok()) return s;
  if (!r.manifest.holdout.clips.empty()) {
    r.manifest.holdout.kind = HoldoutRule::Kind::kClips;
  } else if (options.holdout_every > 0 && static_cast<int>(r.manifest.examples.size()) >= options.holdout_every) {
    r.manifest.holdout.kind = HoldoutRule::Kind::kEvery;
    r.manifest.holdout.every = options.holdout_every;
  }
  s = SynthTargets(options, rig, rig_label, progress, &r);
  if (!s.ok()) return s;
  r.synth["rig"] = rig_label;
  r.synth["deform"] = options.deform;
  r.synth["noise_fraction"] = options.noise;
  r.synth["noise_sigma"] = r.noise_sigma;
  r.synth["seed"] = options.seed;
  r.synth["truth_weights"] = "truth_weights.json";
  return Status::Ok();
}

}  // namespace skinfit
