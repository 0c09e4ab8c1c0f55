// BVH motion capture: hierarchy and motion, read into a Skeleton and Poses.
#ifndef SKINFIT_IO_BVH_READER_H_
#define SKINFIT_IO_BVH_READER_H_

#include <string>
#include <string_view>
#include <vector>

#include "model/pose.h"
#include "model/skeleton.h"
#include "model/status.h"

namespace skinfit {

enum class BvhChannel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

// A BVH file. The skeleton holds every JOINT/ROOT and every End Site, in the
// file's order (parents before children). End Sites are leaf joints named
// "<parent>_EndSite" with no channels; they are structural (deforms = false).
// Rest local transforms are the OFFSETs with identity rotation; inverse bind
// matrices are the inverses of the rest world transforms.
struct Bvh {
  std::string path;
  Skeleton skeleton;
  std::vector<bool> end_site;                     // J
  std::vector<std::vector<BvhChannel>> channels;  // J; the file's order
  std::vector<int> first_channel;                 // J; column in a frame row
  int channel_count = 0;                          // C, numbers per frame
  int frame_count = 0;                            // F
  double frame_time = 0;                          // seconds
  std::vector<double> motion;                     // F * C, row per frame

  // The local pose of frame f (0 <= f < F). Rotation channels apply in the
  // order listed (Zrotation Xrotation Yrotation gives R = Rz * Rx * Ry), in
  // degrees. Position channels REPLACE the joint's OFFSET (Blender's reading):
  // a joint with any position channel gets the translation made of its
  // position channels, with 0 for an axis it has no channel for.
  Pose FramePose(int f) const;
};

// Parses BVH text; `name` is used in messages ("name:line: ..."). Accepts any
// channel order, position channels on any joint, several roots, CRLF or LF,
// tabs, and numbers in any C locale. Errors name the line.
Status ParseBvh(std::string_view text, const std::string& name, Bvh* bvh, Warnings* warnings);

// Reads and parses a BVH file.
Status ReadBvh(const std::string& path, Bvh* bvh, Warnings* warnings);

// The frames a `--frames` range names, 0-based and inclusive at both ends
// (as the Blender tool's, and as Blender's own frame ranges): "FIRST:LAST",
// "FIRST:LAST:STEP", "FIRST:" (to the last frame), ":LAST", or "F" (one
// frame). A range past the last frame is refused, with the inclusive range of
// the whole file in the message: "0:120" on a 120-frame file (the half-open
// spelling of all of it) names frame 120, which it does not have. Errors
// name `where` (the file).
Status BvhFrameRange(const std::string& text, int frame_count, const std::string& where, std::vector<int>* frames);

}  // namespace skinfit

#endif  // SKINFIT_IO_BVH_READER_H_
