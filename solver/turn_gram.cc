#include "solver/turn_gram.h"

#include <Eigen/Geometry>
#include <cmath>

#include "model/pose.h"

namespace skinfit {

namespace {

using M34 = Eigen::Matrix<double, 3, 4>;
using M4 = Eigen::Matrix4d;

M34 Top(const Eigen::Affine3d& a) { return a.matrix().topRows<3>(); }

// Lowest common ancestors by binary lifting (joints parents-before-children;
// -1 when two joints are in different trees).
class Ancestors {
 public:
  explicit Ancestors(const std::vector<int>& parents) : depth_(parents.size(), 0) {
    const int n = static_cast<int>(parents.size());
    int levels = 1;
    while ((1 << levels) < n) ++levels;
    up_.assign(levels, std::vector<int>(n, -1));
    for (int j = 0; j < n; ++j) {
      up_[0][j] = parents[j];
      depth_[j] = parents[j] < 0 ? 0 : depth_[parents[j]] + 1;
    }
    for (int k = 1; k < levels; ++k)
      for (int j = 0; j < n; ++j) up_[k][j] = up_[k - 1][j] < 0 ? -1 : up_[k - 1][up_[k - 1][j]];
  }
  int Lca(int a, int b) const {
    if (depth_[a] < depth_[b]) std::swap(a, b);
    for (int k = static_cast<int>(up_.size()) - 1; k >= 0; --k)
      if (up_[k][a] >= 0 && depth_[up_[k][a]] >= depth_[b]) a = up_[k][a];
    if (a == b) return a;
    for (int k = static_cast<int>(up_.size()) - 1; k >= 0; --k) {
      if (up_[k][a] != up_[k][b]) {
        a = up_[k][a];
        b = up_[k][b];
      }
    }
    return up_[0][a];  // -1 for two roots
  }

 private:
  std::vector<int> depth_;
  std::vector<std::vector<int>> up_;
};

// Regular with irregular: sum over the poses moving both, through the
// prefix over the regular joint's ancestors of each turn's (M-I)^T Delta_u
// (y[k]: per turned joint t, its poses' sum for irregular joint k).
void AddRegularIrregular(const Skeleton& sk, const std::vector<int>& eligible, const std::vector<int>& irr,
                         const std::vector<int>& slot_irr, const std::vector<Eigen::Affine3d>& s0,
                         const std::vector<std::vector<std::pair<int, M4>>>& y, Eigen::MatrixXd* out_gram) {
  Eigen::MatrixXd& out = *out_gram;
  const int n = sk.size();
  const int je = static_cast<int>(eligible.size());
  const int ni = static_cast<int>(irr.size());
  std::vector<M4> z(n);
  std::vector<M4> ysum(n);
  for (int k = 0; k < ni; ++k) {
    std::fill(ysum.begin(), ysum.end(), M4::Zero());
    for (const auto& [t, m] : y[k]) ysum[t] += m;
    for (int j = 0; j < n; ++j) z[j] = (sk.parents[j] < 0 ? M4::Zero() : z[sk.parents[j]]) + ysum[j];
    const int u = irr[k];
    for (int a = 0; a < je; ++a) {
      if (slot_irr[a] >= 0) continue;
      const M4 extra = s0[eligible[a]].matrix().transpose() * z[eligible[a]];
      out.block<4, 4>(4 * a, 4 * u) += extra;
      out.block<4, 4>(4 * u, 4 * a) += extra.transpose();
    }
  }
}

}  // namespace

Eigen::MatrixXd JointTurnGram(const Rig& rig, const std::vector<int>& eligible, double angle_degrees, int* pose_count) {
  const Skeleton& sk = rig.skeleton;
  const int n = sk.size();
  const int je = static_cast<int>(eligible.size());
  const Pose rest = rig.CompletePose(RestPose(sk));
  std::vector<Eigen::Affine3d> g0, s0;
  ComputeGlobalTransforms(sk, rest, &g0);
  ComputeSkinningMatrices(sk, g0, &s0);
  std::vector<char> helper(n, 0), irregular(n, 0);
  for (const HelperBone& h : rig.helpers) helper[h.helper_joint] = irregular[h.helper_joint] = 1;
  for (int j = 0; j < n; ++j)
    if (sk.parents[j] >= 0 && irregular[sk.parents[j]]) irregular[j] = 1;
  M34 e_mat = M34::Zero();
  e_mat.leftCols<3>().setIdentity();
  std::vector<M34> d0(je);  // d at rest
  for (int a = 0; a < je; ++a) d0[a] = Top(s0[eligible[a]]) - e_mat;
  std::vector<int> irr;  // eligible slots of irregular joints
  for (int a = 0; a < je; ++a)
    if (irregular[eligible[a]]) irr.push_back(a);
  const int ni = static_cast<int>(irr.size());

  // Per turned joint: its six M_i - I summed (3 x 4) and (M_i - I)^T (M_i - I)
  // summed (4 x 4); exact sums for the irregular joints.
  std::vector<M34> msum(n, M34::Zero());
  std::vector<M4> psum(n, M4::Zero());
  std::vector<M34> irr_delta_sum(ni, M34::Zero());                     // sum_i Delta_{i,u}
  Eigen::MatrixXd irr_gram = Eigen::MatrixXd::Zero(4 * ni, 4 * ni);   // sum_i Delta_u^T Delta_u'
  std::vector<std::vector<std::pair<int, M4>>> y(ni);                 // per u: (t, sum over t's poses (M-I)^T Delta_u)
  int poses = 0;
  Pose pose = RestPose(sk);  // before the helpers are applied
  std::vector<Eigen::Affine3d> g, s;
  std::vector<int> moved;
  std::vector<M34> delta(ni);
  for (int t = 0; t < n; ++t) {
    if (helper[t]) continue;
    for (int axis = 0; axis < 3; ++axis) {
      for (double sign : {-1.0, 1.0}) {
        ++poses;
        const Trs local = TurnedRestLocal(sk, t, axis, sign, angle_degrees);
        const Eigen::Affine3d gt = (sk.parents[t] < 0 ? Eigen::Affine3d::Identity() : g0[sk.parents[t]]) * local.ToAffine();
        Eigen::Matrix4d mi = (gt * g0[t].inverse()).matrix();
        mi.topRows<3>() -= Eigen::Matrix<double, 3, 4>::Identity();
        const M34 mim = mi.topRows<3>();
        msum[t] += mim;
        psum[t] += mim.transpose() * mim;
        if (ni == 0) continue;
        // The irregular joints from this pose's forward kinematics.
        pose.local[t] = local;
        const Pose full = rig.CompletePose(pose);
        pose.local[t] = sk.rest[t];
        ComputeGlobalTransforms(sk, full, &g);
        ComputeSkinningMatrices(sk, g, &s);
        moved.clear();
        for (int k = 0; k < ni; ++k) {
          const int j = eligible[irr[k]];
          if (s[j].matrix() == s0[j].matrix()) continue;
          delta[k] = Top(s[j]) - Top(s0[j]);
          irr_delta_sum[k] += delta[k];
          moved.push_back(k);
        }
        for (int k : moved) {
          for (int k2 : moved) irr_gram.block<4, 4>(4 * k, 4 * k2) += delta[k].transpose() * delta[k2];
          const M4 yk = mim.transpose() * delta[k];
          if (!y[k].empty() && y[k].back().first == t) {
            y[k].back().second += yk;
          } else {
            y[k].push_back({t, yk});
          }
        }
      }
    }
  }
  if (pose_count) *pose_count = poses;
  // Prefix sums along each joint's path from its root (regular joints only
  // use them, and their ancestors are all regular).
  std::vector<M34> mm(n);
  std::vector<M4> pp(n);
  for (int j = 0; j < n; ++j) {
    const int p = sk.parents[j];
    mm[j] = (p < 0 ? M34::Zero() : mm[p]) + msum[j];
    pp[j] = (p < 0 ? M4::Zero() : pp[p]) + psum[j];
  }
  const Ancestors anc(sk.parents);
  std::vector<M34> delta_sum(je);  // sum over the poses of Delta_{i,a}
  std::vector<int> slot_irr(je, -1);
  for (int k = 0; k < ni; ++k) slot_irr[irr[k]] = k;
  for (int a = 0; a < je; ++a) {
    delta_sum[a] = slot_irr[a] >= 0 ? irr_delta_sum[slot_irr[a]] : M34(mm[eligible[a]] * s0[eligible[a]].matrix());
  }
  Eigen::MatrixXd out(4 * je, 4 * je);
  for (int a = 0; a < je; ++a) {
    for (int b = a; b < je; ++b) {
      M4 blk = poses * (d0[a].transpose() * d0[b]) + d0[a].transpose() * delta_sum[b] +
               delta_sum[a].transpose() * d0[b];
      if (slot_irr[a] < 0 && slot_irr[b] < 0) {
        const int l = anc.Lca(eligible[a], eligible[b]);
        if (l >= 0) blk += s0[eligible[a]].matrix().transpose() * pp[l] * s0[eligible[b]].matrix();
      } else if (slot_irr[a] >= 0 && slot_irr[b] >= 0) {
        blk += irr_gram.block<4, 4>(4 * slot_irr[a], 4 * slot_irr[b]);
      }
      out.block<4, 4>(4 * a, 4 * b) = blk;
      out.block<4, 4>(4 * b, 4 * a) = blk.transpose();
    }
  }
  AddRegularIrregular(sk, eligible, irr, slot_irr, s0, y, &out);
  return out;
}

}  // namespace skinfit
