#include "io/target_pick.h"

#include <algorithm>

namespace skinfit {

int PickTargetPart(const std::vector<TargetPart>& parts, const std::string& wanted, const std::string& rig_name,
                   long long vertex_count) {
  auto named = [&](const std::string& name) {
    for (size_t i = 0; i < parts.size(); ++i) {
      const std::vector<std::string>& n = parts[i].names;
      if (std::find(n.begin(), n.end(), name) != n.end()) return static_cast<int>(i);
    }
    return kNoPart;
  };
  if (!wanted.empty()) return named(wanted);
  if (!rig_name.empty() && named(rig_name) >= 0) return named(rig_name);
  int chosen = kNoPart;
  for (size_t i = 0; i < parts.size(); ++i) {
    if (vertex_count >= 0 && parts[i].vertices != vertex_count) continue;
    if (chosen >= 0) return kSeveralParts;
    chosen = static_cast<int>(i);
  }
  return chosen;
}

std::string TargetPartList(const std::vector<TargetPart>& parts) {
  std::string list;
  for (size_t i = 0; i < parts.size(); ++i) {
    list += std::string(i ? ", '" : "'") + (parts[i].names.empty() ? "" : parts[i].names[0]) + "' (" +
            std::to_string(parts[i].vertices) + " vertices)";
  }
  return list;
}

}  // namespace skinfit
