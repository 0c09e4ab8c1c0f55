// The space of the targets: a DCC may export them Z-up, or in other units,
// than the rig's glTF (Y-up, metres). A known difference is stated in the
// manifest ("target_space"); an unstated one is caught before fitting by
// comparing a target with the rig's posed mesh.
#ifndef SKINFIT_IO_TARGET_SPACE_H_
#define SKINFIT_IO_TARGET_SPACE_H_

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>

#include "model/status.h"

namespace skinfit {

// rig-space position = scale * axes * target position. `axes` is a signed
// permutation (a rotation): row i picks the target axis that becomes rig axis
// i. JSON: {"axes": ["x", "z", "-y"], "scale": 0.01} (each field optional).
struct TargetSpace {
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
  double scale = 1;

  bool IsIdentity() const { return scale == 1 && axes == Eigen::Matrix3d::Identity(); }
  void Apply(Eigen::Matrix3Xd* positions) const;
  nlohmann::json ToJson() const;
};

// Errors name `where`.
Status ParseTargetSpace(const nlohmann::json& j, const std::string& where, TargetSpace* space);

// When `target` is far from `posed` (RMS distance above 10% of `diagonal`),
// tries every axis rotation (24) with every usual scale (1, 0.01, 0.1, 10,
// 100, 2.54, 1 / 2.54) and returns true with the one that brings the target
// within a quarter of that distance and closest, *before and *after the RMS
// distances.
bool DetectTargetSpace(const Eigen::Matrix3Xd& target, const Eigen::Matrix3Xd& posed, double diagonal,
                       TargetSpace* found, double* before, double* after);

}  // namespace skinfit

#endif  // SKINFIT_IO_TARGET_SPACE_H_
