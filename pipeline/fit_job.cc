#include "pipeline/fit_job.h"

#include <algorithm>
#include <chrono>
#include <new>
#include <sstream>

#include "io/assimp_reader.h"
#include "io/rig_reader.h"
#include "io/fbx_writer.h"
#include "io/helper_json.h"

namespace skinfit {

namespace {

// Holding the flagged joints when no prior strength clears the
// range-of-motion check (FinalWeightStage): at most kHoldRounds rounds, each
// kept only while it costs at most kHoldCost of what the fit gains over the
// prior on its training examples (in erms). A hold that costs more says the
// examples do settle those joints' weights: what the check flags is then the
// deformer's own departure from LBS in those turns, not missing motion.
constexpr int kHoldRounds = 3;
constexpr double kHoldCost = 0.1;

using Clock = std::chrono::steady_clock;

// The job's options as each stage takes them.
FitOptions WeightOptions(const FitJobOptions& o) {
  FitOptions w = o.weights;
  w.threads = o.threads;
  w.progress = o.progress;
  return w;
}

// Stage 2: the manifest's helpers joined to the rig, then fitted with the
// weights (and more placed when asked).
Status FitHelperStage(const LoadedExamples& in, const FitJobOptions& o, const FitOptions& weights, FitJobResult* r) {
  for (size_t i = 0; i < in.manifest.helpers.size(); ++i) {
    HelperBone h;
    Status s = HelperFromJson(in.manifest.helpers[i], r->fitted.skeleton,
                              in.manifest.path + ": helpers[" + std::to_string(i) + "]", &h);
    if (s.ok()) s = AddHelperJoint(&h, &r->fitted.skeleton);
    if (!s.ok()) return s;
    r->fitted.helpers.push_back(h);
  }
  r->with_helpers = o.auto_helpers > 0 || !r->fitted.helpers.empty();
  if (!r->with_helpers) return Status::Ok();
  HelperFitOptions ho = o.helpers;
  ho.weights = weights;
  ho.weights.progress = nullptr;
  ho.max_helpers = o.auto_helpers;
  ho.progress = o.progress;
  ho.final_weights = false;  // stage 3 fits the final weights
  const std::vector<int> training = in.examples.TrainingIndices();
  return o.auto_helpers > 0 ? FitHelpersAuto(&r->fitted, in.examples, training, ho, &r->helpers)
                            : FitWeightsAndHelpers(&r->fitted, in.examples, training, ho, &r->helpers);
}

// Stage 5: the fitted asset (the input glTF with the new skin, or a new glTF
// for a BVH + OBJ rig), in memory.
Status WriteStage(const LoadedExamples& in, const FitJobOptions& o, FitJobResult* r) {
  if (in.asset) {
    r->asset = *in.asset;
    r->skinned_mesh = in.skinned_mesh;
    GltfSkinnedMesh& sm = r->asset.skinned_meshes[in.skinned_mesh];
    sm.rig.skeleton = r->fitted.skeleton;  // with any helper joints (new nodes)
    sm.rig.helpers = r->fitted.helpers;
    sm.rig.weights = r->fitted.weights;
    sm.rig.mwe = r->fitted.mwe;
    sm.rig.mesh.positions = r->fitted.mesh.positions;
  } else {
    Status s = MakeGltfAsset(r->fitted, &r->asset);
    if (!s.ok()) return s;
    r->skinned_mesh = 0;
  }
  Status s = WriteGltfToString(r->asset, o.binary, o.write, &r->gltf, &r->warnings);
  if (s.ok() && o.fbx) s = GltfBytesToFbx(r->gltf, r->skinned_mesh, &r->fbx, &r->warnings);
  return s;  // the FBX writer names itself ("FBX output: ...")
}

// The rig the written file holds, on the fitted mesh's vertices: the glTF
// parsed, or the FBX read by the FBX reader (its mesh is the DCC's vertices
// and their split copies, Mesh::source_vertex; each fitted vertex takes a
// read-back vertex of its DCC vertex: a DCC vertex's copies share their
// position and weights).
Status WrittenRig(const FitJobOptions& o, FitJobResult* r, Rig* out) {
  GltfAsset written;
  if (!o.fbx) {
    Status s = ParseGltf(r->gltf, "the fitted glTF", ".", &written, nullptr, ExternalUris::kAllow);  // our own output
    if (!s.ok()) return Status::FitFailed("the written glTF does not read back: " + s.message());
    *out = written.skinned_meshes[r->skinned_mesh].rig;
    return Status::Ok();
  }
  std::string bytes = r->fbx;
  Status s = ParseAssimp(&bytes, "the written FBX", true, &written, nullptr, true);
  if (!s.ok()) return Status::FitFailed("the written FBX does not read back: " + s.message());
  if (written.skinned_meshes.size() != 1) return Status::FitFailed("the written FBX does not read back as one skinned mesh");
  const Rig& back = written.skinned_meshes[0].rig;
  const Mesh& mesh = r->fitted.mesh;
  std::vector<int> of_source(std::max(mesh.source_count(), mesh.vertex_count()), -1);
  for (int b = back.mesh.vertex_count() - 1; b >= 0; --b) {
    const int dcc = back.mesh.source_vertex.empty() ? b : back.mesh.source_vertex[b];
    if (dcc < static_cast<int>(of_source.size())) of_source[dcc] = b;
  }
  *out = back;
  out->mesh.positions.resize(3, mesh.vertex_count());
  out->weights.joints.resize(back.weights.joints.rows(), mesh.vertex_count());
  out->weights.weights.resize(back.weights.weights.rows(), mesh.vertex_count());
  const double tolerance = 1e-5 * std::max(1.0, mesh.positions.cwiseAbs().maxCoeff());
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    const int b = of_source[mesh.source_vertex.empty() ? v : mesh.source_vertex[v]];
    if (b < 0 || !((back.mesh.positions.col(b) - mesh.positions.col(v)).norm() <= tolerance)) {
      return Status::FitFailed("the written FBX does not read back vertex for vertex (vertex " + std::to_string(v) +
                               ")");
    }
    out->mesh.positions.col(v) = back.mesh.positions.col(b);
    out->weights.joints.col(v) = back.weights.joints.col(b);
    out->weights.weights.col(v) = back.weights.weights.col(b);
  }
  return Status::Ok();
}

// The rig as the written file holds it (float weights, bind matrices and
// positions), on the fitted rig's joints: the file may leave out structural
// joints (BVH End Sites), so joints map by name.
Status ReadBackStage(const FitJobOptions& o, FitJobResult* r) {
  Rig back;
  Status s = WrittenRig(o, r, &back);
  if (!s.ok()) return s;
  Rig& stored = r->stored;
  stored = r->fitted;
  stored.mesh.positions = back.mesh.positions;
  const std::vector<int> to_rig = JointsByName(back.skeleton, stored.skeleton);
  for (int j = 0; j < back.skeleton.size(); ++j) {
    const int rj = to_rig[j];
    if (rj < 0) return Status::FitFailed("the written file has a joint the rig lacks: " + back.skeleton.names[j]);
    stored.skeleton.inverse_bind[rj] = back.skeleton.inverse_bind[j];
    stored.skeleton.rest[rj] = back.skeleton.rest[j];
  }
  stored.weights = back.weights;
  RemapJoints(to_rig, &stored.weights.joints);
  stored.mwe = back.mwe;
  RemapJoints(to_rig, &stored.mwe.joints);
  return Status::Ok();
}

// The examples posed as `skinfit eval` of the written file poses them: a
// joint an example leaves at the fitted rig's rest (no clip moves it, as a
// structural ancestor) takes the file's rest as read back, which an FBX holds
// to float precision only.
ExampleSet PosedAsWritten(const ExampleSet& ex, const Skeleton& fitted, const Skeleton& stored) {
  ExampleSet out = ex;
  for (Example& e : out.examples) {
    for (int j = 0; j < fitted.size() && j < static_cast<int>(e.pose.local.size()); ++j) {
      const Trs& p = e.pose.local[j];
      const Trs& rest = fitted.rest[j];
      if (p.translation == rest.translation && p.rotation.coeffs() == rest.rotation.coeffs() &&
          p.scale == rest.scale) {
        e.pose.local[j] = stored.rest[j];
      }
    }
  }
  return out;
}

// Stage 3: the final weights (the helpers fixed, when there are any), with
// the prior strength the range of motion vouches for when it was chosen
// (FitJobOptions::vouch_prior_strength). When no strength of the grid clears
// the check, the joints it flagged are held (FitOptions::held_joints) at the
// chosen strength, up to kHoldRounds times, each round adding the joints the
// last one still flagged. The prior is the input (or bound) weights, not the
// helper stage's fitted ones.
Status FinalWeightStage(const Rig& prior, const ExampleSet& ex, const std::vector<int>& training,
                        const FitJobOptions& o, const FitOptions& weights, FitJobResult* r, SkinWeights* w,
                        Eigen::Matrix3Xd* rest) {
  Rig final_input = r->fitted;
  final_input.weights = prior.weights;
  // A bound prior is a guess from the geometry, not a rig to stay near: the
  // range of motion vouches against input weights only.
  const bool vouch = o.vouch_prior_strength && r->prior == PriorSource::kInputWeights &&
                     r->prior_strength_used > 0 && !r->prior_strength.allowed.empty();
  if (!vouch) return FitWeights(final_input, ex, training, weights, w, rest, &r->weights);
  std::vector<double> strengths = r->prior_strength.allowed;
  for (const OptionPoint& x : r->prior_strength.curve)
    if (x.value > strengths.back()) strengths.push_back(x.value);
  struct Try {
    SkinWeights w;
    Eigen::Matrix3Xd rest;
    FitSummary summary;
  };
  std::vector<Try> tries;
  std::vector<FitJobResult::StrengthCheck>& checks = r->prior_strength_checks;
  auto fit_and_check = [&](double strength, const std::vector<std::string>& held) {
    FitOptions wi = weights;
    wi.prior_strength = strength;
    wi.held_joints = held;
    Try t;
    Status s = FitWeights(final_input, ex, training, wi, &t.w, &t.rest, &t.summary);
    if (!s.ok()) {
      r->weights = std::move(t.summary);  // how far it got
      return s;
    }
    Rig trial = r->fitted;
    trial.weights = t.w;
    trial.mesh.positions = t.rest;
    RangeOfMotionOptions ro = o.range_of_motion;
    ro.threads = o.threads;
    ro.random_poses = 0;  // the rule reads the joints' own turns
    RangeOfMotionReport rom;
    s = CheckRangeOfMotion(trial, prior, ex, ro, &rom);
    if (!s.ok()) return s.WithPrefix("checking the prior strength's range of motion");
    SetMetrics metrics;
    s = EvaluateSets(trial, ex, Deformer::kLbs, o.threads, &metrics);
    if (!s.ok()) return s.WithPrefix("evaluating the prior strength's fit");
    FitJobResult::StrengthCheck check;
    check.strength = strength;
    check.held = held;
    check.training_erms = metrics.training.erms;  // the choice reads nothing held out
    for (const JointMotionCheck& c : rom.joints)
      if (c.flagged) check.flagged.push_back(prior.skeleton.names[c.joint]);
    checks.push_back(check);
    tries.push_back(std::move(t));
    return Status::Ok();
  };
  for (double strength : strengths) {
    Status s = fit_and_check(strength, {});
    if (!s.ok()) return s;
    if (checks.back().flagged.empty()) break;
  }
  // The first vouched strength; if none, the one that leaves the fewest
  // joints flagged: the validation's choice when it is among them (the
  // strength does not change what departs, so it cannot cure it), else the
  // strongest of them.
  size_t pick = checks.size() - 1;
  bool vouched = checks.back().flagged.empty();
  if (!vouched) {
    size_t fewest = checks[0].flagged.size();
    for (const auto& c : checks) fewest = std::min(fewest, c.flagged.size());
    for (size_t i = 0; i < checks.size(); ++i)
      if (checks[i].flagged.size() == fewest) pick = i;
    for (size_t i = 0; i < checks.size(); ++i)
      if (checks[i].flagged.size() == fewest && checks[i].strength == r->prior_strength.value) pick = i;
    // Then the flagged joints held, while that flags fewer and costs little.
    SetMetrics at_prior;
    Status s = EvaluateSets(prior, ex, Deformer::kLbs, o.threads, &at_prior);
    if (!s.ok()) return s.WithPrefix("evaluating the prior");
    const size_t unheld = pick;
    const double gain = std::max(0.0, at_prior.training.erms - checks[unheld].training_erms);
    std::vector<std::string> held;
    for (int round = 0; round < kHoldRounds && !vouched; ++round) {
      const size_t last = round == 0 ? pick : checks.size() - 1;
      const size_t before = held.size();
      for (const std::string& j : checks[last].flagged)
        if (std::find(held.begin(), held.end(), j) == held.end()) held.push_back(j);
      if (held.size() == before) break;  // the same fit again
      s = fit_and_check(checks[pick].strength, held);
      if (!s.ok()) return s;
      if (checks.back().flagged.size() >= checks[pick].flagged.size()) break;
      if (checks.back().training_erms - checks[unheld].training_erms > kHoldCost * gain) break;
      pick = checks.size() - 1;
      vouched = checks[pick].flagged.empty();
    }
  }
  *w = std::move(tries[pick].w);
  *rest = std::move(tries[pick].rest);
  r->weights = std::move(tries[pick].summary);
  r->prior_strength_used = checks[pick].strength;
  r->prior_held_joints = checks[pick].held;
  if (vouched) {
    r->prior_strength_rule = !checks[pick].held.empty() ? "range of motion, flagged joints held"
                             : checks[pick].strength > r->prior_strength.allowed.back()
                                 ? "range of motion, beyond the validation"
                                 : "range of motion";
    return Status::Ok();
  }
  r->prior_strength_rule = checks[pick].held.empty() ? "fewest joints flagged (nothing vouched)"
                                                     : "fewest joints flagged, flagged joints held (nothing vouched)";
  const std::vector<std::string>& joints = checks[pick].flagged;
  std::string list;
  for (size_t i = 0; i < joints.size() && i < 12; ++i) list += (i ? ", " : "") + joints[i];
  if (joints.size() > 12) list += ", ...";
  r->warnings.push_back("no prior strength of the grid keeps the fit within " +
                        NumberText(100 * o.range_of_motion.warn_relative) + "% of the diagonal of the prior where " +
                        std::to_string(joints.size()) + " joints that the training examples turn less than " +
                        NumberText(o.range_of_motion.angle_degrees) + " degrees are turned that far (" + list +
                        "); strength " + NumberText(checks[pick].strength) +
                        " flags the fewest: examples that turn those joints would settle their weights");
  return Status::Ok();
}

// The joint and helper budget (model/work_limits.h), before any work.
Status CheckWorkLimits(const LoadedExamples& in, const FitJobOptions& o) {
  const std::string where = in.manifest.path.empty() ? std::string("the rig") : in.manifest.path;
  const size_t listed = in.manifest.helpers.size();
  if (listed > static_cast<size_t>(kMaxHelpers)) {
    return Status::BadInput(where + ": " + std::to_string(listed) + " helpers; a fit takes at most " +
                            std::to_string(kMaxHelpers));
  }
  const long long joints = static_cast<long long>(in.rig.skeleton.size()) + static_cast<long long>(listed) +
                           o.auto_helpers;
  if (joints > o.max_joints) {
    return Status::BadInput(where + ": the fit would have " + std::to_string(joints) + " joints (" +
                            std::to_string(in.rig.skeleton.size()) + " in the rig, " + std::to_string(listed) +
                            " listed helpers, up to " + std::to_string(o.auto_helpers) +
                            " placed ones); the limit is " + std::to_string(o.max_joints) +
                            " (--max-joints raises it, up to " + std::to_string(kMaxJointsCeiling) +
                            "; the weight fit's memory grows with the square of the joint count: about 550 MB at "
                            "1000 joints)");
  }
  return Status::Ok();
}

Status RunStages(const LoadedExamples& in, const FitJobOptions& o, FitJobResult* r) {
  std::string error;
  if (!o.IsValid(&error)) return Status::BadInput("fit options: " + error);
  Status valid = in.Validate();
  if (valid.ok()) valid = CheckWorkLimits(in, o);
  if (!valid.ok()) return valid;
  const ExampleSet& ex = in.examples;
  const std::vector<int> training = ex.TrainingIndices();
  FitOptions weights = WeightOptions(o);
  // 0. The prior: the input weights, or bound ones when the rig has none.
  Rig prior = in.rig;
  const bool prior_rule = weights.prior_strength > 0 && weights.prior_threshold > 0;
  if (prior.has_weights()) {
    r->prior = PriorSource::kInputWeights;
  } else if (o.bind_prior && prior_rule) {
    auto t_bind = Clock::now();
    BindOptions bo = o.bind;
    bo.max_influences = weights.max_influences;
    Status s = BindWeights(prior, bo, &prior.weights, &r->bind);
    r->timings.emplace_back("bind", SecondsSince(t_bind));
    if (!s.ok()) return s.WithPrefix("binding the prior");
    r->prior = PriorSource::kBound;
  }
  if (r->prior != PriorSource::kNone) r->prior_weights = prior.weights;
  // 1. Smoothness, then the prior's strength (with that smoothness).
  if (o.choose_smoothness) {
    Status s = ChooseSmoothness(prior, ex, training, weights, o.smoothness_grid, &r->smoothness, o.choice_sample);
    r->timings.emplace_back("choose smoothness", r->smoothness.TotalSeconds());
    if (!s.ok()) return s;
    weights.smoothness = r->smoothness.value;
  }
  r->smoothness_used = weights.smoothness;
  if (o.choose_prior_strength && prior_rule && prior.has_weights()) {
    // A bound prior is a guess from the geometry alone, not an artist's
    // intent: the examples may overrule it entirely (strength 0) if the
    // validation says so.
    std::vector<double> grid = o.prior_strength_grid;
    if (r->prior == PriorSource::kBound && grid.front() > 0) grid.insert(grid.begin(), 0.0);
    Status s = ChoosePriorStrength(prior, ex, training, weights, grid, &r->prior_strength, o.choice_sample);
    r->timings.emplace_back("choose prior strength", r->prior_strength.TotalSeconds());
    if (!s.ok()) return s;
    weights.prior_strength = r->prior_strength.value;
    if (r->prior == PriorSource::kBound && weights.prior_strength == 0) {
      r->warnings.push_back(
          "validation chose to let the examples overrule the bound prior (prior strength 0): where they do not turn "
          "a joint, its weights follow nothing; check with --rom, or keep the bound weights there with "
          "--prior-strength 1e-3");
    }
  }
  r->prior_strength_used = prior.has_weights() && prior_rule ? weights.prior_strength : 0;
  if (r->prior_strength_used > 0) r->prior_strength_rule = r->prior_strength.curve.empty() ? "given" : "validation";
  // 2. Helpers.
  r->fitted = prior;
  auto t = Clock::now();
  Status s = FitHelperStage(in, o, weights, r);
  if (r->with_helpers) r->timings.emplace_back("helpers", SecondsSince(t));
  if (!s.ok()) return s;
  // 3. The final weights (with the helpers fixed, when there are any).
  t = Clock::now();
  SkinWeights w;
  Eigen::Matrix3Xd rest;
  s = FinalWeightStage(prior, ex, training, o, weights, r, &w, &rest);
  r->timings.emplace_back("weights", SecondsSince(t));
  r->warnings.insert(r->warnings.end(), r->weights.warnings.begin(), r->weights.warnings.end());
  if (!s.ok()) return s;
  r->fitted.weights = std::move(w);
  r->fitted.mesh.positions = std::move(rest);
  // 4. Multi-weight enveloping.
  if (o.mwe) {
    MweFitOptions mo = o.mwe_options;
    mo.threads = o.threads;
    mo.progress = o.progress;
    s = FitMwe(r->fitted, ex, training, mo, &r->fitted.mwe, &r->mwe);
    r->timings.emplace_back("mwe", r->mwe.TotalSeconds());
    if (!s.ok()) return s;
  }
  // 5. Write and read back.
  t = Clock::now();
  s = WriteStage(in, o, r);
  if (s.ok()) s = ReadBackStage(o, r);
  r->timings.emplace_back("write", SecondsSince(t));
  if (!s.ok()) return s;
  // 6. Evaluate what was written, and the input weights.
  t = Clock::now();
  s = EvaluateRig(r->stored, o.fbx ? PosedAsWritten(ex, r->fitted.skeleton, r->stored.skeleton) : ex, o.threads,
                  &r->metrics);
  r->has_baseline = s.ok() && prior.has_weights();
  if (r->has_baseline) s = EvaluateSets(prior, ex, Deformer::kLbs, o.threads, &r->baseline);
  r->timings.emplace_back("evaluate", SecondsSince(t));
  // 7. The range of motion, against the prior.
  if (s.ok() && o.check_range_of_motion && prior.has_weights()) {
    t = Clock::now();
    RangeOfMotionOptions ro = o.range_of_motion;
    ro.threads = o.threads;
    s = CheckRangeOfMotion(r->stored, prior, ex, ro, &r->range_of_motion);
    r->has_range_of_motion = s.ok();
    r->warnings.insert(r->warnings.end(), r->range_of_motion.warnings.begin(), r->range_of_motion.warnings.end());
    r->timings.emplace_back("range of motion", SecondsSince(t));
  }
  return s;
}

}  // namespace

const char* PriorSourceName(PriorSource source) {
  switch (source) {
    case PriorSource::kInputWeights:
      return "input weights";
    case PriorSource::kBound:
      return "bind";
    case PriorSource::kNone:
      break;
  }
  return "";
}

bool FitJobOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!weights.IsValid(error)) return false;
  // The fields the job sets in its stages' options must be left alone there:
  // a value set in both places would be silently lost.
  if (weights.threads != 0) return fail("weights.threads is set by the job: set threads instead");
  if (weights.progress) return fail("weights.progress is set by the job: set progress instead");
  if (helpers.progress) return fail("helpers.progress is set by the job: set progress instead");
  if (helpers.max_helpers != HelperFitOptions().max_helpers) {
    return fail("helpers.max_helpers is set by the job: set auto_helpers instead");
  }
  if (mwe_options.threads != 0 || mwe_options.progress) {
    return fail("mwe_options.threads and .progress are set by the job: set threads and progress instead");
  }
  if (range_of_motion.threads != 0) return fail("range_of_motion.threads is set by the job: set threads instead");
  if (bind.max_influences != BindOptions().max_influences) {
    return fail("bind.max_influences is set by the job (the fit's K): set weights.max_influences instead");
  }
  if (threads < 0 || threads > kMaxThreads) {
    return fail("threads must be from 0 (all cores) to " + std::to_string(kMaxThreads) + ", got " +
                std::to_string(threads));
  }
  if (auto_helpers < 0 || auto_helpers > kMaxHelpers) {
    return fail("auto_helpers must be from 0 to " + std::to_string(kMaxHelpers) + ", got " +
                std::to_string(auto_helpers));
  }
  if (max_joints < 1 || max_joints > kMaxJointsCeiling) {
    return fail("max_joints must be from 1 to " + std::to_string(kMaxJointsCeiling) + ", got " +
                std::to_string(max_joints));
  }
  if (choose_smoothness && smoothness_grid.empty()) return fail("smoothness_grid must not be empty");
  if (choice_sample < -1 || choice_sample > kMaxChoiceSampleOption) {
    return fail("choice_sample must be from -1 (every vertex) to " + std::to_string(kMaxChoiceSampleOption) +
                ", got " + std::to_string(choice_sample));
  }
  if (choose_prior_strength && prior_strength_grid.empty()) return fail("prior_strength_grid must not be empty");
  if (smoothness_grid.size() > static_cast<size_t>(kMaxGridValues)) {
    return fail("smoothness_grid has " + std::to_string(smoothness_grid.size()) + " values; at most " +
                std::to_string(kMaxGridValues));
  }
  // The grid shares its first pass (FitWeightsForPriorStrengths), which
  // carries at most kMaxSharedPriorStrengths: a bound prior's 0 is put in
  // front.
  constexpr size_t kMaxPriorGrid = kMaxSharedPriorStrengths - 1;
  if (prior_strength_grid.size() > kMaxPriorGrid) {
    return fail("prior_strength_grid has " + std::to_string(prior_strength_grid.size()) + " values; at most " +
                std::to_string(kMaxPriorGrid));
  }
  if (bind_prior && !bind.IsValid(error)) return false;
  HelperFitOptions h = helpers;
  h.weights = weights;
  h.max_helpers = auto_helpers;
  if (!h.IsValid(error)) return false;
  if (mwe && !mwe_options.IsValid(error)) return false;
  if (check_range_of_motion && !range_of_motion.IsValid(error)) return false;
  return true;
}

std::string FitJobResult::BriefReport() const {
  std::ostringstream ss;
  ss << BriefCommon("fit");
  if (!smoothness.curve.empty()) {
    ss << "  smoothness " << smoothness.value << " (validation: " << smoothness.validation << ")\n";
  }
  if (prior != PriorSource::kNone) {
    ss << "  prior: " << PriorSourceName(prior) << ", strength " << prior_strength_used;
    if (!prior_strength_rule.empty()) ss << " (decided by: " << prior_strength_rule << ")";
    ss << "\n";
  }
  if (prior == PriorSource::kBound) ss << bind.BriefReport();
  if (!prior_strength.curve.empty()) {
    ss << "  prior strength " << prior_strength.value << " (validation: " << prior_strength.validation << ")\n";
  }
  if (with_helpers) ss << helpers.BriefReport();
  ss << weights.BriefReport();
  if (!mwe.validation.empty()) ss << mwe.BriefReport();
  return ss.str();
}

Status RunFitJob(const LoadedExamples& input, const FitJobOptions& options, FitJobResult* result) {
  *result = FitJobResult();
  // An allocation that fails anywhere ends this job, not the process: the
  // stage is the last one the progress callback heard of.
  std::string stage = "setting up";
  FitJobOptions o = options;
  o.progress = [&stage, &options](const std::string& name, double fraction) {
    stage = name;
    return options.progress ? options.progress(name, fraction) : true;
  };
  Status s;
  try {
    s = RunStages(input, o, result);
  } catch (const std::bad_alloc&) {
    const std::string last = stage;
    *result = FitJobResult();
    s = Status::FitFailed("out of memory in the stage '" + last + "' (" + std::to_string(input.rig.skeleton.size()) +
                          " joints, " + std::to_string(input.rig.mesh.vertex_count()) + " vertices, " +
                          std::to_string(input.examples.size()) + " examples)");
  }
  result->Close(s);
  return s;
}

bool EvalJobOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (threads < 0 || threads > kMaxThreads) {
    return fail("threads must be from 0 (all cores) to " + std::to_string(kMaxThreads) + ", got " +
                std::to_string(threads));
  }
  if (range_of_motion.threads != 0) return fail("range_of_motion.threads is set by the job: set threads instead");
  if (check_range_of_motion && !range_of_motion.IsValid(error)) return false;
  return true;
}

std::string EvalJobResult::BriefReport() const {
  std::ostringstream ss;
  auto row = [&](const char* label, const SetMetrics& m) {
    ss << "  " << label << ": training erms " << m.training.erms << ", held-out erms " << m.holdout.erms << "\n";
  };
  ss << "eval\n";
  row("rig", metrics.lbs);
  if (metrics.has_mwe) row("rig as MWE", metrics.mwe);
  if (has_baseline) row("baseline", baseline);
  if (has_range_of_motion) ss << "  range of motion: " << range_of_motion.warnings.size() << " joints flagged\n";
  for (const std::string& w : warnings) ss << "  warning: " << w << "\n";
  return ss.str();
}

Status RunEvalJob(const LoadedExamples& in, const EvalJobOptions& options, EvalJobResult* result) {
  *result = EvalJobResult();
  std::string error;
  if (!options.IsValid(&error)) return Status::BadInput("eval options: " + error);
  Status s = in.Validate();
  if (!s.ok()) return s;
  if (!in.rig.has_weights()) return Status::BadInput("the rig has no skin weights to evaluate");
  s = EvaluateRig(in.rig, in.examples, options.threads, &result->metrics);
  if (!s.ok() || in.manifest.rig_gltf.empty()) return s;
  // Baseline: the manifest's own rig, when it is a glTF with weights and the
  // same joints by name, or those of the fitted rig without its helper
  // joints. Its weights move onto the fitted rig's skeleton (the poses are
  // the fitted rig's), where they give the helpers nothing.
  GltfAsset original;
  if (!ReadRigAsset(in.manifest.Resolve(in.manifest.rig_gltf), &original, nullptr).ok()) return Status::Ok();
  const Skeleton& fitted_sk = in.rig.skeleton;
  auto on_fitted_skeleton = [&](const Rig& base, Rig* out) {
    const std::vector<int> to_fitted = JointsByName(base.skeleton, fitted_sk);
    std::vector<char> matched(fitted_sk.size(), 0);
    for (int j = 0; j < base.skeleton.size(); ++j) {
      if (to_fitted[j] < 0) return false;
      matched[to_fitted[j]] = 1;
    }
    for (int j = 0; j < fitted_sk.size(); ++j) {
      bool helper = false;
      for (const HelperBone& h : in.rig.helpers) helper = helper || h.helper_joint == j;
      if (!matched[j] && !helper) return false;
    }
    *out = in.rig;
    out->mwe = MweWeights();
    out->mesh.positions = base.mesh.positions;
    out->weights = base.weights;
    RemapJoints(to_fitted, &out->weights.joints);
    return true;
  };
  // The manifest's mesh, chosen by the manifest's rule (a name or an index).
  int chosen = -1;
  if (!ChooseSkinnedMesh(original, in.manifest.mesh, in.manifest.rig_gltf, &chosen).ok()) return s;
  {
    const GltfSkinnedMesh& sm = original.skinned_meshes[chosen];
    Rig base;
    if (sm.rig.has_weights() && sm.rig.mesh.vertex_count() == in.rig.mesh.vertex_count() &&
        on_fitted_skeleton(sm.rig, &base)) {
      result->has_baseline = EvaluateSets(base, in.examples, Deformer::kLbs, options.threads, &result->baseline).ok();
      if (result->has_baseline) result->baseline_weights = base.weights;
      if (result->has_baseline && options.check_range_of_motion) {
        RangeOfMotionOptions ro = options.range_of_motion;
        ro.threads = options.threads;
        s = CheckRangeOfMotion(in.rig, base, in.examples, ro, &result->range_of_motion);
        result->has_range_of_motion = s.ok();
        if (s.ok()) result->warnings = result->range_of_motion.warnings;
      }
    }
  }
  return s;
}

}  // namespace skinfit
