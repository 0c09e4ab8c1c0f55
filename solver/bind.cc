#include "solver/bind.h"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>
#include <tuple>

#include "model/pose.h"
#include "model/weld.h"

namespace skinfit {

namespace {

struct Bone {
  int slot;  // the deforming joint's index among the eligible joints
  Eigen::Vector3d a, b;
};

double SegmentDistance(const Eigen::Vector3d& p, const Bone& bone) {
  const Eigen::Vector3d ab = bone.b - bone.a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - bone.a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (bone.a + t * ab)).norm();
}

// The bones in the mesh's (bind) space: from each deforming joint to each of
// its children, or its own point when it has none. A joint's frame is its
// inverse bind matrix inverted; a structural joint hangs from its parent's.
std::vector<Bone> Bones(const Skeleton& sk, const std::vector<int>& slot_of_joint) {
  std::vector<Eigen::Affine3d> frame(sk.size());
  for (int j = 0; j < sk.size(); ++j) {
    if (sk.deforms[j]) {
      frame[j] = sk.inverse_bind[j].inverse();
    } else {
      frame[j] = (sk.parents[j] >= 0 ? frame[sk.parents[j]] : Eigen::Affine3d::Identity()) * sk.rest[j].ToAffine();
    }
  }
  std::vector<Bone> bones;
  for (int j = 0; j < sk.size(); ++j) {
    if (slot_of_joint[j] < 0) continue;
    const Eigen::Vector3d a = frame[j].translation();
    bool child = false;
    for (int c = j + 1; c < sk.size(); ++c) {
      if (sk.parents[c] != j) continue;
      const Eigen::Vector3d b = sk.deforms[c] ? Eigen::Vector3d(frame[c].translation())
                                              : Eigen::Vector3d((frame[j] * sk.rest[c].ToAffine()).translation());
      bones.push_back({slot_of_joint[j], a, b});
      child = true;
    }
    if (!child) bones.push_back({slot_of_joint[j], a, a});
  }
  return bones;
}

int Find(std::vector<int>* parent, int v) {
  while ((*parent)[v] != v) v = (*parent)[v] = (*parent)[(*parent)[v]];
  return v;
}

// The welded mesh: vertices numbered 0..R-1 by their representative.
struct WeldedMesh {
  std::vector<int> rep;         // V: the representative vertex
  std::vector<int> index;       // V: the welded number of a representative, else -1
  std::vector<int> rep_vertex;  // R: the representative of each welded vertex
  int size() const { return static_cast<int>(rep_vertex.size()); }
  int Of(int v) const { return index[rep[v]]; }
};

WeldedMesh Weld(const Eigen::Matrix3Xd& x, double tol) {
  WeldedMesh w;
  w.rep = WeldRepresentatives(x, tol);
  w.index.assign(x.cols(), -1);
  for (int v = 0; v < x.cols(); ++v) {
    if (w.rep[v] != v) continue;
    w.index[v] = w.size();
    w.rep_vertex.push_back(v);
  }
  return w;
}

// The diffusion's geometry: cotangent stiffness per edge (clamped at 0 when
// assembled), lumped vertex areas and the connected pieces.
struct Stiffness {
  std::map<std::pair<int, int>, double> edge;
  Eigen::VectorXd mass;
  std::vector<int> piece;  // union-find parents
};

Stiffness CotangentStiffness(const Eigen::Matrix3Xd& x, const Eigen::Matrix3Xi& t, const WeldedMesh& w) {
  Stiffness st;
  st.mass = Eigen::VectorXd::Zero(w.size());
  st.piece.resize(w.size());
  std::iota(st.piece.begin(), st.piece.end(), 0);
  for (int f = 0; f < t.cols(); ++f) {
    const int i[3] = {w.Of(t(0, f)), w.Of(t(1, f)), w.Of(t(2, f))};
    if (i[0] == i[1] || i[1] == i[2] || i[0] == i[2]) continue;
    const Eigen::Vector3d p[3] = {x.col(w.rep_vertex[i[0]]), x.col(w.rep_vertex[i[1]]), x.col(w.rep_vertex[i[2]])};
    const double area2 = (p[1] - p[0]).cross(p[2] - p[0]).norm();
    if (!(area2 > 1e-300)) continue;
    for (int k = 0; k < 3; ++k) {
      const int a = (k + 1) % 3, b = (k + 2) % 3;  // the edge opposite corner k
      const double cot = (p[a] - p[k]).dot(p[b] - p[k]) / area2;
      st.edge[{std::min(i[a], i[b]), std::max(i[a], i[b])}] += 0.5 * cot;
      st.mass[i[k]] += area2 / 6;
      st.piece[Find(&st.piece, i[a])] = Find(&st.piece, i[b]);
    }
  }
  return st;
}

// p_j (R x J: the share of each welded vertex's nearest bones) and the heat
// c / d^2 of each welded vertex.
void NearestBones(const Eigen::Matrix3Xd& x, const WeldedMesh& w, const std::vector<Bone>& bones, int je,
                  double heat_constant, double diagonal, Eigen::MatrixXd* p, Eigen::VectorXd* heat) {
  p->setZero(w.size(), je);
  heat->resize(w.size());
  std::vector<double> dist(bones.size());
  for (int r = 0; r < w.size(); ++r) {
    const Eigen::Vector3d q = x.col(w.rep_vertex[r]);
    double best = std::numeric_limits<double>::infinity();
    for (size_t b = 0; b < bones.size(); ++b) best = std::min(best, dist[b] = SegmentDistance(q, bones[b]));
    const double tie = best * (1 + 1e-9) + 1e-300;
    int nearest = 0;
    for (size_t b = 0; b < bones.size(); ++b) nearest += dist[b] <= tie ? 1 : 0;
    for (size_t b = 0; b < bones.size(); ++b) {
      if (dist[b] <= tie) (*p)(r, bones[b].slot) += 1.0 / nearest;
    }
    const double d = std::max(best, 1e-6 * diagonal);
    (*heat)[r] = heat_constant / (d * d);
  }
}

// Solves (L + M H) w = M H p for every joint at once; a welded vertex without
// area keeps p. *unreferenced counts those.
Status Diffuse(const Stiffness& st, const Eigen::VectorXd& heat, Eigen::MatrixXd rhs, Eigen::MatrixXd* w,
               int* unreferenced) {
  const int r_count = static_cast<int>(heat.size());
  std::vector<Eigen::Triplet<double>> entries;
  Eigen::VectorXd diag = Eigen::VectorXd::Zero(r_count);
  for (const auto& [e, weight] : st.edge) {
    const double c = std::max(weight, 0.0);
    if (c == 0) continue;
    entries.emplace_back(e.first, e.second, -c);
    entries.emplace_back(e.second, e.first, -c);
    diag[e.first] += c;
    diag[e.second] += c;
  }
  for (int r = 0; r < r_count; ++r) {
    if (st.mass[r] > 0) {
      diag[r] += st.mass[r] * heat[r];
      rhs.row(r) *= st.mass[r] * heat[r];
    } else {
      diag[r] = 1;
      ++*unreferenced;
    }
    entries.emplace_back(r, r, diag[r]);
  }
  Eigen::SparseMatrix<double> a(r_count, r_count);
  a.setFromTriplets(entries.begin(), entries.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(a);
  if (solver.info() != Eigen::Success) return Status::FitFailed("the heat diffusion system could not be factored");
  *w = solver.solve(rhs);
  if (solver.info() != Eigen::Success || !w->allFinite()) return Status::FitFailed("the heat diffusion did not solve");
  return Status::Ok();
}

// The K largest weights of each vertex (its welded vertex's), normalized.
Status KeepLargest(const Eigen::MatrixXd& w, const WeldedMesh& welded, const std::vector<int>& eligible, int k,
                   SkinWeights* out) {
  const int v_count = static_cast<int>(welded.rep.size()), je = static_cast<int>(eligible.size());
  const int keep = std::min(k, je);
  out->joints.setZero(k, v_count);
  out->weights.setZero(k, v_count);
  std::vector<std::pair<double, int>> ranked(je);
  for (int v = 0; v < v_count; ++v) {
    const int r = welded.Of(v);
    for (int a = 0; a < je; ++a) ranked[a] = {std::max(0.0, w(r, a)), a};
    std::partial_sort(ranked.begin(), ranked.begin() + keep, ranked.end(), [](const auto& p, const auto& q) {
      return p.first != q.first ? p.first > q.first : p.second < q.second;
    });
    double total = 0;
    for (int i = 0; i < keep; ++i) total += ranked[i].first;
    if (!(total > 0)) return Status::FitFailed("vertex " + std::to_string(v) + " received no weight");
    for (int i = 0; i < keep && ranked[i].first > 0; ++i) {
      out->joints(i, v) = eligible[ranked[i].second];
      out->weights(i, v) = ranked[i].first / total;
    }
  }
  return Status::Ok();
}

Status BindStages(const Rig& rig, const BindOptions& options, SkinWeights* out, BindSummary* sum) {
  std::string error;
  if (!options.IsValid(&error)) return Status::BadInput("bind options: " + error);
  Status s = rig.mesh.Validate();
  if (!s.ok()) return s.WithPrefix("rig mesh");
  const Skeleton& sk = rig.skeleton;
  const Eigen::Matrix3Xd& x = rig.mesh.positions;
  sum->vertices = static_cast<int>(x.cols());
  if (x.cols() == 0) return Status::BadInput("the rig's mesh has no vertices");
  std::vector<int> slot_of_joint(sk.size(), -1), eligible;
  for (int j = 0; j < sk.size(); ++j) {
    if (!sk.deforms[j]) continue;
    slot_of_joint[j] = static_cast<int>(eligible.size());
    eligible.push_back(j);
  }
  if (eligible.empty()) return Status::BadInput("the skeleton has no deforming joint to bind to");
  const std::vector<Bone> bones = Bones(sk, slot_of_joint);
  sum->bones = static_cast<int>(bones.size());
  const double diagonal = rig.mesh.BoundingBoxDiagonal();
  const WeldedMesh welded = Weld(x, options.weld_tolerance * diagonal);
  sum->welded_vertices = welded.size();
  const Stiffness st = CotangentStiffness(x, rig.mesh.triangles, welded);
  Eigen::MatrixXd p, w;
  Eigen::VectorXd heat;
  NearestBones(x, welded, bones, static_cast<int>(eligible.size()), options.heat, diagonal, &p, &heat);
  s = Diffuse(st, heat, std::move(p), &w, &sum->unreferenced_vertices);
  if (!s.ok()) return s;
  std::vector<int> piece = st.piece;
  for (int r = 0; r < welded.size(); ++r) sum->pieces += Find(&piece, r) == r && st.mass[r] > 0 ? 1 : 0;
  return KeepLargest(w, welded, eligible, options.max_influences, out);
}

}  // namespace

bool BindOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (max_influences < 1 || max_influences > 8) {
    return fail("max_influences must be 1 to 8, got " + std::to_string(max_influences));
  }
  if (!(heat > 0) || !std::isfinite(heat)) return fail("heat must be > 0, got " + NumberText(heat));
  if (!(weld_tolerance >= 0 && weld_tolerance <= 0.01)) {
    return fail("weld_tolerance must be from 0 (identical positions only) to 0.01 of the diagonal, got " +
                NumberText(weld_tolerance));
  }
  return true;
}

std::string BindSummary::BriefReport() const {
  std::ostringstream ss;
  ss << BriefCommon("bind");
  ss << "  " << vertices << " vertices (" << welded_vertices << " after welding), " << pieces << " pieces, "
     << unreferenced_vertices << " without triangles, " << bones << " bones\n";
  return ss.str();
}

Status BindWeights(const Rig& rig, const BindOptions& options, SkinWeights* weights, BindSummary* summary) {
  const auto t0 = std::chrono::steady_clock::now();
  BindSummary sum;
  SkinWeights w;
  const Status s = BindStages(rig, options, &w, &sum);
  sum.timings.emplace_back("bind", SecondsSince(t0));
  sum.Close(s);
  if (s.ok()) *weights = std::move(w);
  if (summary) *summary = std::move(sum);
  return s;
}

}  // namespace skinfit
