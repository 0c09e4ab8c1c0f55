// The prior rule's reference quadratic form (solver/weight_fit.h, "The prior
// rule"): over the poses that turn each joint but the helpers alone by
// +-angle about its local x, y and z axes (model/pose.h JointTurnPoses),
//
//   T = sum_i D_i^T D_i,   D_i = [d_{i,1} ... d_{i,Je}] (3 x 4Je),
//   d_{i,a} = the top rows of S_{i,a} (joint a's skinning matrix) - [I 0],
//
// for the eligible joints a. Forming D (18J x 4J) and its product costs
// O(J^3) and O(J^2) memory per pose set; this computes the same T in
// O(J^2 log J) time and O(J) memory beyond T, from the structure of a turn:
// turning joint t moves its subtree rigidly (S_{i,a} = M_i S0_a, M_i =
// G_t(pose) G_t(rest)^-1, S0 at rest) and leaves every other joint at rest.
// Helper joints and their descendants, whose motion the pose drives
// (model/helper_bone.h), are summed exactly from each pose's forward
// kinematics: O(J) per pose, only when an eligible joint is one of them.
#ifndef SKINFIT_SOLVER_TURN_GRAM_H_
#define SKINFIT_SOLVER_TURN_GRAM_H_

#include <Eigen/Core>
#include <vector>

#include "model/rig.h"

namespace skinfit {

// T for the rig's eligible joints (skeleton indices), 4Je x 4Je, block (a, b)
// for eligible[a], eligible[b]. *poses (if not null) receives the number of
// turn poses (6 per turned joint).
Eigen::MatrixXd JointTurnGram(const Rig& rig, const std::vector<int>& eligible, double angle_degrees,
                              int* poses = nullptr);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_TURN_GRAM_H_
