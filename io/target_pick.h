// Which part of a file is the target, for files that hold several (a DCC
// exporting the whole scene: OBJ objects, glTF mesh nodes). One rule for
// every format: the part named `wanted` if given, else the one named like
// the rig's mesh, else the only one with the rig's vertex count.
#ifndef SKINFIT_IO_TARGET_PICK_H_
#define SKINFIT_IO_TARGET_PICK_H_

#include <string>
#include <vector>

namespace skinfit {

struct TargetPart {
  std::vector<std::string> names;  // what it answers to (an object's name; a node's and its mesh's)
  long long vertices = 0;
};

// The index of the part, or kNoPart / kSeveralParts (several with the
// vertex count, none named). A vertex_count < 0 takes any count: the only
// part.
constexpr int kNoPart = -1;
constexpr int kSeveralParts = -2;
int PickTargetPart(const std::vector<TargetPart>& parts, const std::string& wanted, const std::string& rig_name,
                   long long vertex_count);

// "'Cube' (8 vertices), 'Body' (96 vertices)": the parts (by first name) for
// errors; "" when there are none.
std::string TargetPartList(const std::vector<TargetPart>& parts);

}  // namespace skinfit

#endif  // SKINFIT_IO_TARGET_PICK_H_
