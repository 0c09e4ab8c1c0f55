// The rule for files an asset references from inside itself (glTF buffer and
// image uris): a referenced path must resolve, after percent-decoding and
// symbolic links, inside the asset's own folder. data: uris are fine;
// `..` that leaves the folder, absolute paths and any scheme (file:, http:)
// are refused. Assets come from many hands on a farm: without the rule a
// glTF could make skinfit read, and copy into its output, any file the job
// can read. Trusted pipelines lift it with --allow-external-uris
// (ExternalUris::kAllow), and the report says so.
#ifndef SKINFIT_IO_URI_RULE_H_
#define SKINFIT_IO_URI_RULE_H_

#include <string>
#include <vector>

#include "model/status.h"

namespace skinfit {

enum class ExternalUris { kInsideAssetFolder, kAllow };

// The uri with %XX sequences decoded (as glTF readers decode it); false if a
// % is not followed by two hex digits.
bool PercentDecode(const std::string& uri, std::string* decoded);

// Checks one uri found at `field` (for example "buffers[0].uri") of the
// asset `asset_name` whose folder is `folder`. Ok when the rule allows it
// (always with kAllow); otherwise kBadInput naming the asset, the field, the
// uri and the rule.
Status CheckAssetUri(const std::string& asset_name, const std::string& folder, const std::string& field,
                     const std::string& uri, ExternalUris rule);

// Every buffer and image uri of a glTF's JSON (`json`, the text of a .gltf or
// a GLB's JSON chunk) checked as above. JSON that does not parse is left to
// the glTF reader to refuse.
Status CheckGltfUris(const std::string& json, const std::string& asset_name, const std::string& folder,
                     ExternalUris rule);

// The JSON text of a glTF file's bytes: the whole text of a .gltf, or a
// GLB's JSON chunk (as far as the bytes hold it).
std::string GltfJsonText(const std::string& data);

// The files a glTF's JSON references (buffer and image uris that are not
// data: uris), percent-decoded and joined to `folder`, in order, each once.
// For fingerprints of everything a job reads (skinfit batch).
std::vector<std::string> GltfReferencedFiles(const std::string& json, const std::string& folder);

}  // namespace skinfit

#endif  // SKINFIT_IO_URI_RULE_H_
