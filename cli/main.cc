// skinfit: fits skins from examples. See README.md and `skinfit --help`.
#include <CLI/CLI.hpp>
#include <cctype>
#include <functional>
#include <iostream>
#include <memory>
#include <vector>

#include "cli/commands.h"
#include "io/atomic_file.h"
#include "pipeline/bind_job.h"
#include "pipeline/rig_job.h"
#include "pipeline/decompose_options.h"
#include "pipeline/version.h"

namespace {

void AddCommon(CLI::App* cmd, skinfit::CommonFlags* common) {
  cmd->add_flag("-q,--quiet", common->quiet, "No warnings or progress on stderr");
  cmd->add_flag("-v,--verbose", common->verbose, "More detail on stderr");
  cmd->add_flag("--allow-external-uris", common->allow_external_uris,
                "Let glTF files read buffers and images outside their own folder (trusted assets only)");
  cmd->add_option("--max-input-mb", common->max_input_mb,
                  "Refuse text inputs (OBJ, BVH, JSON, .gltf) larger than this many MiB (default 512)");
}

// A flag of a job's option table (pipeline/option_table.h) and its help.
struct FlagRow {
  const skinfit::OptionSpec* spec;
  std::string help;
};

// The rows' flags: each one given is collected, as written, into *values
// (in the order given), for the table to check and set after parsing.
void AddOptionFlags(CLI::App* cmd, const std::vector<FlagRow>& rows, skinfit::OptionValues* values) {
  for (const FlagRow& row : rows) {
    const skinfit::OptionSpec& o = *row.spec;
    const std::string names = o.alias.size() == 1 ? o.LongFlag() + ",-" + o.alias : o.LongFlag();
    if (o.type == skinfit::OptionType::kFlag) {
      cmd->add_flag_callback(
          names, [values, key = o.name]() { values->emplace_back(key, skinfit::OptionValue::Bool(true)); }, row.help);
    } else {
      cmd->add_option_function<std::string>(
          names,
          [values, key = o.name](const std::string& text) {
            values->emplace_back(key, skinfit::OptionValue::CommandLine(text));
          },
          row.help);
    }
  }
}

// A table's options, each with its help and default.
template <typename O>
std::vector<FlagRow> TableRows(const skinfit::OptionTable<O>& table) {
  std::vector<FlagRow> rows;
  for (const auto& o : table.options()) rows.push_back({&o, o.HelpWithDefault()});
  return rows;
}

// `skinfit inspect`: its flags into *inspect.
CLI::App* AddInspect(CLI::App* app, skinfit::InspectArgs& inspect) {
  CLI::App* inspect_cmd = app->add_subcommand("inspect", "Summarize a glTF, BVH or OBJ file");
  inspect_cmd->add_option("file", inspect.file, "The file (.gltf, .glb, .fbx, .dae, .bvh, .obj)")->required();
  inspect_cmd->add_flag("--json", inspect.json, "Print the summary as JSON");
  AddCommon(inspect_cmd, &inspect.common);
  return inspect_cmd;
}

// `skinfit pose`: its flags into *pose.
CLI::App* AddPose(CLI::App* app, skinfit::PoseArgs& pose) {
  CLI::App* pose_cmd = app->add_subcommand(
      "pose", "Evaluate a rig at given times (glTF: skinned world positions; BVH: joint world positions)");
  pose_cmd->add_option("--rig", pose.rig, "The rig (.gltf, .glb, .fbx, .dae or .bvh)")->required();
  pose_cmd->add_option("--clip", pose.clip, "Animation name or index (glTF; default the first, 'none' for rest)");
  pose_cmd->add_option("--times", pose.times, "Comma-separated times in seconds (glTF; default the clip's key times)");
  pose_cmd->add_option("--frames", pose.frames, "Frames FIRST:LAST[:STEP], 0-based and inclusive (BVH; default all)");
  pose_cmd->add_option("--mesh", pose.mesh, "Skinned mesh node name or index (default all)");
  pose_cmd->add_option("--deform", pose.deform, "lbs, dqs or mwe (default lbs)");
  pose_cmd->add_option("--out", pose.out, "OUT.json (reference layout) or OUT.obj (one time)")->required();
  AddCommon(pose_cmd, &pose.common);
  return pose_cmd;
}

// `skinfit synth`: its flags into *synth.
CLI::App* AddSynth(CLI::App* app, skinfit::SynthArgs& synth) {
  CLI::App* synth_cmd = app->add_subcommand("synth", "Make an example set with a known answer from a skinned glTF");
  synth_cmd->add_option("--rig", synth.rig, "A skinned glTF; its weights are the known answer")->required();
  synth_cmd->add_option("--mesh", synth.mesh, "Skinned mesh node name or index (when there are several)");
  AddOptionFlags(synth_cmd, TableRows(skinfit::SynthOptionTable()), &synth.options);
  synth_cmd->add_option("--out", synth.out, "A new or empty folder: manifest.json, targets/, truth_weights.json")
      ->required();
  AddCommon(synth_cmd, &synth.common);
  return synth_cmd;
}

// `skinfit fit`: its flags into *fit.
CLI::App* AddFit(CLI::App* app, skinfit::FitArgs& fit) {
  CLI::App* fit_cmd = app->add_subcommand("fit", "Fit skinning weights to the examples of a manifest");
  fit_cmd->add_option("manifest", fit.manifest, "The examples manifest (JSON)")->required();
  fit_cmd->add_option("--out", fit.outputs.out, "The fitted rig (.glb, .gltf or .fbx)")->required();
  fit_cmd->add_option("--report", fit.outputs.report, "Write the report (JSON) here");
  fit_cmd->add_option("--heatmap", fit.outputs.heatmap, "Write the per-vertex held-out error as COLOR_0 here (.glb)");
  fit_cmd->add_option("--coverage-map", fit.outputs.coverage_map,
                      "Write where the examples determined the weights (blue) and where the prior held (red) as "
                      "COLOR_0 here (.glb)");
  fit_cmd->add_option("--html", fit.outputs.html,
                      "Write the report as one self-contained web page here (.html): the rig in 3D coloured by its "
                      "error, every example with its target, the curves and the numbers");
  fit_cmd->add_flag("--html-embed-rig", fit.outputs.html_embed_rig,
                    "Embed the fitted glTF in the page (a download link) instead of linking to --out");
  // The fit's options, from its table (pipeline/fit_options.h).
  AddOptionFlags(fit_cmd, TableRows(skinfit::FitOptionTable()), &fit.options);
  AddCommon(fit_cmd, &fit.common);
  return fit_cmd;
}

// `skinfit eval`: its flags into *eval.
CLI::App* AddEval(CLI::App* app, skinfit::EvalArgs& eval) {
  CLI::App* eval_cmd = app->add_subcommand("eval", "Evaluate a fitted rig on the examples of a manifest");
  eval_cmd->add_option("manifest", eval.manifest, "The examples manifest (JSON)")->required();
  eval_cmd->add_option("--rig", eval.rig, "The fitted rig (.glb, .gltf, .fbx or .dae)")->required();
  eval_cmd->add_option("--report", eval.outputs.report, "Write the report (JSON) here");
  eval_cmd->add_option("--heatmap", eval.outputs.heatmap, "Write the per-vertex held-out error as COLOR_0 here (.glb)");
  eval_cmd->add_option("--html", eval.outputs.html,
                       "Write the evaluation as one self-contained web page here (.html): the rig in 3D coloured by "
                       "its error, every example with its target and the numbers");
  eval_cmd->add_flag("--html-embed-rig", eval.outputs.html_embed_rig,
                     "Embed the rig's glTF in the page instead of linking to it");
  AddOptionFlags(eval_cmd, TableRows(skinfit::EvalOptionTable()), &eval.options);
  AddCommon(eval_cmd, &eval.common);
  return eval_cmd;
}

// `skinfit bind`: its flags into *bind.
CLI::App* AddBind(CLI::App* app, skinfit::BindArgs& bind) {
  CLI::App* bind_cmd = app->add_subcommand(
      "bind", "Initial skin weights from the skeleton and the rest mesh alone (heat diffusion), written as a glTF");
  bind_cmd->add_option("--rig", bind.rig, "A glTF, FBX or Collada rig (its weights, if any, are replaced)");
  bind_cmd->add_option("--mesh", bind.mesh, "Skinned mesh node name or index (default: the only one)");
  bind_cmd->add_option("--skeleton", bind.skeleton, "Or a BVH skeleton ...");
  bind_cmd->add_option("--rest", bind.rest, "... with this OBJ rest mesh");
  bind_cmd->add_option("--out", bind.outputs.out, "BOUND.glb, .gltf or .fbx")->required();
  bind_cmd->add_option("--report", bind.outputs.report, "Write a summary (JSON) here");
  AddOptionFlags(bind_cmd, TableRows(skinfit::BindOptionTable()), &bind.options);
  AddCommon(bind_cmd, &bind.common);
  return bind_cmd;
}

// `skinfit rig`: its flags into *rig.
CLI::App* AddRig(CLI::App* app, skinfit::RigArgs& rig) {
  CLI::App* cmd = app->add_subcommand(
      "rig", "Automatic rigging: a template skeleton embedded into a closed mesh, then bound (heat diffusion)");
  cmd->add_option("mesh", rig.mesh_file, "The closed, one-piece mesh: OBJ, or a glTF / FBX / Collada at rest")
      ->required();
  cmd->add_option("--mesh", rig.mesh, "A rig file's skinned mesh node name or index (default: the only one)");
  cmd->add_option("--template", rig.template_spec, "biped, quadruped, or a skinned TEMPLATE.glb")->required();
  cmd->add_option("--out", rig.outputs.out, "RIG.glb, .gltf or .fbx")->required();
  cmd->add_option("--report", rig.outputs.report, "Write a summary (JSON) here");
  AddOptionFlags(cmd, TableRows(skinfit::RigOptionTable()), &rig.options);
  AddCommon(cmd, &rig.common);
  return cmd;
}

// `skinfit decompose`: its flags into *d.
CLI::App* AddDecompose(CLI::App* app, skinfit::DecomposeArgs& d) {
  CLI::App* cmd = app->add_subcommand(
      "decompose", "Find bones and LBS weights that play a mesh sequence (skinning decomposition)");
  cmd->add_option("sequence", d.sequence, "The sequence (JSON: rest mesh, frames, fps, holdout)")->required();
  cmd->add_option("--out", d.outputs.out, "The rig with its animation \"decomposed\" (.glb, .gltf or .fbx)")->required();
  cmd->add_option("--rig", d.rig,
                  "A rig (glTF, FBX, Collada) whose skeleton the frames move: its poses are solved (bone lengths "
                  "kept), then fit's weights and helpers");
  cmd->add_option("--mesh", d.mesh, "With --rig: its skinned mesh node name or index (default the only one)")
      ->needs(cmd->get_option("--rig"));
  cmd->add_flag("--skeleton", d.skeleton,
                "Make a skeleton from the sequence: joints at the pivots of the flat decomposition's bones, a "
                "hierarchy, the clip as joint rotations, then fit's weights on it")
      ->excludes(cmd->get_option("--rig"));
  // The two forms' tables (pipeline/decompose_options.h): the flat form's
  // flags, each with the skeleton form's meaning when it has one.
  const auto& flat = skinfit::DecomposeOptionTable();
  const auto& on_rig = skinfit::DecomposeRigOptionTable();
  std::vector<FlagRow> rows;
  for (const auto& o : flat.options()) {
    const auto* r = on_rig.Find(o.name);
    std::string help = o.HelpWithDefault();
    if (r == nullptr) {
      help += "; not with --rig";
    } else if (r->HelpWithDefault() != help) {
      std::string rig_help = r->HelpWithDefault();
      rig_help[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(rig_help[0])));
      help += "; with --rig: " + rig_help;
    }
    rows.push_back({&o, help});
  }
  for (const auto& r : on_rig.options())
    if (!flat.Find(r.name)) rows.push_back({&r, "With --rig: " + r.HelpWithDefault()});
  AddOptionFlags(cmd, rows, &d.options);
  cmd->add_option("--report", d.outputs.report, "Write the report (JSON) here");
  cmd->add_option("--html", d.outputs.html, "Write the HTML report page here (.html)");
  cmd->add_flag("--html-embed-rig", d.outputs.html_embed_rig, "Embed the glTF in the page (else it links to --out)");
  AddCommon(cmd, &d.common);
  return cmd;
}

// `skinfit batch` and `skinfit batch-report`.
CLI::App* AddBatch(CLI::App* app, skinfit::BatchArgs& batch) {
  CLI::App* cmd = app->add_subcommand(
      "batch", "Run the fits of a job list (JSON lines: name, manifest, options), this task's share, in process");
  cmd->add_option("jobs", batch.jobs, "JOBS.jsonl")->required();
  cmd->add_option("--out-dir", batch.out_dir, "NAME.glb, NAME.report.json and NAME.status.json per job")->required();
  cmd->add_flag("--html", batch.html, "Also write NAME.html per job, the fit's HTML report (as fit --html)");
  cmd->add_option("--task-index", batch.task_index, "This task (default $SLURM_ARRAY_TASK_ID, else 0)");
  cmd->add_option("--tasks", batch.tasks, "Tasks sharing the list (default $SLURM_ARRAY_TASK_COUNT, else 1)");
  cmd->add_option("--chunk", batch.chunk, "Jobs per task: task N runs jobs N*C to N*C+C-1 (default: every tasks-th)");
  cmd->add_option("--threads", batch.threads, "Worker threads per fit (default $SLURM_CPUS_PER_TASK, else all cores)");
  cmd->add_option("--max-seconds", batch.max_seconds, "Cancel a job that runs longer (reported timed_out)");
  AddCommon(cmd, &batch.common);
  return cmd;
}

CLI::App* AddBatchReport(CLI::App* app, skinfit::BatchReportArgs& report) {
  CLI::App* cmd = app->add_subcommand("batch-report", "Summarize a batch's out-dir (counts, held-out erms, worst)");
  cmd->add_option("dir", report.out_dir, "The batch's --out-dir")->required();
  cmd->add_option("--json", report.json, "Write the summary here (default DIR/batch_summary.json)");
  cmd->add_option("--html", report.html,
                  "Also write an index page here (.html): every job, worst held-out erms first, with links to its "
                  "HTML report (batch --html) and its glTF");
  AddCommon(cmd, &report.common);
  return cmd;
}

// `skinfit rom`: its flags into *r.
CLI::App* AddRom(CLI::App* app, skinfit::RomArgs& r) {
  CLI::App* cmd = app->add_subcommand("rom", "Make a range-of-motion clip a DCC plays on the character (to bake a deformer)");
  cmd->add_option("--rig", r.rig, "A glTF, FBX or Collada rig")->required();
  cmd->add_option("--mesh", r.mesh, "Skinned mesh node name or index (default: the only one)");
  cmd->add_option("--out", r.out, "ROM.glb, .gltf or .fbx (the rig with the animation \"rom\"); ROM.json beside it lists "
                  "the frames")->required();
  AddOptionFlags(cmd, TableRows(skinfit::RomOptionTable()), &r.options);
  AddCommon(cmd, &r.common);
  return cmd;
}

// `skinfit helpers-bake`: its flags into *h.
CLI::App* AddHelpersBake(CLI::App* app, skinfit::HelpersBakeArgs& h) {
  CLI::App* cmd = app->add_subcommand(
      "helpers-bake", "Key a fitted rig's helper bones on an animation the fit never saw (for engines and DCCs)");
  cmd->add_option("--rig", h.rig, "The fitted rig (glTF or FBX) with its helper bones")->required();
  cmd->add_option("--mesh", h.mesh, "Its skinned mesh node name or index (default: the only one)");
  cmd->add_option("--anim", h.anim, "The animation: a glTF or FBX rig with clips (joints matched by name) or a BVH")
      ->required();
  cmd->add_option("--anim-mesh", h.anim_mesh, "The animation file's skinned mesh (default: the only one)");
  cmd->add_option("--clip", h.clips, "Its clips to take, by name (default: every one)")->delimiter(',');
  cmd->add_option("--out", h.out, "OUT.glb, .gltf or .fbx: the fitted rig with those clips, helpers keyed")
      ->required();
  AddCommon(cmd, &h.common);
  return cmd;
}

// A subcommand: its flags' parser, the flags every command has, its run.
struct Command {
  CLI::App* cmd = nullptr;
  const skinfit::CommonFlags* common = nullptr;
  std::function<int()> run;
};

// Adds a subcommand whose flags `add` declares into an Args that `run` takes.
template <typename Args>
void Register(CLI::App* app, std::vector<Command>* commands, CLI::App* (*add)(CLI::App*, Args&),
              int (*run)(const Args&, std::ostream&, std::ostream&)) {
  auto args = std::make_shared<Args>();
  CLI::App* cmd = add(app, *args);
  commands->push_back({cmd, &args->common, [args, run] { return run(*args, std::cout, std::cerr); }});
}

}  // namespace

int main(int argc, char** argv) {
  skinfit::NoteStartUp();
  skinfit::RemoveTemporaryFileOnSignals();
  CLI::App app{"skinfit: example-based skin fitting (LBS weights, helper bones, multi-weight enveloping)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("skinfit ") + skinfit::Version());

  std::vector<Command> commands;
  Register(&app, &commands, AddInspect, skinfit::RunInspect);
  Register(&app, &commands, AddPose, skinfit::RunPose);
  Register(&app, &commands, AddSynth, skinfit::RunSynth);
  Register(&app, &commands, AddFit, skinfit::RunFit);
  Register(&app, &commands, AddEval, skinfit::RunEval);
  Register(&app, &commands, AddBind, skinfit::RunBind);
  Register(&app, &commands, AddRig, skinfit::RunRig);
  Register(&app, &commands, AddRom, skinfit::RunRom);
  Register(&app, &commands, AddHelpersBake, skinfit::RunHelpersBake);
  Register(&app, &commands, AddDecompose, skinfit::RunDecompose);
  Register(&app, &commands, AddBatch, skinfit::RunBatch);
  Register(&app, &commands, AddBatchReport, skinfit::RunBatchReport);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? skinfit::kExitOk : skinfit::kExitUsage;
  }
  auto Dispatch = [&]() -> int {
    for (const Command& c : commands) {
      if (!c.cmd->parsed()) continue;
      const std::string usage = skinfit::ApplyCommonFlags(*c.common);
      if (!usage.empty()) return skinfit::Usage(usage, std::cerr);
      return c.run();
    }
    return skinfit::kExitUsage;
  };
  // An allocation that fails outside a fit (reading a huge input) ends the
  // command with exit 3 and a message, not an abort (the fit itself reports
  // the stage: pipeline/fit_job.h).
  try {
    return Dispatch();
  } catch (const std::bad_alloc&) {
    std::cerr << "error: out of memory (the inputs are too large for this machine's memory)\n";
    return skinfit::kExitFitFailed;
  }
}
