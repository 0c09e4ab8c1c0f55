#include "solver/joint_positions.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

namespace skinfit {
namespace {

// A linear map of the joint positions onto a point: per joint (ascending)
// its 3 x 3 coefficient.
using Blocks = std::vector<std::pair<int, Eigen::Matrix3d>>;

void AddBlock(int joint, const Eigen::Matrix3d& m, Blocks* b) {
  for (auto& [j, c] : *b) {
    if (j == joint) {
      c += m;
      return;
    }
  }
  b->emplace_back(joint, m);
}

// Checks the rig is one the positions can be solved for; "" or why not.
std::string Unsolvable(const Rig& rig, const std::vector<Eigen::Vector3d>& p, int frames, int poses) {
  const Skeleton& sk = rig.skeleton;
  if (!rig.helpers.empty()) return "the rig has helper bones";
  if (!rig.has_weights()) return "the rig has no weights";
  if (poses != frames) return std::to_string(poses) + " poses for " + std::to_string(frames) + " frames";
  for (int j = 0; j < sk.size(); ++j) {
    if ((sk.parents[j] < 0) != (j == 0)) return "the skeleton must have one root, its first joint";
    const Trs& r = sk.rest[j];
    if (!r.rotation.coeffs().isApprox(Eigen::Quaterniond::Identity().coeffs(), 1e-12) ||
        !r.scale.isApprox(Eigen::Vector3d::Ones(), 1e-12)) {
      return "joint " + sk.names[j] + " has a rest rotation or scale";
    }
    const Eigen::Affine3d& b = sk.inverse_bind[j];
    if (!b.linear().isIdentity(1e-12) || (b.translation() + p[j]).norm() > 1e-9 * (1 + p[j].norm())) {
      return "joint " + sk.names[j] + " is not bound at its rest position";
    }
  }
  return "";
}

}  // namespace

Status SolveJointPositions(const ExampleSet& frames, double ridge, Rig* rig, std::vector<Pose>* poses,
                           JointPositionSummary* summary) {
  Skeleton& sk = rig->skeleton;
  const int j_count = sk.size(), n = 3 * j_count;
  std::vector<Eigen::Vector3d> p(j_count);
  for (int j = 0; j < j_count; ++j) p[j] = (sk.parents[j] < 0 ? Eigen::Vector3d::Zero() : p[sk.parents[j]]) + sk.rest[j].translation;
  if (const std::string why = Unsolvable(*rig, p, frames.size(), static_cast<int>(poses->size())); !why.empty()) {
    return Status::BadInput("joint positions: " + why);
  }
  if (!(ridge >= 0) || frames.training < 1) return Status::BadInput("joint positions: no training frame, or a bad ridge");
  Eigen::VectorXd x(n);
  for (int j = 0; j < j_count; ++j) x.segment<3>(3 * j) = p[j];
  const Eigen::Matrix3Xd& u = rig->mesh.positions;
  const SkinWeights& w = rig->weights;
  const int v_count = static_cast<int>(u.cols());
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(n);
  double s = 0;  // the data's constant: E(x) = s - 2 b.x + x'Ax
  std::vector<Eigen::MatrixXd> cf(frames.size());  // per frame: sum over vertices of H
  std::vector<Eigen::Vector3d> df(frames.size());   // and of y - a
  for (int f = 0; f < frames.size(); ++f) {
    const Pose& pose = (*poses)[f];
    std::vector<Eigen::Matrix3d> q(j_count);
    std::vector<Blocks> h(j_count);  // per joint: g_j - t - Q_j p_j
    std::vector<Blocks> g(j_count);  // per joint: g_j - t
    for (int j = 0; j < j_count; ++j) {
      const int up = sk.parents[j];
      const Eigen::Matrix3d local = pose.local[j].rotation.normalized().toRotationMatrix();
      q[j] = up < 0 ? local : Eigen::Matrix3d(q[up] * local);
      if (up >= 0) {
        g[j] = g[up];
        AddBlock(j, q[up], &g[j]);
        AddBlock(up, -q[up], &g[j]);
      }
      h[j] = g[j];
      AddBlock(j, -q[j], &h[j]);
    }
    const auto target = frames.Target(f);
    const bool training = f < frames.training;
    cf[f] = Eigen::MatrixXd::Zero(3, n);
    df[f].setZero();
    Blocks hv;
    for (int v = 0; v < v_count; ++v) {
      hv.clear();
      Eigen::Vector3d av = Eigen::Vector3d::Zero();
      for (int k = 0; k < w.max_influences(); ++k) {
        const double wk = w.weights(k, v);
        if (wk <= 0) continue;
        const int j = w.joints(k, v);
        av += wk * (q[j] * u.col(v));
        for (const auto& [joint, c] : h[j]) AddBlock(joint, wk * c, &hv);
      }
      const Eigen::Vector3d r = target.col(v) - av;
      for (const auto& [joint, c] : hv) cf[f].middleCols<3>(3 * joint) += c;
      df[f] += r;
      if (!training) continue;
      s += r.squaredNorm();
      for (const auto& [j1, c1] : hv) {
        b.segment<3>(3 * j1) += c1.transpose() * r;
        for (const auto& [j2, c2] : hv) a.block<3, 3>(3 * j1, 3 * j2) += c1.transpose() * c2;
      }
    }
    if (!training) continue;
    a -= cf[f].transpose() * cf[f] / v_count;
    b -= cf[f].transpose() * df[f] / v_count;
    s -= df[f].squaredNorm() / v_count;
  }
  const long long points = static_cast<long long>(frames.training) * v_count;
  auto rmse = [&](const Eigen::VectorXd& y) {
    return std::sqrt(std::max(0.0, s - 2 * b.dot(y) + y.dot(a * y)) / points);
  };
  const double lambda = std::max(ridge * a.trace() / n, 1e-300);
  Eigen::MatrixXd held = a;
  held.diagonal().array() += lambda;
  const Eigen::VectorXd solved = held.ldlt().solve(b + lambda * x);
  if (!solved.allFinite()) return Status::FitFailed("joint positions: the solve did not give finite positions");
  if (summary) {
    summary->before_rmse = rmse(x);
    summary->after_rmse = rmse(solved);
    summary->largest_move = 0;
    for (int j = 0; j < j_count; ++j) {
      summary->largest_move = std::max(summary->largest_move, (solved.segment<3>(3 * j) - x.segment<3>(3 * j)).norm());
    }
  }
  for (int j = 0; j < j_count; ++j) {
    const Eigen::Vector3d pj = solved.segment<3>(3 * j);
    const int up = sk.parents[j];
    sk.rest[j].translation = up < 0 ? pj : Eigen::Vector3d(pj - solved.segment<3>(3 * up));
    sk.inverse_bind[j] = Eigen::Affine3d::Identity();
    sk.inverse_bind[j].translation() = -pj;
  }
  for (int f = 0; f < frames.size(); ++f) {
    Pose& pose = (*poses)[f];
    for (int j = 1; j < j_count; ++j) pose.local[j].translation = sk.rest[j].translation;
    pose.local[0].translation = (df[f] - cf[f] * solved) / v_count;
  }
  return Status::Ok();
}

}  // namespace skinfit
