// Free helpers: bones found in what the fit still misses, not chosen from the
// helper vocabulary (after Le & Deng's skinning decomposition and Mukai's
// example-based helper rigs). Where the residual is largest, a cluster of
// vertices gets a bone whose rigid transform is solved per fit example
// (weighted Procrustes); those transforms, taken in the frame of the
// cluster's joint, are regressed on the rotations of the joints near it
// (ridge, its strength chosen on contiguous blocks of the examples), so the
// bone becomes a pose-driven helper (kPoseDriven) that any pose drives, at
// its bind at the rest pose (no constant term, so the rig at rest is the rest
// mesh). The
// placement (solver/helper_fit.h FitHelpersAuto) then fits its weights and
// refines the function with them, and keeps it only as it keeps any helper.
#ifndef SKINFIT_SOLVER_FREE_HELPER_H_
#define SKINFIT_SOLVER_FREE_HELPER_H_

#include <string>
#include <vector>

#include "model/example_set.h"
#include "model/helper_bone.h"
#include "model/rig.h"
#include "solver/helper_fit_internal.h"
#include "solver/procrustes.h"

namespace skinfit {

// Free helpers' names start with this.
constexpr const char* kFreeHelperPrefix = "skinfit_free_";

// Whether h is a free helper (a pose-driven helper named so): its bias is
// held at 0, so that at the rest pose it sits at its bind.
inline bool IsFreeHelper(const HelperBone& h) {
  return h.type == HelperType::kPoseDriven && h.name.rfind(kFreeHelperPrefix, 0) == 0;
}

// Up to `count` free helper candidates for `current` (its residual in
// `data`, on the examples `fit`), each from a separate cluster, named
// skinfit_free_<joint>[_n].
std::vector<HelperBone> FreeHelperCandidates(const Rig& current, const helper_fit_internal::ScreenData& data,
                                             const ExampleSet& ex, const std::vector<int>& fit, int count);

// One round of the skinning decomposition's transform step for free helper
// `index` of rig->helpers (kPoseDriven), the weights fixed: per fit example,
// the helper's rigid transform that best carries its share of each of its
// vertices (weighted Procrustes on what the other joints leave, weights
// squared), then the pose-driven function regressed on those transforms
// again (the strength chosen on blocks). No vertex on the helper: nothing
// changes.
Status FreeHelperTransformStep(Rig* rig, int index, const ExampleSet& ex, const std::vector<int>& fit);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_FREE_HELPER_H_
