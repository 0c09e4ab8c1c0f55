#include "model/helper_bone.h"

#include <cmath>

namespace skinfit {

namespace {

// A rotation taking +x to `axis`.
Eigen::Quaterniond AxisFrame(const Eigen::Vector3d& axis) {
  return Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitX(), axis.normalized());
}

}  // namespace

const char* HelperTypeName(HelperType type) {
  switch (type) {
    case HelperType::kInterpolated:
      return "interpolated";
    case HelperType::kTwist:
      return "twist";
    case HelperType::kBulge:
      return "bulge";
    case HelperType::kPoseDriven:
      return "pose_driven";
    case HelperType::kSwingTwist:
      return "swing_twist";
  }
  return "?";
}

bool ParseHelperType(const std::string& name, HelperType* type) {
  for (HelperType t : {HelperType::kInterpolated, HelperType::kTwist, HelperType::kBulge, HelperType::kPoseDriven,
                       HelperType::kSwingTwist}) {
    if (name == HelperTypeName(t)) {
      *type = t;
      return true;
    }
  }
  return false;
}

Status HelperBone::Validate(const Skeleton& skeleton) const {
  const std::string where = std::string(HelperTypeName(type)) + " helper '" + name + "'";
  if (joint < 0 || joint >= skeleton.size()) return Status::BadInput(where + ": joint out of range");
  if (!std::isfinite(alpha) || !std::isfinite(swing_fraction) || !std::isfinite(beta) || !std::isfinite(beta_linear) ||
      !std::isfinite(beta_cubic) || !(bend_limit >= 0) || !axis.allFinite() || !offset.allFinite()) {
    return Status::BadInput(where + ": parameters are not finite");
  }
  if ((type == HelperType::kTwist || type == HelperType::kBulge || type == HelperType::kSwingTwist) &&
      !(axis.norm() > 0)) {
    return Status::BadInput(where + ": axis is zero");
  }
  if (type == HelperType::kSwingTwist && driver >= 0 &&
      (driver >= skeleton.size() || skeleton.parents[driver] != joint)) {
    return Status::BadInput(where + ": the twist's driver must be a child of the helper's joint");
  }
  if (type == HelperType::kBulge && (driver < 0 || driver >= skeleton.size())) {
    return Status::BadInput(where + ": driver joint out of range");
  }
  if (type == HelperType::kPoseDriven) {
    for (int d : drivers)
      if (d < 0 || d >= skeleton.size()) return Status::BadInput(where + ": driver joint out of range");
    if (coefficients.rows() != 6 || coefficients.cols() != 4 * static_cast<int>(drivers.size()) ||
        !coefficients.allFinite() || !bias.allFinite()) {
      return Status::BadInput(where + ": coefficients must be 6 x (4 x drivers) finite numbers");
    }
  }
  return Status::Ok();
}

Eigen::Quaterniond RelativeRotation(const Skeleton& skeleton, const Pose& pose, int j) {
  return (skeleton.rest[j].rotation.conjugate() * pose.local[j].rotation).normalized();
}

void SwingTwist(const Eigen::Quaterniond& q, const Eigen::Vector3d& axis, Eigen::Quaterniond* swing,
                Eigen::Quaterniond* twist) {
  const Eigen::Vector3d a = axis.normalized();
  const double p = q.vec().dot(a);
  Eigen::Quaterniond t(q.w(), p * a.x(), p * a.y(), p * a.z());
  const double n = t.norm();
  // A half turn of swing leaves no defined twist: take none.
  t = n > 1e-12 ? Eigen::Quaterniond(t.coeffs() / n) : Eigen::Quaterniond::Identity();
  *twist = t;
  *swing = q * t.conjugate();
}

double TwistAngle(const Eigen::Quaterniond& q, const Eigen::Vector3d& axis) {
  Eigen::Quaterniond swing, twist;
  SwingTwist(q, axis, &swing, &twist);
  // Angle about +axis in (-pi, pi].
  double angle = 2 * std::atan2(twist.vec().dot(axis.normalized()), twist.w());
  if (angle > M_PI) angle -= 2 * M_PI;
  if (angle <= -M_PI) angle += 2 * M_PI;
  return angle;
}

void SwingTwistTurns(const HelperBone& h, const Skeleton& skeleton, const Pose& pose, Eigen::AngleAxisd* first,
                     Eigen::AngleAxisd* second) {
  const Eigen::Vector3d axis = h.axis.normalized();
  const Eigen::Quaterniond rel = RelativeRotation(skeleton, pose, h.joint);
  if (h.driver < 0) {
    Eigen::Quaterniond swing, twist;
    SwingTwist(rel, axis, &swing, &twist);
    *first = Eigen::AngleAxisd(swing);
    *second = Eigen::AngleAxisd(TwistAngle(rel, axis), axis);
    return;
  }
  // The child's twist about its own bone: the axis seen from the child's
  // frame (its rest rotation undone), the turn about `axis` in j's.
  const Eigen::Vector3d child_axis = skeleton.rest[h.driver].rotation.conjugate() * axis;
  *first = Eigen::AngleAxisd(rel);
  *second = Eigen::AngleAxisd(TwistAngle(RelativeRotation(skeleton, pose, h.driver), child_axis), axis);
}

Eigen::VectorXd PoseDrivenFeatures(const Skeleton& skeleton, const Pose& pose, const std::vector<int>& drivers) {
  Eigen::VectorXd f(4 * drivers.size());
  for (size_t i = 0; i < drivers.size(); ++i) {
    const Eigen::Quaterniond q = RelativeRotation(skeleton, pose, drivers[i]);
    const double sign = q.w() < 0 ? -1.0 : 1.0;  // the hemisphere of the identity
    f.segment<4>(4 * i) << sign * q.x(), sign * q.y(), sign * q.z(), sign * q.w() - 1;
  }
  return f;
}

double BulgeGain(const HelperBone& h, double bend) {
  const double theta = std::min(bend, h.bend_limit);
  const double u = theta / (0.5 * M_PI);
  return h.beta * (1 - std::cos(theta)) + h.beta_linear * u + h.beta_cubic * u * u * u;
}

Eigen::Vector3d BoneAxis(const Skeleton& skeleton, int j) {
  for (int c = j + 1; c < skeleton.size(); ++c) {
    if (skeleton.parents[c] == j && skeleton.rest[c].translation.norm() > 0) {
      return skeleton.rest[c].translation.normalized();
    }
  }
  return Eigen::Vector3d::UnitX();
}

Status AddHelperJoint(HelperBone* h, Skeleton* skeleton) {
  Status s = h->Validate(*skeleton);
  if (!s.ok()) return s;
  if (h->name.empty() || skeleton->Find(h->name) >= 0) {
    return Status::BadInput("helper name '" + h->name + "' is empty or already a joint");
  }
  const int j = h->joint;
  // Where j is bound (its bind matrix when it deforms, else its rest).
  std::vector<Eigen::Affine3d> g;
  ComputeGlobalTransforms(*skeleton, RestPose(*skeleton), &g);
  const Eigen::Affine3d j_bind = skeleton->deforms[j] ? skeleton->inverse_bind[j].inverse() : g[j];
  switch (h->type) {
    case HelperType::kInterpolated:
    case HelperType::kTwist:
    case HelperType::kSwingTwist: {
      // Coincides with j at rest and at bind.
      h->helper_joint = skeleton->AddJoint(h->name, skeleton->parents[j], skeleton->rest[j], j_bind.inverse(), true);
      break;
    }
    case HelperType::kBulge:
    case HelperType::kPoseDriven: {
      Trs rest;
      rest.translation = h->offset;
      if (h->type == HelperType::kBulge) rest.rotation = AxisFrame(h->axis);
      h->helper_joint = skeleton->AddJoint(h->name, j, rest, (j_bind * rest.ToAffine()).inverse(), true);
      break;
    }
  }
  return Status::Ok();
}

void UpdateHelperRest(const HelperBone& h, Skeleton* skeleton) {
  if (h.type != HelperType::kBulge) return;
  const int j = h.joint;
  std::vector<Eigen::Affine3d> g;
  ComputeGlobalTransforms(*skeleton, RestPose(*skeleton), &g);
  const Eigen::Affine3d j_bind = skeleton->deforms[j] ? skeleton->inverse_bind[j].inverse() : g[j];
  Trs rest;
  rest.translation = h.offset;
  rest.rotation = AxisFrame(h.axis);
  skeleton->rest[h.helper_joint] = rest;
  skeleton->inverse_bind[h.helper_joint] = (j_bind * rest.ToAffine()).inverse();
}

Trs HelperLocal(const HelperBone& h, const Skeleton& skeleton, const Pose& pose) {
  const int j = h.joint;
  Trs out;
  switch (h.type) {
    case HelperType::kInterpolated: {
      out = pose.local[j];
      const Eigen::AngleAxisd rel(RelativeRotation(skeleton, pose, j));
      out.rotation =
          (skeleton.rest[j].rotation * Eigen::Quaterniond(Eigen::AngleAxisd(h.alpha * rel.angle(), rel.axis())))
              .normalized();
      break;
    }
    case HelperType::kTwist: {
      out = pose.local[j];
      const double angle = TwistAngle(RelativeRotation(skeleton, pose, j), h.axis);
      out.rotation =
          (skeleton.rest[j].rotation * Eigen::Quaterniond(Eigen::AngleAxisd(h.alpha * angle, h.axis.normalized())))
              .normalized();
      break;
    }
    case HelperType::kBulge: {
      const double theta = Eigen::AngleAxisd(RelativeRotation(skeleton, pose, h.driver)).angle();
      out.translation = h.offset;
      out.rotation = AxisFrame(h.axis);
      out.scale = Eigen::Vector3d(1 + BulgeGain(h, theta), 1, 1);
      break;
    }
    case HelperType::kSwingTwist: {
      out = pose.local[j];
      Eigen::AngleAxisd first, second;
      SwingTwistTurns(h, skeleton, pose, &first, &second);
      out.rotation = (skeleton.rest[j].rotation *
                      Eigen::Quaterniond(Eigen::AngleAxisd(h.swing_fraction * first.angle(), first.axis())) *
                      Eigen::Quaterniond(Eigen::AngleAxisd(h.alpha * second.angle(), second.axis())))
                         .normalized();
      break;
    }
    case HelperType::kPoseDriven: {
      const Eigen::Matrix<double, 6, 1> y = h.coefficients * PoseDrivenFeatures(skeleton, pose, h.drivers) + h.bias;
      const Trs& rest = skeleton.rest[h.helper_joint];
      out = rest;
      out.translation = rest.translation + y.head<3>();
      const Eigen::Vector3d rv = y.tail<3>();
      const double angle = rv.norm();
      if (angle > 0)
        out.rotation = (rest.rotation * Eigen::Quaterniond(Eigen::AngleAxisd(angle, rv / angle))).normalized();
      break;
    }
  }
  return out;
}

void ApplyHelpers(const std::vector<HelperBone>& helpers, const Skeleton& skeleton, Pose* pose) {
  for (const HelperBone& h : helpers) pose->local[h.helper_joint] = HelperLocal(h, skeleton, *pose);
}

}  // namespace skinfit
