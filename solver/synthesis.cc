#include "solver/synthesis.h"

#include <cmath>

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

}  // namespace skinfit
