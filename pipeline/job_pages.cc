#include "pipeline/job_pages.h"

#include <filesystem>

#include "pipeline/html_report.h"

namespace skinfit {

namespace fs = std::filesystem;

std::string PathFromPage(const std::string& page, const std::string& target) {
  std::error_code ec;
  const fs::path base = fs::absolute(page, ec).parent_path();
  const fs::path rel = fs::absolute(target, ec).lexically_normal().lexically_relative(base.lexically_normal());
  return rel.empty() ? target : rel.generic_string();
}

namespace {

// What both pages show: the rig (as its file holds it) on the examples, its
// metrics, the baseline's (when there is one), the glTF linked from the page.
HtmlReportInput PageInput(const std::string& gltf_path, const nlohmann::json& report, const Rig& rig,
                          const ExampleSet& examples, const RigMetrics& metrics, bool has_baseline,
                          const SetMetrics& baseline, const SkinWeights& baseline_weights, const std::string& page_path) {
  HtmlReportInput page;
  page.title = gltf_path;
  page.report = &report;
  page.rig = &rig;
  page.examples = &examples;
  page.metrics = &metrics;
  page.baseline = has_baseline ? &baseline : nullptr;
  page.baseline_weights = has_baseline ? &baseline_weights : nullptr;
  page.gltf_link = PathFromPage(page_path, gltf_path);
  return page;
}

}  // namespace

Status MakeFitPage(const FitJobResult& r, const LoadedExamples& input, const nlohmann::json& report,
                   const std::string& page_path, const std::string& gltf_path, bool embed_gltf, std::string* html) {
  HtmlReportInput page = PageInput(gltf_path, report, r.stored, input.examples, r.metrics, r.has_baseline, r.baseline,
                                   r.prior_weights, page_path);
  page.baseline_skeleton = &input.rig.skeleton;  // the prior's joints
  page.baseline_label = r.prior == PriorSource::kBound ? "bound weights" : "input weights";
  page.determined = r.weights.prior_rule ? &r.weights.determined : nullptr;
  page.gltf_bytes = embed_gltf ? &r.gltf : nullptr;
  return MakeHtmlReport(page, html);
}

Status MakeEvalPage(const EvalJobResult& result, const LoadedExamples& input, const nlohmann::json& report,
                    const std::string& page_path, const std::string& rig_path, const std::string* rig_bytes,
                    std::string* html) {
  HtmlReportInput page = PageInput(rig_path, report, input.rig, input.examples, result.metrics, result.has_baseline,
                                   result.baseline, result.baseline_weights, page_path);
  page.gltf_bytes = rig_bytes;
  return MakeHtmlReport(page, html);
}

Status MakeDecomposePage(const DecomposeJobResult& r, const nlohmann::json& report, const std::string& page_path,
                         const std::string& gltf_path, bool embed_gltf, std::string* html) {
  HtmlReportInput page =
      PageInput(gltf_path, report, r.stored, r.frames, r.metrics, false, SetMetrics(), SkinWeights(), page_path);
  page.gltf_bytes = embed_gltf ? &r.gltf : nullptr;
  return MakeHtmlReport(page, html);
}

}  // namespace skinfit
