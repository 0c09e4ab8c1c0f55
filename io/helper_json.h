// Helper bone definitions as JSON, with joints by name: the "helpers" of a
// manifest and the "skinfit_helper" extras of a helper's glTF node.
//
//   {"type": "interpolated" | "twist" | "swing_twist" | "bulge" | "pose_driven",
//    "name": "...", "joint": "forearm_L",
//    "alpha": 0.5,                                  interpolated, twist
//    "swing": 1, "twist": 0.5, "twist_from": "hand_L"   swing_twist (twist_from:
//                                                   a child; absent: the joint's own)
//    "axis": [x, y, z],                              twist, swing_twist, bulge (joint frame)
//    "driver": "hand_L", "beta": 0.2, "beta_linear": 0, "beta_cubic": 0,
//    "offset": [x, y, z], "bend_limit": radians      bulge (gain 1 + beta (1 - cos t)
//                                                   + beta_linear u + beta_cubic u^3,
//                                                   u = t / (pi/2), t <= bend_limit)
//    "drivers": ["a", "b"], "coefficients": [[...6 rows of 4 per driver...]],
//    "bias": [6 numbers], "offset": [x, y, z]}       pose_driven (offset: its rest)
#ifndef SKINFIT_IO_HELPER_JSON_H_
#define SKINFIT_IO_HELPER_JSON_H_

#include <nlohmann/json.hpp>
#include <string>

#include "model/helper_bone.h"
#include "model/skeleton.h"
#include "model/status.h"

namespace skinfit {

nlohmann::json HelperToJson(const HelperBone& helper, const Skeleton& skeleton);

// Reads a definition; absent parameters keep their defaults (twist axis: the
// bone axis; bulge driver: the joint's first child, offset: mid-bone, axis:
// across the bone). `where` prefixes errors. helper_joint is not set.
Status HelperFromJson(const nlohmann::json& j, const Skeleton& skeleton, const std::string& where, HelperBone* helper);

}  // namespace skinfit

#endif  // SKINFIT_IO_HELPER_JSON_H_
