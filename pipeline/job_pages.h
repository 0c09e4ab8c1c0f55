// The HTML report (pipeline/html_report.h) of a fit job and of an eval job:
// what `fit --html`, `eval --html`, `batch --html` and Python's
// FitResult.write_html put on the page.
#ifndef SKINFIT_PIPELINE_JOB_PAGES_H_
#define SKINFIT_PIPELINE_JOB_PAGES_H_

#include <nlohmann/json.hpp>
#include <string>

#include "io/load_examples.h"
#include "model/status.h"
#include "pipeline/decompose_job.h"
#include "pipeline/fit_job.h"

namespace skinfit {

// `target` as a page at `page` links to it: relative to the page's folder
// (both made absolute first), '/'-separated.
std::string PathFromPage(const std::string& page, const std::string& target);

// The page of a fit that will be written at page_path, linking to (or, with
// embed_gltf, embedding) the fitted glTF written at gltf_path.
Status MakeFitPage(const FitJobResult& result, const LoadedExamples& input, const nlohmann::json& report,
                   const std::string& page_path, const std::string& gltf_path, bool embed_gltf, std::string* html);

// The page of an evaluation of input.rig (read from rig_path) written at
// page_path; rig_bytes (or null) is the rig's file, embedded.
Status MakeEvalPage(const EvalJobResult& result, const LoadedExamples& input, const nlohmann::json& report,
                    const std::string& page_path, const std::string& rig_path, const std::string* rig_bytes,
                    std::string* html);

// The page of a decomposition written at page_path, linking to (or, with
// embed_gltf, embedding) its glTF written at gltf_path.
Status MakeDecomposePage(const DecomposeJobResult& result, const nlohmann::json& report, const std::string& page_path,
                         const std::string& gltf_path, bool embed_gltf, std::string* html);

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_JOB_PAGES_H_
