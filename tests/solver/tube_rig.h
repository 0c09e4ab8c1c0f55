// A tube of rings around a chain of joints along +x, for binding tests and
// the bind benchmark.
#ifndef SKINFIT_TESTS_SOLVER_TUBE_RIG_H_
#define SKINFIT_TESTS_SOLVER_TUBE_RIG_H_

#include <cmath>
#include <string>

#include "model/pose.h"
#include "model/rig.h"

namespace skinfit {
namespace testing {

// `joints` joints one unit apart along +x (bound at rest); a closed tube of
// radius `radius` from x = 0.05 to joints - 1.05 with `rings` rings of
// `around` vertices (ring r at x_r, vertex a at angle 2 pi a / around).
inline Rig MakeTube(int joints, int rings, int around, double radius) {
  Rig rig;
  Skeleton& sk = rig.skeleton;
  for (int j = 0; j < joints; ++j) {
    Trs t;
    if (j > 0) t.translation = Eigen::Vector3d(1, 0, 0);
    sk.AddJoint("j" + std::to_string(j), j - 1, t);
  }
  std::vector<Eigen::Affine3d> g;
  ComputeGlobalTransforms(sk, RestPose(sk), &g);
  for (int j = 0; j < joints; ++j) sk.inverse_bind[j] = g[j].inverse();
  Eigen::Matrix3Xd& x = rig.mesh.positions;
  x.resize(3, rings * around);
  const double x0 = 0.05, x1 = joints - 1.05;
  for (int r = 0; r < rings; ++r) {
    for (int a = 0; a < around; ++a) {
      const double t = 2 * M_PI * a / around;
      x.col(r * around + a) << x0 + (x1 - x0) * r / (rings - 1), radius * std::cos(t), radius * std::sin(t);
    }
  }
  rig.mesh.triangles.resize(3, 2 * (rings - 1) * around);
  int f = 0;
  for (int r = 0; r + 1 < rings; ++r) {
    for (int a = 0; a < around; ++a) {
      const int i = r * around + a, j = r * around + (a + 1) % around, k = i + around, l = j + around;
      rig.mesh.triangles.col(f++) << i, j, k;
      rig.mesh.triangles.col(f++) << j, l, k;
    }
  }
  return rig;
}

}  // namespace testing
}  // namespace skinfit

#endif  // SKINFIT_TESTS_SOLVER_TUBE_RIG_H_
