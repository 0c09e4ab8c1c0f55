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

Status MakeFitPage(const FitJobResult& r, const LoadedExamples& input, const nlohmann::json& report,
                   const std::string& page_path, const std::string& gltf_path, bool embed_gltf, std::string* html) {
  HtmlReportInput page;
  page.title = gltf_path;
  page.report = &report;
  page.rig = &r.stored;
  page.examples = &input.examples;
  page.metrics = &r.metrics;
  page.baseline = r.has_baseline ? &r.baseline : nullptr;
  page.baseline_weights = r.has_baseline ? &r.prior_weights : nullptr;
  page.baseline_skeleton = &input.rig.skeleton;  // the prior's joints
  page.baseline_label = r.prior == PriorSource::kBound ? "bound weights" : "input weights";
  page.determined = r.weights.prior_rule ? &r.weights.determined : nullptr;
  page.gltf_link = PathFromPage(page_path, gltf_path);
  page.gltf_bytes = embed_gltf ? &r.gltf : nullptr;
  return MakeHtmlReport(page, html);
}

Status MakeEvalPage(const EvalJobResult& result, const LoadedExamples& input, const nlohmann::json& report,
                    const std::string& page_path, const std::string& rig_path, const std::string* rig_bytes,
                    std::string* html) {
  HtmlReportInput page;
  page.title = rig_path;
  page.report = &report;
  page.rig = &input.rig;
  page.examples = &input.examples;
  page.metrics = &result.metrics;
  page.baseline = result.has_baseline ? &result.baseline : nullptr;
  page.baseline_weights = result.has_baseline ? &result.baseline_weights : nullptr;
  page.gltf_link = PathFromPage(page_path, rig_path);
  page.gltf_bytes = rig_bytes;
  return MakeHtmlReport(page, html);
}

}  // namespace skinfit
