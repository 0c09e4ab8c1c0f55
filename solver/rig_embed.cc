#include "solver/rig_embed.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>

#include "model/weld.h"
#include "solver/rig_embed_internal.h"

namespace skinfit {

namespace rig_internal {

std::string Frame::Name(int k) const { return std::string(sign[k] > 0 ? "+" : "-") + "xyz"[axis[k]]; }

bool ParseAxis(const std::string& text, int* axis, int* sign) {
  if (text.size() != 2 || (text[0] != '+' && text[0] != '-')) return false;
  const size_t a = std::string("xyz").find(text[1]);
  if (a == std::string::npos) return false;
  *axis = static_cast<int>(a);
  *sign = text[0] == '+' ? 1 : -1;
  return true;
}

Frame MakeFrame(int up_axis, int up_sign, int front_axis, int front_sign) {
  Frame f;
  f.axis[1] = up_axis;
  f.sign[1] = up_sign;
  f.axis[2] = front_axis;
  f.sign[2] = front_sign;
  Eigen::Vector3d u = Eigen::Vector3d::Zero(), fr = Eigen::Vector3d::Zero();
  u[up_axis] = up_sign;
  fr[front_axis] = front_sign;
  const Eigen::Vector3d l = u.cross(fr);
  for (int a = 0; a < 3; ++a) {
    if (l[a] != 0) {
      f.axis[0] = a;
      f.sign[0] = l[a] > 0 ? 1 : -1;
    }
  }
  return f;
}

bool ParseFrame(const std::string& up, const std::string& front, Frame* frame) {
  int ua, us, fa, fs;
  if (!ParseAxis(up, &ua, &us) || !ParseAxis(front, &fa, &fs) || ua == fa) return false;
  *frame = MakeFrame(ua, us, fa, fs);
  return true;
}

Aligned Align(const Eigen::Matrix3Xd& points, const Frame& frame) {
  Aligned a;
  a.r.setZero();
  for (int k = 0; k < 3; ++k) a.r(k, frame.axis[k]) = frame.sign[k];
  const Eigen::Vector3d lo = points.rowwise().minCoeff(), hi = points.rowwise().maxCoeff();
  a.origin = 0.5 * (lo + hi);
  // The bottom along up: the lower end in the aligned sense.
  const int up = frame.axis[1];
  a.origin[up] = frame.sign[1] > 0 ? lo[up] : hi[up];
  a.extent = (a.r * (hi - lo)).cwiseAbs().cwiseMax(1e-12);
  return a;
}

bool IsLeaf(const std::vector<int>& parents, int j) {
  return std::find(parents.begin() + j + 1, parents.end(), j) == parents.end();
}

int ChainStart(const std::vector<int>& parents, int j) {
  while (parents[j] >= 0 && parents[parents[j]] >= 0 &&
         std::count(parents.begin(), parents.end(), parents[j]) == 1) {
    j = parents[j];
  }
  return j;
}

Eigen::Vector3d FarthestInCone(const Eigen::Matrix3Xd& points, const Eigen::Vector3d& start,
                               const Eigen::Vector3d& direction, const Eigen::Vector3d& fallback, int side) {
  const double cos_cone = std::cos(35.0 * M_PI / 180.0);
  const double n = direction.norm();
  if (!(n > 0)) return fallback;
  const Eigen::Vector3d d = direction / n;
  double best = -std::numeric_limits<double>::infinity();
  Eigen::Vector3d out = fallback;
  for (int v = 0; v < points.cols(); ++v) {
    const Eigen::Vector3d w = points.col(v) - start;
    const double along = w.dot(d), len = w.norm();
    if (side != 0 && points(0, v) * side <= 0) continue;
    const double score = along - 0.5 * std::sqrt(std::max(0.0, len * len - along * along));
    if (len > 0 && along >= cos_cone * len && score > best) {
      best = score;
      out = points.col(v);
    }
  }
  return out;
}

}  // namespace rig_internal

namespace {

using rig_internal::Aligned;
using rig_internal::Frame;

int Find(std::vector<int>* parent, int v) {
  while ((*parent)[v] != v) v = (*parent)[v] = (*parent)[(*parent)[v]];
  return v;
}

// The mesh's triangles in aligned coordinates, for ray casts.
struct Surface {
  std::vector<Eigen::Vector3d> a, e1, e2;

  // The distances along `dir` (unit) from `o` at which the ray crosses the
  // surface, ascending.
  std::vector<double> Hits(const Eigen::Vector3d& o, const Eigen::Vector3d& dir) const {
    std::vector<double> t;
    for (size_t f = 0; f < a.size(); ++f) {
      const Eigen::Vector3d p = dir.cross(e2[f]);
      const double det = e1[f].dot(p);
      if (std::abs(det) < 1e-300) continue;
      const Eigen::Vector3d s = o - a[f];
      const double u = s.dot(p) / det;
      if (u < 0 || u > 1) continue;
      const Eigen::Vector3d q = s.cross(e1[f]);
      const double v = dir.dot(q) / det;
      if (v < 0 || u + v > 1) continue;
      const double d = e2[f].dot(q) / det;
      if (d > 0) t.push_back(d);
    }
    std::sort(t.begin(), t.end());
    return t;
  }
  // Inside by ray parity, the majority of three skew directions.
  bool Inside(const Eigen::Vector3d& o) const {
    static const Eigen::Vector3d dirs[3] = {Eigen::Vector3d(0.5773, 0.5774, 0.5775).normalized(),
                                            Eigen::Vector3d(-0.6123, 0.3512, -0.7083).normalized(),
                                            Eigen::Vector3d(0.2113, -0.9012, 0.3784).normalized()};
    int votes = 0;
    for (const auto& d : dirs) votes += Hits(o, d).size() % 2;
    return votes >= 2;
  }
};

Surface MakeSurface(const Mesh& mesh, const Aligned& al) {
  Surface s;
  for (int f = 0; f < mesh.triangles.cols(); ++f) {
    const Eigen::Vector3d p0 = al.ToAligned(mesh.positions.col(mesh.triangles(0, f)));
    s.a.push_back(p0);
    s.e1.push_back(al.ToAligned(mesh.positions.col(mesh.triangles(1, f))) - p0);
    s.e2.push_back(al.ToAligned(mesh.positions.col(mesh.triangles(2, f))) - p0);
  }
  return s;
}

// Mean distance from the mirror images (across the box's middle plane
// normal to `axis`) of up to 400 sample vertices to their nearest vertex.
double ReflectionError(const Eigen::Matrix3Xd& x, int axis) {
  const double mid = 0.5 * (x.row(axis).maxCoeff() + x.row(axis).minCoeff());
  const int v_count = static_cast<int>(x.cols());
  const int step = std::max(1, v_count / 400), target_step = std::max(1, v_count / 20000);
  double total = 0;
  int n = 0;
  for (int v = 0; v < v_count; v += step, ++n) {
    Eigen::Vector3d m = x.col(v);
    m[axis] = 2 * mid - m[axis];
    double best = std::numeric_limits<double>::infinity();
    for (int w = 0; w < v_count; w += target_step) best = std::min(best, (x.col(w) - m).squaredNorm());
    total += std::sqrt(best);
  }
  return total / std::max(1, n);
}

// The joints of `t` on the mesh's box in aligned coordinates (step 1).
Eigen::Matrix3Xd MapToBox(const RigTemplate& t, const Aligned& al) {
  Eigen::Matrix3Xd p(3, t.size());
  for (int j = 0; j < t.size(); ++j) p.col(j) = al.Denormalize(t.joints.col(j));
  return p;
}

// Step 2: each leaf's chain turned and scaled onto the mesh's farthest
// vertex in the chain's direction.
// Returns the mean distance from the template's tips (on the box) to the
// vertices found, / the box's diagonal.
double FitChains(const RigTemplate& t, const Eigen::Matrix3Xd& verts, const Aligned& al, Eigen::Matrix3Xd* p) {
  double miss = 0;
  int tips = 0;
  for (int leaf = 0; leaf < t.size(); ++leaf) {
    if (!rig_internal::IsLeaf(t.parents, leaf) || !t.tips.col(leaf).allFinite()) continue;
    const int s = rig_internal::ChainStart(t.parents, leaf);
    const Eigen::Vector3d start = p->col(s), tip = al.Denormalize(t.tips.col(leaf));
    const Eigen::Vector3d d = tip - start;
    if (!(d.norm() > 0)) continue;
    const int side = std::abs(t.tips(0, leaf)) > 0.02 ? (t.tips(0, leaf) > 0 ? 1 : -1) : 0;
    const Eigen::Vector3d e = rig_internal::FarthestInCone(verts, start, d, tip, side);
    miss += (e - tip).norm() / al.extent.norm();
    ++tips;
    if (std::abs(d[1]) > 0.8 * d.norm() && std::abs(e[1] - start[1]) > 0) {
      // A chain that hangs (a leg) stands on its tip: its joints keep their
      // template heights' fractions between the tip and the start (where
      // step 1b put it), and move across with the tip.
      const double top = al.Denormalize(t.joints.col(s))[1];
      const Eigen::Vector3d across(e[0] - tip[0], 0, e[2] - tip[2]);
      for (int j = leaf; j != t.parents[s]; j = t.parents[j]) {
        if (j != s && top != tip[1]) p->col(j)[1] = e[1] + (p->col(j)[1] - tip[1]) / (top - tip[1]) * (start[1] - e[1]);
        p->col(j) += across;
      }
      continue;
    }
    const Eigen::Vector3d to = e - start;
    const double scale = to.norm() / d.norm();
    const Eigen::Matrix3d rot = Eigen::Quaterniond::FromTwoVectors(d, to).toRotationMatrix();
    for (int j = leaf; j != t.parents[s]; j = t.parents[j]) p->col(j) = start + scale * rot * (p->col(j) - start);
  }
  return tips ? miss / tips : 0;
}

// The middle of the nearest inside interval from an outside point `o`
// along 16 directions across `bone` (unit), else along 26 directions, or `o`
// when no ray enters the mesh.
Eigen::Vector3d NearestInside(const Surface& surf, const Eigen::Vector3d& o, const Eigen::Vector3d& bone) {
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector3d out = o;
  auto try_ray = [&](const Eigen::Vector3d& d) {
    const std::vector<double> h = surf.Hits(o, d);
    if (h.size() >= 2 && h[0] < best) {
      best = h[0];
      out = o + 0.5 * (h[0] + h[1]) * d;
    }
  };
  const Eigen::Vector3d u = bone.unitOrthogonal(), w = bone.cross(u);
  for (int k = 0; k < 16; ++k) try_ray(std::cos(k * M_PI / 8) * u + std::sin(k * M_PI / 8) * w);
  if (best < std::numeric_limits<double>::infinity()) return out;
  for (int dx = -1; dx <= 1; ++dx)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dz = -1; dz <= 1; ++dz) {
        if (dx != 0 || dy != 0 || dz != 0) try_ray(Eigen::Vector3d(dx, dy, dz).normalized());
      }
  return out;
}

// Step 3 for one joint: to the centre of the cross-section normal to
// `bone` (unit), three passes of two perpendicular ray pairs.
Eigen::Vector3d Centre(const Surface& surf, Eigen::Vector3d p, const Eigen::Vector3d& bone, double reach,
                       bool midline) {
  Eigen::Vector3d u = bone.unitOrthogonal(), w = bone.cross(u);
  for (int pass = 0; pass < 4; ++pass) {
    if (!surf.Inside(p)) p = NearestInside(surf, p, bone);
    const double angle = pass * M_PI / 4;
    const Eigen::Vector3d dirs[2] = {std::cos(angle) * u + std::sin(angle) * w,
                                     -std::sin(angle) * u + std::cos(angle) * w};
    Eigen::Vector3d shift = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& e : dirs) {
      const std::vector<double> plus = surf.Hits(p, e), minus = surf.Hits(p, -e);
      if (plus.empty() || minus.empty() || plus[0] > reach || minus[0] > reach) continue;
      shift += 0.5 * (plus[0] - minus[0]) * e;
    }
    if (midline) shift[0] = 0;
    if (surf.Inside(p + shift)) p += shift;
  }
  return p;
}

// Pairs of joints mirror images of each other in the template (normalized
// positions within 1e-3, x opposite and not 0); -1 for others.
std::vector<int> MirrorOf(const RigTemplate& t) {
  std::vector<int> mirror(t.size(), -1);
  for (int i = 0; i < t.size(); ++i) {
    if (std::abs(t.joints(0, i)) < 1e-3) continue;
    Eigen::Vector3d m = t.joints.col(i);
    m[0] = -m[0];
    double best = 1e-3;
    for (int j = 0; j < t.size(); ++j) {
      const double d = (t.joints.col(j) - m).norm();
      if (j != i && d < best) {
        best = d;
        mirror[i] = j;
      }
    }
  }
  for (int i = 0; i < t.size(); ++i) {
    if (mirror[i] >= 0 && mirror[mirror[i]] != i) mirror[i] = -1;
  }
  return mirror;
}

// Step 4: mirror pairs exact (their mean), midline joints on the plane.
void Symmetrize(const RigTemplate& t, const std::vector<int>& mirror, Eigen::Matrix3Xd* p) {
  for (int i = 0; i < t.size(); ++i) {
    const int m = mirror[i];
    if (m < 0) {
      if (std::abs(t.joints(0, i)) < 1e-3) (*p)(0, i) = 0;
      continue;
    }
    if (m < i) continue;
    Eigen::Vector3d a = p->col(i), b = p->col(m);
    b[0] = -b[0];
    const Eigen::Vector3d mean = 0.5 * (a + b);
    p->col(i) = mean;
    p->col(m) = Eigen::Vector3d(-mean[0], mean[1], mean[2]);
  }
}

// The height at which a ray up the mirror plane from below the box at
// front coordinate z first enters the mesh, or NaN.
double MidlineEntry(const Surface& surf, const Aligned& al, double z) {
  const Eigen::Vector3d from(0, -0.01 * al.extent[1], z);
  const std::vector<double> h = surf.Hits(from, Eigen::Vector3d::UnitY());
  return h.empty() ? std::numeric_limits<double>::quiet_NaN() : from[1] + h[0];
}

// Step 1b: each chain start with a split height (where its limb meets the
// body: a leg's crotch) moved to that height above the mesh's own split,
// found by a ray up the mirror plane from below the mesh at the start's
// front coordinate; its parent moved by its such chains' mean.
void SetSplitHeights(const RigTemplate& t, const Surface& surf, const Aligned& al, Eigen::Matrix3Xd* p) {
  std::vector<double> shift(t.size(), 0.0), parent_sum(t.size(), 0.0);
  std::vector<int> parent_count(t.size(), 0);
  for (int s = 0; s < t.size(); ++s) {
    if (!std::isfinite(t.split[s])) continue;
    const double split = MidlineEntry(surf, al, (*p)(2, s));
    if (!std::isfinite(split)) continue;
    shift[s] = split + (t.joints(1, s) - t.split[s]) * al.extent[1] - (*p)(1, s);
    if (t.parents[s] >= 0) parent_sum[t.parents[s]] += shift[s], ++parent_count[t.parents[s]];
  }
  // The chain's start and the parent (by its chains' mean) move; the
  // chain's other joints follow in FitChains.
  for (int j = 0; j < t.size(); ++j) {
    (*p)(1, j) += shift[j];
    if (parent_count[j] > 0) (*p)(1, j) += parent_sum[j] / parent_count[j];
  }
}

// The longest interval inside the mesh along a ray in +z at (x, y): its
// length (0 when none) and middle.
struct Section {
  double depth = 0, z = 0, width = 0;
};
Section SectionAt(const Surface& surf, const Aligned& al, double x, double y) {
  Section s;
  const Eigen::Vector3d from(x, y, -al.extent[2]);
  const std::vector<double> h = surf.Hits(from, Eigen::Vector3d::UnitZ());
  for (size_t i = 0; i + 1 < h.size(); i += 2) {
    if (h[i + 1] - h[i] > s.depth) s.depth = h[i + 1] - h[i], s.z = from[2] + 0.5 * (h[i] + h[i + 1]);
  }
  if (s.depth <= 0) return s;
  const Eigen::Vector3d o(x, y, s.z);
  const std::vector<double> plus = surf.Hits(o, Eigen::Vector3d::UnitX()), minus = surf.Hits(o, -Eigen::Vector3d::UnitX());
  if (!plus.empty() && !minus.empty()) s.width = plus[0] + minus[0];
  return s;
}

// Heights from y0 to y1 in `n` steps and the section at each (x, y).
std::vector<std::pair<double, Section>> Profile(const Surface& surf, const Aligned& al, double x, double y0, double y1,
                                                int n) {
  std::vector<std::pair<double, Section>> out;
  for (int i = 0; i <= n; ++i) {
    const double y = y0 + (y1 - y0) * i / n;
    out.emplace_back(y, SectionAt(surf, al, x, y));
  }
  return out;
}

// The height between samples i and k (adjacent) where `value` crosses
// `level`, linearly.
double Crossing(const std::vector<std::pair<double, Section>>& prof, const std::vector<double>& value, int i, int k,
                double level) {
  const double a = value[i], b = value[k];
  const double f = b != a ? std::clamp((level - a) / (b - a), 0.0, 1.0) : 0.0;
  return prof[i].first + f * (prof[k].first - prof[i].first);
}

// The neck and head on the midline from the profile of the cross-section's
// area (width x depth) from the neck's parent's height to the top: the
// head's widest section in the upper half; the narrowest below it; the neck
// where the narrow part begins (the area, going down from the narrowest,
// first exceeds 1.25 x the least), the head where it ends (going up, 2 x).
void PlaceNeck(const RigTemplate& t, const Surface& surf, const Aligned& al, int neck, Eigen::Matrix3Xd* p) {
  const int n = 64;
  const auto prof = Profile(surf, al, 0, (*p)(1, t.parents[neck]), al.extent[1], n);
  std::vector<double> area;
  for (const auto& [y, s] : prof) area.push_back(s.width * s.depth);
  const int top = static_cast<int>(std::max_element(area.begin() + n / 2, area.end()) - area.begin());
  const int low = static_cast<int>(std::min_element(area.begin(), area.begin() + top) - area.begin());
  if (!(area[low] > 0) || area[top] < 2 * area[low]) return;
  int i = low, k = low;
  while (i > 0 && area[i - 1] <= 1.25 * area[low]) --i;
  while (k < top && area[k + 1] < 2 * area[low]) ++k;
  if (i == 0 || k == top) return;
  (*p)(1, neck) = Crossing(prof, area, i, i - 1, 1.25 * area[low]);
  (*p)(2, neck) = prof[low].second.z;
  for (int j = neck + 1; j < t.size(); ++j) {
    if (t.parents[j] != neck || t.features[j] != RigFeature::kHead) continue;
    (*p)(1, j) = Crossing(prof, area, k, k + 1, 2 * area[low]);
    (*p)(2, j) = prof[low].second.z;
  }
}

// The ankle from the profile of the leg's front-back extent from the ground
// to its parent (the knee): going down from the narrowest section above a
// quarter of the knee's height (below, a rounded sole is narrow), where the
// extent first exceeds 1.2 x the least (the foot begins); its front-back
// position the middle of the narrowest section.
void PlaceAnkle(const RigTemplate& t, const Surface& surf, const Aligned& al, int ankle, Eigen::Matrix3Xd* p) {
  const int n = 64;
  const auto prof = Profile(surf, al, (*p)(0, ankle), 0, (*p)(1, t.parents[ankle]), n);
  std::vector<double> depth;
  for (const auto& [y, s] : prof) depth.push_back(s.depth > 0 ? s.depth : std::numeric_limits<double>::infinity());
  const int low = static_cast<int>(std::min_element(depth.begin() + n / 4, depth.end()) - depth.begin());
  if (!std::isfinite(depth[low])) return;
  int i = low;
  while (i > 0 && depth[i - 1] <= 1.2 * depth[low]) --i;
  if (i == 0 || !std::isfinite(depth[i - 1])) return;
  (*p)(1, ankle) = Crossing(prof, depth, i, i - 1, 1.2 * depth[low]);
  (*p)(2, ankle) = prof[low].second.z;
}

// Step 2b: the template's marked joints placed at features of the mesh's
// surface along their bones.
void PlaceFeatures(const RigTemplate& t, const Surface& surf, const Aligned& al, Eigen::Matrix3Xd* p) {
  if (t.features.empty()) return;
  for (int j = 0; j < t.size(); ++j) {
    if (t.parents[j] < 0) continue;
    if (t.features[j] == RigFeature::kNeck) PlaceNeck(t, surf, al, j, p);
    if (t.features[j] == RigFeature::kAnkle) PlaceAnkle(t, surf, al, j, p);
  }
}

struct Embedding {
  Frame frame;
  Aligned aligned;
  Eigen::Matrix3Xd joints;  // aligned
  int inside = 0;           // joints inside after step 2
  double tip_miss = 0;      // FitChains's
  int feet_forward = 0;     // FeetForward's
};

// +1 when the mesh's lowest 4% (feet) lies in front of its 10% to 20% of
// the height (shins) on average, -1 when behind, 0 when either is empty:
// feet point forward.
int FeetForward(const Eigen::Matrix3Xd& verts, const Aligned& al) {
  double low = 0, shin = 0;
  int n_low = 0, n_shin = 0;
  for (int v = 0; v < verts.cols(); ++v) {
    const double h = verts(1, v) / al.extent[1];
    if (h < 0.04) low += verts(2, v), ++n_low;
    if (h > 0.1 && h < 0.2) shin += verts(2, v), ++n_shin;
  }
  if (n_low == 0 || n_shin == 0) return 0;
  const double d = low / n_low - shin / n_shin;
  return d > 0 ? 1 : d < 0 ? -1 : 0;
}

// Steps 1 and 2 in one frame, and how many joints land inside.
Embedding Place(const Mesh& mesh, const RigTemplate& t, const Frame& frame) {
  Embedding e;
  e.frame = frame;
  e.aligned = rig_internal::Align(mesh.positions, frame);
  Eigen::Matrix3Xd verts(3, mesh.vertex_count());
  for (int v = 0; v < verts.cols(); ++v) verts.col(v) = e.aligned.ToAligned(mesh.positions.col(v));
  e.joints = MapToBox(t, e.aligned);
  const Surface surf = MakeSurface(mesh, e.aligned);
  SetSplitHeights(t, surf, e.aligned, &e.joints);
  e.tip_miss = FitChains(t, verts, e.aligned, &e.joints);
  e.feet_forward = FeetForward(verts, e.aligned);
  for (int j = 0; j < t.size(); ++j) e.inside += surf.Inside(e.joints.col(j)) ? 1 : 0;
  return e;
}

// The frames to try: the given up / front, the others every one whose
// lateral axis is `lateral` (glTF's +y up, +z front first, then +z up, +x
// front: the first of equal scores wins).
std::vector<Frame> Candidates(int lateral, const std::string& up, const std::string& front) {
  std::vector<Frame> out;
  const int pref_up[3] = {1, 2, 0}, pref_front[3] = {2, 0, 1};
  int ua = -1, us = 0, fa = -1, fs = 0;
  if (up != "auto") rig_internal::ParseAxis(up, &ua, &us);
  if (front != "auto") rig_internal::ParseAxis(front, &fa, &fs);
  for (int a : pref_up)
    for (int s_up : {1, -1})
      for (int b : pref_front)
        for (int s_front : {1, -1}) {
          if (a == b) continue;
          // A given axis is taken as given; an auto one avoids the mirror
          // axis (unless the other, given, axis is the mirror axis).
          if (ua >= 0 ? (a != ua || s_up != us) : (a == lateral && fa != lateral)) continue;
          if (fa >= 0 ? (b != fa || s_front != fs) : (b == lateral && ua != lateral)) continue;
          out.push_back(rig_internal::MakeFrame(a, s_up, b, s_front));
        }
  return out;
}

std::string PiecesText(const std::vector<int>& sizes) {
  std::ostringstream ss;
  const size_t shown = std::min<size_t>(sizes.size(), 5);
  for (size_t i = 0; i < shown; ++i) ss << (i ? ", " : "") << sizes[i];
  if (sizes.size() > shown) ss << ", ...";
  return ss.str();
}

}  // namespace

Status RigTemplate::Validate() const {
  const int n = size();
  if (n == 0) return Status::BadInput("the template has no joints");
  if (static_cast<int>(parents.size()) != n || joints.cols() != n || tips.cols() != n || split.size() != n) {
    return Status::BadInput("the template's joints, parents, tips and split heights differ in count");
  }
  if (!features.empty() && static_cast<int>(features.size()) != n) {
    return Status::BadInput("the template's features and joints differ in count");
  }
  for (int j = 0; j < n; ++j) {
    if (parents[j] >= j || parents[j] < -1) return Status::BadInput("template joint " + names[j] + ": bad parent");
    if (!joints.col(j).allFinite()) return Status::BadInput("template joint " + names[j] + ": not finite");
  }
  return Status::Ok();
}

bool EmbedOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  int a, s;
  if (up != "auto" && !rig_internal::ParseAxis(up, &a, &s)) return fail("up must be auto or +x .. -z, got " + up);
  if (front != "auto" && !rig_internal::ParseAxis(front, &a, &s)) {
    return fail("front must be auto or +x .. -z, got " + front);
  }
  if (up != "auto" && front != "auto" && up[1] == front[1]) return fail("up and front must be different axes");
  if (!(weld_tolerance >= 0 && weld_tolerance <= 0.01)) {
    return fail("weld_tolerance must be from 0 to 0.01, got " + NumberText(weld_tolerance));
  }
  return true;
}

Status CheckClosedOnePiece(const Mesh& mesh, double weld_tolerance, MeshTopology* topo) {
  *topo = MeshTopology();
  topo->vertices = mesh.vertex_count();
  const std::vector<int> rep = WeldRepresentatives(mesh.positions, weld_tolerance * mesh.BoundingBoxDiagonal());
  std::vector<int> parent(rep.size());
  std::iota(parent.begin(), parent.end(), 0);
  std::map<std::pair<int, int>, int> edges;
  std::vector<bool> used(rep.size(), false);
  for (int f = 0; f < mesh.triangles.cols(); ++f) {
    const int i[3] = {rep[mesh.triangles(0, f)], rep[mesh.triangles(1, f)], rep[mesh.triangles(2, f)]};
    if (i[0] == i[1] || i[1] == i[2] || i[0] == i[2]) continue;
    ++topo->triangles;
    for (int k = 0; k < 3; ++k) {
      const int a = i[k], b = i[(k + 1) % 3];
      ++edges[{std::min(a, b), std::max(a, b)}];
      parent[Find(&parent, a)] = Find(&parent, b);
      used[a] = true;
    }
  }
  std::map<int, int> piece;
  for (size_t v = 0; v < rep.size(); ++v) {
    if (rep[v] != static_cast<int>(v)) continue;
    ++topo->welded_vertices;
    if (used[v]) ++piece[Find(&parent, static_cast<int>(v))];
  }
  for (const auto& [root, count] : piece) topo->piece_sizes.push_back(count);
  std::sort(topo->piece_sizes.rbegin(), topo->piece_sizes.rend());
  std::vector<int> hole(rep.size());
  std::iota(hole.begin(), hole.end(), 0);
  for (const auto& [e, count] : edges) {
    if (count > 2) ++topo->overshared_edges;
    if (count != 1) continue;
    ++topo->boundary_edges;
    hole[Find(&hole, e.first)] = Find(&hole, e.second);
  }
  std::vector<bool> counted(rep.size(), false);
  for (const auto& [e, count] : edges) {
    const int h = Find(&hole, e.first);
    if (count == 1 && !counted[h]) {
      counted[h] = true;
      ++topo->holes;
    }
  }
  const std::string welded = " after welding coincident vertices (" + std::to_string(topo->welded_vertices) +
                             " of " + std::to_string(topo->vertices) + ")";
  if (topo->triangles == 0) return Status::BadInput("the mesh has no triangles; rig needs a closed surface");
  if (topo->boundary_edges > 0 || topo->overshared_edges > 0) {
    std::ostringstream ss;
    ss << "the mesh is not closed: " << topo->boundary_edges << " boundary edges in " << topo->holes << " holes";
    if (topo->overshared_edges > 0) ss << ", " << topo->overshared_edges << " edges shared by more than two triangles";
    ss << welded << "; rig needs every edge shared by exactly two triangles (close the holes, or raise "
       << "--weld-tolerance if the seams are only near each other)";
    return Status::BadInput(ss.str());
  }
  if (topo->piece_sizes.size() > 1) {
    return Status::BadInput("the mesh is " + std::to_string(topo->piece_sizes.size()) + " pieces (" +
                            PiecesText(topo->piece_sizes) + " welded vertices)" + welded +
                            "; rig needs one connected piece (join them, or rig each piece on its own)");
  }
  return Status::Ok();
}

std::string EmbedSummary::BriefReport() const {
  std::ostringstream ss;
  ss << BriefCommon("embed");
  ss << "  " << topology.welded_vertices << " welded vertices, " << joints << " joints, frame lateral " << lateral
     << " up " << up << " front " << front << ", " << outside_before << " outside before centring, "
     << outside_after << " after, " << mirror_pairs << " mirror pairs\n";
  return ss.str();
}

namespace {

Status EmbedStages(const Mesh& mesh, const RigTemplate& t, const EmbedOptions& options, Skeleton* out,
                   EmbedSummary* sum) {
  std::string error;
  if (!options.IsValid(&error)) return Status::BadInput("rig options: " + error);
  if (Status s = t.Validate(); !s.ok()) return s;
  if (Status s = mesh.Validate(); !s.ok()) return s;
  if (Status s = CheckClosedOnePiece(mesh, options.weld_tolerance, &sum->topology); !s.ok()) return s;
  const double diagonal = mesh.BoundingBoxDiagonal();
  int lateral = 0;
  double best_error = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    const double e = ReflectionError(mesh.positions, a);
    if (e < best_error) best_error = e, lateral = a;
  }
  sum->symmetry_error = best_error / std::max(diagonal, 1e-300);
  // The frame whose placement holds the most joints inside the mesh and
  // puts the chains' tips nearest the template's (score: the fraction
  // inside - 2 x the mean tip miss).
  Embedding best;
  best.inside = -1;
  double best_score = -std::numeric_limits<double>::infinity();
  for (const Frame& f : Candidates(lateral, options.up, options.front)) {
    Embedding e = Place(mesh, t, f);
    const double score = static_cast<double>(e.inside) / t.size() - 2 * e.tip_miss + 0.05 * e.feet_forward;
    if (score > best_score) best_score = score, best = std::move(e);
  }
  if (best.inside < 0) return Status::BadInput("rig options: no frame has up " + options.up + " and front " + options.front);
  sum->lateral = best.frame.Name(0);
  sum->up = best.frame.Name(1);
  sum->front = best.frame.Name(2);
  sum->outside_before = t.size() - best.inside;
  const Surface surf = MakeSurface(mesh, best.aligned);
  Eigen::Matrix3Xd& p = best.joints;
  const Eigen::Matrix3Xd before_features = p;
  PlaceFeatures(t, surf, best.aligned, &p);
  for (int j = 0; j < t.size(); ++j) {
    // A joint placed at a feature is at its section's middle already.
    if (p.col(j) != before_features.col(j) && surf.Inside(p.col(j))) continue;
    const int parent = t.parents[j];
    Eigen::Vector3d bone = parent >= 0 ? Eigen::Vector3d(p.col(j) - p.col(parent)) : Eigen::Vector3d::UnitY();
    if (!(bone.norm() > 1e-12 * diagonal)) bone = Eigen::Vector3d::UnitY();
    p.col(j) = Centre(surf, p.col(j), bone.normalized(), 0.12 * diagonal, std::abs(t.joints(0, j)) < 1e-3);
  }
  const std::vector<int> mirror = MirrorOf(t);
  for (int m : mirror) sum->mirror_pairs += m >= 0 ? 1 : 0;
  sum->mirror_pairs /= 2;
  Symmetrize(t, mirror, &p);
  Skeleton sk;
  for (int j = 0; j < t.size(); ++j) {
    sum->outside_after += surf.Inside(p.col(j)) ? 0 : 1;
    const Eigen::Vector3d world = best.aligned.FromAligned(p.col(j));
    const Eigen::Vector3d parent_world =
        t.parents[j] >= 0 ? best.aligned.FromAligned(p.col(t.parents[j])) : Eigen::Vector3d::Zero();
    Trs rest;
    rest.translation = world - parent_world;
    Eigen::Affine3d ib = Eigen::Affine3d::Identity();
    ib.translation() = -world;
    sk.AddJoint(t.names[j], t.parents[j], rest, ib, true);
  }
  sum->joints = sk.size();
  if (Status s = sk.Validate(); !s.ok()) return s;
  *out = std::move(sk);
  return Status::Ok();
}

}  // namespace

Status EmbedTemplate(const Mesh& mesh, const RigTemplate& tmpl, const EmbedOptions& options, Skeleton* skeleton,
                     EmbedSummary* summary) {
  const auto t0 = std::chrono::steady_clock::now();
  EmbedSummary sum;
  Skeleton sk;
  const Status s = EmbedStages(mesh, tmpl, options, &sk, &sum);
  sum.timings.emplace_back("embed", SecondsSince(t0));
  sum.Close(s);
  if (s.ok()) *skeleton = std::move(sk);
  if (summary) *summary = std::move(sum);
  return s;
}

namespace rig_internal {

double SplitHeight(const Eigen::Matrix3Xd& positions, const Eigen::Matrix3Xi& triangles, const Aligned& al, double z) {
  Mesh mesh;
  mesh.positions = positions;
  mesh.triangles = triangles;
  return MidlineEntry(MakeSurface(mesh, al), al, z);
}

}  // namespace rig_internal

}  // namespace skinfit
