// Issue 42's measure of a skeleton found from meshes alone (decompose
// --skeleton, rig): of the true rig's joints that carry >= 2% of the skin
// (their weights' sum over the vertices / V), how many lie within 2% of the
// diagonal of a joint found, and their median distance.
#ifndef SKINFIT_TESTS_SOLVER_JOINT_MATCH_H_
#define SKINFIT_TESTS_SOLVER_JOINT_MATCH_H_

#include <Eigen/Core>
#include <algorithm>
#include <vector>

#include "model/pose.h"
#include "model/rig.h"

namespace skinfit {

// World positions (3 x J) of a skeleton's joints at its rest pose.
inline Eigen::Matrix3Xd RestJointPositions(const Skeleton& sk) {
  std::vector<Eigen::Affine3d> g;
  ComputeGlobalTransforms(sk, RestPose(sk), &g);
  Eigen::Matrix3Xd out(3, sk.size());
  for (int j = 0; j < sk.size(); ++j) out.col(j) = g[j].translation();
  return out;
}

struct JointMatch {
  int heavy = 0;  // the true joints carrying >= 2% of the skin
  int near = 0;   // of them, within 2% of the diagonal of a joint found
  double median = 0;  // their distances' median, of the diagonal
};

// `truth_at`: the true joints' positions (3 x J, the space `found` is in).
inline JointMatch MatchJoints(const Rig& truth, const Eigen::Matrix3Xd& truth_at, const Eigen::Matrix3Xd& found,
                              double diagonal) {
  const SkinWeights& w = truth.weights;
  std::vector<double> share(truth.skeleton.size(), 0);
  for (int v = 0; v < w.vertex_count(); ++v)
    for (int k = 0; k < w.max_influences(); ++k) share[w.joints(k, v)] += w.weights(k, v) / w.vertex_count();
  std::vector<double> d;
  for (int j = 0; j < truth.skeleton.size(); ++j) {
    if (share[j] < 0.02) continue;
    d.push_back((found.colwise() - truth_at.col(j)).colwise().norm().minCoeff() / diagonal);
  }
  JointMatch m;
  m.heavy = static_cast<int>(d.size());
  for (double x : d) m.near += x <= 0.02 ? 1 : 0;
  std::sort(d.begin(), d.end());
  const size_t n = d.size();
  if (n > 0) m.median = n % 2 ? d[n / 2] : 0.5 * (d[n / 2 - 1] + d[n / 2]);
  return m;
}

}  // namespace skinfit

#endif  // SKINFIT_TESTS_SOLVER_JOINT_MATCH_H_
