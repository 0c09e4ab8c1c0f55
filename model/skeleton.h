// Skeleton: the joint hierarchy with rest local transforms and bind matrices.
#ifndef SKINFIT_MODEL_SKELETON_H_
#define SKINFIT_MODEL_SKELETON_H_

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "model/status.h"
#include "model/transform.h"

namespace skinfit {

// J joints stored parents-before-children: parents[j] < j, roots have -1, so
// forward kinematics is one forward loop. Every vector has J entries.
//
// A joint either deforms (it is an influence of the skin: vertices may be
// weighted to it, and inverse_bind[j] is its inverse bind matrix) or is only
// structural (an ancestor node of the skin's joints, or a BVH End Site), in which
// case inverse_bind[j] is the identity and no weight may refer to it.
struct Skeleton {
  std::vector<std::string> names;             // unique, non-empty
  std::vector<int> parents;                   // -1 or < own index
  std::vector<Trs> rest;                      // rest local transform, parent space
  std::vector<Eigen::Affine3d> inverse_bind;  // world -> joint bind space
  std::vector<bool> deforms;                  // an influence of the skin

  int size() const { return static_cast<int>(names.size()); }

  // Index of the joint with this name, or -1.
  int Find(const std::string& name) const;

  // Appends a joint; returns its index. `parent` must be < size().
  int AddJoint(const std::string& name, int parent, const Trs& rest_local,
               const Eigen::Affine3d& inverse_bind_matrix = Eigen::Affine3d::Identity(), bool deforming = true);

  // Checks sizes, parent order, unique non-empty names, finite transforms and
  // invertible bind matrices of deforming joints.
  Status Validate() const;
};

// Bind-space joint positions (3 x J): the inverse of each deforming joint's
// inverse bind matrix, a structural joint's rest chain below its parent.
Eigen::Matrix3Xd JointPositions(const Skeleton& skeleton);

// Per joint of `from`, the joint of `to` with its name, or -1: the one way
// joints move between two skeletons of a rig (a file read back, a BVH's
// frames, a baseline's weights). O(J) in the two sizes.
std::vector<int> JointsByName(const Skeleton& from, const Skeleton& to);
// The same for a list of names (a glTF's node names).
std::vector<int> JointsByName(const std::vector<std::string>& names, const Skeleton& to);

}  // namespace skinfit

#endif  // SKINFIT_MODEL_SKELETON_H_
