// Linear blend skinning: v' = sum_k w_k S_{j_k} v.
//
// Two evaluators: a double-precision reference used for evaluation and fitting
// metrics, and a float fast path (LbsJob) for throughput.
#ifndef SKINFIT_MODEL_LBS_H_
#define SKINFIT_MODEL_LBS_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "model/skin_weights.h"

namespace skinfit {

// Reference LBS in double precision. skinning[j] maps bind space to world
// space (see ComputeSkinningMatrices). rest is 3 x V bind-space positions,
// *out receives 3 x V world positions. Every weights.joints entry must index
// skinning.
void SkinLbs(const std::vector<Eigen::Affine3d>& skinning, const SkinWeights& weights, const Eigen::Matrix3Xd& rest,
             Eigen::Matrix3Xd* out);

// Reference LBS of unit normals: each normal is transformed by the inverse
// transpose of the blended 3 x 3 matrix and renormalized (exact under
// non-uniform scale).
void SkinLbsNormals(const std::vector<Eigen::Affine3d>& skinning, const SkinWeights& weights,
                    const Eigen::Matrix3Xd& rest_normals, Eigen::Matrix3Xd* out_normals);

// A skinning matrix for the fast path: the 3 x 4 matrix [A | t] stored as
// four columns of four floats, (a00 a10 a20 0), (a01 ...), (a02 ...),
// (t0 t1 t2 1), aligned for 256-bit loads.
struct alignas(32) SkinMatrixF {
  float m[16];
};

// Converts double skinning matrices to the fast path's layout.
void PackSkinningMatrices(const std::vector<Eigen::Affine3d>& skinning, std::vector<SkinMatrixF>* packed);

// Which code LbsJob runs. kAuto picks the fastest the processor supports;
// the others exist for tests and benchmarks (a kernel the processor lacks
// makes Run() return false).
enum class LbsKernel { kAuto, kPortable, kAvx2 };

// Whether this processor can run the kernel.
bool LbsKernelSupported(LbsKernel kernel);

// The float fast path, after ozz-animation's SkinningJob: a plain struct of
// input and output arrays, checked by Validate() and executed by Run(). All
// arrays are owned by the caller. Uses AVX2/FMA when the processor has them
// and portable code otherwise; on one machine (and kernel) the result is
// always the same. (A 512-bit kernel, one register per matrix, measured no
// faster: at 100k vertices the job is bound by memory traffic, see
// bench/lbs_bench.cc.)
struct LbsJob {
  int vertex_count = 0;                   // V >= 0
  int influences = 0;                     // K in [1, 8]
  const SkinMatrixF* matrices = nullptr;  // matrix_count entries
  int matrix_count = 0;
  const uint16_t* joint_indices = nullptr;  // V * K, each < matrix_count
  const float* weights = nullptr;           // V * K; each vertex's sum to 1
  const float* in_positions = nullptr;      // V * 3 (x, y, z)
  float* out_positions = nullptr;           // V * 3; may equal in_positions
  // Optional normals: both null or both set. Normals are transformed by the
  // blended 3 x 3 part (exact for rigid and uniformly scaled joints) and are
  // not renormalized.
  const float* in_normals = nullptr;  // V * 3
  float* out_normals = nullptr;       // V * 3; may equal in_normals
  LbsKernel kernel = LbsKernel::kAuto;

  // True when the sizes and pointers are consistent. Joint indices are not
  // checked (that would cost as much as the job): callers guarantee them.
  bool Validate() const;
  // Validates, then skins. Returns false (and writes nothing) if invalid.
  bool Run() const;
};

// The kernel that kAuto selects on this processor.
LbsKernel AutoLbsKernel();

}  // namespace skinfit

#endif  // SKINFIT_MODEL_LBS_H_
