#include "pipeline/html_report.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "io/helper_json.h"
#include "model/pose.h"
#include "pipeline/rom_job.h"
#include "pipeline/viewer_assets.h"

namespace skinfit {

std::string Base64(const void* bytes, size_t size) {
  static const char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const auto* p = static_cast<const unsigned char*>(bytes);
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 3 <= size; i += 3) {
    const uint32_t n = (uint32_t{p[i]} << 16) | (uint32_t{p[i + 1]} << 8) | p[i + 2];
    out += kAlphabet[n >> 18];
    out += kAlphabet[(n >> 12) & 63];
    out += kAlphabet[(n >> 6) & 63];
    out += kAlphabet[n & 63];
  }
  if (i < size) {
    uint32_t n = uint32_t{p[i]} << 16;
    if (i + 1 < size) n |= uint32_t{p[i + 1]} << 8;
    out += kAlphabet[n >> 18];
    out += kAlphabet[(n >> 12) & 63];
    out += i + 1 < size ? kAlphabet[(n >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

namespace {

template <typename T>
std::string Encode(const std::vector<T>& values) {
  return Base64(values.data(), values.size() * sizeof(T));
}

// Doubles in storage order (3 x V column-major: x0 y0 z0 x1 ...) as float32.
template <typename Derived>
std::vector<float> Floats(const Eigen::PlainObjectBase<Derived>& m) {
  std::vector<float> out(static_cast<size_t>(m.size()));
  for (Eigen::Index i = 0; i < m.size(); ++i) out[i] = static_cast<float>(m.data()[i]);
  return out;
}

nlohmann::json Field(const std::string& label, const Eigen::VectorXd& values, double saturation,
                     const std::string& unit) {
  return {{"label", label}, {"data", Encode(Floats(values))}, {"saturation", saturation}, {"unit", unit},
          {"max", values.size() ? values.maxCoeff() : 0.0}};
}

// The per-vertex RMS error field of one deformer's metrics: held-out
// examples when there are any, else training.
nlohmann::json ErrorField(const std::string& what, const SetMetrics& m, double saturation) {
  const bool held = m.holdout.examples > 0;
  return Field(what + (held ? " error, held-out examples" : " error, training examples"),
               held ? m.holdout.per_vertex_rmse : m.training.per_vertex_rmse, saturation, "length");
}

}  // namespace

namespace {

// The fitted skin: influences vertex by vertex (joint k of vertex v at v K + k).
void AddSkin(const Rig& rig, nlohmann::json* out) {
  nlohmann::json& d = *out;
  const int V = rig.mesh.vertex_count();
  const int K = rig.weights.max_influences();
  std::vector<uint16_t> wj(static_cast<size_t>(K) * V);
  std::vector<float> ww(static_cast<size_t>(K) * V);
  for (int v = 0; v < V; ++v) {
    for (int k = 0; k < K; ++k) {
      wj[static_cast<size_t>(v) * K + k] = static_cast<uint16_t>(std::max(0, rig.weights.joints(k, v)));
      ww[static_cast<size_t>(v) * K + k] = static_cast<float>(rig.weights.weights(k, v));
    }
  }
  d["influences"] = K;
  d["weight_joints"] = Encode(wj);
  d["weights"] = Encode(ww);
}

// The baseline's skin, on the rig's joints by name (left out when one of
// its joints is not the rig's).
void AddBaselineSkin(const HtmlReportInput& in, nlohmann::json* out) {
  nlohmann::json& d = *out;
  const Rig& rig = *in.rig;
  const int V = rig.mesh.vertex_count();
  if (in.baseline_weights && in.baseline_weights->vertex_count() == V) {
    const SkinWeights& b = *in.baseline_weights;
    const Skeleton& bs = in.baseline_skeleton ? *in.baseline_skeleton : rig.skeleton;
    const int KB = b.max_influences();
    std::vector<uint16_t> bj(static_cast<size_t>(KB) * V);
    std::vector<float> bw(static_cast<size_t>(KB) * V);
    const std::vector<int> to_rig = JointsByName(bs, rig.skeleton);
    bool matched = true;
    for (int v = 0; v < V && matched; ++v) {
      for (int k = 0; k < KB; ++k) {
        const double w = b.weights(k, v);
        const int j = b.joints(k, v);
        const int to = w > 0 && j >= 0 && j < bs.size() ? to_rig[j] : 0;
        if (to < 0) matched = false;  // a joint the rig does not have: no such skin on the page
        bj[static_cast<size_t>(v) * KB + k] = static_cast<uint16_t>(std::max(0, to));
        bw[static_cast<size_t>(v) * KB + k] = w > 0 ? static_cast<float>(w) : 0.0f;
      }
    }
    if (matched) {
      d["baseline_skin"] = {{"label", in.baseline_label}, {"influences", KB}, {"joints", Encode(bj)},
                            {"weights", Encode(bw)}};
    }
  }
}

// The multi-weight coefficients, when the rig has them.
void AddMwe(const Rig& rig, nlohmann::json* out) {
  nlohmann::json& d = *out;
  const int V = rig.mesh.vertex_count();
  if (!rig.mwe.empty()) {
    const int KM = rig.mwe.max_influences();
    std::vector<uint16_t> mj(static_cast<size_t>(KM) * V);
    for (int v = 0; v < V; ++v)
      for (int k = 0; k < KM; ++k) mj[static_cast<size_t>(v) * KM + k] = static_cast<uint16_t>(std::max(0, rig.mwe.joints(k, v)));
    std::vector<float> mc(rig.mwe.coefficients.begin(), rig.mwe.coefficients.end());
    d["mwe"] = {{"influences", KM}, {"joints", Encode(mj)}, {"coefficients", Encode(mc)}};
  }
}

// Per example: its skinning matrices (3 x 4 row major, every joint, the
// helpers following their drivers) and the joints' world positions (the
// skeleton overlay); the rest pose comes after the examples (entry E).
void AddPoses(const Rig& rig, const ExampleSet& ex, nlohmann::json* out) {
  nlohmann::json& d = *out;
  const int J = rig.skeleton.size();
  const int E = ex.size();
  std::vector<float> skinning(static_cast<size_t>(E + 1) * J * 12), joint_positions(static_cast<size_t>(E + 1) * J * 3);
  std::vector<Eigen::Affine3d> global, s;
  for (int e = 0; e <= E; ++e) {
    const Pose pose = rig.CompletePose(e < E ? ex.examples[e].pose : RestPose(rig.skeleton));
    ComputeGlobalTransforms(rig.skeleton, pose, &global);
    ComputeSkinningMatrices(rig.skeleton, global, &s);
    for (int j = 0; j < J; ++j) {
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 4; ++c)
          skinning[(static_cast<size_t>(e) * J + j) * 12 + 4 * r + c] = static_cast<float>(s[j].matrix()(r, c));
        joint_positions[(static_cast<size_t>(e) * J + j) * 3 + r] = static_cast<float>(global[j].translation()[r]);
      }
    }
  }
  d["joint_positions"] = Encode(joint_positions);
  d["skinning"] = Encode(skinning);
}

// A rig with helper bones: the skeleton, the helpers' definitions (their
// extras.skinfit_helper) and the range of motion `skinfit rom` makes (its
// default frames, which no fit saw) as every joint's local transform, for
// the page to drive the helpers itself (pipeline/viewer/helpers.js) and skin
// the frames (pipeline/viewer/motion.js). Per joint 10 floats: translation,
// rotation (x, y, z, w), scale; inverse binds 3 x 4 row major.
Status AddMotion(const Rig& rig, nlohmann::json* out) {
  const Skeleton& sk = rig.skeleton;
  const int J = sk.size();
  RomJobResult rom;
  Status s = RomPoses(rig, RomJobOptions(), &rom);
  if (!s.ok()) return s.WithPrefix("HTML report: the range of motion");
  auto put = [](const Trs& t, std::vector<float>* v) {
    for (int i = 0; i < 3; ++i) v->push_back(static_cast<float>(t.translation[i]));
    for (double c : {t.rotation.x(), t.rotation.y(), t.rotation.z(), t.rotation.w()}) v->push_back(static_cast<float>(c));
    for (int i = 0; i < 3; ++i) v->push_back(static_cast<float>(t.scale[i]));
  };
  std::vector<float> rest, binds, locals;
  for (int j = 0; j < J; ++j) {
    put(sk.rest[j], &rest);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) binds.push_back(static_cast<float>(sk.inverse_bind[j].matrix()(r, c)));
  }
  for (const Pose& p : rom.poses)
    for (int j = 0; j < J; ++j) put(j < static_cast<int>(p.local.size()) ? p.local[j] : sk.rest[j], &locals);
  nlohmann::json helpers = nlohmann::json::array();
  for (const HelperBone& h : rig.helpers) helpers.push_back({{"joint", h.helper_joint}, {"def", HelperToJson(h, sk)}});
  (*out)["motion"] = {{"label", "range of motion (skinfit rom's frames: no fit saw them)"},
                      {"parents", sk.parents},
                      {"rest", Encode(rest)},
                      {"inverse_bind", Encode(binds)},
                      {"helpers", helpers},
                      {"frames", static_cast<int>(rom.poses.size())},
                      {"locals", Encode(locals)}};
  return Status::Ok();
}

// The examples' names and their targets, quantized to 16 bits per
// coordinate on their common bounding box.
Status AddTargets(const ExampleSet& ex, int V, nlohmann::json* out) {
  nlohmann::json& d = *out;
  const int E = ex.size();
  nlohmann::json examples = nlohmann::json::array();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (int e = 0; e < E; ++e) {
    const auto t = ex.Target(e);
    if (!t.allFinite()) return Status::BadInput("HTML report: example " + ex.examples[e].name + " is not finite");
    lo = lo.cwiseMin(t.rowwise().minCoeff());
    hi = hi.cwiseMax(t.rowwise().maxCoeff());
    examples.push_back({{"name", ex.examples[e].name}, {"holdout", ex.examples[e].holdout},
                        {"weight", ex.examples[e].weight}});
  }
  d["examples"] = examples;
  Eigen::Vector3d step = Eigen::Vector3d::Zero();
  if (E > 0) step = ((hi - lo) / 65535.0).cwiseMax(1e-30);
  std::vector<uint16_t> q(static_cast<size_t>(E) * 3 * V);
  for (int e = 0; e < E; ++e) {
    const auto t = ex.Target(e);
    for (int v = 0; v < V; ++v)
      for (int a = 0; a < 3; ++a) {
        const double x = std::round((t(a, v) - lo[a]) / step[a]);
        q[(static_cast<size_t>(e) * V + v) * 3 + a] = static_cast<uint16_t>(std::clamp(x, 0.0, 65535.0));
      }
  }
  if (E == 0) lo.setZero();
  d["targets"] = {{"min", {lo[0], lo[1], lo[2]}}, {"step", {step[0], step[1], step[2]}}, {"data", Encode(q)}};
  return Status::Ok();
}

// The colour fields, on the heatmap's scale (1% of the diagonal).
void AddFields(const HtmlReportInput& in, nlohmann::json* out) {
  nlohmann::json& d = *out;
  const Rig& rig = *in.rig;
  const int V = rig.mesh.vertex_count();
  const double diagonal = in.metrics->lbs.training.examples > 0 ? in.metrics->lbs.training.diagonal
                                                                : rig.mesh.BoundingBoxDiagonal();
  const double saturation = 0.01 * diagonal;
  d["diagonal"] = diagonal;
  d["saturation"] = saturation;
  nlohmann::json fields = nlohmann::json::object();
  fields["error"] = ErrorField(rig.helpers.empty() ? "fitted LBS" : "fitted LBS + helpers", in.metrics->lbs, saturation);
  if (in.metrics->has_mwe) fields["mwe_error"] = ErrorField("fitted MWE", in.metrics->mwe, saturation);
  if (in.baseline) fields["baseline_error"] = ErrorField(in.baseline_label, *in.baseline, saturation);
  if (in.determined && in.determined->size() == V) {
    fields["undetermined"] = Field("share of the weights the prior set (1 - determined by the examples)",
                                   1.0 - in.determined->cast<double>().array(), 1.0, "fraction");
  }
  d["fields"] = fields;
}

}  // namespace

Status HtmlReportData(const HtmlReportInput& in, nlohmann::json* data) {
  if (!in.report || !in.rig || !in.examples || !in.metrics) return Status::BadInput("HTML report: missing input");
  const Rig& rig = *in.rig;
  const ExampleSet& ex = *in.examples;
  const int V = rig.mesh.vertex_count();
  const int J = rig.skeleton.size();
  if (!rig.has_weights() || rig.weights.vertex_count() != V) {
    return Status::BadInput("HTML report: the rig has no weights for its " + std::to_string(V) + " vertices");
  }
  if (Status valid = rig.Validate(); !valid.ok()) return valid.WithPrefix("HTML report: rig");
  if (ex.vertex_count() != V) {
    return Status::BadInput("HTML report: the examples have " + std::to_string(ex.vertex_count()) +
                            " vertices, the rig " + std::to_string(V));
  }
  if (J > std::numeric_limits<uint16_t>::max()) return Status::BadInput("HTML report: more than 65535 joints");
  nlohmann::json& d = *data;
  d = nlohmann::json::object();
  d["skinfit_page"] = 1;
  d["title"] = in.title;
  d["three_version"] = std::string(GetViewerAssets().three_version);
  d["report"] = *in.report;
  d["vertices"] = V;
  d["rest"] = Encode(Floats(rig.mesh.positions));
  std::vector<uint32_t> tri(static_cast<size_t>(rig.mesh.triangles.size()));
  for (Eigen::Index i = 0; i < rig.mesh.triangles.size(); ++i) tri[i] = static_cast<uint32_t>(rig.mesh.triangles.data()[i]);
  d["triangles"] = Encode(tri);
  d["joints"] = rig.skeleton.names;
  d["parents"] = rig.skeleton.parents;
  AddSkin(rig, &d);
  AddBaselineSkin(in, &d);
  AddMwe(rig, &d);
  AddPoses(rig, ex, &d);
  Status s = AddTargets(ex, V, &d);
  if (!s.ok()) return s;
  if (!rig.helpers.empty()) {
    s = AddMotion(rig, &d);
    if (!s.ok()) return s;
  }
  AddFields(in, &d);
  if (in.gltf_bytes) {
    d["gltf"] = {{"name", in.gltf_link},
                 {"data_uri", "data:model/gltf-binary;base64," + Base64(in.gltf_bytes->data(), in.gltf_bytes->size())}};
  } else if (!in.gltf_link.empty()) {
    d["gltf"] = {{"name", in.gltf_link}, {"href", EscapeUriPath(in.gltf_link)}};
  }
  return Status::Ok();
}

namespace {

// Text that may sit inside a <script> element: "</script" and "<!--", which
// the HTML parser would act on, get a backslash (the same text inside a JS
// string, regular expression or comment; the viewer has them nowhere else).
std::string ForScriptElement(std::string_view js) {
  std::string out;
  out.reserve(js.size());
  for (size_t i = 0; i < js.size(); ++i) {
    if (js[i] == '<' && js.compare(i, 4, "<!--") == 0) {
      out += "<\\";
      continue;
    }
    if (js[i] == '<' && i + 7 < js.size() && js[i + 1] == '/') {
      std::string tag(js.substr(i + 2, 6));
      for (char& c : tag) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      if (tag == "script") {
        out += "<\\";
        continue;
      }
    }
    out += js[i];
  }
  return out;
}

std::string JsonForScript(const nlohmann::json& j) {
  const std::string text = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  std::string out;
  out.reserve(text.size() + 64);
  for (char c : text) {
    if (c == '<') {
      out += "\\u003c";
    } else {
      out += c;
    }
  }
  return out;
}

// The module script, the same in every page (three.js bundled, then the
// viewer, escaped for a <script> element): made once per process.
struct ModuleScript {
  std::string text, error;  // text empty: error says why
};
const ModuleScript& TheModuleScript() {
  static const ModuleScript script = [] {
    ModuleScript m;
    const ViewerAssets& a = GetViewerAssets();
    const std::string three = BundleThree(a.three_core, a.three_module, &m.error);
    if (three.empty()) return m;
    // helpers.js is an ES module (tests import it); here its functions are
    // the object skinfitHelpers.
    const std::string helpers = ModuleAsObject(a.helpers_js, "helpers.js", "skinfitHelpers", &m.error);
    if (helpers.empty()) return m;
    m.text = ForScriptElement(three) + "\n" + ForScriptElement(helpers) + "\n" + ForScriptElement(a.viewer_js) + "\n" +
             ForScriptElement(a.motion_js);
    return m;
  }();
  return script;
}

}  // namespace

std::string EscapeHtml(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string EscapeUriPath(const std::string& path) {
  static const char kHex[] = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : path) {
    if (std::isalnum(c) || c == '-' || c == '.' || c == '_' || c == '~' || c == '/') {
      out += static_cast<char>(c);
    } else {
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

Status MakeHtmlReport(const HtmlReportInput& in, std::string* html) {
  if (!ViewerAssetsAvailable()) {
    return Status::BadInput(
        "this skinfit was built without three.js, which the HTML report inlines: configure with "
        "-DSKINFIT_THREE_DIR=<the npm package three> (scripts/setup.sh installs it)");
  }
  nlohmann::json data;
  Status s = HtmlReportData(in, &data);
  if (!s.ok()) return s;
  const ViewerAssets& a = GetViewerAssets();
  const ModuleScript& script = TheModuleScript();
  if (script.text.empty()) {
    return Status::WriteFailed("HTML report: three.js " + std::string(a.three_version) + ": " + script.error);
  }
  std::string& out = *html;
  out.clear();
  out.reserve(script.text.size() + 4 * 1024 * 1024);
  out += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
  out += "<meta name=\"generator\" content=\"skinfit\">\n";
  out += "<title>skinfit: " + EscapeHtml(in.title) + "</title>\n<style>\n";
  out += ForScriptElement(a.viewer_css);
  out += "</style>\n</head>\n<body>\n<noscript>This report needs JavaScript.</noscript>\n";
  out += "<script type=\"application/json\" id=\"skinfit-data\">";
  out += JsonForScript(data);
  out += "</script>\n";
  // three.js (MIT licence; its licence header is kept) and the viewer, as
  // one module script: nothing is imported or fetched.
  out += "<script type=\"module\">\n";
  out += script.text;
  out += "\n</script>\n</body>\n</html>\n";
  return Status::Ok();
}

}  // namespace skinfit
