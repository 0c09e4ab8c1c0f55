#include "pipeline/rom_job.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>

#include "io/gltf_writer.h"
#include "model/pose.h"
#include "solver/stage_summary.h"

namespace skinfit {
namespace {

constexpr double kDegrees = 180 / M_PI;

// Per joint, whether turning it bends the skin (rom_job.h).
std::vector<char> BendingJoints(const Rig& rig) {
  const Skeleton& sk = rig.skeleton;
  const int j_count = sk.size();
  std::vector<char> bends(j_count, 0);
  if (rig.weights.empty()) {
    for (int j = 0; j < j_count; ++j) bends[j] = sk.deforms[j] ? 1 : 0;
    return bends;
  }
  // Per vertex, the weight on each joint's subtree: each influence adds its
  // weight to its joint and every joint above it.
  const SkinWeights& w = rig.weights;
  std::vector<double> inside(j_count, 0);
  std::vector<int> touched;
  for (int v = 0; v < w.vertex_count(); ++v) {
    double total = 0;
    touched.clear();
    for (int k = 0; k < w.max_influences(); ++k) {
      const double x = w.weights(k, v);
      if (x <= 0) continue;
      total += x;
      for (int a = w.joints(k, v); a >= 0; a = sk.parents[a]) {
        if (inside[a] == 0) touched.push_back(a);
        inside[a] += x;
      }
    }
    for (int a : touched) {
      if (inside[a] > 1e-6 * total && inside[a] < (1 - 1e-6) * total) bends[a] = 1;
      inside[a] = 0;
    }
  }
  return bends;
}

// The rotation of `local` from the rest's, as a rotation vector in degrees
// (local axes).
Eigen::Vector3d TurnFromRest(const Trs& rest, const Trs& local) {
  Eigen::Quaterniond r = rest.rotation.conjugate() * local.rotation;
  if (r.w() < 0) r.coeffs() *= -1;
  const Eigen::AngleAxisd aa(r.normalized());
  return aa.axis() * aa.angle() * kDegrees;
}

// Joint j's local transform in `pose` turned further about local `axis`
// (from the rest about x, y or z: TurnedRestLocal, model/pose.h).
void Turn(Pose* pose, int j, const Eigen::Vector3d& axis, double degrees) {
  Trs& t = pose->local[j];
  t.rotation = (t.rotation * Eigen::Quaterniond(Eigen::AngleAxisd(degrees / kDegrees, axis))).normalized();
}

// Per joint, its extent each way about each local axis (+x, +y, +z, -x,
// -y, -z), degrees: +-angle, or the furthest the `from` clips turn it
// (directions under min_degrees: 0, left out).
using Extent = std::array<double, 6>;
using NamedClip = std::pair<const Clip*, std::string>;
std::vector<Extent> Extents(const Skeleton& sk, const std::vector<int>& bending, const std::vector<NamedClip>& from,
                            const RomJobOptions& o) {
  std::vector<Extent> extent(sk.size());
  for (Extent& e : extent) e.fill(from.empty() ? o.angle_degrees : 0);
  for (const NamedClip& named : from) {
    const Clip& clip = *named.first;
    std::vector<double> times;
    for (const Channel& ch : clip.channels) times.insert(times.end(), ch.times.begin(), ch.times.end());
    std::sort(times.begin(), times.end());
    times.erase(std::unique(times.begin(), times.end()), times.end());
    for (double t : times) {
      const Pose p = PoseAt(sk, clip, t);
      for (int j : bending) {
        const Eigen::Vector3d turn = TurnFromRest(sk.rest[j], p.local[j]);
        for (int a = 0; a < 3; ++a) {
          extent[j][a] = std::max(extent[j][a], turn[a]);
          extent[j][3 + a] = std::max(extent[j][3 + a], -turn[a]);
        }
      }
    }
  }
  if (!from.empty()) {
    for (int j : bending)
      for (double& e : extent[j])
        if (e < o.min_degrees) e = 0;
  }
  return extent;
}

void AddFrame(Pose pose, RomFrame frame, RomJobResult* r) {
  r->poses.push_back(std::move(pose));
  r->frames.push_back(std::move(frame));
}

// Each bending joint alone, about each axis, each way, in `steps` steps.
void SingleJointFrames(const Skeleton& sk, const std::vector<int>& bending, const std::vector<Extent>& extent,
                       const RomJobOptions& o, RomJobResult* r) {
  for (int j : bending) {
    for (int a = 0; a < 3; ++a) {
      for (int sign : {1, -1}) {
        const double e = extent[j][sign > 0 ? a : 3 + a];
        if (e <= 0) continue;
        for (int s = 1; s <= o.steps; ++s) {
          const double degrees = sign * e * s / o.steps;
          Pose p = RestPose(sk);
          p.local[j] = TurnedRestLocal(sk, j, a, 1, degrees);
          AddFrame(std::move(p), RomFrame{"joint", {{j, Eigen::Vector3d::Unit(a), degrees}}, "", 0}, r);
        }
      }
    }
  }
}

// Chains: runs of bending joints, each the only bending child of the one
// above (a chain starts below a joint that does not bend or that branches),
// turned together by half their extents.
void ChainFrames(const Skeleton& sk, const std::vector<char>& bends, const std::vector<int>& bending,
                 const std::vector<Extent>& extent, RomJobResult* r) {
  std::vector<std::vector<int>> bending_children(sk.size());
  for (int j : bending)
    if (sk.parents[j] >= 0) bending_children[sk.parents[j]].push_back(j);
  for (int j : bending) {
    const int parent = sk.parents[j];
    if (parent >= 0 && bends[parent] && bending_children[parent].size() == 1) continue;  // inside a chain
    std::vector<int> chain = {j};
    while (bending_children[chain.back()].size() == 1) chain.push_back(bending_children[chain.back()][0]);
    if (chain.size() < 2) continue;
    for (int a = 0; a < 3; ++a) {
      for (int sign : {1, -1}) {
        Pose p = RestPose(sk);
        RomFrame f{"chain", {}, "", 0};
        for (int c : chain) {
          const double degrees = sign * extent[c][sign > 0 ? a : 3 + a] / 2;
          if (degrees == 0) continue;
          p.local[c] = TurnedRestLocal(sk, c, a, 1, degrees);
          f.turns.push_back({c, Eigen::Vector3d::Unit(a), degrees});
        }
        if (f.turns.size() >= 2) AddFrame(std::move(p), std::move(f), r);
      }
    }
  }
}

// `around` poses of the clip at evenly spaced times, every bending joint
// turned further about a random axis by up to around_degrees.
void AroundFrames(const Skeleton& sk, const Clip& clip, const std::string& clip_name, const std::vector<int>& bending,
                  const RomJobOptions& o, std::mt19937_64* rng, RomJobResult* r) {
  std::uniform_real_distribution<double> unit(0, 1);
  std::normal_distribution<double> gauss(0, 1);
  const double t0 = clip.StartTime(), t1 = clip.EndTime();
  for (int i = 0; i < o.around; ++i) {
    const double t = o.around > 1 ? t0 + (t1 - t0) * i / (o.around - 1) : t0;
    Pose p = PoseAt(sk, clip, t);
    RomFrame f{"around", {}, clip_name, t};
    for (int j : bending) {
      Eigen::Vector3d axis(gauss(*rng), gauss(*rng), gauss(*rng));
      if (!(axis.norm() > 1e-12)) axis = Eigen::Vector3d::UnitX();
      axis.normalize();
      const double degrees = o.around_degrees * unit(*rng);
      Turn(&p, j, axis, degrees);
      f.turns.push_back({j, axis, degrees});
    }
    AddFrame(std::move(p), std::move(f), r);
  }
}

// The frames of `rig`'s range of motion and their clip (RunRomJob without
// the file): the joints that bend the skin (a helper bone follows its
// drivers: never turned itself), each alone, chains, around the clips.
Status RomFrames(const Rig& rig, const std::vector<NamedClip>& from, const RomJobOptions& o, RomJobResult* result) {
  const Skeleton& sk = rig.skeleton;
  RomJobResult& r = *result;
  std::vector<char> bends = BendingJoints(rig);
  for (const HelperBone& h : rig.helpers)
    if (h.helper_joint >= 0 && h.helper_joint < sk.size()) bends[h.helper_joint] = 0;
  for (int j = 0; j < sk.size(); ++j)
    if (bends[j]) r.bending.push_back(j);
  if (r.bending.empty()) return Status::BadInput("no joint bends the skin (every vertex moves rigidly with its joints)");
  const std::vector<Extent> extent = Extents(sk, r.bending, from, o);
  r.poses.push_back(RestPose(sk));
  r.frames.push_back(RomFrame{"rest", {}, "", 0});
  SingleJointFrames(sk, r.bending, extent, o, &r);
  if (o.chains) ChainFrames(sk, bends, r.bending, extent, &r);
  std::mt19937_64 rng(o.seed);
  for (const NamedClip& c : from) AroundFrames(sk, *c.first, c.second, r.bending, o, &rng, &r);
  std::vector<double> times;
  for (size_t i = 0; i < r.poses.size(); ++i) times.push_back(static_cast<double>(i) / o.fps);
  r.clip = ClipFromPoses(kRomClip, r.poses, times, 0, sk.size());
  return Status::Ok();
}

}  // namespace

Status RomPoses(const Rig& rig, const RomJobOptions& o, RomJobResult* result) {
  *result = RomJobResult();
  std::string error;
  if (!o.IsValid(&error)) return Status::BadInput("rom options: " + error);
  if (!o.from.empty()) return Status::BadInput("rom options: clips to take extents from need the rig's file");
  return RomFrames(rig, {}, o, result);
}

const OptionTable<RomJobOptions>& RomOptionTable() {
  using O = RomJobOptions;
  using T = OptionType;
  static const OptionTable<O> table([] {
    std::vector<JobOption<O>> t;
    auto number = [&](const char* name, T type, double lo, double hi, const char* help, double O::*field) {
      t.push_back({{name, "", type, lo, hi, {}, help}, [field](const O& o) { return NumberText(o.*field); },
                   [field](const OptionValue& v, O* o) { o->*field = OptionNumber(v); }});
    };
    auto integer = [&](const char* name, double lo, double hi, const char* help, int O::*field) {
      t.push_back({{name, "", T::kInteger, lo, hi, {}, help}, [field](const O& o) { return std::to_string(o.*field); },
                   [field](const OptionValue& v, O* o) { o->*field = static_cast<int>(OptionInteger(v)); }});
    };
    number("angle", T::kNumberAbove, 0, 180,
           "Each joint's turn each way about each local axis, degrees (without from)", &O::angle_degrees);
    t.push_back(NamesOption<O>("from",
                               "Clips of the rig (names or indices) whose turns give each joint's range, and whose "
                               "poses are perturbed",
                               [](auto& o) -> auto& { return o.from; }));
    integer("steps", 1, 8, "Frames per direction of a single-joint turn", &O::steps);
    number("min_angle", T::kNumber, 0, 180, "With from: leave out a direction turned less, degrees", &O::min_degrees);
    t.push_back({{"no_chains", "", T::kFlag, 0, 0, {}, "Leave out the frames that turn a chain of joints together"},
                 [](const O& o) { return std::string(o.chains ? "false" : "true"); },
                 [](const OptionValue& v, O* o) { o->chains = !v.flag; }});
    integer("around", 0, 1000, "With from: perturbed poses per clip", &O::around);
    number("around_angle", T::kNumberAbove, 0, 180, "Their extra turn per joint at most, degrees", &O::around_degrees);
    t.push_back({{"seed", "", T::kInteger, 0, 9007199254740991.0, {}, "Seed of the perturbations"},
                 [](const O& o) { return std::to_string(o.seed); },
                 [](const OptionValue& v, O* o) { o->seed = static_cast<uint64_t>(OptionInteger(v)); }});
    number("fps", T::kNumber, 1e-3, 1e6, "Frame i is keyed at i / fps", &O::fps);
    return t;
  }());
  return table;
}

bool RomJobOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!(angle_degrees > 0 && angle_degrees <= 180)) return fail("angle must be > 0 and at most 180 degrees");
  if (steps < 1 || steps > 8) return fail("steps must be 1 to 8, got " + std::to_string(steps));
  if (!(min_degrees >= 0 && min_degrees <= 180)) return fail("min angle must be 0 to 180 degrees");
  if (around < 0 || around > 1000) return fail("around must be 0 to 1000, got " + std::to_string(around));
  if (!(around_degrees > 0 && around_degrees <= 180)) return fail("around angle must be > 0 and at most 180 degrees");
  if (!(fps >= 1e-3 && fps <= 1e6)) return fail("fps must be from 0.001 to 1e6");
  return true;
}

Status RunRomJob(const RigSource& source, const RomJobOptions& o, RomJobResult* result) {
  *result = RomJobResult();
  std::string error;
  if (!o.IsValid(&error)) return Status::BadInput("rom options: " + error);
  if (Status v = source.Validate(); !v.ok()) return v;
  const GltfAsset& asset = *source.asset;
  const std::string& rig_label = source.path;
  const GltfSkinnedMesh& sm = source.mesh();
  std::vector<NamedClip> from;
  for (const std::string& name : o.from) {
    const int c = asset.FindClip(name);
    if (c < 0 || c >= static_cast<int>(sm.clips.size())) {
      return Status::BadInput(rig_label + ": no animation '" + name + "'" + asset.ClipList());
    }
    from.emplace_back(&sm.clips[c], asset.clips[c].name.empty() ? std::to_string(c) : asset.clips[c].name);
  }
  Status s = RomFrames(sm.rig, from, o, result);
  if (!s.ok()) return s.WithPrefix(rig_label);
  RomJobResult& r = *result;
  s = MakeGltfAsset(sm.rig, &r.asset, {r.clip});
  if (!s.ok()) return s.WithPrefix(rig_label);
  return WriteGltfToString(r.asset, o.binary, GltfWriteOptions(), &r.gltf, &r.warnings);
}

nlohmann::json RomJobResult::FramesJson(const Skeleton& sk, const RomJobOptions& o, const std::string& rig) const {
  nlohmann::json list = nlohmann::json::array();
  for (size_t i = 0; i < frames.size(); ++i) {
    const RomFrame& f = frames[i];
    nlohmann::json turns = nlohmann::json::array();
    for (const RomTurn& t : f.turns) {
      nlohmann::json axis;
      for (int a = 0; a < 3; ++a)
        if (t.axis == Eigen::Vector3d::Unit(a)) axis = std::string(1, static_cast<char>('x' + a));
      if (axis.is_null()) axis = {t.axis.x(), t.axis.y(), t.axis.z()};
      turns.push_back({{"joint", sk.names[t.joint]}, {"axis", axis}, {"degrees", t.degrees}});
    }
    nlohmann::json x = {{"frame", i}, {"time", static_cast<double>(i) / o.fps}, {"kind", f.kind}, {"turns", turns}};
    if (f.kind == "around") {
      x["clip"] = f.clip;
      x["clip_time"] = f.clip_time;
    }
    list.push_back(x);
  }
  nlohmann::json bend = nlohmann::json::array();
  for (int j : bending) bend.push_back(sk.names[j]);
  nlohmann::json from = o.from;
  return {{"skinfit_rom", 1},
          {"rig", rig},
          {"clip", kRomClip},
          {"fps", o.fps},
          {"options",
           {{"angle", o.angle_degrees},
            {"from", from},
            {"steps", o.steps},
            {"min_angle", o.min_degrees},
            {"chains", o.chains},
            {"around", o.around},
            {"around_angle", o.around_degrees},
            {"seed", o.seed}}},
          {"bending_joints", bend},
          {"frames", list}};
}

}  // namespace skinfit
