// Automatic rigging as one library call (`skinfit rig`, Python's
// skinfit.rig()): a closed mesh of one piece and a template skeleton in; the
// template embedded into the mesh (solver/rig_embed.h), the weights bind
// gives on it (solver/bind.h) and the skinned glTF that holds both out.
#ifndef SKINFIT_PIPELINE_RIG_JOB_H_
#define SKINFIT_PIPELINE_RIG_JOB_H_

#include <nlohmann/json.hpp>
#include <string>

#include "io/uri_rule.h"
#include "model/mesh.h"
#include "model/status.h"
#include "pipeline/bind_job.h"
#include "pipeline/option_table.h"
#include "pipeline/report.h"
#include "solver/rig_embed.h"

namespace skinfit {

struct RigJobOptions {
  EmbedOptions embed;
  BindJobOptions bind;  // K, the heat constant, the weights' storage, .glb or .gltf
  // A TEMPLATE.glb's own frame (its mesh normalizes its joints).
  std::string template_up = "+y", template_front = "+z";

  bool IsValid(std::string* error) const;
};

// rig's options: the mesh's frame, the weld tolerance, the template's
// frame, then bind's. The CLI's flags, Python's keywords, the report's
// options block and the reference's list come from it.
const OptionTable<RigJobOptions>& RigOptionTable();

// "biped", "quadruped" (the built-ins) or a skinned glTF / FBX / Collada
// whose skeleton is the shape to embed (TemplateFromRig, in the options'
// template frame). Errors name the file.
Status ResolveTemplate(const std::string& spec, const RigJobOptions& options, ExternalUris uris,
                       RigTemplate* out, Warnings* warnings);

// The mesh to rig: an OBJ, or a glTF / FBX / Collada's skinned mesh
// (`mesh`: a node name or index, "" = the only one) at rest. Only its
// positions and triangles are kept. Errors name the file.
Status ReadRigMesh(const std::string& path, const std::string& mesh, ExternalUris uris, Mesh* out,
                   Warnings* warnings);

struct RigJobResult {
  Skeleton skeleton;  // the embedded template (the asset adds a non-deforming "<leaf>_end" under each leaf)
  EmbedSummary embed;
  BindJobResult bind;  // the weights on it, the asset and its bytes
  bool embedded = false;
};

// Embeds `tmpl` into `mesh` and binds it; `name` names the rig in the asset.
Status RunRigJob(const Mesh& mesh, const RigTemplate& tmpl, const RigJobOptions& options, const std::string& name,
                 RigJobResult* result);

// The report `skinfit rig --report` writes.
nlohmann::json RigReportJson(const RigJobResult& result, const RigJobOptions& options, const ReportContext& context,
                             const std::string& template_spec);

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_RIG_JOB_H_
