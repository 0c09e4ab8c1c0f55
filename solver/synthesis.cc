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
      p.local[j].rotation = (skeleton.rest[j].rotation * Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis))).normalized();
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

}  // namespace skinfit
