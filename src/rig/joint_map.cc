// SPDX-License-Identifier: MIT
#include "rig/joint_map.h"

#include <algorithm>
#include <array>
#include <unordered_map>

#include "base/text_reader.h"
#include "rig/hierarchy_fit.h"
#include "rig/leg_roles.h"
#include "rig/name_families.h"

namespace animera {

namespace {

constexpr std::string_view kUnmapped = "-";

std::string_view Trim(std::string_view s) {
  while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
  while (!s.empty() && s.back() == ' ') s.remove_suffix(1);
  return s;
}

// Appends every part to one string. Messages are built this way rather than with `"text" + string`,
// whose rvalue overload trips GCC 12's false -Wrestrict warning.
template <class... Parts>
std::string Cat(const Parts&... parts) {
  std::string out;
  (out += ... += parts);
  return out;
}

// "source skeleton 'walk'", or just "source skeleton" when it has no name.
std::string SkeletonLabel(std::string_view side, const Skeleton& skeleton) {
  if (skeleton.name().empty()) return Cat(side, " skeleton");
  return Cat(side, " skeleton ", Quoted(skeleton.name()));
}

std::string ValidPresetIds() {
  std::string ids = "auto";
  for (const NameFamily& family : NameFamilies()) ids += Cat(", ", family.id);
  return ids;
}

// Per role, the joint holding it (-1 when none).
std::array<int, static_cast<size_t>(Role::kCount)> JointsByRole(const std::vector<Role>& roles) {
  std::array<int, static_cast<size_t>(Role::kCount)> joint_of;
  joint_of.fill(-1);
  for (size_t j = 0; j < roles.size(); ++j) {
    if (roles[j] != Role::kCount) joint_of[static_cast<size_t>(roles[j])] = static_cast<int>(j);
  }
  return joint_of;
}

// Maps every target joint whose role the source also has; returns how many it mapped. AssignRoles gives
// each role to one joint per skeleton, so no two target joints get the same source joint.
size_t MatchByRole(const std::vector<Role>& source_roles, const std::vector<Role>& target_roles,
                   std::vector<int>& source_of_target) {
  const auto source_of_role = JointsByRole(source_roles);
  size_t mapped = 0;
  for (size_t t = 0; t < target_roles.size(); ++t) {
    if (target_roles[t] == Role::kCount) continue;
    const int s = source_of_role[static_cast<size_t>(target_roles[t])];
    if (s < 0) continue;
    source_of_target[t] = s;
    ++mapped;
  }
  return mapped;
}

struct ResolvedFamily {
  const NameFamily* family = nullptr;
  bool detected = false;
};

// One side of a preset: a family id, or "auto"/empty to detect it. Fails for an unknown id and for a
// skeleton that matches the family in fewer than kMinFamilyMatch joints.
Result<ResolvedFamily> ResolveFamily(std::string_view id, std::string_view preset, std::string_view side,
                                     const Skeleton& skeleton) {
  const std::string where = Cat("joint map preset ", Quoted(preset), ": ");
  if (id.empty() || id == "auto") {
    const FamilyMatch match = DetectFamily(skeleton);
    if (match.family == nullptr) {
      return MakeError(Cat(where, SkeletonLabel(side, skeleton), " matches no naming family (at most ",
                           std::to_string(match.matched), " joints of one family; need ",
                           std::to_string(kMinFamilyMatch), ")"));
    }
    return ResolvedFamily{match.family, true};
  }
  const NameFamily* family = FindFamily(id);
  if (family == nullptr) {
    return MakeError(Cat(where, "unknown ", side, " family ", Quoted(id), "; valid ids: ", ValidPresetIds()));
  }
  const std::vector<Role> roles = AssignRoles(skeleton, *family);
  const auto matched = static_cast<size_t>(
      std::count_if(roles.begin(), roles.end(), [](Role r) { return r != Role::kCount; }));
  if (matched < kMinFamilyMatch) {
    return MakeError(Cat(where, SkeletonLabel(side, skeleton), " does not match family ", Quoted(family->id),
                         " (", family->description, "): only ", std::to_string(matched),
                         " of its joints have one of the family's names, need ",
                         std::to_string(kMinFamilyMatch)));
  }
  return ResolvedFamily{family, false};
}

// Leaves out the pairs that break either hierarchy, keeping their lines in the map; returns the note for
// its description: ", 2 left out to follow both hierarchies ('Spine1', 'Spine2')", or nothing.
std::string FitAndNote(const Skeleton& source, const Skeleton& target, JointMap& map) {
  const std::vector<LeftOutPair> left_out = FitToHierarchies(source, target, map.source_of_target);
  if (left_out.empty()) return {};
  std::string names;
  for (const LeftOutPair& pair : left_out) {
    names += Cat(names.empty() ? "" : ", ", "'", target[pair.target].name, "'");
    map.left_out.push_back(pair.line);
  }
  return Cat(", ", std::to_string(left_out.size()), " left out to follow both hierarchies (", names, ")");
}

}  // namespace

Result<JointMap> ParseJointMap(std::string_view text, const std::string& where, const Skeleton& source,
                               const Skeleton& target) {
  JointMap map;
  map.source_of_target.assign(target.size(), -1);
  map.description = Cat("file ", where);
  std::vector<size_t> listed_on(target.size(), 0);  // line of each target's entry, 0 until listed

  TextReader reader(text, where);
  while (reader.NextLine()) {
    // Rejoining the tokens with single spaces makes "a=b", "a = b" and "a\t=  b" one shape.
    std::string line;
    for (const std::string_view token : reader.tokens()) {
      if (!line.empty()) line += ' ';
      line += token;
    }
    const size_t eq = line.find('=');
    if (eq == std::string::npos) return reader.Fail(Cat("expected 'target = source', got ", Quoted(line)));
    if (line.find('=', eq + 1) != std::string::npos) {
      return reader.Fail(Cat("more than one '=' in ", Quoted(line), "; expected 'target = source'"));
    }
    const std::string_view target_name = Trim(std::string_view(line).substr(0, eq));
    const std::string_view source_name = Trim(std::string_view(line).substr(eq + 1));
    if (target_name.empty()) return reader.Fail(Cat("no target joint before '=' in ", Quoted(line)));
    const std::string target_label = Cat("target joint ", Quoted(target_name));
    if (source_name.empty()) {
      return reader.Fail(Cat(target_label, ": no source joint after '=' (write '-' to leave it unmapped)"));
    }
    // Joint names never contain whitespace, so a space left here means extra tokens.
    if (target_name.find(' ') != std::string_view::npos) {
      return reader.Fail(Cat("expected one target joint name before '=', got ", Quoted(target_name)));
    }
    if (source_name.find(' ') != std::string_view::npos) {
      return reader.Fail(
          Cat(target_label, ": expected one source joint name after '=', got ", Quoted(source_name)));
    }

    const int t = target.Find(target_name);
    if (t < 0) return reader.Fail(Cat(target_label, ": not in the ", SkeletonLabel("target", target)));
    if (listed_on[t] != 0) {
      return reader.Fail(
          Cat(target_label, ": listed twice (first on line ", std::to_string(listed_on[t]), ")"));
    }
    listed_on[t] = reader.line_number();
    if (source_name == kUnmapped) continue;
    const int s = source.Find(source_name);
    if (s < 0) {
      return reader.Fail(Cat("source joint ", Quoted(source_name), " (for ", target_label, "): not in the ",
                             SkeletonLabel("source", source)));
    }
    map.source_of_target[t] = s;
  }
  return map;
}

Result<JointMap> LoadJointMap(const std::string& path, const Skeleton& source, const Skeleton& target) {
  Result<std::string> text = ReadFile(path);
  if (!text) return text.error();
  return ParseJointMap(*text, path, source, target);
}

Result<JointMap> PresetJointMap(std::string_view preset, const Skeleton& source, const Skeleton& target) {
  const size_t colon = preset.find(':');
  const std::string_view source_id = preset.substr(0, colon);
  const std::string_view target_id =
      colon == std::string_view::npos ? std::string_view() : preset.substr(colon + 1);
  if (target_id.find(':') != std::string_view::npos) {
    return MakeError(Cat("joint map preset ", Quoted(preset), ": expected SOURCE:TARGET with ids from ",
                         ValidPresetIds()));
  }
  Result<ResolvedFamily> source_family = ResolveFamily(source_id, preset, "source", source);
  if (!source_family) return source_family.error();
  Result<ResolvedFamily> target_family = ResolveFamily(target_id, preset, "target", target);
  if (!target_family) return target_family.error();

  // A side left to detection takes the roles its file declares, when it declares them.
  const auto roles = [](const Skeleton& skeleton, const ResolvedFamily& family) {
    return family.detected && !skeleton.roles().empty() ? skeleton.roles() : AssignRoles(skeleton, *family.family);
  };
  JointMap map;
  map.source_of_target.assign(target.size(), -1);
  const size_t by_role = MatchByRole(roles(source, *source_family), roles(target, *target_family), map.source_of_target);
  const std::string left_out = FitAndNote(source, target, map);
  const bool source_detected = source_family->detected;
  const bool target_detected = target_family->detected;
  const std::string_view detected = source_detected && target_detected ? " (both detected)"
                                    : source_detected                  ? " (source detected)"
                                    : target_detected                  ? " (target detected)"
                                                                       : "";
  map.description =
      Cat("preset ", source_family->family->id, ":", target_family->family->id, detected, ", ",
          std::to_string(by_role - map.left_out.size()), " of ", std::to_string(target.size()),
          " target joints mapped by role", left_out);
  return map;
}

std::vector<Role> AutoRoles(const Skeleton& skeleton) {
  const FamilyMatch family = DetectFamily(skeleton);
  std::vector<Role> roles = !skeleton.roles().empty() ? skeleton.roles()
                            : family.family != nullptr ? AssignRoles(skeleton, *family.family)
                                                       : std::vector<Role>(skeleton.size(), Role::kCount);
  AddLegRolesByName(skeleton, roles);
  return roles;
}

JointMap AutoJointMap(const Skeleton& source, const Skeleton& target) {
  const FamilyMatch source_family = DetectFamily(source);
  const FamilyMatch target_family = DetectFamily(target);
  // Roles the file declares (VRM's humanoid map) are taken as they are; otherwise they come from the
  // detected family, and a skeleton whose family is unknown has none: its joints match by name only.
  const std::vector<Role> source_roles = AutoRoles(source);
  const std::vector<Role> target_roles = AutoRoles(target);

  JointMap map;
  map.source_of_target.assign(target.size(), -1);
  const size_t by_role = MatchByRole(source_roles, target_roles, map.source_of_target);

  // A source joint drives at most one target joint: role matches claim theirs first.
  std::vector<bool> used(source.size(), false);
  for (const int s : map.source_of_target) {
    if (s >= 0) used[s] = true;
  }
  std::unordered_map<std::string, std::vector<size_t>> source_by_name;
  for (size_t s = 0; s < source.size(); ++s) source_by_name[NormalizeJointName(source[s].name)].push_back(s);

  size_t by_name = 0;
  for (size_t t = 0; t < target.size(); ++t) {
    if (map.source_of_target[t] >= 0) continue;
    const auto it = source_by_name.find(NormalizeJointName(target[t].name));
    if (it == source_by_name.end()) continue;
    for (const size_t s : it->second) {
      // Families disagree on some names (Biovision's LeftShoulder is CMU's LeftArm, not CMU's
      // LeftShoulder), so a name never pairs two joints whose roles differ.
      if (used[s] || (source_roles[s] != Role::kCount && target_roles[t] != Role::kCount)) continue;
      map.source_of_target[t] = static_cast<int>(s);
      used[s] = true;
      ++by_name;
      break;
    }
  }

  const std::string left_out = FitAndNote(source, target, map);

  auto family_id = [](const Skeleton& skeleton, const FamilyMatch& match) {
    if (!skeleton.roles().empty()) return std::string_view("roles from the file");
    return match.family != nullptr ? match.family->id : std::string_view("unknown");
  };
  map.description = Cat("auto: ", family_id(source, source_family), " -> ", family_id(target, target_family), ", ",
                        std::to_string(by_role), " by role, ", std::to_string(by_name), " by name", left_out, ", ",
                        std::to_string(target.size() - by_role - by_name + map.left_out.size()), " of ",
                        std::to_string(target.size()), " target joints unmapped");
  return map;
}

std::string FormatJointMap(const JointMap& map, const Skeleton& source, const Skeleton& target) {
  // Names and descriptions go into comment lines, which must stay one line each.
  auto comment_text = [](std::string_view text) {
    std::string line(text.empty() ? std::string_view("(unnamed)") : text);
    std::replace(line.begin(), line.end(), '\n', ' ');
    std::replace(line.begin(), line.end(), '\r', ' ');
    return line;
  };
  std::string out = "# AnimeraMera joint map: `target = source` per target joint; `-` leaves it unmapped.\n";
  out += Cat("# source: ", comment_text(source.name()), ", target: ", comment_text(target.name()), "\n");
  if (!map.description.empty()) out += Cat("# made by: ", comment_text(map.description), "\n");

  size_t width = 0;
  for (const Joint& joint : target.joints()) width = std::max(width, joint.name.size());
  for (size_t t = 0; t < target.size(); ++t) {
    const int s = t < map.source_of_target.size() ? map.source_of_target[t] : -1;
    out += target[t].name;
    out.append(width - target[t].name.size(), ' ');
    out += " = ";
    out += s >= 0 && static_cast<size_t>(s) < source.size() ? std::string_view(source[s].name) : kUnmapped;
    out += '\n';
  }
  return out;
}

}  // namespace animera
