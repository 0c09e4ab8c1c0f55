// Animation clips: keyframed joint channels, sampled with glTF semantics.
#ifndef SKINFIT_MODEL_ANIMATION_H_
#define SKINFIT_MODEL_ANIMATION_H_

#include <string>
#include <vector>

#include "model/pose.h"
#include "model/skeleton.h"
#include "model/status.h"

namespace skinfit {

enum class Interpolation { kLinear, kStep, kCubicSpline };
enum class ChannelPath { kTranslation, kRotation, kScale };

// One animated property of one joint. N key times, strictly increasing, in
// seconds. values holds C components per key (C = 3 for translation and scale,
// 4 for rotation as x, y, z, w); for kCubicSpline each key holds three groups
// of C (in-tangent, value, out-tangent) in that order, as in glTF. Rotation
// values (not tangents) are unit quaternions.
struct Channel {
  int joint = -1;
  ChannelPath path = ChannelPath::kRotation;
  Interpolation interpolation = Interpolation::kLinear;
  std::vector<double> times;   // N
  std::vector<double> values;  // N * C, or 3 * N * C for kCubicSpline

  int components() const { return path == ChannelPath::kRotation ? 4 : 3; }
  int key_count() const { return static_cast<int>(times.size()); }
};

struct Clip {
  std::string name;
  std::vector<Channel> channels;

  // Earliest and latest key time over all channels (0 for an empty clip).
  double StartTime() const;
  double EndTime() const;
  // Largest key count of any channel.
  int MaxKeyCount() const;

  // Checks joint indices, strictly increasing finite times, value counts and
  // finite values.
  Status Validate(int joint_count) const;
};

// Writes the clip's value at time t into the channels' joints of *pose (joints
// without channels keep their transform). Before the first key the first value
// holds, after the last key the last one (glTF). Rotations: slerp for kLinear,
// Hermite then normalization for kCubicSpline.
void SampleClip(const Clip& clip, double t, Pose* pose);

// The skeleton's rest pose with the clip applied at time t.
Pose PoseAt(const Skeleton& skeleton, const Clip& clip, double t);

// A clip `name` keyed at times[i] with poses[i] (times strictly increasing):
// joints [first_joint, joint_end) each a linear translation and rotation
// channel, rotations kept on one hemisphere from key to key (so that slerp
// takes the short way). What a clip made of solved or generated poses is
// (decompose's "decomposed", rom's "rom").
Clip ClipFromPoses(const std::string& name, const std::vector<Pose>& poses, const std::vector<double>& times,
                   int first_joint, int joint_end);

}  // namespace skinfit

#endif  // SKINFIT_MODEL_ANIMATION_H_
