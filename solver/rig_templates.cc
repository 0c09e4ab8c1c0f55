// The built-in templates of solver/rig_embed.h and the template a skinned
// rig makes. The built-ins are written in units of the figure's height (y
// up from the ground, z front, x the figure's left) from general
// proportions, then normalized by the box they span.
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "solver/rig_embed.h"
#include "solver/rig_embed_internal.h"

namespace skinfit {

namespace {

struct Row {
  std::string name;
  std::string parent;  // "" for the root
  double x, y, z;
  double tx = kNoTip, ty = 0, tz = 0;  // the tip beyond a leaf
  static constexpr double kNoTip = 1e300;
};

// The rows (each parent before its children) normalized by the box
// `width` x `height` x `depth` centred at x = 0, z = `z_centre`, y from 0.
RigTemplate Make(const char* name, const std::vector<Row>& rows, double width, double height, double depth,
                 double z_centre) {
  RigTemplate t;
  t.name = name;
  const int n = static_cast<int>(rows.size());
  t.joints.resize(3, n);
  t.tips.setConstant(3, n, std::numeric_limits<double>::quiet_NaN());
  t.split.setConstant(n, std::numeric_limits<double>::quiet_NaN());
  auto norm = [&](double x, double y, double z) { return Eigen::Vector3d(x / width, y / height, (z - z_centre) / depth); };
  for (int j = 0; j < n; ++j) {
    const Row& r = rows[j];
    t.names.push_back(r.name);
    int parent = -1;
    for (int p = 0; p < j; ++p) {
      if (t.names[p] == r.parent) parent = p;
    }
    t.parents.push_back(parent);
    t.joints.col(j) = norm(r.x, r.y, r.z);
    if (r.tx != Row::kNoTip) t.tips.col(j) = norm(r.tx, r.ty, r.tz);
  }
  return t;
}

// The left rows (x > 0, '*' in a name for the side) as "_L" rows, then
// mirrored as "_R" rows.
void AddPair(std::vector<Row>* rows, const std::vector<Row>& left) {
  for (const char* side : {"_L", "_R"}) {
    for (Row r : left) {
      for (std::string* s : {&r.name, &r.parent}) {
        const size_t star = s->find('*');
        if (star != std::string::npos) s->replace(star, 1, side);
      }
      if (side[1] == 'R') {
        r.x = -r.x;
        if (r.tx != Row::kNoTip) r.tx = -r.tx;
      }
      rows->push_back(r);
    }
  }
}

void SetSplit(RigTemplate* t, const std::string& name, double height) {
  for (int j = 0; j < t->size(); ++j) {
    if (t->names[j] == name) t->split[j] = height;
  }
}

}  // namespace

RigTemplate BipedTemplate() {
  // A human 1 tall, arms 30 degrees below horizontal, feet 0.18 apart.
  std::vector<Row> rows = {{"Hips", "", 0, 0.53, 0},       {"Spine", "Hips", 0, 0.62, 0},
                           {"Chest", "Spine", 0, 0.72, 0}, {"Neck", "Chest", 0, 0.84, 0},
                           {"Head", "Neck", 0, 0.90, 0.01, 0, 1.0, 0.01}};
  AddPair(&rows, {{"Shoulder*", "Chest", 0.03, 0.81, 0},
                  {"UpperArm*", "Shoulder*", 0.12, 0.81, 0},
                  {"LowerArm*", "UpperArm*", 0.267, 0.725, 0},
                  {"Hand*", "LowerArm*", 0.397, 0.65, 0, 0.484, 0.60, 0}});
  AddPair(&rows, {{"UpperLeg*", "Hips", 0.09, 0.50, 0},
                  {"LowerLeg*", "UpperLeg*", 0.09, 0.28, 0.01},
                  {"Foot*", "LowerLeg*", 0.09, 0.05, -0.01},
                  {"Toes*", "Foot*", 0.09, 0.01, 0.10, 0.09, 0.0, 0.15}});
  RigTemplate t = Make("biped", rows, 0.97, 1.0, 0.25, 0.025);
  for (const char* leg : {"UpperLeg_L", "UpperLeg_R"}) SetSplit(&t, leg, 0.47);  // the crotch
  t.features.assign(t.size(), RigFeature::kNone);
  for (int j = 0; j < t.size(); ++j) {
    const std::string& n = t.names[j];
    if (n == "Neck") t.features[j] = RigFeature::kNeck;
    if (n == "Head") t.features[j] = RigFeature::kHead;
    if (n == "Foot_L" || n == "Foot_R") t.features[j] = RigFeature::kAnkle;
  }
  return t;
}

RigTemplate QuadrupedTemplate() {
  // A four-legged animal 1 tall (to the top of the head), 2.15 long from
  // the tail's tip to the nose, legs 0.2 apart.
  std::vector<Row> rows = {{"Hips", "", 0, 0.62, -0.45},
                           {"Spine1", "Hips", 0, 0.65, -0.15},
                           {"Spine2", "Spine1", 0, 0.65, 0.15},
                           {"Chest", "Spine2", 0, 0.63, 0.35},
                           {"Neck", "Chest", 0, 0.72, 0.50},
                           {"Head", "Neck", 0, 0.82, 0.65, 0, 0.75, 0.95},
                           {"Tail1", "Hips", 0, 0.62, -0.60},
                           {"Tail2", "Tail1", 0, 0.55, -0.80},
                           {"Tail3", "Tail2", 0, 0.45, -1.00, 0, 0.35, -1.2}};
  AddPair(&rows, {{"FrontUpperLeg*", "Chest", 0.1, 0.55, 0.38},
                  {"FrontLowerLeg*", "FrontUpperLeg*", 0.1, 0.30, 0.36},
                  {"FrontFoot*", "FrontLowerLeg*", 0.1, 0.08, 0.38, 0.1, 0.0, 0.45}});
  AddPair(&rows, {{"HindUpperLeg*", "Hips", 0.1, 0.58, -0.45},
                  {"HindLowerLeg*", "HindUpperLeg*", 0.1, 0.32, -0.38},
                  {"HindAnkle*", "HindLowerLeg*", 0.1, 0.15, -0.50},
                  {"HindFoot*", "HindAnkle*", 0.1, 0.05, -0.46, 0.1, 0.0, -0.40}});
  RigTemplate t = Make("quadruped", rows, 0.3, 1.0, 2.15, -0.125);
  for (const char* leg : {"FrontUpperLeg_L", "FrontUpperLeg_R"}) SetSplit(&t, leg, 0.40);  // the chest's underside
  for (const char* leg : {"HindUpperLeg_L", "HindUpperLeg_R"}) SetSplit(&t, leg, 0.45);    // the flank's
  return t;
}

Status TemplateFromRig(const Rig& rig, const std::string& up, const std::string& front, RigTemplate* out) {
  const Skeleton& sk = rig.skeleton;
  if (sk.size() == 0) return Status::BadInput("the template has no joints");
  if (rig.mesh.vertex_count() == 0) return Status::BadInput("the template has no mesh to normalize its joints by");
  rig_internal::Frame frame;
  if (!rig_internal::ParseFrame(up, front, &frame)) {
    return Status::BadInput("template frame: up '" + up + "' and front '" + front + "' must be two different axes");
  }
  const Eigen::Matrix3Xd world = JointPositions(sk);
  // Deforming joints only, each under its nearest deforming ancestor.
  std::vector<int> keep(sk.size(), -1);
  RigTemplate t;
  t.name = rig.name.empty() ? "template" : rig.name;
  std::vector<int> source;
  for (int j = 0; j < sk.size(); ++j) {
    if (!sk.deforms[j]) continue;
    int p = sk.parents[j];
    while (p >= 0 && keep[p] < 0) p = sk.parents[p];
    keep[j] = t.size();
    t.names.push_back(sk.names[j]);
    t.parents.push_back(p >= 0 ? keep[p] : -1);
    source.push_back(j);
  }
  const rig_internal::Aligned a = rig_internal::Align(rig.mesh.positions, frame);
  t.joints.resize(3, t.size());
  for (int k = 0; k < t.size(); ++k) t.joints.col(k) = a.Normalize(a.ToAligned(world.col(source[k])));
  t.tips.setConstant(3, t.size(), std::numeric_limits<double>::quiet_NaN());
  Eigen::Matrix3Xd normalized(3, rig.mesh.vertex_count());
  for (int v = 0; v < normalized.cols(); ++v) normalized.col(v) = a.Normalize(a.ToAligned(rig.mesh.positions.col(v)));
  t.split.setConstant(t.size(), std::numeric_limits<double>::quiet_NaN());
  for (int k = 0; k < t.size(); ++k) {
    if (rig_internal::IsLeaf(t.parents, k)) {
      const int s = rig_internal::ChainStart(t.parents, k);
      const double x = t.joints(0, k);
      t.tips.col(k) = rig_internal::FarthestInCone(normalized, t.joints.col(s), t.joints.col(k) - t.joints.col(s),
                                                   t.joints.col(k), std::abs(x) > 0.02 ? (x > 0 ? 1 : -1) : 0);
      // A hanging chain (a leg): where the rig's own mesh splits there.
      const Eigen::Vector3d d = t.tips.col(k) - t.joints.col(s);
      const double z = a.Denormalize(t.joints.col(s))[2];
      const double split = rig_internal::SplitHeight(rig.mesh.positions, rig.mesh.triangles, a, z);
      if (std::abs(d[1]) > 0.8 * d.norm() && std::isfinite(split)) t.split[s] = split / a.extent[1];
    }
  }
  *out = std::move(t);
  return out->Validate();
}

}  // namespace skinfit
