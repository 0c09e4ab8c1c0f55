#include "solver/free_helper.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "model/lbs.h"
#include "model/mesh.h"
#include "solver/validation.h"

namespace skinfit {

using helper_fit_internal::ScreenData;

namespace {

// Ridge regression Y = C F (columns are examples) with no constant term: the
// features are 0 at the rest pose, where a free helper is at its bind (so
// the rig at rest is the rest mesh).
void RidgeFit(const Eigen::MatrixXd& f, const Eigen::MatrixXd& y, double ridge, Eigen::MatrixXd* c) {
  Eigen::MatrixXd gram = f * f.transpose();
  gram.diagonal().array() += ridge;
  *c = gram.ldlt().solve(f * y.transpose()).transpose();
}

// The cluster of seed vertex `seed`: the vertices within `radius` of it at
// rest whose residual energy is at least a tenth of the seed's.
std::vector<int> Cluster(const Eigen::Matrix3Xd& rest, const Eigen::VectorXd& energy, int seed, double radius) {
  std::vector<int> out;
  for (int v = 0; v < rest.cols(); ++v) {
    if ((rest.col(v) - rest.col(seed)).norm() <= radius && energy[v] >= 0.1 * energy[seed]) out.push_back(v);
  }
  return out;
}

// The deforming joint carrying most of the cluster's residual-weighted weight.
int ClusterJoint(const Rig& rig, const std::vector<int>& cluster, const Eigen::VectorXd& energy) {
  std::vector<double> load(rig.skeleton.size(), 0.0);
  for (int v : cluster)
    for (int k = 0; k < rig.weights.max_influences(); ++k)
      load[rig.weights.joints(k, v)] += energy[v] * rig.weights.weights(k, v);
  int best = -1;
  for (int j = 0; j < rig.skeleton.size(); ++j) {
    bool helper = false;
    for (const HelperBone& h : rig.helpers) helper = helper || h.helper_joint == j;
    if (!helper && rig.skeleton.deforms[j] && load[j] > 0 && (best < 0 || load[j] > load[best])) best = j;
  }
  return best;
}

// The joints whose rotations drive a free helper at joint j: j, its parent
// and its children (those that deform and are not helpers), at most four.
std::vector<int> NearbyDrivers(const Rig& rig, int j) {
  const Skeleton& sk = rig.skeleton;
  auto usable = [&](int k) {
    if (k < 0 || !sk.deforms[k]) return false;
    for (const HelperBone& h : rig.helpers)
      if (h.helper_joint == k) return false;
    return true;
  };
  std::vector<int> out = {j};
  if (usable(sk.parents[j])) out.push_back(sk.parents[j]);
  for (int c = 0; c < sk.size() && out.size() < 4; ++c)
    if (sk.parents[c] == j && usable(c)) out.push_back(c);
  return out;
}

// The regression's strength by contiguous blocks of the examples (in units
// of the features' mean square): the one with the least
// prediction error.
double ChooseRidge(const Eigen::MatrixXd& f, const Eigen::MatrixXd& y) {
  const int n = static_cast<int>(f.cols());
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  const ValidationPlan plan = MakeBlockedValidationPlan(order);
  const double scale = std::max(f.squaredNorm() / std::max(1, n), 1e-12);
  double best = 1, best_error = std::numeric_limits<double>::infinity();
  if (plan.scheme != ValidationPlan::Scheme::kBlocks) return scale;  // too few examples to check: a firm ridge
  for (double r : {1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0}) {
    double err = 0;
    for (const ValidationFold& fold : plan.folds) {
      Eigen::MatrixXd ff(f.rows(), fold.fit.size()), yf(y.rows(), fold.fit.size());
      for (size_t i = 0; i < fold.fit.size(); ++i) ff.col(i) = f.col(fold.fit[i]), yf.col(i) = y.col(fold.fit[i]);
      Eigen::MatrixXd c;
      RidgeFit(ff, yf, r * scale, &c);
      for (int v : fold.validation) err += (c * f.col(v) - y.col(v)).squaredNorm();
    }
    if (err < best_error * (1 - 1e-9)) best_error = err, best = r;
  }
  return best * scale;
}

// The pose-driven function of h from per-example local transforms y
// (translation over `size`, rotation vector; columns are examples) and their
// features: ridge regression, its strength chosen on blocks.
void RegressTransforms(const Eigen::MatrixXd& features, const Eigen::MatrixXd& y, double size, HelperBone* h) {
  Eigen::MatrixXd c;
  RidgeFit(features, y, ChooseRidge(features, y), &c);
  c.topRows<3>() *= size;
  h->coefficients = c;
  h->bias.setZero();
}

// A local transform under j (the helper's rest at h.offset) as y's column.
Eigen::Matrix<double, 6, 1> LocalColumn(const Eigen::Affine3d& local, const HelperBone& h, double size) {
  Eigen::Matrix<double, 6, 1> y;
  const Eigen::AngleAxisd turn(local.linear());
  y.head<3>() = (local.translation() - h.offset) / size;
  y.tail<3>() = turn.angle() * turn.axis();
  return y;
}

}  // namespace

Status FreeHelperTransformStep(Rig* rig, int index, const ExampleSet& ex, const std::vector<int>& fit) {
  HelperBone& h = rig->helpers[index];
  if (h.type != HelperType::kPoseDriven) return Status::BadInput("helper '" + h.name + "' is not pose-driven");
  const Skeleton& sk = rig->skeleton;
  const SkinWeights& sw = rig->weights;
  const int hj = h.helper_joint, j = h.joint;
  std::vector<int> vertices;
  std::vector<double> share;
  for (int v = 0; v < sw.vertex_count(); ++v) {
    double w = 0;
    for (int k = 0; k < sw.max_influences(); ++k)
      if (sw.joints(k, v) == hj) w += sw.weights(k, v);
    if (w > 1e-3) vertices.push_back(v), share.push_back(w);
  }
  if (vertices.size() < 3 || fit.empty()) return Status::Ok();
  const int n = static_cast<int>(vertices.size());
  Eigen::Matrix3Xd x(3, n);
  Eigen::VectorXd w(n);
  for (int i = 0; i < n; ++i) x.col(i) = rig->mesh.positions.col(vertices[i]), w[i] = share[i] * share[i];
  const Eigen::Vector3d centre = x * w / w.sum();
  const double size = std::max(std::sqrt((x.colwise() - centre).colwise().squaredNorm().mean()), 1e-12);
  const Eigen::Affine3d j_bind = sk.inverse_bind[j].inverse();
  const Eigen::Affine3d helper_bind = j_bind * Eigen::Translation3d(h.offset);
  Eigen::MatrixXd features(4 * h.drivers.size(), fit.size()), y(6, fit.size());
  for (size_t e = 0; e < fit.size(); ++e) {
    const Pose pose = rig->CompletePose(ex.examples[fit[e]].pose);
    const std::vector<Eigen::Affine3d> skin = SkinningMatrices(sk, pose);
    // What the helper must carry of each vertex: its target less the other
    // joints' part, per unit of the helper's weight.
    Eigen::Matrix3Xd z(3, n);
    for (int i = 0; i < n; ++i) {
      const int v = vertices[i];
      Eigen::Vector3d rest_of = Eigen::Vector3d::Zero();
      for (int k = 0; k < sw.max_influences(); ++k) {
        const int jk = sw.joints(k, v);
        if (jk != hj && sw.weights(k, v) > 0) rest_of += sw.weights(k, v) * (skin[jk] * x.col(i));
      }
      z.col(i) = (ex.Target(fit[e]).col(v) - rest_of) / share[i];
    }
    const Eigen::Affine3d motion = WeightedProcrustes(x, z, w);
    const Eigen::Affine3d joint_global = skin[j] * j_bind;
    y.col(e) = LocalColumn(joint_global.inverse() * motion * helper_bind, h, size);
    features.col(e) = PoseDrivenFeatures(sk, pose, h.drivers);
  }
  RegressTransforms(features, y, size, &h);
  return Status::Ok();
}

std::vector<HelperBone> FreeHelperCandidates(const Rig& current, const ScreenData& data, const ExampleSet& ex,
                                             const std::vector<int>& fit, int count) {
  std::vector<HelperBone> out;
  const Skeleton& sk = current.skeleton;
  const Eigen::Matrix3Xd& rest = current.mesh.positions;
  const int nv = static_cast<int>(rest.cols());
  if (nv == 0 || fit.empty()) return out;
  Eigen::VectorXd energy = Eigen::VectorXd::Zero(nv);
  for (int v = 0; v < nv; ++v) energy[v] = data.residual.col(v).squaredNorm();
  // A cluster spans about a limb's joint: a tenth of the rest mesh's extent.
  const double radius = 0.1 * (rest.rowwise().maxCoeff() - rest.rowwise().minCoeff()).norm();
  std::vector<char> covered(nv, 0);
  for (int attempt = 0; static_cast<int>(out.size()) < count && attempt < 4 * count; ++attempt) {
    int seed = -1;
    for (int v = 0; v < nv; ++v)
      if (!covered[v] && energy[v] > 0 && (seed < 0 || energy[v] > energy[seed])) seed = v;
    if (seed < 0) break;
    for (int v = 0; v < nv; ++v)
      if ((rest.col(v) - rest.col(seed)).norm() <= 2 * radius) covered[v] = 1;
    const std::vector<int> cluster = Cluster(rest, energy, seed, radius);
    const int j = ClusterJoint(current, cluster, energy);
    if (j < 0 || cluster.size() < 4) continue;
    // The helper's rest: at the cluster's residual-weighted centre, in j's
    // frame, turned as j is.
    const Eigen::Affine3d j_bind = sk.inverse_bind[j].inverse();
    Eigen::Matrix3Xd x(3, cluster.size());
    Eigen::VectorXd w(cluster.size());
    for (size_t i = 0; i < cluster.size(); ++i) x.col(i) = rest.col(cluster[i]), w[i] = energy[cluster[i]];
    const Eigen::Vector3d centre = x * w / w.sum();
    HelperBone h;
    h.type = HelperType::kPoseDriven;
    h.joint = j;
    h.drivers = NearbyDrivers(current, j);
    h.offset = sk.inverse_bind[j] * centre;
    const Eigen::Affine3d helper_bind = j_bind * Eigen::Translation3d(h.offset);
    // Per fit example: the cluster's rigid motion to its targets (Procrustes,
    // residual-weighted), as the helper's local transform under j.
    Eigen::MatrixXd features(4 * h.drivers.size(), fit.size()), y(6, fit.size());
    const double size = std::max(std::sqrt((x.colwise() - centre).colwise().squaredNorm().mean()), 1e-12);
    for (size_t e = 0; e < fit.size(); ++e) {
      Eigen::Matrix3Xd target(3, cluster.size());
      for (size_t i = 0; i < cluster.size(); ++i) target.col(i) = ex.Target(fit[e]).col(cluster[i]);
      const Eigen::Affine3d motion = WeightedProcrustes(x, target, w);
      const Eigen::Affine3d joint_global = data.skin[e][j] * j_bind;
      y.col(e) = LocalColumn(joint_global.inverse() * motion * helper_bind, h, size);
      features.col(e) = PoseDrivenFeatures(sk, current.CompletePose(ex.examples[fit[e]].pose), h.drivers);
    }
    RegressTransforms(features, y, size, &h);
    const std::string base = kFreeHelperPrefix + sk.names[j];
    h.name = base;
    for (int n = 2; sk.Find(h.name) >= 0 || std::any_of(out.begin(), out.end(), [&](const HelperBone& o) {
                      return o.name == h.name;
                    });
         ++n)
      h.name = base + "_" + std::to_string(n);
    out.push_back(h);
  }
  return out;
}

}  // namespace skinfit
