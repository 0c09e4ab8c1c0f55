#include "pipeline/decompose_options.h"

#include "io/gltf_writer.h"
#include "model/work_limits.h"
#include "solver/stage_summary.h"

namespace skinfit {
namespace {

using T = OptionType;

// The options both forms share: `k(o)` and `write(o)` are the form's K and
// weights' storage (generic lambdas, for const and mutable O alike).
template <typename O, typename K, typename W>
void AddShared(std::vector<JobOption<O>>* t, K k, W write) {
  t->push_back(MaxInfluencesOption<O>(k, "K, the most bones per vertex"));
  t->push_back(WeightsFormatOption<O>(write));
  t->back().report = [write](const O& o) { return nlohmann::json(WeightsFormatName(write(o))); };
  t->push_back({{"max_vertex_frames", "", T::kInteger, 1, static_cast<double>(kMaxVertexFramesCeiling), {},
                 "Refuse a sequence of more frames x vertices, before reading its frames (memory: "
                 "docs/reference.md, Limits)"},
                [](const O& o) { return std::to_string(o.max_vertex_frames); },
                [](const OptionValue& v, O* o) { o->max_vertex_frames = OptionInteger(v); }});
  t->push_back(ThreadsOption<O>([](auto& o) -> auto& { return o.threads; }));
}

std::vector<JobOption<DecomposeJobOptions>> FlatTable() {
  using O = DecomposeJobOptions;
  std::vector<JobOption<O>> t;
  t.push_back({{"bones", "", T::kCountOrAuto, 1, kMaxDecomposeBones, {},
                "N, the bones, or auto: chosen on held-out frames (bones double from 1 while the held-out error "
                "falls by 10% or more)"},
               [](const O& o) { return o.choose_bones ? std::string("auto") : std::to_string(o.solve.bones); },
               [](const OptionValue& v, O* o) {
                 o->choose_bones = v.IsWord("auto");
                 if (!o->choose_bones) o->solve.bones = static_cast<int>(OptionInteger(v));
               },
               [](const O& o) { return o.choose_bones ? nlohmann::json("auto") : nlohmann::json(o.solve.bones); }});
  t.push_back({{"max_bones", "", T::kInteger, 1, kMaxDecomposeBones, {},
                "With bones auto: the most bones tried"},
               [](const O& o) { return std::to_string(o.bone_grid.empty() ? 0 : o.bone_grid.back()); },
               [](const OptionValue& v, O* o) { o->bone_grid = BoneGridUpTo(static_cast<int>(OptionInteger(v))); }});
  t.push_back({{"max_iterations", "", T::kInteger, 1, 1000, {}, "Alternations of weights and transforms at most (a cap: the tolerance stops the solve first)"},
               [](const O& o) { return std::to_string(o.solve.max_iterations); },
               [](const OptionValue& v, O* o) { o->solve.max_iterations = static_cast<int>(OptionInteger(v)); },
               [](const O& o) { return nlohmann::json(o.solve.max_iterations); }});
  t.push_back({{"tolerance", "", T::kNumber, 0, 1e30, {},
                "Converged: stop when the watched error has not fallen by this fraction of its best for " +
                    std::to_string(DecomposeOptions().patience) + " iterations in a row"},
               [](const O& o) { return NumberText(o.solve.tolerance); },
               [](const OptionValue& v, O* o) { o->solve.tolerance = OptionNumber(v); },
               [](const O& o) { return nlohmann::json(o.solve.tolerance); }});
  t.push_back({{"sample_vertices", "", T::kInteger, 0, 100000000, {},
                "Converge first on every (V / N)-th vertex when the mesh has 2N or more (its bones then start all of "
                "them: fewer costly iterations); 0: every vertex from the start"},
               [](const O& o) { return std::to_string(o.solve.sample_vertices); },
               [](const OptionValue& v, O* o) { o->solve.sample_vertices = static_cast<int>(OptionInteger(v)); },
               [](const O& o) { return nlohmann::json(o.solve.sample_vertices); }});
  t.push_back({{"restarts", "", T::kInteger, 0, 1000, {},
                "When the error stops falling, restart the least useful bone at the worst residual this many times"},
               [](const O& o) { return std::to_string(o.solve.restarts); },
               [](const OptionValue& v, O* o) { o->solve.restarts = static_cast<int>(OptionInteger(v)); },
               [](const O& o) { return nlohmann::json(o.solve.restarts); }});
  t.push_back({{"smoothness", "", T::kNumber, 0, 1e30, {}, "The weight fit's smoothness (lambda_s, as fit's)"},
               [](const O& o) { return NumberText(o.solve.smoothness); },
               [](const OptionValue& v, O* o) { o->solve.smoothness = OptionNumber(v); },
               [](const O& o) { return nlohmann::json(o.solve.smoothness); }});
  t.push_back({{"anchor", "", T::kNumber, 0, 1e30, {},
                "How strongly bones first fit the vertices they carry most (halved every iteration; 0: off)"},
               [](const O& o) { return NumberText(o.solve.anchor); },
               [](const OptionValue& v, O* o) { o->solve.anchor = OptionNumber(v); },
               [](const O& o) { return nlohmann::json(o.solve.anchor); }});
  t.push_back({{"start", "", T::kChoice, 0, 0, {"split", "kmeans"}, "How the bones start"},
               [](const O& o) { return std::string(o.solve.start == DecomposeStart::kKMeans ? "kmeans" : "split"); },
               [](const OptionValue& v, O* o) {
                 o->solve.start = v.text == "kmeans" ? DecomposeStart::kKMeans : DecomposeStart::kSplit;
               },
               [](const O& o) { return nlohmann::json(o.solve.start == DecomposeStart::kKMeans ? "kmeans" : "split"); }});
  t.push_back({{"seed", "", T::kInteger, 0, 4294967295.0, {}, "The k-means start's seed"},
               [](const O& o) { return std::to_string(o.solve.seed); },
               [](const OptionValue& v, O* o) { o->solve.seed = static_cast<unsigned>(OptionInteger(v)); },
               [](const O& o) { return nlohmann::json(o.solve.seed); }});
  AddShared<O>(&t, [](auto& o) -> auto& { return o.solve.max_influences; }, [](auto& o) -> auto& { return o.write.weights_format; });
  return t;
}

std::vector<JobOption<DecomposeRigJobOptions>> RigTable() {
  using O = DecomposeRigJobOptions;
  std::vector<JobOption<O>> t;
  t.push_back({{"bones", "", T::kInteger, 0, kMaxHelpers, {},
                "The free helper bones found in what the skeleton leaves, at most"},
               [](const O& o) { return std::to_string(o.free_helpers); },
               [](const OptionValue& v, O* o) { o->free_helpers = static_cast<int>(OptionInteger(v)); }});
  AddShared<O>(&t, [](auto& o) -> auto& { return o.fit.weights.max_influences; },
               [](auto& o) -> auto& { return o.fit.write.weights_format; });
  return t;
}

}  // namespace

const OptionTable<DecomposeJobOptions>& DecomposeOptionTable() {
  static const OptionTable<DecomposeJobOptions> table(FlatTable());
  return table;
}

const OptionTable<DecomposeRigJobOptions>& DecomposeRigOptionTable() {
  static const OptionTable<DecomposeRigJobOptions> table(RigTable());
  return table;
}

}  // namespace skinfit
