#include "model/skeleton.h"

#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "model/pose.h"

namespace skinfit {

int Skeleton::Find(const std::string& name) const {
  for (int j = 0; j < size(); ++j) {
    if (names[j] == name) return j;
  }
  return -1;
}

std::vector<int> JointsByName(const std::vector<std::string>& names, const Skeleton& to) {
  std::unordered_map<std::string, int> index;
  index.reserve(to.names.size());
  for (int j = to.size() - 1; j >= 0; --j) index[to.names[j]] = j;  // the first of a repeated name, as Find
  std::vector<int> map(names.size(), -1);
  for (size_t j = 0; j < names.size(); ++j) {
    const auto it = index.find(names[j]);
    if (it != index.end()) map[j] = it->second;
  }
  return map;
}

std::vector<int> JointsByName(const Skeleton& from, const Skeleton& to) { return JointsByName(from.names, to); }

int Skeleton::AddJoint(const std::string& name, int parent, const Trs& rest_local,
                       const Eigen::Affine3d& inverse_bind_matrix, bool deforming) {
  names.push_back(name);
  parents.push_back(parent);
  rest.push_back(rest_local);
  inverse_bind.push_back(inverse_bind_matrix);
  deforms.push_back(deforming);
  return size() - 1;
}

Status Skeleton::Validate() const {
  const size_t n = names.size();
  if (parents.size() != n || rest.size() != n || inverse_bind.size() != n || deforms.size() != n) {
    return Status::BadInput("skeleton arrays have different lengths");
  }
  std::unordered_set<std::string> seen;
  for (int j = 0; j < size(); ++j) {
    if (names[j].empty()) {
      return Status::BadInput("joint " + std::to_string(j) + " has no name");
    }
    if (!seen.insert(names[j]).second) {
      return Status::BadInput("duplicate joint name '" + names[j] + "'");
    }
    if (parents[j] < -1 || parents[j] >= j) {
      return Status::BadInput("joint '" + names[j] + "' is not stored after its parent");
    }
    const Trs& t = rest[j];
    if (!t.translation.allFinite() || !t.rotation.coeffs().allFinite() || !t.scale.allFinite()) {
      return Status::BadInput("joint '" + names[j] + "' has a non-finite rest transform");
    }
    if (!inverse_bind[j].matrix().allFinite()) {
      return Status::BadInput("joint '" + names[j] + "' has a non-finite inverse bind matrix");
    }
    if (deforms[j] && std::abs(inverse_bind[j].linear().determinant()) < 1e-300) {
      return Status::BadInput("joint '" + names[j] + "' has a singular inverse bind matrix");
    }
  }
  // The rest pose's world transforms (and so every skinning matrix) must be
  // finite: a finite but huge translation or scale (1e308) overflows there.
  std::vector<Eigen::Affine3d> global;
  ComputeGlobalTransforms(*this, RestPose(*this), &global);
  for (int j = 0; j < size(); ++j) {
    if (!global[j].matrix().allFinite() || !(global[j] * inverse_bind[j]).matrix().allFinite()) {
      return Status::BadInput("joint '" + names[j] +
                              "': its rest world transform is not finite (a translation or scale on its path from "
                              "the root is too large)");
    }
  }
  return Status::Ok();
}

Eigen::Matrix3Xd JointPositions(const Skeleton& sk) {
  Eigen::Matrix3Xd out(3, sk.size());
  std::vector<Eigen::Affine3d> frame(sk.size());
  for (int j = 0; j < sk.size(); ++j) {
    frame[j] = sk.deforms[j] ? sk.inverse_bind[j].inverse()
                             : (sk.parents[j] >= 0 ? frame[sk.parents[j]] : Eigen::Affine3d::Identity()) *
                                   sk.rest[j].ToAffine();
    out.col(j) = frame[j].translation();
  }
  return out;
}

}  // namespace skinfit
