// The HTML report's data block and page (pipeline/html_report.h) and the
// bundling of three.js (pipeline/viewer_assets.h). What the page does in a
// browser is tests/browser/browser_test.py's.
#include "pipeline/html_report.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "io/input_files.h"
#include "model/pose.h"
#include "pipeline/viewer_assets.h"
#include "solver/evaluation.h"
#include "tests/cli/cli_fixture.h"
#include "tests/solver/synthetic_rig.h"

namespace skinfit {
namespace {

// A decoder written apart from the encoder (RFC 4648 alphabet, padding).
std::string DecodeBase64(const std::string& s) {
  std::string out;
  uint32_t acc = 0;
  int bits = 0;
  for (char c : s) {
    int v;
    if (c >= 'A' && c <= 'Z') v = c - 'A';
    else if (c >= 'a' && c <= 'z') v = c - 'a' + 26;
    else if (c >= '0' && c <= '9') v = c - '0' + 52;
    else if (c == '+') v = 62;
    else if (c == '/') v = 63;
    else break;  // '='
    acc = (acc << 6) | static_cast<uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out += static_cast<char>((acc >> bits) & 0xff);
    }
  }
  return out;
}

template <typename T>
std::vector<T> Decode(const nlohmann::json& field) {
  const std::string bytes = DecodeBase64(field.get<std::string>());
  EXPECT_EQ(bytes.size() % sizeof(T), 0u);
  std::vector<T> out(bytes.size() / sizeof(T));
  std::memcpy(out.data(), bytes.data(), out.size() * sizeof(T));
  return out;
}

TEST(Base64, MatchesTheRfc4648TestVectors) {
  const std::pair<const char*, const char*> vectors[] = {{"", ""},         {"f", "Zg=="},         {"fo", "Zm8="},
                                                         {"foo", "Zm9v"},  {"foob", "Zm9vYg=="}, {"fooba", "Zm9vYmE="},
                                                         {"foobar", "Zm9vYmFy"}};
  for (const auto& [in, out] : vectors) EXPECT_EQ(Base64(in, std::strlen(in)), out) << in;
  std::string all;
  for (int i = 0; i < 256; ++i) all += static_cast<char>(i);
  EXPECT_EQ(DecodeBase64(Base64(all.data(), all.size())), all);
}

TEST(HtmlText, EscapesMarkupAndUriBytes) {
  EXPECT_EQ(EscapeHtml("a<b> & \"c\""), "a&lt;b&gt; &amp; &quot;c&quot;");
  EXPECT_EQ(EscapeUriPath("../my rig#2%.glb"), "../my%20rig%232%25.glb");
  EXPECT_EQ(EscapeUriPath("caf\xc3\xa9.glb"), "caf%C3%A9.glb");  // UTF-8 bytes one by one
}

// Runs `script` with node (when the tests have it); its stdout.
bool RunNode(const std::string& dir, const std::string& script, std::string* out) {
  if (std::string(SKINFIT_NODE).empty()) return false;
  const std::string path = dir + "/script.mjs";
  std::ofstream(path, std::ios::binary) << script;
  return testing::RunCommand(std::string(SKINFIT_NODE) + " '" + path + "'", out) == 0;
}

class BundleTest : public CliTest {};

TEST_F(BundleTest, TwoModulesBecomeOneScriptWithTheirExports) {
  const std::string core =
      "const _v = 1;\nfunction Foo() { return _v; }\nconst Renamed = 2;\nexport { Foo, Renamed as Bar };\n";
  // The module has its own private _v: the scopes must keep them apart.
  const std::string module =
      "import { Foo, Bar } from './three.core.js';\nexport { Bar } from './three.core.js';\n"
      "const _v = 40;\nfunction Baz() { return Foo() + Bar + _v; }\nexport { Baz };\n";
  std::string error;
  const std::string js = BundleThree(core, module, &error);
  ASSERT_FALSE(js.empty()) << error;
  for (const char* s : {"\nimport", "\nexport"}) EXPECT_EQ(js.find(s), std::string::npos) << s;
  std::string out;
  if (!RunNode(Path(""), js + "console.log(JSON.stringify([THREE.Baz(), THREE.Bar, typeof THREE.Foo]));\n", &out)) {
    SKINFIT_SKIP_UNLESS(false, "node not found: the bundle was not run");
  }
  EXPECT_EQ(out, "[43,2,\"function\"]\n");
}

TEST(Bundle, AnExportItDoesNotKnowIsAnError) {
  std::string error;
  EXPECT_EQ(BundleThree("export default 3;\n", "", &error), "");
  EXPECT_NE(error.find("three.core.js"), std::string::npos) << error;
  EXPECT_EQ(BundleThree("export { A };\n", "import { A } from './other.js';\n", &error), "");
  EXPECT_NE(error.find("./other.js"), std::string::npos) << error;
}

TEST_F(BundleTest, TheBundledThreeRunsAndHasWhatTheViewerUses) {
  SKINFIT_SKIP_UNLESS(ViewerAssetsAvailable(), "built without three.js");
  const ViewerAssets& a = GetViewerAssets();
  std::string error;
  const std::string js = BundleThree(a.three_core, a.three_module, &error);
  ASSERT_FALSE(js.empty()) << error;
  std::string out;
  if (!RunNode(Path(""),
               js + "console.log([THREE.REVISION, typeof THREE.WebGLRenderer, typeof THREE.BufferGeometry, "
                    "typeof THREE.MeshLambertMaterial, typeof THREE.LineSegments].join(' '));\n",
               &out)) {
    SKINFIT_SKIP_UNLESS(false, "node not found: the bundle was not run");
  }
  const std::string version(a.three_version);
  EXPECT_EQ(out, version.substr(version.find('.') + 1, version.rfind('.') - version.find('.') - 1) +
                     " function function function function\n");
}

class HtmlReportDataTest : public ::testing::Test {
 protected:
  void SetUp() override {
    s_ = testing::MakeSyntheticSet(5, 40, 6, 2, 3, 0.8, 7, 1e-3);
    ASSERT_TRUE(EvaluateRig(s_.rig, s_.examples, 1, &metrics_).ok());
    in_.title = "fitted.glb";
    in_.report = &report_;
    in_.rig = &s_.rig;
    in_.examples = &s_.examples;
    in_.metrics = &metrics_;
  }
  testing::SyntheticSet s_;
  RigMetrics metrics_;
  nlohmann::json report_ = {{"command", "fit"}, {"warnings", {"a <b> & </script>"}}};
  HtmlReportInput in_;
};

TEST_F(HtmlReportDataTest, HoldsTheRigTheExamplesAndTheErrors) {
  nlohmann::json d;
  ASSERT_TRUE(HtmlReportData(in_, &d).ok());
  const Rig& rig = s_.rig;
  const ExampleSet& ex = s_.examples;
  const int V = rig.mesh.vertex_count(), J = rig.skeleton.size(), K = rig.weights.max_influences(), E = ex.size();
  EXPECT_EQ(d["vertices"], V);
  EXPECT_EQ(d["report"], report_);
  const std::vector<float> rest = Decode<float>(d["rest"]);
  ASSERT_EQ(rest.size(), 3u * V);
  for (int v = 0; v < V; ++v)
    for (int a = 0; a < 3; ++a) EXPECT_FLOAT_EQ(rest[3 * v + a], rig.mesh.positions(a, v));
  const std::vector<uint16_t> wj = Decode<uint16_t>(d["weight_joints"]);
  const std::vector<float> ww = Decode<float>(d["weights"]);
  ASSERT_EQ(wj.size(), static_cast<size_t>(K) * V);
  for (int v = 0; v < V; ++v)
    for (int k = 0; k < K; ++k) {
      EXPECT_FLOAT_EQ(ww[v * K + k], rig.weights.weights(k, v));
      if (rig.weights.weights(k, v) > 0) EXPECT_EQ(wj[v * K + k], rig.weights.joints(k, v));
    }
  // Skinning matrices: every example, then the rest pose.
  const std::vector<float> skin = Decode<float>(d["skinning"]);
  ASSERT_EQ(skin.size(), static_cast<size_t>(E + 1) * J * 12);
  for (int e = 0; e <= E; ++e) {
    const std::vector<Eigen::Affine3d> s =
        SkinningMatrices(rig.skeleton, rig.CompletePose(e < E ? ex.examples[e].pose : RestPose(rig.skeleton)));
    for (int j = 0; j < J; ++j)
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c)
          EXPECT_NEAR(skin[(e * J + j) * 12 + 4 * r + c], s[j].matrix()(r, c), 1e-6 * (1 + std::abs(s[j].matrix()(r, c))));
  }
  // The joints' world positions (the skeleton overlay), every example and the rest pose.
  const std::vector<float> jp = Decode<float>(d["joint_positions"]);
  ASSERT_EQ(jp.size(), static_cast<size_t>(E + 1) * J * 3);
  for (int e = 0; e <= E; ++e) {
    std::vector<Eigen::Affine3d> g;
    ComputeGlobalTransforms(rig.skeleton, rig.CompletePose(e < E ? ex.examples[e].pose : RestPose(rig.skeleton)), &g);
    for (int j = 0; j < J; ++j)
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(jp[(e * J + j) * 3 + a], g[j].translation()[a], 1e-6 * (1 + std::abs(g[j].translation()[a])));
  }
  // Targets to within half a quantization step.
  const std::vector<uint16_t> q = Decode<uint16_t>(d["targets"]["data"]);
  ASSERT_EQ(q.size(), static_cast<size_t>(E) * 3 * V);
  for (int e = 0; e < E; ++e)
    for (int v = 0; v < V; ++v)
      for (int a = 0; a < 3; ++a) {
        const double step = d["targets"]["step"][a], lo = d["targets"]["min"][a];
        EXPECT_LE(std::abs(lo + step * q[(e * V + v) * 3 + a] - ex.Target(e)(a, v)), 0.5 * step * (1 + 1e-9));
      }
  ASSERT_EQ(d["examples"].size(), static_cast<size_t>(E));
  EXPECT_EQ(d["examples"][E - 1]["holdout"], true);
  EXPECT_EQ(d["examples"][0]["holdout"], false);
  // The error field is the held-out per-vertex RMS; its scale the heatmap's.
  const std::vector<float> err = Decode<float>(d["fields"]["error"]["data"]);
  ASSERT_EQ(err.size(), static_cast<size_t>(V));
  for (int v = 0; v < V; ++v) EXPECT_FLOAT_EQ(err[v], metrics_.lbs.holdout.per_vertex_rmse[v]);
  EXPECT_DOUBLE_EQ(d["saturation"], 0.01 * metrics_.lbs.training.diagonal);
  EXPECT_FALSE(d.contains("mwe"));
  EXPECT_FALSE(d["fields"].contains("undetermined"));
  EXPECT_FALSE(d.contains("baseline_skin"));
}

TEST_F(HtmlReportDataTest, TheInputWeightsAreMatchedToTheRigsJointsByName) {
  // The input weights on a skeleton whose joints come in another order.
  Skeleton reversed = s_.rig.skeleton;
  std::reverse(reversed.names.begin(), reversed.names.end());
  SkinWeights base = s_.rig.weights;
  const int J = s_.rig.skeleton.size();
  for (int v = 0; v < base.vertex_count(); ++v)
    for (int k = 0; k < base.max_influences(); ++k) base.joints(k, v) = J - 1 - base.joints(k, v);
  in_.baseline_weights = &base;
  in_.baseline_skeleton = &reversed;
  in_.baseline_label = "bound weights";
  nlohmann::json d;
  ASSERT_TRUE(HtmlReportData(in_, &d).ok());
  ASSERT_TRUE(d.contains("baseline_skin"));
  EXPECT_EQ(d["baseline_skin"]["label"], "bound weights");
  const std::vector<uint16_t> bj = Decode<uint16_t>(d["baseline_skin"]["joints"]);
  const std::vector<float> bw = Decode<float>(d["baseline_skin"]["weights"]);
  const SkinWeights& w = s_.rig.weights;
  const int K = w.max_influences();
  for (int v = 0; v < w.vertex_count(); ++v)
    for (int k = 0; k < K; ++k) {
      EXPECT_FLOAT_EQ(bw[v * K + k], w.weights(k, v));
      if (w.weights(k, v) > 0) EXPECT_EQ(bj[v * K + k], w.joints(k, v));
    }
  // A joint the rig does not have: the page has no such skin.
  reversed.names[0] = "elsewhere";
  ASSERT_TRUE(HtmlReportData(in_, &d).ok());
  EXPECT_FALSE(d.contains("baseline_skin"));
}

TEST_F(HtmlReportDataTest, RefusesExamplesOfAnotherMesh) {
  ExampleSet other = s_.examples;
  other.targets.conservativeResize(Eigen::NoChange, other.targets.cols() - 1);
  in_.examples = &other;
  nlohmann::json d;
  const Status s = HtmlReportData(in_, &d);
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find("39 vertices, the rig 40"), std::string::npos) << s.message();
}

TEST_F(HtmlReportDataTest, ThePageIsOneFileWithTwoScriptsAndTheDataVerbatim) {
  std::string html;
  const Status s = MakeHtmlReport(in_, &html);
  if (!ViewerAssetsAvailable()) {
    EXPECT_EQ(s.code(), StatusCode::kBadInput);
    EXPECT_NE(s.message().find("SKINFIT_THREE_DIR"), std::string::npos);
    SKINFIT_SKIP_UNLESS(false, "built without three.js: the page itself was not checked");
  }
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  // Exactly two script elements end: the report's "</script>" text is escaped.
  size_t ends = 0;
  for (size_t p = html.find("</script"); p != std::string::npos; p = html.find("</script", p + 1)) ++ends;
  EXPECT_EQ(ends, 2u);
  EXPECT_EQ(html.find("src="), std::string::npos);  // nothing loaded from elsewhere
  EXPECT_EQ(html.find("import("), std::string::npos);
  const std::string open = "<script type=\"application/json\" id=\"skinfit-data\">";
  const size_t b = html.find(open) + open.size();
  const nlohmann::json page_data = nlohmann::json::parse(html.substr(b, html.find("</script>", b) - b));
  nlohmann::json d;
  ASSERT_TRUE(HtmlReportData(in_, &d).ok());
  EXPECT_EQ(page_data, d);
  EXPECT_EQ(page_data["report"]["warnings"][0], "a <b> & </script>");
  EXPECT_NE(html.find("SPDX-License-Identifier: MIT"), std::string::npos);  // three.js keeps its licence
}

// `skinfit fit --html` and `eval --html` on the README's main job.
class HtmlCliTest : public CliTest {
 protected:
  std::string Normal(const std::string& name) const {
    return std::filesystem::path(Path(name)).lexically_normal().string();
  }
};

TEST_F(HtmlCliTest, FitAndEvalWriteThePageAndSayWhere) {
  SKINFIT_SKIP_UNLESS(ViewerAssetsAvailable(), "built without three.js");
  ASSERT_EQ(Run("synth -q --rig " + testing::Fixture("gltf/CesiumMan.glb") +
                " --clip 0 --count 10 --deform dqs --out " + Path("set")),
            0)
      << out_;
  ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " --out " + Path("fit.glb") + " --html " + Path("fit.html")),
            0)
      << out_;
  EXPECT_NE(out_.find("report page: " + Normal("fit.html")), std::string::npos) << out_;
  std::string html;
  ASSERT_TRUE(ReadFileToString(Path("fit.html"), &html).ok());
  EXPECT_NE(html.find("\"href\":\"fit.glb\""), std::string::npos);  // linked beside the page
  std::string ignored;
  testing::RunCommand("mkdir -p '" + Path("sub") + "'", &ignored);
  ASSERT_EQ(Run("eval -q " + Path("set/manifest.json") + " --rig " + Path("fit.glb") + " --html " +
                Path("sub/eval.html") + " --html-embed-rig"),
            0)
      << out_;
  EXPECT_NE(out_.find("report page: " + Normal("sub/eval.html")), std::string::npos) << out_;
  std::string glb, page;
  ASSERT_TRUE(ReadFileToString(Path("fit.glb"), &glb).ok());
  ASSERT_TRUE(ReadFileToString(Path("sub/eval.html"), &page).ok());
  EXPECT_NE(page.find("data:model/gltf-binary;base64," + Base64(glb.data(), glb.size())), std::string::npos);
  EXPECT_NE(page.find("\"name\":\"../fit.glb\""), std::string::npos);
}

TEST_F(HtmlCliTest, BadPageArgumentsAreUsageErrorsAndWriteNothing) {
  ASSERT_EQ(Run("synth -q --rig " + testing::Fixture("gltf/CesiumMan.glb") +
                " --clip 0 --count 4 --deform lbs --out " + Path("set")),
            0)
      << out_;
  EXPECT_EQ(Run("fit -q " + Path("set/manifest.json") + " --out " + Path("fit.glb") + " --html " + Path("page.txt")), 1);
  EXPECT_NE(out_.find("--html must end in .html"), std::string::npos) << out_;
  EXPECT_EQ(Run("fit -q " + Path("set/manifest.json") + " --out " + Path("fit.glb") + " --html-embed-rig"), 1);
  EXPECT_NE(out_.find("--html-embed-rig needs --html"), std::string::npos) << out_;
  std::string ignored;
  EXPECT_NE(testing::RunCommand("test -e '" + Path("fit.glb") + "'", &ignored), 0);  // nothing half-written
}

}  // namespace
}  // namespace skinfit
