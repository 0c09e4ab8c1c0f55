// Multi-weight enveloping (Wang & Phillips, SCA 2002): every influence of a
// vertex has a 3 x 4 weight matrix, one weight per entry of the joint's
// skinning matrix:  v' = sum_k (W_vk o S_k) [u; 1]  (o: entrywise product).
#ifndef SKINFIT_MODEL_MWE_H_
#define SKINFIT_MODEL_MWE_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "model/skin_weights.h"
#include "model/status.h"

namespace skinfit {

// K influences per vertex (the same joints as the LBS weights); for vertex v
// and slot k, 12 coefficients W_vk row major (row r, column c at 4 r + c).
// LBS is the special case W_vk = w_vk in every entry.
struct MweWeights {
  MatrixXi joints;                   // K x V skeleton joints (slot order of the LBS weights)
  std::vector<double> coefficients;  // V * K * 12

  int max_influences() const { return static_cast<int>(joints.rows()); }
  int vertex_count() const { return static_cast<int>(joints.cols()); }
  bool empty() const { return joints.size() == 0; }
  const double* At(int v, int k) const { return &coefficients[(static_cast<size_t>(v) * max_influences() + k) * 12]; }
  double* At(int v, int k) { return &coefficients[(static_cast<size_t>(v) * max_influences() + k) * 12]; }

  // The MWE form of LBS weights (every entry equal to the weight).
  static MweWeights FromLbs(const SkinWeights& weights);
  Status Validate(int joint_count) const;
};

// v' = sum_k (W_vk o S_{j_k}) [u; 1] for 3 x V bind-space positions.
void SkinMwe(const std::vector<Eigen::Affine3d>& skinning, const MweWeights& mwe, const Eigen::Matrix3Xd& rest,
             Eigen::Matrix3Xd* out);

}  // namespace skinfit

#endif  // SKINFIT_MODEL_MWE_H_
