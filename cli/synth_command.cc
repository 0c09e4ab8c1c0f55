// skinfit synth: an example set with a known answer (pipeline/synth_job.h),
// its folder built under a temporary name and renamed into place.
#include <filesystem>
#include <ostream>

#include "cli/commands.h"
#include "cli/progress.h"
#include "io/atomic_file.h"
#include "io/obj_io.h"
#include "pipeline/synth_job.h"

namespace skinfit {

namespace {

namespace fs = std::filesystem;

// `path` as the manifest in `out_abs` refers to it (relative when possible).
std::string RelativeTo(const std::string& path, const fs::path& out_abs) {
  std::error_code ec;
  const std::string rel = fs::relative(fs::absolute(path), out_abs, ec).string();
  return ec || rel.empty() ? fs::absolute(path).string() : rel;
}

// manifest.json, targets/*.obj and truth_weights.json into `stage`.
Status WriteSynthFiles(const SynthArgs& args, const SynthJobOptions& options, const Rig& rig, const SynthJobResult& r,
                       const fs::path& stage) {
  std::error_code ec;
  fs::create_directories(stage / "targets", ec);
  for (size_t i = 0; i < r.targets.size(); ++i) {
    Status s = WriteObj((stage / r.manifest.examples[i].target).string(), r.targets[i], Eigen::Matrix3Xd(3, 0),
                        rig.mesh.triangles, 9);
    if (!s.ok()) return s;
  }
  Status s = WriteFileAtomically((stage / "truth_weights.json").string(), r.TruthJson(options.deform).dump());
  if (s.ok()) s = WriteFileAtomically((stage / "manifest.json").string(), r.ManifestJson().dump(2));
  return s;
}

}  // namespace

int RunSynth(const SynthArgs& args, std::ostream& out, std::ostream& err) {
  SynthJobOptions options;
  // The options' fields as the flags spell them: holdout_every -> --holdout-every.
  auto flag = [](const std::string& field) { return SynthOptionTable().Spelling(field); };
  std::string usage = SynthOptionTable().SetAll(args.options, flag, &options);
  if (usage.empty()) options.IsValid(&usage, flag);
  if (!usage.empty()) return Usage(usage, err);
  if (args.out.empty()) return Usage("--out DIR is required", err);
  RigSource rig;
  if (const int code = ReadRigSource(args.rig, args.mesh, args.common, &rig, err); code != kExitOk) return code;
  // The output folder: built under a temporary name, renamed at the end.
  std::error_code ec;
  if (fs::exists(args.out, ec) && !(fs::is_directory(args.out, ec) && fs::is_empty(args.out, ec))) {
    return Fail(Status::WriteFailed(args.out + ": exists and is not an empty folder"), err);
  }
  fs::path out_abs = fs::absolute(args.out).lexically_normal();
  if (out_abs.filename().empty()) out_abs = out_abs.parent_path();  // "DIR/"
  ProgressPrinter progress(err, args.common.quiet);
  SynthJobResult result;
  Status s = RunSynthJob(rig, RelativeTo(args.rig, out_abs), options.bvh.empty() ? "" : RelativeTo(options.bvh, out_abs),
                         options, &result, [&](const std::string& stage, double f) { return progress(stage, f); });
  progress.Finish();
  PrintWarnings(result.warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  if (!args.mesh.empty()) result.manifest.mesh = args.mesh;
  fs::create_directories(out_abs.parent_path(), ec);
  std::string stage_name;
  s = MakeTemporaryFolder(out_abs.string(), &stage_name);
  if (!s.ok()) return Fail(s, err);
  const fs::path stage(stage_name);
  s = WriteSynthFiles(args, options, rig.rig(), result, stage);
  if (s.ok()) {
    if (fs::exists(out_abs, ec)) fs::remove(out_abs, ec);
    fs::rename(stage, out_abs, ec);
    if (ec) s = Status::WriteFailed(args.out + ": cannot move the examples into place (" + ec.message() + ")");
  }
  if (!s.ok()) {
    fs::remove_all(stage, ec);
    return Fail(s, err);
  }
  out << "wrote " << result.manifest.examples.size() << " examples (" << options.deform << ", noise " << options.noise
      << " of the diagonal) to " << args.out << "/manifest.json\n";
  return kExitOk;
}

}  // namespace skinfit
