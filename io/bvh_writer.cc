#include "io/bvh_writer.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <functional>

namespace skinfit {

namespace {

// Locale-free, 12 significant digits (a BVH reader reads plain decimals).
void AppendNumber(double v, std::string* out) {
  if (v == 0) v = 0;  // no "-0"
  char buf[40];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::general, 12);
  out->append(buf, r.ptr);
}

void AppendVector(const Eigen::Vector3d& v, std::string* out) {
  for (int a = 0; a < 3; ++a) {
    out->push_back(' ');
    AppendNumber(v[a], out);
  }
}

bool NameIsAToken(const std::string& name) {
  for (char c : name) {
    if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '{' || c == '}') return false;
  }
  return !name.empty();
}

}  // namespace

Eigen::Vector3d ZxyDegrees(const Eigen::Quaterniond& q) {
  // R = Rz(a) Rx(b) Ry(c): its last row is (-cos b sin c, sin b, cos b cos c)
  // and its middle column (-sin a cos b, cos a cos b, sin b).
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  const double sb = std::clamp(r(2, 1), -1.0, 1.0);
  const double b = std::asin(sb);
  double a, c;
  if (std::abs(sb) < 1 - 1e-12) {
    a = std::atan2(-r(0, 1), r(1, 1));
    c = std::atan2(-r(2, 0), r(2, 2));
  } else {  // cos b = 0: R = Rz(a) Rx(b), c = 0
    a = std::atan2(r(1, 0), r(0, 0));
    c = 0;
  }
  constexpr double kDeg = 180.0 / M_PI;
  return Eigen::Vector3d(a * kDeg, b * kDeg, c * kDeg);
}

Status WriteBvhText(const Skeleton& sk, const std::vector<Pose>& poses, double frame_time, std::string* text) {
  const int n = sk.size();
  if (n == 0) return Status::BadInput("BVH: the skeleton has no joints");
  if (!(frame_time > 0) || !std::isfinite(frame_time)) return Status::BadInput("BVH: the frame time must be > 0");
  std::vector<std::vector<int>> children(n);
  for (int j = 0; j < n; ++j) {
    if (!NameIsAToken(sk.names[j])) {
      return Status::BadInput("BVH: joint '" + sk.names[j] + "': a BVH name has no white space or braces");
    }
    if (sk.parents[j] >= 0) children[sk.parents[j]].push_back(j);
  }
  // Position channels: roots, and joints whose translation leaves the rest.
  std::vector<char> moves(n, 0);
  for (int j = 0; j < n; ++j) moves[j] = sk.parents[j] < 0;
  auto same_scale = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return (a - b).cwiseAbs().maxCoeff() <= 1e-9 * b.cwiseAbs().maxCoeff();
  };
  for (size_t f = 0; f < poses.size(); ++f) {
    if (static_cast<int>(poses[f].local.size()) != n) {
      return Status::BadInput("BVH: pose " + std::to_string(f) + " has " + std::to_string(poses[f].local.size()) +
                              " joints, the skeleton " + std::to_string(n));
    }
    for (int j = 0; j < n; ++j) {
      const Trs& t = poses[f].local[j];
      if (!t.translation.allFinite() || !t.rotation.coeffs().allFinite() || !t.scale.allFinite()) {
        return Status::BadInput("BVH: pose " + std::to_string(f) + ", joint '" + sk.names[j] + "' is not finite");
      }
      if (!same_scale(t.scale, sk.rest[j].scale)) {
        return Status::BadInput("BVH: pose " + std::to_string(f) + ", joint '" + sk.names[j] +
                                "' is scaled from its rest; a BVH has no scale");
      }
      if ((t.translation - sk.rest[j].translation).cwiseAbs().maxCoeff() > 1e-12 * (1 + t.translation.norm())) {
        moves[j] = 1;
      }
    }
  }
  std::string& out = *text;
  out = "HIERARCHY\n";
  std::vector<int> order;  // the joints in the file's order (depth first)
  std::function<void(int, int)> write = [&](int j, int depth) {
    const std::string pad(2 * depth, ' ');
    order.push_back(j);
    out += pad + (sk.parents[j] < 0 ? "ROOT " : "JOINT ") + sk.names[j] + "\n" + pad + "{\n" + pad + "  OFFSET";
    AppendVector(sk.rest[j].translation, &out);
    out += "\n" + pad + (moves[j] ? "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
                                  : "  CHANNELS 3 Zrotation Xrotation Yrotation\n");
    for (int c : children[j]) write(c, depth + 1);
    if (children[j].empty()) {
      // The bone continued by half of its own offset (a unit up if it has none).
      Eigen::Vector3d end = 0.5 * sk.rest[j].translation;
      if (end.norm() == 0) end = Eigen::Vector3d::UnitY();
      out += pad + "  End Site\n" + pad + "  {\n" + pad + "    OFFSET";
      AppendVector(end, &out);
      out += "\n" + pad + "  }\n";
    }
    out += pad + "}\n";
  };
  for (int j = 0; j < n; ++j)
    if (sk.parents[j] < 0) write(j, 0);
  out += "MOTION\nFrames: " + std::to_string(poses.size()) + "\nFrame Time: ";
  AppendNumber(frame_time, &out);
  out += "\n";
  for (const Pose& p : poses) {
    std::string row;
    for (int j : order) {
      if (moves[j]) AppendVector(p.local[j].translation, &row);
      AppendVector(ZxyDegrees(p.local[j].rotation), &row);
    }
    out += row.substr(1) + "\n";
  }
  return Status::Ok();
}

}  // namespace skinfit
