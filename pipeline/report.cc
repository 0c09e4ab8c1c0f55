#include "pipeline/report.h"

#include <algorithm>
#include <cmath>

#include "io/gltf_writer.h"
#include "io/helper_json.h"

namespace skinfit {

namespace {

nlohmann::json Number(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }


nlohmann::json OptionsJson(const FitJobResult& r, const FitJobOptions& o, const ReportContext& c) {
  const FitOptions& w = o.weights;
  return {{"max_influences", w.max_influences},
          {"candidates", r.weights.candidates},
          {"smoothness", r.smoothness_used},
          {"smoothness_chosen_by", o.choose_smoothness ? "validation" : "user"},
          {"smoothing_passes", w.smoothing_passes},
          {"rigidity_strain", w.rigidity_strain},
          {"rest_refinement_iterations", w.rest_refinement_iterations},
          {"locked_joints", w.locked_joints},
          {"locked_vertices", w.locked_vertices.size()},
          {"weights_format", WeightsFormatName(o.write.weights_format)},
          {"threads", o.threads}};
}

nlohmann::json SummaryJson(const FitJobResult& r, const ExampleSet& ex) {
  const FitSummary& w = r.weights;
  return {{"termination", TerminationName(r.termination)},
          {"message", r.message},
          {"vertices", w.vertices},
          {"solved_vertices", w.solved_vertices},
          {"training_examples", w.training_examples},
          {"holdout_examples", ex.size() - ex.training},
          {"eligible_joints", w.eligible_joints},
          {"undetermined_vertices", w.undetermined_vertices},
          {"support_search", {{"method", w.exact_support ? "exact where determined" : "backward elimination"},
                              {"vertices_cut_short", w.support_search_cut}}},
          {"initial_cost", w.initial_cost},
          {"final_cost", w.final_cost}};
}

nlohmann::json MweJson(const MweFitSummary& m) {
  nlohmann::json curve = nlohmann::json::array();
  for (const MweCurvePoint& c : m.curve) {
    curve.push_back({{"lambda", c.lambda}, {"training_erms", c.training_erms}, {"validation_erms", c.validation_erms}});
  }
  return {{"lambda", m.lambda}, {"validation", m.validation}, {"curve", curve}, {"seconds", m.TotalSeconds()}};
}

nlohmann::json HelpersJson(const FitJobResult& r, const ReportContext& c) {
  nlohmann::json fitted = nlohmann::json::array();
  for (const HelperBone& h : r.fitted.helpers) fitted.push_back(HelperToJson(h, r.fitted.skeleton));
  nlohmann::json contributions = nlohmann::json::array();
  for (const HelperFitSummary::Contribution& c : r.helpers.contributions) {
    contributions.push_back({{"name", c.name},
                             {"type", HelperTypeName(c.type)},
                             {"found_in", c.free ? "residual cluster" : "helper types"},
                             {"validation_erms_before", c.validation_before},
                             {"validation_erms_after", c.validation_after},
                             {"share_of_error_removed", r.helpers.ShareOfErrorRemoved(c)},
                             {"blocks_erms_before", c.blocks_before},
                             {"blocks_erms_after", c.blocks_after}});
  }
  return {{"mode", c.helpers_mode},
          {"fitted", fitted},
          {"validation", r.helpers.validation},
          {"validation_erms_before", r.helpers.validation_erms_before},
          {"validation_erms_after", r.helpers.validation_erms_after},
          {"alternations", r.helpers.rounds},
          {"contributions", contributions},
          {"placement_seconds",
           {{"screening", r.helpers.placement_seconds.screening},
            {"trials", r.helpers.placement_seconds.trials},
            {"blocked_checks", r.helpers.placement_seconds.blocked_checks},
            {"kept_refits", r.helpers.placement_seconds.kept_refits}}},
          {"trials", r.helpers.trials},
          {"trials_on_part", r.helpers.trials_on_part},
          {"trial_part_vertices", r.helpers.trial_part_vertices},
          {"log", r.helpers.log}};
}

}  // namespace

nlohmann::json StageJson(const StageSummary& s) {
  return {{"termination", TerminationName(s.termination)}, {"message", s.message}, {"seconds", s.TotalSeconds()}};
}

nlohmann::json ReportHeader(const char* command, const ReportContext& c) {
  nlohmann::json report;
  report["skinfit_report"] = 1;
  report["command"] = c.command.empty() ? std::string(command) : c.command;
  report[c.input_field.empty() ? std::string("manifest") : c.input_field] = c.manifest;
  return report;
}

// The job's stages, each once (they do not overlap), so that they sum to
// the wall time; "other" is what lies between them.
nlohmann::json TimingsJson(const StageSummary& r, const ReportContext& c) {
  nlohmann::json t = {{"load", c.load_seconds}};
  double sum = c.load_seconds;
  for (const auto& [stage, sec] : r.timings) {
    std::string key = stage;
    std::replace(key.begin(), key.end(), ' ', '_');
    t[key] = t.value(key, 0.0) + sec;
    sum += sec;
  }
  if (c.wall_seconds > 0) t["other"] = std::max(0.0, c.wall_seconds - sum);
  return t;
}

// A stage's own breakdown, as {"setup": s, ...}.
nlohmann::json StageTimingsJson(const StageSummary& s) {
  nlohmann::json t = nlohmann::json::object();
  for (const auto& [stage, sec] : s.timings) {
    std::string key = stage;
    std::replace(key.begin(), key.end(), ' ', '_');
    t[key] = t.value(key, 0.0) + sec;
  }
  return t;
}


const char* const kErmsNote =
    "erms = 1000 * ||A - A_fit||_F / (sqrt(3 E V) * d), d = the full diagonal of the rest mesh's bounding box; "
    "rmse = sqrt(sum ||a - a_fit||^2 / (E V)) in scene units";

nlohmann::json MetricsJson(const ErrorMetrics& m, const ExampleSet& ex, const std::vector<int>& which) {
  nlohmann::json j;
  j["examples"] = m.examples;
  j["vertices"] = m.vertices;
  if (m.examples == 0) return j;
  j["rmse"] = Number(m.rmse);
  j["erms"] = Number(m.erms);
  j["max_error"] = Number(m.max_error);
  j["max_error_relative"] = Number(m.max_error_relative);
  j["max_error_example"] =
      m.max_example >= 0 ? nlohmann::json(ex.examples[m.max_example].name) : nlohmann::json(nullptr);
  j["max_error_vertex"] = m.max_vertex;
  j["distortion_percent"] = Number(m.distortion_percent);
  nlohmann::json per = nlohmann::json::array();
  for (size_t i = 0; i < which.size() && i < m.per_example_rmse.size(); ++i) {
    per.push_back({{"name", ex.examples[which[i]].name}, {"rmse", Number(m.per_example_rmse[i])}});
  }
  j["per_example"] = per;
  return j;
}

nlohmann::json SetsJson(const SetMetrics& m, const ExampleSet& ex) {
  return {{"training", MetricsJson(m.training, ex, ex.TrainingIndices())},
          {"holdout", MetricsJson(m.holdout, ex, ex.HoldoutIndices())}};
}

nlohmann::json RangeOfMotionJson(const RangeOfMotionReport& r, const RangeOfMotionOptions& o, const Skeleton& sk) {
  nlohmann::json joints = nlohmann::json::array(), flagged = nlohmann::json::array();
  for (const JointMotionCheck& c : r.joints) {
    joints.push_back({{"joint", sk.names[c.joint]},
                      {"max_relative", c.max_relative},
                      {"vertex", c.vertex},
                      {"vertices_over", c.vertices_over},
                      {"trained_degrees", c.trained_degrees},
                      {"flagged", c.flagged}});
    if (c.flagged) flagged.push_back(sk.names[c.joint]);
  }
  return {{"note",
           "no ground truth: distances between the fitted rig and the input weights (LBS) in poses that turn each "
           "joint alone by +-angle_degrees about its local axes, and in random poses; a guard, not a score"},
          {"angle_degrees", o.angle_degrees},
          {"random_poses", o.random_poses},
          {"warn_relative", o.warn_relative},
          {"max_relative", r.max_relative},
          {"random_max_relative", r.random_max_relative},
          {"random_vertex", r.random_vertex},
          {"flagged", flagged},
          {"joints", joints}};
}

nlohmann::json CurveJson(const OptionChoice& c, const std::string& name) {
  nlohmann::json curve = nlohmann::json::array();
  for (const OptionPoint& p : c.curve) {
    curve.push_back({{name, p.value}, {"fit_erms", p.fit_erms}, {"validation_erms", p.validation_erms}});
  }
  return curve;
}

// The prior rule: where the examples determined the weights and where the
// prior held, per vertex (summarized) and per joint.
nlohmann::json PriorJson(const FitJobResult& r, const FitJobOptions& o) {
  const FitSummary& w = r.weights;
  nlohmann::json j = {
      {"source", PriorSourceName(r.prior)},
      {"note",
       "per vertex, the directions in which its weights can move are determined by the examples in the share "
       "sigma / (sigma + strength) (1 when sigma >= threshold), sigma being how much the training examples move "
       "the skin along them relative to turning each joint alone by +-turn_degrees; the weights move from the "
       "prior only as far as that share allows"},
      {"strength", r.prior_strength_used},
      {"threshold", o.weights.prior_threshold},
      {"turn_degrees", o.weights.prior_turn_degrees}};
  if (!r.prior_strength_rule.empty()) j["strength_decided_by"] = r.prior_strength_rule;
  if (!r.prior_strength.curve.empty()) {
    j["strength_validation"] = r.prior_strength.validation;
    j["strength_curve"] = CurveJson(r.prior_strength, "strength");
    j["strength_allowed_by_validation"] = r.prior_strength.allowed;
    j["strength_sample_vertices"] = r.prior_strength.sample_vertices;
    j["strength_scored_vertices"] = r.prior_strength.scored_vertices;
  }
  if (!r.prior_strength_checks.empty()) {
    nlohmann::json checks = nlohmann::json::array();
    for (const FitJobResult::StrengthCheck& c : r.prior_strength_checks) {
      checks.push_back({{"strength", c.strength}, {"held_joints", c.held}, {"flagged_joints", c.flagged},
                        {"training_erms", c.training_erms}});
    }
    j["strength_range_of_motion"] = checks;
    j["held_joints"] = r.prior_held_joints;
  }
  if (!w.prior_rule) return j;
  j["vertices_pulled"] = w.pulled_vertices;
  j["mean_determined"] = w.determined.size() ? static_cast<double>(w.determined.mean()) : 1.0;
  // Per joint: the vertices' determined shares, weighted by the joint's
  // weight in the fit and in the prior together.
  const Skeleton& sk = r.fitted.skeleton;
  std::vector<double> sum(sk.size(), 0.0), wsum(sk.size(), 0.0);
  std::vector<int> count(sk.size(), 0), last_vertex(sk.size(), -1);
  for (int v = 0; v < w.determined.size(); ++v) {
    for (const SkinWeights* sw : {&r.fitted.weights, &r.prior_weights}) {
      for (int k = 0; k < sw->max_influences(); ++k) {
        const double weight = sw->weights(k, v);
        if (!(weight > 0)) continue;
        const int joint = sw->joints(k, v);
        sum[joint] += weight * w.determined[v];
        wsum[joint] += weight;
        if (last_vertex[joint] != v) ++count[joint];
        last_vertex[joint] = v;
      }
    }
  }
  nlohmann::json joints = nlohmann::json::array();
  for (int k = 0; k < sk.size(); ++k) {
    if (count[k] == 0) continue;
    joints.push_back({{"joint", sk.names[k]}, {"determined", sum[k] / wsum[k]}, {"vertices", count[k]}});
  }
  j["joints"] = joints;
  return j;
}

nlohmann::json FitReportJson(const FitJobResult& r, const FitJobOptions& o, const LoadedExamples& in,
                             const ReportContext& c) {
  const ExampleSet& ex = in.examples;
  nlohmann::json report = ReportHeader("fit", c);
  report["output"] = c.output;
  report["options"] = OptionsJson(r, o, c);
  report["options"]["allow_external_uris"] = c.allow_external_uris;
  report["summary"] = SummaryJson(r, ex);
  report["normalization"] = kErmsNote;
  report["fitted"] = SetsJson(r.metrics.lbs, ex);
  if (r.has_baseline) report["baseline_input_weights"] = SetsJson(r.baseline, ex);
  if (o.choose_smoothness) {
    report["smoothness_curve"] = CurveJson(r.smoothness, "smoothness");
    report["smoothness_validation"] = r.smoothness.validation;
    report["smoothness_sample_vertices"] = r.smoothness.sample_vertices;
    report["smoothness_scored_vertices"] = r.smoothness.scored_vertices;
  }
  if (r.prior != PriorSource::kNone) report["prior"] = PriorJson(r, o);
  if (r.metrics.has_mwe) {
    report["fitted_mwe"] = SetsJson(r.metrics.mwe, ex);
    report["mwe"] = MweJson(r.mwe);
  }
  if (r.has_range_of_motion) {
    report["range_of_motion"] = RangeOfMotionJson(r.range_of_motion, o.range_of_motion, in.rig.skeleton);
  }
  report["timings_seconds"] = TimingsJson(r, c);
  if (c.wall_seconds > 0) report["wall_seconds"] = c.wall_seconds;
  nlohmann::json stages = {{"weights", StageJson(r.weights)}};
  stages["weights"]["timings_seconds"] = StageTimingsJson(r.weights);
  if (o.choose_smoothness) stages["choose_smoothness"] = StageJson(r.smoothness);
  if (!r.prior_strength.curve.empty()) stages["choose_prior_strength"] = StageJson(r.prior_strength);
  if (r.prior == PriorSource::kBound) stages["bind"] = StageJson(r.bind);
  if (r.with_helpers) {
    report["helpers"] = HelpersJson(r, c);
    stages["helpers"] = StageJson(r.helpers);
  }
  if (o.mwe) stages["mwe"] = StageJson(r.mwe);
  report["stages"] = stages;
  Warnings all = c.load_warnings;
  if (r.with_helpers) all.insert(all.end(), r.helpers.warnings.begin(), r.helpers.warnings.end());
  all.insert(all.end(), r.warnings.begin(), r.warnings.end());
  report["warnings"] = all;
  return report;
}

nlohmann::json EvalReportJson(const EvalJobResult& r, const EvalJobOptions& o, const LoadedExamples& in,
                              const ReportContext& c) {
  const ExampleSet& ex = in.examples;
  nlohmann::json report = ReportHeader("eval", c);
  report["rig"] = c.output;
  report["allow_external_uris"] = c.allow_external_uris;
  report["normalization"] = kErmsNote;
  report["fitted"] = SetsJson(r.metrics.lbs, ex);
  if (r.metrics.has_mwe) report["fitted_mwe"] = SetsJson(r.metrics.mwe, ex);
  if (r.has_baseline) report["baseline_input_weights"] = SetsJson(r.baseline, ex);
  Warnings warnings = c.load_warnings;
  if (r.has_range_of_motion) {
    report["range_of_motion"] = RangeOfMotionJson(r.range_of_motion, o.range_of_motion, in.rig.skeleton);
    warnings.insert(warnings.end(), r.range_of_motion.warnings.begin(), r.range_of_motion.warnings.end());
  }
  report["warnings"] = warnings;
  return report;
}

Eigen::Vector3d HeatmapColor(double t) {
  if (!(t >= 0)) t = 0;  // NaN too
  t = std::min(t, 1.0);
  static const Eigen::Vector3d stops[5] = {{0, 0, 1}, {0, 1, 1}, {0, 1, 0}, {1, 1, 0}, {1, 0, 0}};
  const double x = t * 4;
  const int i = std::min(3, static_cast<int>(x));
  const double f = x - i;
  return (1 - f) * stops[i] + f * stops[i + 1];
}

namespace {

// `asset` with skinned mesh `skinned_mesh` coloured (COLOR_0) by ramp(t[v]),
// described in asset.extras.skinfit.heatmap.
Status ColouredAsset(const GltfAsset& asset, int skinned_mesh, const Eigen::VectorXd& t, nlohmann::json description,
                     bool binary, std::string* bytes) {
  GltfAsset heat = asset;
  GltfSkinnedMesh& sm = heat.skinned_meshes[skinned_mesh];
  sm.vertex_colors.resize(3, t.size());
  for (int v = 0; v < t.size(); ++v) sm.vertex_colors.col(v) = HeatmapColor(t[v]);
  GltfWriteOptions options;
  options.extras = {{"heatmap", std::move(description)}};
  return WriteGltfToString(heat, binary, options, bytes, nullptr);
}

}  // namespace

Status MakeHeatmap(const GltfAsset& asset, int skinned_mesh, const SetMetrics& metrics, bool binary,
                   std::string* bytes) {
  const bool use_held = metrics.holdout.examples > 0;
  const Eigen::VectorXd& errors = use_held ? metrics.holdout.per_vertex_rmse : metrics.training.per_vertex_rmse;
  const double saturation = 0.01 * metrics.training.diagonal;
  return ColouredAsset(
      asset, skinned_mesh, errors / saturation,
      {{"quantity", use_held ? "per-vertex RMS error over the held-out examples"
                             : "per-vertex RMS error over the training examples"},
       {"colors", "COLOR_0 = ramp(error / saturation): 0 blue, 0.25 cyan, 0.5 green, 0.75 yellow, 1 red"},
       {"saturation", saturation},
       {"saturation_relative_to_diagonal", 0.01},
       {"max_error", errors.size() ? errors.maxCoeff() : 0.0}},
      binary, bytes);
}

Status MakeCoverageMap(const GltfAsset& asset, int skinned_mesh, const Eigen::VectorXf& determined, bool binary,
                       std::string* bytes) {
  const Eigen::VectorXd t = 1.0 - determined.cast<double>().array();
  return ColouredAsset(asset, skinned_mesh, t,
                       {{"quantity",
                         "per-vertex share of the weight directions the examples determine (the prior rule); "
                         "the rest follows the prior"},
                        {"colors",
                         "COLOR_0 = ramp(1 - determined): blue = determined by the examples, red = the "
                         "prior's"},
                        {"mean_determined", determined.size() ? static_cast<double>(determined.mean()) : 1.0}},
                       binary, bytes);
}

}  // namespace skinfit
