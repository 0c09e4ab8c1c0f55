#include "io/target_space.h"

#include <Eigen/LU>
#include <cmath>
#include <vector>

namespace skinfit {

namespace {

const char* const kAxisNames[] = {"x", "y", "z"};

double RmsDistance(const Eigen::Matrix3Xd& a, const Eigen::Matrix3Xd& b) {
  return a.cols() ? std::sqrt((a - b).squaredNorm() / a.cols()) : 0.0;
}

// The 24 rotations that map axes to signed axes.
std::vector<Eigen::Matrix3d> AxisRotations() {
  std::vector<Eigen::Matrix3d> out;
  const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (const auto& p : perms) {
    for (int signs = 0; signs < 8; ++signs) {
      Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
      for (int i = 0; i < 3; ++i) m(i, p[i]) = (signs >> i) & 1 ? -1 : 1;
      if (m.determinant() > 0) out.push_back(m);
    }
  }
  return out;
}

}  // namespace

void TargetSpace::Apply(Eigen::Matrix3Xd* positions) const { *positions = scale * axes * *positions; }

nlohmann::json TargetSpace::ToJson() const {
  nlohmann::json axes_json = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) {
      if (axes(i, k) != 0) axes_json.push_back(std::string(axes(i, k) < 0 ? "-" : "") + kAxisNames[k]);
    }
  }
  nlohmann::json j = nlohmann::json::object();
  j["axes"] = axes_json;
  j["scale"] = scale;
  return j;
}

Status ParseTargetSpace(const nlohmann::json& j, const std::string& where, TargetSpace* space) {
  TargetSpace out;
  if (!j.is_object()) return Status::BadInput(where + " must be an object like {\"axes\": [\"x\", \"z\", \"-y\"]}");
  for (const auto& [key, value] : j.items()) {
    if (key == "scale") {
      if (!value.is_number() || !(value.get<double>() > 0) || !std::isfinite(value.get<double>())) {
        return Status::BadInput(where + ": 'scale' must be a number > 0");
      }
      out.scale = value.get<double>();
    } else if (key == "axes") {
      if (!value.is_array() || value.size() != 3) {
        return Status::BadInput(where + ": 'axes' must name 3 target axes, like [\"x\", \"z\", \"-y\"]");
      }
      out.axes.setZero();
      for (int i = 0; i < 3; ++i) {
        const std::string a = value[i].is_string() ? value[i].get<std::string>() : "";
        const bool negative = !a.empty() && a[0] == '-';
        const std::string name = negative ? a.substr(1) : a;
        int k = -1;
        for (int c = 0; c < 3; ++c)
          if (name == kAxisNames[c]) k = c;
        if (k < 0) return Status::BadInput(where + ": axes[" + std::to_string(i) + "] must be x, y, z, -x, -y or -z");
        out.axes(i, k) = negative ? -1 : 1;
      }
      if (std::abs(std::abs(out.axes.determinant()) - 1) > 1e-12) {
        return Status::BadInput(where + ": 'axes' must name each of x, y and z once");
      }
    } else {
      return Status::BadInput(where + ": unknown field '" + key + "' (expected 'axes' and 'scale')");
    }
  }
  *space = out;
  return Status::Ok();
}

bool DetectTargetSpace(const Eigen::Matrix3Xd& target, const Eigen::Matrix3Xd& posed, double diagonal,
                       TargetSpace* found, double* before, double* after) {
  *before = RmsDistance(target, posed);
  *after = *before;
  if (!(*before > 0.1 * diagonal)) return false;
  bool any = false;
  for (const Eigen::Matrix3d& r : AxisRotations()) {
    for (double scale : {1.0, 0.01, 0.1, 10.0, 100.0, 2.54, 1 / 2.54}) {
      const double d = RmsDistance(scale * r * target, posed);
      if (d < 0.25 * *before && d < *after) {
        found->axes = r;
        found->scale = scale;
        *after = d;
        any = true;
      }
    }
  }
  return any;
}

}  // namespace skinfit
