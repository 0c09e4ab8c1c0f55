#include "pipeline/viewer_assets.h"

#include <cstddef>
#include <vector>

// Each file is assembled into .rodata as it is (.incbin), with a zero byte
// after it; CMake passes the paths and makes this file depend on them.
#define SKINFIT_STRINGIFY2(x) #x
#define SKINFIT_STRINGIFY(x) SKINFIT_STRINGIFY2(x)
#define SKINFIT_INCBIN(name, path)                                                               \
  __asm__(".pushsection .rodata\n.balign 16\n.global skinfit_asset_" #name "_begin\n"          \
          ".hidden skinfit_asset_" #name "_begin\nskinfit_asset_" #name "_begin:\n.incbin \"" path \
          "\"\n.global skinfit_asset_" #name "_end\n.hidden skinfit_asset_" #name                \
          "_end\nskinfit_asset_" #name "_end:\n.byte 0\n.popsection\n");                        \
  extern "C" const char skinfit_asset_##name##_begin[];                                          \
  extern "C" const char skinfit_asset_##name##_end[];

#ifdef SKINFIT_VIEWER_DIR
SKINFIT_INCBIN(viewer_js, SKINFIT_VIEWER_DIR "/viewer.js")
SKINFIT_INCBIN(viewer_css, SKINFIT_VIEWER_DIR "/viewer.css")
SKINFIT_INCBIN(helpers_js, SKINFIT_VIEWER_DIR "/helpers.js")
SKINFIT_INCBIN(motion_js, SKINFIT_VIEWER_DIR "/motion.js")
#endif
#ifdef SKINFIT_THREE_DIR
SKINFIT_INCBIN(three_core, SKINFIT_THREE_DIR "/build/three.core.js")
SKINFIT_INCBIN(three_module, SKINFIT_THREE_DIR "/build/three.module.js")
#endif

namespace skinfit {

#define SKINFIT_ASSET(name) \
  std::string_view(skinfit_asset_##name##_begin, static_cast<size_t>(skinfit_asset_##name##_end - skinfit_asset_##name##_begin))

bool ViewerAssetsAvailable() {
#if defined(SKINFIT_THREE_DIR) && defined(SKINFIT_VIEWER_DIR)
  return true;
#else
  return false;
#endif
}

const ViewerAssets& GetViewerAssets() {
  static const ViewerAssets assets = [] {
    ViewerAssets a;
#if defined(SKINFIT_THREE_DIR) && defined(SKINFIT_VIEWER_DIR)
    a.three_core = SKINFIT_ASSET(three_core);
    a.three_module = SKINFIT_ASSET(three_module);
    a.viewer_js = SKINFIT_ASSET(viewer_js);
    a.viewer_css = SKINFIT_ASSET(viewer_css);
    a.helpers_js = SKINFIT_ASSET(helpers_js);
    a.motion_js = SKINFIT_ASSET(motion_js);
#endif
#ifdef SKINFIT_THREE_VERSION
    a.three_version = SKINFIT_THREE_VERSION;
#endif
    return a;
  }();
  return assets;
}

namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\n' || s.front() == '\r'))
    s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\n' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

// One `import {...} from '...';` or `export {...} [from '...'];` statement.
struct ModuleStatement {
  bool is_import = false;
  std::string from;  // empty: no from clause
  std::vector<std::pair<std::string, std::string>> names;  // (name in the source, name it gets)
};

// The module's body without its import / export statements (which must each
// start a line), and those statements. False with *error otherwise.
bool SplitModule(std::string_view text, const char* which, std::string* body, std::vector<ModuleStatement>* statements,
                 std::string* error) {
  size_t pos = 0;
  while (pos < text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    const std::string_view line = text.substr(pos, eol - pos);
    const bool is_import = line.rfind("import", 0) == 0 && line.size() > 6 && (line[6] == ' ' || line[6] == '{');
    const bool is_export = line.rfind("export", 0) == 0 && line.size() > 6 && (line[6] == ' ' || line[6] == '{');
    if (!is_import && !is_export) {
      body->append(line.data(), line.size());
      body->push_back('\n');
      pos = eol + 1;
      continue;
    }
    const size_t open = text.find('{', pos);
    const size_t close = text.find('}', pos);
    const size_t semi = close == std::string_view::npos ? close : text.find(';', close);
    if (open == std::string_view::npos || close == std::string_view::npos || semi == std::string_view::npos ||
        open > close || Trim(text.substr(pos + 6, open - pos - 6)) != "") {
      *error = std::string(which) + ": an import or export this bundler does not handle: " +
               std::string(line.substr(0, 80));
      return false;
    }
    ModuleStatement st;
    st.is_import = is_import;
    std::string_view tail = Trim(text.substr(close + 1, semi - close - 1));
    if (!tail.empty()) {
      if (tail.rfind("from", 0) != 0 || tail.size() < 7) {
        *error = std::string(which) + ": unexpected '" + std::string(tail) + "' after an import or export list";
        return false;
      }
      tail = Trim(tail.substr(4));
      st.from = std::string(tail.substr(1, tail.size() - 2));
    }
    std::string_view list = text.substr(open + 1, close - open - 1);
    while (!list.empty()) {
      const size_t comma = list.find(',');
      std::string_view item = Trim(list.substr(0, comma));
      list = comma == std::string_view::npos ? std::string_view() : list.substr(comma + 1);
      if (item.empty()) continue;
      const size_t as = item.find(" as ");
      std::string_view a = as == std::string_view::npos ? item : Trim(item.substr(0, as));
      std::string_view b = as == std::string_view::npos ? item : Trim(item.substr(as + 4));
      st.names.emplace_back(std::string(a), std::string(b));
    }
    statements->push_back(std::move(st));
    pos = semi + 1;
  }
  return true;
}

// `{ exported: local, ... }` from the export statements without a from
// clause, and `exported: source_object.local` from those with one.
std::string ExportObject(const std::vector<ModuleStatement>& statements, const std::string& source_object) {
  std::string out = "{";
  for (const ModuleStatement& st : statements) {
    if (st.is_import) continue;
    for (const auto& [local, exported] : st.names) {
      out += exported + ": " + (st.from.empty() ? local : source_object + "." + local) + ", ";
    }
  }
  return out + "}";
}

}  // namespace

std::string BundleThree(std::string_view core, std::string_view module, std::string* error) {
  std::string core_body, module_body;
  std::vector<ModuleStatement> core_st, module_st;
  if (!SplitModule(core, "three.core.js", &core_body, &core_st, error) ||
      !SplitModule(module, "three.module.js", &module_body, &module_st, error)) {
    return "";
  }
  for (const ModuleStatement& st : core_st) {
    if (st.is_import || !st.from.empty()) {
      *error = "three.core.js: imports from '" + st.from + "'; expected a module without imports";
      return "";
    }
  }
  std::string imports;
  for (const ModuleStatement& st : module_st) {
    if (!st.from.empty() && st.from != "./three.core.js") {
      *error = "three.module.js: imports from '" + st.from + "'; expected only ./three.core.js";
      return "";
    }
    if (!st.is_import) continue;
    imports += "const {";
    for (const auto& [name, local] : st.names) imports += " " + name + (name == local ? "" : ": " + local) + ",";
    imports += " } = threeCore__;\n";
  }
  std::string out;
  out.reserve(core.size() + module.size() + 4096);
  out += "const threeCore__ = (() => {\n";
  out += core_body;
  out += "return " + ExportObject(core_st, "") + ";\n})();\n";
  out += "const threeModule__ = (() => {\n" + imports;
  out += module_body;
  out += "return " + ExportObject(module_st, "threeCore__") + ";\n})();\n";
  out += "const THREE = Object.freeze(Object.assign({}, threeCore__, threeModule__));\n";
  return out;
}

std::string ModuleAsObject(std::string_view module, const char* which, const std::string& object_name,
                           std::string* error) {
  std::string body;
  std::vector<ModuleStatement> statements;
  if (!SplitModule(module, which, &body, &statements, error)) return "";
  for (const ModuleStatement& st : statements) {
    if (st.is_import || !st.from.empty()) {
      *error = std::string(which) + ": imports from '" + st.from + "'; expected a module without imports";
      return "";
    }
  }
  return "const " + object_name + " = (() => {\n" + body + "return " + ExportObject(statements, "") + ";\n})();\n";
}

}  // namespace skinfit
