#include "pipeline/rig_job.h"

#include "io/file_kind.h"
#include "io/obj_io.h"
#include "io/rig_reader.h"
#include "solver/rig_embed_internal.h"

namespace skinfit {

namespace {

// An axis option ("auto" among the choices when `with_auto`).
template <typename F>
JobOption<RigJobOptions> AxisOption(const char* name, const char* help, bool with_auto, F field) {
  std::vector<std::string> choices = {"+x", "-x", "+y", "-y", "+z", "-z"};
  if (with_auto) choices.insert(choices.begin(), "auto");
  return {{name, "", OptionType::kChoice, 0, 0, choices, help},
          [field](const RigJobOptions& o) { return field(o); },
          [field](const OptionValue& v, RigJobOptions* o) { field(*o) = v.text; },
          [field](const RigJobOptions& o) { return nlohmann::json(field(o)); }};
}

// The skeleton with a non-deforming child "<leaf>_end" under each leaf joint
// at the mesh's vertex farthest beyond it along its bone (within 35
// degrees; rig_internal::FarthestInCone): bind's bone for a leaf is then
// the segment to its tip rather than its point, where its parent's bone
// ends too (every vertex beyond a leaf would be equally near both).
Skeleton WithTipJoints(const Skeleton& sk, const Mesh& mesh) {
  const Eigen::Matrix3Xd p = JointPositions(sk);
  Skeleton out = sk;
  for (int j = 0; j < sk.size(); ++j) {
    const int parent = sk.parents[j];
    if (parent < 0 || !rig_internal::IsLeaf(sk.parents, j)) continue;
    const Eigen::Vector3d tip =
        rig_internal::FarthestInCone(mesh.positions, p.col(j), p.col(j) - p.col(parent), p.col(j), 0);
    if (!((tip - p.col(j)).norm() > 0)) continue;
    Trs rest;
    rest.translation = tip - p.col(j);
    out.AddJoint(sk.names[j] + "_end", j, rest, Eigen::Affine3d::Identity(), false);
  }
  return out;
}

}  // namespace

bool RigJobOptions::IsValid(std::string* error) const {
  if (!embed.IsValid(error) || !bind.IsValid(error)) return false;
  if (template_up.size() == 2 && template_front.size() == 2 && template_up[1] == template_front[1]) {
    if (error) *error = "template_up and template_front must be different axes";
    return false;
  }
  return true;
}

const OptionTable<RigJobOptions>& RigOptionTable() {
  using O = RigJobOptions;
  using T = OptionType;
  static const OptionTable<O> table([] {
    std::vector<JobOption<O>> t;
    t.push_back(AxisOption("up", "The mesh's up axis (auto: the frame that holds most of the template's joints)",
                           true, [](auto& o) -> auto& { return o.embed.up; }));
    t.push_back(AxisOption("front", "The way the mesh faces (auto as for up)", true,
                           [](auto& o) -> auto& { return o.embed.front; }));
    t.push_back({{"weld_tolerance", "", T::kNumber, 0, 0.01, {},
                  "Rest positions closer than this (of the diagonal) are one vertex for the closed / one-piece "
                  "checks and the binding"},
                 [](const O& o) { return NumberText(o.embed.weld_tolerance); },
                 [](const OptionValue& v, O* o) { o->embed.weld_tolerance = o->bind.bind.weld_tolerance = OptionNumber(v); },
                 [](const O& o) { return nlohmann::json(o.embed.weld_tolerance); }});
    t.push_back(AxisOption("template_up", "A TEMPLATE.glb's up axis", false,
                           [](auto& o) -> auto& { return o.template_up; }));
    t.push_back(AxisOption("template_front", "A TEMPLATE.glb's front axis", false,
                           [](auto& o) -> auto& { return o.template_front; }));
    for (const auto& b : BindOptionTable().options()) {
      JobOption<O> row;
      static_cast<OptionSpec&>(row) = b;
      row.get = [b](const O& o) { return b.get(o.bind); };
      row.set = [b](const OptionValue& v, O* o) { b.set(v, &o->bind); };
      if (b.report) row.report = [b](const O& o) { return b.report(o.bind); };
      t.push_back(row);
    }
    return t;
  }());
  return table;
}

Status ResolveTemplate(const std::string& spec, const RigJobOptions& options, ExternalUris uris, RigTemplate* out,
                       Warnings* warnings) {
  if (spec == "biped") return *out = BipedTemplate(), Status::Ok();
  if (spec == "quadruped") return *out = QuadrupedTemplate(), Status::Ok();
  RigSource source;
  Status s = source.Read(spec, "", uris, warnings);
  if (s.ok()) s = TemplateFromRig(source.rig(), options.template_up, options.template_front, out);
  return s.ok() ? s : s.WithPrefix(spec + " (the template: biped, quadruped or a skinned glTF)");
}

Status ReadRigMesh(const std::string& path, const std::string& mesh, ExternalUris uris, Mesh* out,
                   Warnings* warnings) {
  Mesh read;
  if (KindOfFile(path) == FileKind::kObj) {
    Status s = ReadObj(path, &read, warnings);
    if (!s.ok()) return s;
  } else {
    RigSource source;
    Status s = source.Read(path, mesh, uris, warnings);
    if (!s.ok()) return s;
    read = source.rig().mesh;
  }
  *out = Mesh();
  out->positions = read.positions;
  out->triangles = read.triangles;
  return Status::Ok();
}

Status RunRigJob(const Mesh& mesh, const RigTemplate& tmpl, const RigJobOptions& options, const std::string& name,
                 RigJobResult* result) {
  *result = RigJobResult();
  std::string error;
  if (!options.IsValid(&error)) return Status::BadInput("rig options: " + error);
  RigJobResult& r = *result;
  Status s = EmbedTemplate(mesh, tmpl, options.embed, &r.skeleton, &r.embed);
  if (!s.ok()) return s;
  r.embedded = true;
  Rig rig;
  rig.name = name;
  rig.skeleton = WithTipJoints(r.skeleton, mesh);
  rig.mesh = mesh;
  RigSource source;
  s = RigSource::FromRig(rig, name, &source);
  if (!s.ok()) return s;
  BindJobOptions bind = options.bind;
  bind.bind.weld_tolerance = options.embed.weld_tolerance;
  return RunBindJob(source, bind, &r.bind);
}

nlohmann::json RigReportJson(const RigJobResult& r, const RigJobOptions& options, const ReportContext& c,
                             const std::string& template_spec) {
  const EmbedSummary& e = r.embed;
  ReportContext header = c;
  header.input_field = "mesh";
  nlohmann::json report = ReportHeader("rig", header);
  report["output"] = c.output;
  report["template"] = template_spec;
  report["method"] = "template embedded on the mesh's medial axis (chains to the mesh's extremes, joints to their "
                     "cross-sections' centres, mirror pairs exact), then bind's heat diffusion";
  report["options"] = RigOptionTable().ReportJson(options);
  nlohmann::json joints = nlohmann::json::array();
  const Eigen::Matrix3Xd p = JointPositions(r.skeleton);
  for (int j = 0; j < r.skeleton.size(); ++j) {
    joints.push_back({{"name", r.skeleton.names[j]},
                      {"parent", r.skeleton.parents[j]},
                      {"position", {p(0, j), p(1, j), p(2, j)}}});
  }
  report["joints"] = joints;
  report["summary"] = {{"termination", TerminationName(r.bind.summary.termination)},
                       {"vertices", e.topology.vertices},
                       {"welded_vertices", e.topology.welded_vertices},
                       {"triangles", e.topology.triangles},
                       {"frame", {{"lateral", e.lateral}, {"up", e.up}, {"front", e.front}}},
                       {"symmetry_error", e.symmetry_error},
                       {"joints", e.joints},
                       {"mirror_pairs", e.mirror_pairs},
                       {"outside_before_centring", e.outside_before},
                       {"outside_after", e.outside_after},
                       {"bones", r.bind.summary.bones}};
  report["timings_seconds"] = {{"embed", e.TotalSeconds()}, {"bind", r.bind.summary.TotalSeconds()}};
  report["warnings"] = r.bind.warnings;
  return report;
}

}  // namespace skinfit
