#include "model/animation.h"

#include <algorithm>
#include <cmath>

namespace skinfit {

namespace {

// Hermite spline between p0 (out-tangent m0) and p1 (in-tangent m1), with the
// tangents already scaled by the key interval (glTF Appendix C).
double Hermite(double p0, double m0, double p1, double m1, double s) {
  const double s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1;
}

void Apply(const Channel& ch, const double* v, Pose* pose) {
  Trs& trs = pose->local[ch.joint];
  switch (ch.path) {
    case ChannelPath::kTranslation:
      trs.translation = Eigen::Vector3d(v[0], v[1], v[2]);
      break;
    case ChannelPath::kScale:
      trs.scale = Eigen::Vector3d(v[0], v[1], v[2]);
      break;
    case ChannelPath::kRotation:
      trs.rotation = Eigen::Quaterniond(v[3], v[0], v[1], v[2]).normalized();
      break;
  }
}

void SampleChannel(const Channel& ch, double t, Pose* pose) {
  const int n = ch.key_count();
  const int c = ch.components();
  const bool cubic = ch.interpolation == Interpolation::kCubicSpline;
  const int stride = cubic ? 3 * c : c;
  const int value_offset = cubic ? c : 0;  // skip the in-tangent
  auto key_value = [&](int k) { return ch.values.data() + k * stride + value_offset; };
  if (n == 1 || t <= ch.times.front()) {
    Apply(ch, key_value(0), pose);
    return;
  }
  if (t >= ch.times.back()) {
    Apply(ch, key_value(n - 1), pose);
    return;
  }
  // First key with time > t; the interval is [k0, k1].
  const int k1 = static_cast<int>(std::upper_bound(ch.times.begin(), ch.times.end(), t) - ch.times.begin());
  const int k0 = k1 - 1;
  const double t0 = ch.times[k0], t1 = ch.times[k1];
  const double dt = t1 - t0;
  const double s = (t - t0) / dt;
  double out[4];
  switch (ch.interpolation) {
    case Interpolation::kStep:
      Apply(ch, key_value(k0), pose);
      return;
    case Interpolation::kLinear:
      if (ch.path == ChannelPath::kRotation) {
        const double* a = key_value(k0);
        const double* b = key_value(k1);
        const Eigen::Quaterniond qa(a[3], a[0], a[1], a[2]);
        const Eigen::Quaterniond qb(b[3], b[0], b[1], b[2]);
        const Eigen::Quaterniond q = SlerpShortest(qa, qb, s);
        pose->local[ch.joint].rotation = q;
        return;
      }
      for (int i = 0; i < c; ++i) {
        out[i] = (1 - s) * key_value(k0)[i] + s * key_value(k1)[i];
      }
      break;
    case Interpolation::kCubicSpline: {
      const double* p0 = key_value(k0);
      const double* b0 = ch.values.data() + k0 * stride + 2 * c;  // out-tangent
      const double* a1 = ch.values.data() + k1 * stride;          // in-tangent
      const double* p1 = key_value(k1);
      for (int i = 0; i < c; ++i) {
        out[i] = Hermite(p0[i], dt * b0[i], p1[i], dt * a1[i], s);
      }
      break;
    }
  }
  Apply(ch, out, pose);
}

}  // namespace

double Clip::StartTime() const {
  double start = 0;
  bool first = true;
  for (const Channel& ch : channels) {
    if (ch.times.empty()) continue;
    start = first ? ch.times.front() : std::min(start, ch.times.front());
    first = false;
  }
  return start;
}

double Clip::EndTime() const {
  double end = 0;
  for (const Channel& ch : channels) {
    if (!ch.times.empty()) end = std::max(end, ch.times.back());
  }
  return end;
}

int Clip::MaxKeyCount() const {
  int n = 0;
  for (const Channel& ch : channels) n = std::max(n, ch.key_count());
  return n;
}

Status Clip::Validate(int joint_count) const {
  for (size_t i = 0; i < channels.size(); ++i) {
    const Channel& ch = channels[i];
    const std::string where = "clip '" + name + "' channel " + std::to_string(i);
    if (ch.joint < 0 || ch.joint >= joint_count) {
      return Status::BadInput(where + ": joint index out of range");
    }
    if (ch.times.empty()) return Status::BadInput(where + ": no keys");
    for (size_t k = 0; k < ch.times.size(); ++k) {
      if (!std::isfinite(ch.times[k])) {
        return Status::BadInput(where + ": key time " + std::to_string(k) + " is not finite");
      }
      if (k > 0 && !(ch.times[k] > ch.times[k - 1])) {
        return Status::BadInput(where + ": key times are not increasing at key " + std::to_string(k));
      }
    }
    const size_t per_key =
        static_cast<size_t>(ch.components()) * (ch.interpolation == Interpolation::kCubicSpline ? 3 : 1);
    if (ch.values.size() != per_key * ch.times.size()) {
      return Status::BadInput(where + ": " + std::to_string(ch.values.size()) + " values for " +
                              std::to_string(ch.times.size()) + " keys");
    }
    for (size_t k = 0; k < ch.values.size(); ++k) {
      if (!std::isfinite(ch.values[k])) {
        return Status::BadInput(where + ": value of key " + std::to_string(k / per_key) + " is not finite");
      }
    }
  }
  return Status::Ok();
}

void SampleClip(const Clip& clip, double t, Pose* pose) {
  for (const Channel& ch : clip.channels) SampleChannel(ch, t, pose);
}

Pose PoseAt(const Skeleton& skeleton, const Clip& clip, double t) {
  Pose pose = RestPose(skeleton);
  SampleClip(clip, t, &pose);
  return pose;
}

Clip ClipFromPoses(const std::string& name, const std::vector<Pose>& poses, const std::vector<double>& times,
                   int first_joint, int joint_end) {
  Clip clip;
  clip.name = name;
  for (int j = first_joint; j < joint_end; ++j) {
    Channel t, q;
    t.joint = q.joint = j;
    t.path = ChannelPath::kTranslation;
    q.path = ChannelPath::kRotation;
    t.times = q.times = times;
    Eigen::Quaterniond previous = Eigen::Quaterniond::Identity();
    for (size_t i = 0; i < poses.size(); ++i) {
      const Trs& l = poses[i].local[j];
      for (int c = 0; c < 3; ++c) t.values.push_back(l.translation[c]);
      Eigen::Quaterniond r = l.rotation.normalized();
      if (r.coeffs().dot(previous.coeffs()) < 0) r.coeffs() *= -1;
      previous = r;
      for (double c : {r.x(), r.y(), r.z(), r.w()}) q.values.push_back(c);
    }
    clip.channels.push_back(std::move(t));
    clip.channels.push_back(std::move(q));
  }
  return clip;
}

}  // namespace skinfit
