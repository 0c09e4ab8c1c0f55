// The HTML report: one self-contained page per fit or evaluation that shows
// the rig in 3D coloured by its error, every example (the fitted skin with
// the target as a wire overlay), the plots of the report's curves and its
// numbers. Nothing it needs is fetched: three.js, the viewer and the data are
// inlined (docs/user_guide.md, "The HTML report").
#ifndef SKINFIT_PIPELINE_HTML_REPORT_H_
#define SKINFIT_PIPELINE_HTML_REPORT_H_

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>

#include "model/example_set.h"
#include "model/rig.h"
#include "model/status.h"
#include "solver/evaluation.h"

namespace skinfit {

struct HtmlReportInput {
  std::string title;                   // the page's heading (the fitted glTF's name)
  const nlohmann::json* report = nullptr;  // the JSON report, shown and embedded whole
  const Rig* rig = nullptr;            // the rig the metrics are of (as its file holds it)
  const ExampleSet* examples = nullptr;
  const RigMetrics* metrics = nullptr;  // of `rig` on `examples`
  const SetMetrics* baseline = nullptr;  // the input weights' metrics, or null
  // The input weights themselves (the page can skin with them), on the
  // joints of baseline_skeleton (null: rig's skeleton), matched to the rig's
  // joints by name; or null. baseline_label names them ("input weights").
  const SkinWeights* baseline_weights = nullptr;
  const Skeleton* baseline_skeleton = nullptr;
  std::string baseline_label = "input weights";
  // The prior rule's per-vertex share of weights the examples determine
  // (FitSummary::determined), or null when it did not run.
  const Eigen::VectorXf* determined = nullptr;
  // The fitted glTF: a link to it by this path relative to the page, or (when
  // gltf_bytes is given) embedded as a data URI to download.
  std::string gltf_link;
  const std::string* gltf_bytes = nullptr;
};

// The page's data block (what the viewer script reads), without the page.
// Positions of the examples' targets are quantized to 16 bits per coordinate
// on their common bounding box; everything else is float32 or integers.
Status HtmlReportData(const HtmlReportInput& in, nlohmann::json* data);

// The whole page. kBadInput when this build has no three.js
// (ViewerAssetsAvailable()) or the input is inconsistent.
Status MakeHtmlReport(const HtmlReportInput& in, std::string* html);

// Standard base64 (with padding) of `size` bytes.
std::string Base64(const void* bytes, size_t size);

// `text` with & < > " as HTML character references.
std::string EscapeHtml(const std::string& text);

// A relative path as a URI reference: every byte but A-Z a-z 0-9 - . _ ~ /
// percent-encoded ("my rig#2.glb" -> "my%20rig%232.glb").
std::string EscapeUriPath(const std::string& path);

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_HTML_REPORT_H_
