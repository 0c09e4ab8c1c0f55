#include "io/helper_json.h"

#include <cmath>

namespace skinfit {

namespace {

nlohmann::json Vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

Status ReadVec(const nlohmann::json& j, const char* key, const std::string& where, Eigen::Vector3d* out) {
  if (!j.contains(key)) return Status::Ok();
  const nlohmann::json& v = j[key];
  if (!v.is_array() || v.size() != 3) return Status::BadInput(where + ": '" + key + "' must be 3 numbers");
  for (int i = 0; i < 3; ++i) {
    if (!v[i].is_number()) return Status::BadInput(where + ": '" + key + "' must be 3 numbers");
    (*out)[i] = v[i].get<double>();
  }
  return Status::Ok();
}

Status ReadJoint(const nlohmann::json& j, const char* key, const Skeleton& sk, const std::string& where, int* out) {
  if (!j.contains(key)) return Status::Ok();
  if (!j[key].is_string()) return Status::BadInput(where + ": '" + key + "' must be a joint name");
  *out = sk.Find(j[key].get<std::string>());
  if (*out < 0) return Status::BadInput(where + ": unknown joint '" + j[key].get<std::string>() + "'");
  return Status::Ok();
}

Status ReadNumber(const nlohmann::json& j, const char* key, const std::string& where, double* out) {
  if (!j.contains(key)) return Status::Ok();
  if (!j[key].is_number() || !std::isfinite(j[key].get<double>())) {
    return Status::BadInput(where + ": '" + key + "' must be a number");
  }
  *out = j[key].get<double>();
  return Status::Ok();
}

}  // namespace

nlohmann::json HelperToJson(const HelperBone& h, const Skeleton& sk) {
  nlohmann::json j = {{"type", HelperTypeName(h.type)}, {"name", h.name}, {"joint", sk.names[h.joint]}};
  switch (h.type) {
    case HelperType::kInterpolated:
      j["alpha"] = h.alpha;
      break;
    case HelperType::kTwist:
      j["alpha"] = h.alpha;
      j["axis"] = Vec(h.axis);
      break;
    case HelperType::kBulge:
      j["driver"] = sk.names[h.driver];
      j["beta"] = h.beta;
      j["beta_linear"] = h.beta_linear;
      j["beta_cubic"] = h.beta_cubic;
      if (std::isfinite(h.bend_limit)) j["bend_limit"] = h.bend_limit;
      j["axis"] = Vec(h.axis);
      j["offset"] = Vec(h.offset);
      break;
    case HelperType::kSwingTwist:
      j["swing"] = h.swing_fraction;
      j["twist"] = h.alpha;
      j["axis"] = Vec(h.axis);
      if (h.driver >= 0) j["twist_from"] = sk.names[h.driver];
      break;
    case HelperType::kPoseDriven: {
      nlohmann::json drivers = nlohmann::json::array(), rows = nlohmann::json::array();
      for (int d : h.drivers) drivers.push_back(sk.names[d]);
      for (int r = 0; r < h.coefficients.rows(); ++r) {
        nlohmann::json row = nlohmann::json::array();
        for (int c = 0; c < h.coefficients.cols(); ++c) row.push_back(h.coefficients(r, c));
        rows.push_back(row);
      }
      j["drivers"] = drivers;
      if (!h.offset.isZero()) j["offset"] = Vec(h.offset);
      j["coefficients"] = rows;
      j["bias"] = std::vector<double>(h.bias.data(), h.bias.data() + 6);
      break;
    }
  }
  return j;
}

Status HelperFromJson(const nlohmann::json& j, const Skeleton& sk, const std::string& where, HelperBone* out) {
  if (!j.is_object()) return Status::BadInput(where + " must be an object");
  HelperBone h;
  if (!j.contains("type") || !j["type"].is_string() || !ParseHelperType(j["type"].get<std::string>(), &h.type)) {
    return Status::BadInput(where + ": 'type' must be interpolated, twist, swing_twist, bulge or pose_driven");
  }
  if (!j.contains("joint")) return Status::BadInput(where + ": missing 'joint'");
  Status s = ReadJoint(j, "joint", sk, where, &h.joint);
  if (!s.ok()) return s;
  if (j.contains("name") && j["name"].is_string()) {
    h.name = j["name"].get<std::string>();
  } else {
    // helper_<type>_<joint>, then _2, _3, ...: several of one type on a joint
    // (a twist chain) need no names.
    const std::string base = std::string("helper_") + HelperTypeName(h.type) + "_" + sk.names[h.joint];
    h.name = base;
    for (int i = 2; sk.Find(h.name) >= 0; ++i) h.name = base + "_" + std::to_string(i);
  }
  int child = -1;
  for (int c = h.joint + 1; c < sk.size() && child < 0; ++c)
    if (sk.parents[c] == h.joint && sk.rest[c].translation.norm() > 0) child = c;
  h.axis = BoneAxis(sk, h.joint);
  if (h.type == HelperType::kBulge) {
    h.driver = child;
    h.axis = h.axis.unitOrthogonal();
    h.beta = 0.1;
    if (child >= 0) h.offset = 0.5 * sk.rest[child].translation;
  }
  s = ReadNumber(j, "alpha", where, &h.alpha);
  if (s.ok()) s = ReadNumber(j, "beta", where, &h.beta);
  if (s.ok()) s = ReadNumber(j, "beta_linear", where, &h.beta_linear);
  if (s.ok()) s = ReadNumber(j, "beta_cubic", where, &h.beta_cubic);
  if (s.ok()) s = ReadNumber(j, "bend_limit", where, &h.bend_limit);
  if (h.type == HelperType::kSwingTwist) {
    if (s.ok()) s = ReadNumber(j, "swing", where, &h.swing_fraction);
    if (s.ok()) s = ReadNumber(j, "twist", where, &h.alpha);
    if (s.ok()) s = ReadJoint(j, "twist_from", sk, where, &h.driver);
  }
  if (s.ok()) s = ReadVec(j, "axis", where, &h.axis);
  if (s.ok()) s = ReadVec(j, "offset", where, &h.offset);
  if (s.ok()) s = ReadJoint(j, "driver", sk, where, &h.driver);
  if (!s.ok()) return s;
  if (h.type == HelperType::kBulge && h.driver < 0)
    return Status::BadInput(where + ": a bulge helper needs a 'driver' joint");
  if (!(h.axis.norm() > 0)) return Status::BadInput(where + ": 'axis' is zero");
  h.axis.normalize();
  if (h.type == HelperType::kPoseDriven) {
    if (j.contains("drivers")) {
      if (!j["drivers"].is_array()) return Status::BadInput(where + ": 'drivers' must be joint names");
      for (const auto& d : j["drivers"]) {
        const int k = d.is_string() ? sk.Find(d.get<std::string>()) : -1;
        if (k < 0) return Status::BadInput(where + ": unknown driver joint " + d.dump());
        h.drivers.push_back(k);
      }
    } else {
      h.drivers = {h.joint};
    }
    const int f = 4 * static_cast<int>(h.drivers.size());
    h.coefficients = Eigen::MatrixXd::Zero(6, f);
    if (j.contains("coefficients")) {
      const auto& c = j["coefficients"];
      if (!c.is_array() || c.size() != 6) return Status::BadInput(where + ": 'coefficients' must be 6 rows");
      for (int r = 0; r < 6; ++r) {
        if (!c[r].is_array() || static_cast<int>(c[r].size()) != f) {
          return Status::BadInput(where + ": each 'coefficients' row needs " + std::to_string(f) + " numbers");
        }
        for (int k = 0; k < f; ++k) {
          if (!c[r][k].is_number()) return Status::BadInput(where + ": 'coefficients' must be numbers");
          h.coefficients(r, k) = c[r][k].get<double>();
        }
      }
    }
    if (j.contains("bias")) {
      const auto& b = j["bias"];
      if (!b.is_array() || b.size() != 6) return Status::BadInput(where + ": 'bias' must be 6 numbers");
      for (int r = 0; r < 6; ++r) {
        if (!b[r].is_number()) return Status::BadInput(where + ": 'bias' must be 6 numbers");
        h.bias[r] = b[r].get<double>();
      }
    }
  }
  s = h.Validate(sk);
  if (!s.ok()) return s.WithPrefix(where);
  *out = h;
  return Status::Ok();
}

}  // namespace skinfit
