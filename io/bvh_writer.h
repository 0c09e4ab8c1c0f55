// BVH motion out: a skeleton's poses as a BVH file (io/bvh_reader.h reads it
// back to the same world transforms).
#ifndef SKINFIT_IO_BVH_WRITER_H_
#define SKINFIT_IO_BVH_WRITER_H_

#include <string>
#include <vector>

#include "model/pose.h"
#include "model/skeleton.h"
#include "model/status.h"

namespace skinfit {

// The rotation R = Rz(z) * Rx(x) * Ry(y) of `q` as degrees {z, x, y}: what a
// BVH's "Zrotation Xrotation Yrotation" channels hold. x in [-90, 90]; at
// x = +-90 degrees (gimbal lock) y is 0.
Eigen::Vector3d ZxyDegrees(const Eigen::Quaterniond& q);

// BVH text for `poses` of `skeleton`, one frame each, frame_time seconds
// apart. Every joint is a ROOT (no parent) or JOINT in the skeleton's
// hierarchy; a joint without children gets an End Site continuing it. OFFSET
// is the joint's rest local translation; rotation channels (Z X Y) hold its
// local rotation in each pose (a BVH's rest is unrotated, so its own rest pose
// differs from the rig's); roots, and joints whose translation leaves the rest
// in some pose, also get position channels with the pose's translation. So
// each frame's local rotations and translations are the pose's: applied to
// the rig by joint name (a manifest's BVH pose source, a DCC connecting
// channels by name) they give the rig's poses exactly, its rest scales
// included; the BVH's own skeleton is the rig's without scale (the same
// world transforms where no joint is scaled). Refused (BadInput, naming the
// joint): a pose scaled away from the rest (a BVH has no scale), a name with
// white space or braces, poses with the wrong joint count, non-finite values.
Status WriteBvhText(const Skeleton& skeleton, const std::vector<Pose>& poses, double frame_time, std::string* text);

}  // namespace skinfit

#endif  // SKINFIT_IO_BVH_WRITER_H_
