// Rigs that are not a single glTF file: a BVH skeleton with an OBJ rest mesh.
#ifndef SKINFIT_IO_RIG_READER_H_
#define SKINFIT_IO_RIG_READER_H_

#include <string>

#include "io/bvh_reader.h"
#include "model/mesh.h"
#include "model/rig.h"
#include "model/status.h"

namespace skinfit {

// A rig made of a BVH skeleton (its rest pose is the OFFSETs; every joint but
// the End Sites deforms, bound at rest) and a rest mesh in the same space and
// units as the BVH's rest pose. It has no weights yet. `name` names the rig.
Rig MakeBvhObjRig(const Bvh& bvh, const Mesh& mesh, const std::string& name);

// Reads the BVH and the OBJ and makes the rig. Errors name the file at fault.
Status ReadBvhObjRig(const std::string& bvh_path, const std::string& obj_path, Rig* rig, Bvh* bvh, Warnings* warnings);

// The pose of `skeleton` for BVH frame f: every joint named like a BVH joint
// takes that joint's local translation and rotation (position channels
// replace OFFSETs); the others keep their rest transform. *matched (if not
// null) receives the number of joints matched.
Pose BvhFramePoseFor(const Bvh& bvh, int frame, const Skeleton& skeleton, int* matched);

}  // namespace skinfit

#endif  // SKINFIT_IO_RIG_READER_H_
