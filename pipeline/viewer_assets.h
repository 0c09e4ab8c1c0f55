// The files the HTML report inlines, compiled into the library: three.js
// (the npm package's two ES modules, found at configure time) and the
// viewer's own script and style sheet (pipeline/viewer/).
#ifndef SKINFIT_PIPELINE_VIEWER_ASSETS_H_
#define SKINFIT_PIPELINE_VIEWER_ASSETS_H_

#include <string>
#include <string_view>

namespace skinfit {

struct ViewerAssets {
  std::string_view three_core;    // build/three.core.js
  std::string_view three_module;  // build/three.module.js (imports three.core.js)
  std::string_view three_version;
  std::string_view viewer_js;
  std::string_view viewer_css;
  std::string_view helpers_js;  // the helper evaluator (an ES module; the page strips its exports)
  std::string_view motion_js;   // the range-of-motion player (runs after viewer.js)
};

// False when this build has no three.js (CMake's SKINFIT_THREE_DIR was not
// found): the HTML report cannot be written.
bool ViewerAssetsAvailable();
const ViewerAssets& GetViewerAssets();

// three.core.js and three.module.js as one script with no import or export:
// each module's body runs in its own function scope (their private top-level
// names may clash) and hands its exports on; the result defines
// `const THREE`. Empty with *error when the modules do not have the shape
// this expects (one `import {...} from './three.core.js'`, `export {...}`
// lists).
std::string BundleThree(std::string_view core, std::string_view module, std::string* error);

// An ES module without imports (its exports an `export {...}` list) as a
// script that defines `const object_name` holding its exports, its body in a
// function scope. Empty with *error otherwise (`which` names the module).
std::string ModuleAsObject(std::string_view module, const char* which, const std::string& object_name,
                           std::string* error);

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_VIEWER_ASSETS_H_
