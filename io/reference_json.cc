#include "io/reference_json.h"

#include <limits>

namespace skinfit {

namespace {

nlohmann::json Flatten(const Eigen::Matrix3Xd& m) {
  nlohmann::json a = nlohmann::json::array();
  for (int c = 0; c < m.cols(); ++c)
    for (int r = 0; r < 3; ++r) a.push_back(m(r, c));
  return a;
}

Eigen::Matrix3Xd Unflatten(const nlohmann::json& a) {
  Eigen::Matrix3Xd m(3, static_cast<int>(a.size() / 3));
  for (int c = 0; c < m.cols(); ++c) {
    for (int r = 0; r < 3; ++r) {
      const nlohmann::json& v = a[3 * c + r];
      m(r, c) = v.is_number() ? v.get<double>() : std::numeric_limits<double>::quiet_NaN();
    }
  }
  return m;
}

}  // namespace

nlohmann::json SkinSamplesJson(const std::string& source, int clip_index, const std::string& clip_name, double duration,
                               const std::vector<PosedSample>& samples) {
  nlohmann::json j;
  j["source"] = source;
  j["generator"] = "skinfit";
  if (clip_index >= 0) {
    j["clip"] = {{"index", clip_index}, {"name", clip_name}, {"duration", duration}};
  } else {
    j["clip"] = nullptr;
  }
  nlohmann::json arr = nlohmann::json::array();
  for (const PosedSample& s : samples) {
    nlohmann::json meshes = nlohmann::json::array();
    for (const PosedPart& p : s.meshes) {
      meshes.push_back({{"name", p.name},
                        {"gltf_node", p.gltf_node},
                        {"gltf_mesh", p.gltf_mesh},
                        {"gltf_primitive", p.gltf_primitive},
                        {"vertex_count", p.positions.cols()},
                        {"positions", Flatten(p.positions)}});
    }
    arr.push_back({{"t", s.t}, {"meshes", std::move(meshes)}});
  }
  j["samples"] = std::move(arr);
  return j;
}

nlohmann::json JointFramesJson(const std::string& source, double frame_time, int frame_count,
                               const std::vector<JointInfo>& joints, const std::vector<JointFrame>& frames) {
  nlohmann::json j;
  j["source"] = source;
  j["generator"] = "skinfit";
  j["frame_time"] = frame_time;
  j["frame_count"] = frame_count;
  nlohmann::json ja = nlohmann::json::array();
  for (const JointInfo& info : joints) {
    ja.push_back({{"name", info.name}, {"parent", info.parent}, {"endsite", info.endsite}});
  }
  j["joints"] = std::move(ja);
  nlohmann::json fa = nlohmann::json::array();
  for (const JointFrame& f : frames) {
    fa.push_back({{"frame", f.frame}, {"t", f.t}, {"positions", Flatten(f.positions)}});
  }
  j["frames"] = std::move(fa);
  return j;
}

Status ParseSkinSamplesJson(const std::string& text, const std::string& name, std::vector<PosedSample>* samples) {
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    samples->clear();
    for (const auto& s : j.at("samples")) {
      PosedSample ps;
      ps.t = s.at("t").get<double>();
      for (const auto& m : s.at("meshes")) {
        PosedPart p;
        p.name = m.value("name", "");
        p.gltf_node = m.at("gltf_node").get<int>();
        p.gltf_mesh = m.at("gltf_mesh").get<int>();
        p.gltf_primitive = m.at("gltf_primitive").get<int>();
        p.positions = Unflatten(m.at("positions"));
        ps.meshes.push_back(std::move(p));
      }
      samples->push_back(std::move(ps));
    }
  } catch (const std::exception& e) {
    return Status::BadInput(name + ": " + e.what());
  }
  return Status::Ok();
}

Status ParseJointFramesJson(const std::string& text, const std::string& name, std::vector<JointInfo>* joints,
                            std::vector<JointFrame>* frames) {
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    joints->clear();
    frames->clear();
    for (const auto& x : j.at("joints")) {
      joints->push_back({x.at("name").get<std::string>(), x.at("parent").get<int>(), x.value("endsite", false)});
    }
    for (const auto& f : j.at("frames")) {
      JointFrame jf;
      jf.frame = f.at("frame").get<int>();
      jf.t = f.at("t").get<double>();
      jf.positions = Unflatten(f.at("positions"));
      frames->push_back(std::move(jf));
    }
  } catch (const std::exception& e) {
    return Status::BadInput(name + ": " + e.what());
  }
  return Status::Ok();
}

}  // namespace skinfit
