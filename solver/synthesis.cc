#include "solver/synthesis.h"

#include <cmath>

#include "model/lbs.h"

namespace skinfit {

uint64_t SeededRandom::Next() {
  uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double SeededRandom::Uniform() { return (Next() >> 11) * (1.0 / 9007199254740992.0); }

double SeededRandom::Gaussian() {
  if (have_spare_) {
    have_spare_ = false;
    return spare_;
  }
  double u1 = Uniform();
  while (u1 <= 0) u1 = Uniform();
  const double u2 = Uniform();
  const double r = std::sqrt(-2 * std::log(u1));
  spare_ = r * std::sin(2 * M_PI * u2);
  have_spare_ = true;
  return r * std::cos(2 * M_PI * u2);
}

Eigen::Vector3d SeededRandom::UnitVector() {
  const double z = 2 * Uniform() - 1;
  const double a = 2 * M_PI * Uniform();
  const double r = std::sqrt(std::max(0.0, 1 - z * z));
  return Eigen::Vector3d(r * std::cos(a), r * std::sin(a), z);
}

std::vector<Pose> RandomPoses(const Skeleton& skeleton, int count, double max_angle_degrees, uint64_t seed) {
  SeededRandom random(seed);
  std::vector<Pose> poses;
  for (int i = 0; i < count; ++i) {
    Pose p = RestPose(skeleton);
    for (int j = 0; j < skeleton.size(); ++j) {
      if (!skeleton.deforms[j]) continue;
      const Eigen::Vector3d axis = random.UnitVector();
      const double angle = max_angle_degrees * M_PI / 180 * random.Uniform();
      p.local[j].rotation =
          (skeleton.rest[j].rotation * Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis))).normalized();
    }
    poses.push_back(std::move(p));
  }
  return poses;
}

Eigen::Matrix3Xd SynthesizeTarget(const Rig& rig, const Pose& pose, Deformer deformer, double noise,
                                  SeededRandom* random) {
  Eigen::Matrix3Xd out = Deform(rig, pose, deformer);
  if (noise > 0) {
    for (int v = 0; v < out.cols(); ++v)
      for (int c = 0; c < 3; ++c) out(c, v) += noise * random->Gaussian();
  }
  return out;
}

Status AddKnownHelper(Rig* rig, HelperType type, int joint) {
  if (type != HelperType::kTwist && type != HelperType::kBulge) {
    return Status::BadInput("known helpers are twist or bulge");
  }
  if (!rig->has_weights()) return Status::BadInput("the rig has no weights to share with a helper");
  Skeleton& sk = rig->skeleton;
  auto first_child = [&](int j) {
    for (int c = j + 1; c < sk.size(); ++c)
      if (sk.parents[c] == j && sk.rest[c].translation.norm() > 0) return c;
    return -1;
  };
  if (joint < 0) {
    const Eigen::MatrixXd dense = rig->weights.ToDense(sk.size());
    double best = 0;
    for (int j = 0; j < sk.size(); ++j) {
      const double load = dense.col(j).sum();
      if (sk.deforms[j] && first_child(j) >= 0 && load > best) {
        best = load;
        joint = j;
      }
    }
    if (joint < 0) return Status::BadInput("no deforming joint with a child carries weight");
  }
  const int child = first_child(joint);
  if (!sk.deforms[joint] || child < 0) {
    return Status::BadInput("joint '" + sk.names[joint] + "' must deform and have a child for a known helper");
  }
  HelperBone h;
  h.type = type;
  h.joint = joint;
  h.name = std::string("truth_") + HelperTypeName(type) + "_" + sk.names[joint];
  const Eigen::Vector3d bone = sk.rest[child].translation;
  if (type == HelperType::kTwist) {
    h.alpha = 0.5;
    h.axis = bone.normalized();
  } else {
    h.driver = child;
    h.beta = 0.5;
    h.axis = bone.normalized().unitOrthogonal();
    h.offset = 0.5 * bone;
  }
  Status s = AddHelperJoint(&h, &sk);
  if (!s.ok()) return s;
  rig->helpers.push_back(h);
  // Position along the bone in the joint's bind frame.
  const Eigen::Affine3d to_joint = sk.inverse_bind[joint];
  const double length = bone.norm();
  Eigen::MatrixXd dense = rig->weights.ToDense(sk.size());
  for (int v = 0; v < dense.rows(); ++v) {
    const double w = dense(v, joint);
    if (w <= 0) continue;
    const Eigen::Vector3d p = to_joint * rig->mesh.positions.col(v);
    const double t = std::min(1.0, std::max(0.0, p.dot(bone) / (length * length)));
    const double share = type == HelperType::kTwist ? 0.6 * (1 - t) : 0.6 * (1 - std::abs(2 * t - 1));
    dense(v, joint) -= share * w;
    dense(v, h.helper_joint) += share * w;
  }
  rig->weights = SkinWeights::FromDense(dense, std::min(8, rig->weights.max_influences() + 1));
  return Status::Ok();
}

namespace {

int FirstChild(const Skeleton& sk, int j) {
  for (int c = j + 1; c < sk.size(); ++c)
    if (sk.parents[c] == j && sk.rest[c].translation.norm() > 0) return c;
  return -1;
}

// Bind-space geometry of the bone from joint a to its child b: origin and
// direction (unit) and length, from the bind matrices.
struct BindBone {
  Eigen::Vector3d origin, direction;
  double length = 0;
};
BindBone BoneInBind(const Skeleton& sk, int a, int b) {
  BindBone bone;
  bone.origin = sk.inverse_bind[a].inverse().translation();
  const Eigen::Vector3d end = sk.inverse_bind[b].inverse().translation();
  bone.length = (end - bone.origin).norm();
  bone.direction = bone.length > 0 ? Eigen::Vector3d((end - bone.origin) / bone.length) : Eigen::Vector3d::UnitX();
  return bone;
}

}  // namespace

Status PrepareSegmentEffects(const Rig& rig, SegmentEffects* effects) {
  const Skeleton& sk = rig.skeleton;
  if (!rig.has_weights()) return Status::BadInput("the rig has no weights to pose");
  auto usable = [&](int j) {
    const int p = j >= 0 ? sk.parents[j] : -1;
    const int c = j >= 0 ? FirstChild(sk, j) : -1;
    return j >= 0 && sk.deforms[j] && p >= 0 && sk.deforms[p] && c >= 0 && sk.deforms[c] &&
           BoneInBind(sk, p, j).length > 0 && BoneInBind(sk, j, c).length > 0;
  };
  if (effects->joint < 0) {
    const Eigen::MatrixXd dense = rig.weights.ToDense(sk.size());
    double best = 0;
    for (int j = 0; j < sk.size(); ++j) {
      if (!usable(j)) continue;
      const double load = dense.col(j).sum() + dense.col(sk.parents[j]).sum();
      if (load > best) best = load, effects->joint = j;
    }
    if (effects->joint < 0) return Status::BadInput("no deforming joint has a deforming parent and child");
  }
  if (!usable(effects->joint)) {
    return Status::BadInput("joint '" + sk.names[effects->joint] +
                            "' must deform and have a deforming parent and child (bound apart)");
  }
  if (!(effects->muscle >= 0) || !std::isfinite(effects->muscle)) return Status::BadInput("muscle swell must be >= 0");
  if (!(effects->slide >= 0) || !std::isfinite(effects->slide)) return Status::BadInput("slide must be >= 0");
  if (!effects->muscle_side.allFinite()) return Status::BadInput("muscle side must be finite");
  if (effects->muscle_one_sided && effects->muscle_side.isZero()) {
    // The side the child swings toward when the joint bends about its
    // first rest axis across the bone: a fixed side, as a biceps has.
    const BindBone bone = BoneInBind(sk, sk.parents[effects->joint], effects->joint);
    effects->muscle_side = bone.direction.unitOrthogonal();
  }
  return Status::Ok();
}

Eigen::Matrix3Xd SynthesizeSegmentEffects(const Rig& rig, const Pose& input, const SegmentEffects& fx) {
  const Skeleton& sk = rig.skeleton;
  const int j = fx.joint, parent = sk.parents[j], child = FirstChild(sk, j);
  const Pose pose = rig.CompletePose(input);
  const std::vector<Eigen::Affine3d> skin = SkinningMatrices(sk, pose);
  Eigen::Matrix3Xd out;
  SkinLbs(skin, rig.weights, rig.mesh.positions, &out);
  const Eigen::MatrixXd dense = rig.weights.ToDense(sk.size());
  if (fx.spread_twist) {
    // The child's twist about the bone (its rest frame), and the bone in bind
    // space: j's share of a vertex at fraction t turns about it by t times
    // the twist before j's skinning matrix applies.
    const Eigen::Vector3d axis_child = (sk.rest[child].rotation.conjugate() * sk.rest[child].translation).normalized();
    const double twist = TwistAngle(RelativeRotation(sk, pose, child), axis_child);
    const BindBone bone = BoneInBind(sk, j, child);
    for (int v = 0; v < out.cols() && twist != 0; ++v) {
      const double w = dense(v, j);
      if (w <= 0) continue;
      const Eigen::Vector3d x = rig.mesh.positions.col(v);
      const double t = std::clamp((x - bone.origin).dot(bone.direction) / bone.length, 0.0, 1.0);
      const Eigen::Vector3d turned = bone.origin + Eigen::AngleAxisd(t * twist, bone.direction) * (x - bone.origin);
      out.col(v) += w * (skin[j] * turned - skin[j] * x);
    }
  }
  if (fx.own_twist) {
    // j's own twist about its bone to the child, in j's frame; a vertex at
    // fraction t keeps t of it: (1 - t) of it is turned back before j's
    // skinning matrix applies (j's frame at bind: its inverse bind matrix).
    const Eigen::Vector3d axis = sk.rest[child].translation.normalized();
    const double twist = TwistAngle(RelativeRotation(sk, pose, j), axis);
    const BindBone bone = BoneInBind(sk, j, child);
    const Eigen::Affine3d to_joint = sk.inverse_bind[j], from_joint = to_joint.inverse();
    for (int v = 0; v < out.cols() && twist != 0; ++v) {
      const double w = dense(v, j);
      if (w <= 0) continue;
      const Eigen::Vector3d x = rig.mesh.positions.col(v);
      const double t = std::clamp((x - bone.origin).dot(bone.direction) / bone.length, 0.0, 1.0);
      const Eigen::Vector3d turned = from_joint * (Eigen::AngleAxisd(-(1 - t) * twist, axis) * (to_joint * x));
      out.col(v) += w * (skin[j] * turned - skin[j] * x);
    }
  }
  const double bend_angle = Eigen::AngleAxisd(RelativeRotation(sk, pose, j)).angle();
  if (fx.muscle > 0) {
    const BindBone bone = BoneInBind(sk, parent, j);
    const double bend = fx.muscle_one_sided ? bend_angle / (0.5 * M_PI) : 1 - std::cos(bend_angle);
    const Eigen::Vector3d side = fx.muscle_side.normalized();
    const Eigen::Matrix3d to_world = skin[parent].linear();
    for (int v = 0; v < out.cols(); ++v) {
      const double w = dense(v, parent);
      if (w <= 0) continue;
      const Eigen::Vector3d d = rig.mesh.positions.col(v) - bone.origin;
      const double t = d.dot(bone.direction) / bone.length;
      if (t <= 0 || t >= 1) continue;
      const Eigen::Vector3d radial = d - d.dot(bone.direction) * bone.direction;
      const double lobe = !fx.muscle_one_sided              ? 1.0
                          : radial.norm() > 0 ? std::max(0.0, radial.normalized().dot(side))
                                              : 0.0;
      out.col(v) += fx.muscle * bend * lobe * std::sin(M_PI * t) * w * (to_world * radial);
    }
  }
  if (fx.slide > 0) {
    const BindBone bone = BoneInBind(sk, parent, j);
    const Eigen::Vector3d along = skin[parent].linear() * bone.direction;
    const double amount = fx.slide * bone.length * bend_angle / (0.5 * M_PI);
    for (int v = 0; v < out.cols(); ++v) {
      const double t = (rig.mesh.positions.col(v) - bone.origin).dot(bone.direction) / bone.length;
      const double fade = std::max(0.0, 1 - std::abs(t - 1) / 0.4);
      out.col(v) += amount * fade * fade * along;
    }
  }
  return out;
}

Rig MakeTubeArm(int rings, int around) {
  Rig rig;
  Skeleton& sk = rig.skeleton;
  const double at[4] = {0.0, 1.0, 2.0, 2.4};
  const char* names[4] = {"shoulder", "elbow", "wrist", "hand"};
  for (int j = 0; j < 4; ++j) {
    Trs t;
    t.translation = Eigen::Vector3d(j == 0 ? 0.0 : at[j] - at[j - 1], 0, 0);
    Eigen::Affine3d inverse_bind = Eigen::Affine3d::Identity();
    inverse_bind.translation() = Eigen::Vector3d(-at[j], 0, 0);
    sk.AddJoint(names[j], j - 1, t, inverse_bind, j < 3);
  }
  const double x0 = -0.1, x1 = 2.4, radius = 0.15;
  rig.mesh.positions.resize(3, rings * around);
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(rings * around, 4);
  for (int r = 0; r < rings; ++r) {
    const double x = x0 + (x1 - x0) * r / (rings - 1);
    // Linear blends 0.2 wide centred on the elbow and the wrist.
    const double to_elbow = std::clamp((x - 0.9) / 0.2, 0.0, 1.0), to_wrist = std::clamp((x - 1.9) / 0.2, 0.0, 1.0);
    for (int a = 0; a < around; ++a) {
      const int v = r * around + a;
      const double phi = 2 * M_PI * a / around;
      rig.mesh.positions.col(v) = Eigen::Vector3d(x, radius * std::cos(phi), radius * std::sin(phi));
      dense(v, 0) = 1 - to_elbow;
      dense(v, 1) = to_elbow * (1 - to_wrist);
      dense(v, 2) = to_wrist;
    }
  }
  std::vector<int> tris;
  for (int r = 0; r + 1 < rings; ++r) {
    for (int a = 0; a < around; ++a) {
      const int v00 = r * around + a, v01 = r * around + (a + 1) % around;
      const int v10 = v00 + around, v11 = v01 + around;
      tris.insert(tris.end(), {v00, v10, v11, v00, v11, v01});
    }
  }
  rig.mesh.triangles = Eigen::Map<Eigen::Matrix3Xi>(tris.data(), 3, static_cast<Eigen::Index>(tris.size() / 3));
  rig.mesh.parts.push_back(MeshPart{"arm", 0, rings * around});
  rig.weights = SkinWeights::FromDense(dense, 4);
  return rig;
}

std::vector<Pose> TubeArmPoses(const Skeleton& arm, int count, Eigen::Vector2d bend_degrees, double twist_degrees,
                               uint64_t seed, bool twist_at_elbow) {
  SeededRandom random(seed);
  const double deg = M_PI / 180;
  std::vector<Pose> poses;
  for (int i = 0; i < count; ++i) {
    Pose p = RestPose(arm);
    p.local[0].rotation = Eigen::Quaterniond(Eigen::AngleAxisd(45 * deg * random.Uniform(), random.UnitVector()));
    const double bend = bend_degrees.x() + (bend_degrees.y() - bend_degrees.x()) * random.Uniform();
    p.local[1].rotation = Eigen::Quaterniond(Eigen::AngleAxisd(bend * deg, Eigen::Vector3d::UnitZ()));
    const double twist = twist_degrees * (2 * random.Uniform() - 1);
    Eigen::Vector3d swing_axis(0, random.Uniform() - 0.5, random.Uniform() - 0.5);
    if (swing_axis.norm() < 1e-6) swing_axis = Eigen::Vector3d::UnitY();
    const Eigen::Quaterniond twist_turn(Eigen::AngleAxisd(twist * deg, Eigen::Vector3d::UnitX()));
    const Eigen::Quaterniond swing(Eigen::AngleAxisd(15 * deg * random.Uniform(), swing_axis.normalized()));
    if (twist_at_elbow) {
      p.local[1].rotation = p.local[1].rotation * twist_turn;
      p.local[2].rotation = swing;
    } else {
      p.local[2].rotation = swing * twist_turn;
    }
    poses.push_back(std::move(p));
  }
  return poses;
}

}  // namespace skinfit
