// SPDX-License-Identifier: MIT
// VRM's humanoid map and what it decides for a glTF character (gltf_vrm.h).
#include "io/gltf_vrm.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "rig/name_families.h"

namespace animera::gltf {
namespace {

// A member of a JSON object, or null when `v` is no object or lacks it (TinyGLTF's Get asserts).
const tinygltf::Value& Member(const tinygltf::Value& v, const std::string& key) {
  static const tinygltf::Value kNull;
  return v.IsObject() && v.Has(key) ? v.Get(key) : kNull;
}

// A node index from a JSON number, which TinyGLTF keeps as an int or a double.
std::optional<int> IndexOf(const tinygltf::Value& v) {
  if (v.IsInt()) return v.GetNumberAsInt();
  if (v.IsReal()) {
    const double d = v.GetNumberAsDouble();
    if (std::isfinite(d) && d == std::floor(d) && d >= 0 && d < 2147483647.0) return static_cast<int>(d);
  }
  return std::nullopt;
}

std::string StringOf(const tinygltf::Value& v) { return v.IsString() ? v.Get<std::string>() : std::string(); }

}  // namespace

std::optional<Humanoid> ReadHumanoid(const Context& c) {
  const auto& extensions = c.model.extensions;
  // A VRM animation (.vrma) maps its humanoid as VRM 1.0 does, under an extension of its own.
  const char* vrm1_name = extensions.count("VRMC_vrm") != 0 ? "VRMC_vrm" : "VRMC_vrm_animation";
  const auto vrm1 = extensions.find(vrm1_name);
  const auto vrm0 = extensions.find("VRM");
  if (vrm1 == extensions.end() && vrm0 == extensions.end()) return std::nullopt;
  Humanoid h;
  const int n = static_cast<int>(c.model.nodes.size());
  const auto add = [&](const std::string& bone, const tinygltf::Value& node, const std::string& where) {
    const std::optional<int> index = IndexOf(node);
    if (bone.empty()) {
      c.Warn(Cat(where, ": has no bone name; skipped"));
    } else if (!index || *index < 0 || *index >= n) {
      c.Warn(Cat(where, " ", QuotedName(bone), ": node ", index ? Str(*index) : std::string("(not a number)"),
                 " is not a node of this file; skipped"));
    } else {
      h.bones.push_back({bone, *index});
    }
  };
  if (vrm1 != extensions.end()) {
    if (vrm0 != extensions.end()) c.Warn(Cat("has both VRM 0.x and VRM 1.0 extensions; reading VRM 1.0 (", vrm1_name, ")"));
    h.version = 1;
    const tinygltf::Value& ext = vrm1->second;
    h.title = StringOf(Member(Member(ext, "meta"), "name"));
    const tinygltf::Value& bones = Member(Member(ext, "humanoid"), "humanBones");
    if (!bones.IsObject()) {
      c.Warn(Cat(vrm1_name, ".humanoid.humanBones is not an object; no humanoid roles"));
      return h;
    }
    for (const std::string& key : bones.Keys()) add(key, Member(Member(bones, key), "node"), Cat(vrm1_name, " humanBones"));
  } else {
    h.version = 0;
    const tinygltf::Value& ext = vrm0->second;
    h.title = StringOf(Member(Member(ext, "meta"), "title"));
    const tinygltf::Value& bones = Member(Member(ext, "humanoid"), "humanBones");
    if (!bones.IsArray()) {
      c.Warn("VRM.humanoid.humanBones is not an array; no humanoid roles");
      return h;
    }
    for (size_t i = 0; i < bones.ArrayLen(); ++i) {
      const tinygltf::Value& entry = bones.Get(static_cast<int>(i));
      add(StringOf(Member(entry, "bone")), Member(entry, "node"), Cat("VRM humanBones[", Str(i), "]"));
    }
  }
  return h;
}

std::optional<tinygltf::Skin> HumanoidSkin(const tinygltf::Model& model, const Humanoid& humanoid) {
  if (!model.skins.empty() || humanoid.version != 1 || humanoid.bones.empty()) return std::nullopt;
  tinygltf::Skin skin;
  for (const HumanBone& b : humanoid.bones) {
    if (std::find(skin.joints.begin(), skin.joints.end(), b.node) == skin.joints.end()) skin.joints.push_back(b.node);
  }
  return skin;
}

int BodySkin(const tinygltf::Model& model, const Humanoid& humanoid) {
  int hips = -1;
  for (const HumanBone& b : humanoid.bones) {
    if (b.bone == "hips") hips = b.node;
  }
  int best = -1;
  size_t best_count = 0;
  for (size_t i = 0; i < model.skins.size(); ++i) {
    const std::vector<int>& joints = model.skins[i].joints;
    if (hips < 0 || std::find(joints.begin(), joints.end(), hips) == joints.end()) continue;
    size_t count = 0;
    for (const HumanBone& b : humanoid.bones) count += std::count(joints.begin(), joints.end(), b.node) > 0 ? 1 : 0;
    if (best < 0 || count > best_count) {
      best = static_cast<int>(i);
      best_count = count;
    }
  }
  return best;
}

std::vector<Role> HumanoidRoles(const Context& c, const Humanoid& humanoid, const std::vector<int>& joint_nodes,
                                int skin) {
  const NameFamily& family = *FindFamily(humanoid.version == 0 ? "unity" : "vrm1");
  std::vector<Role> roles(joint_nodes.size(), Role::kCount);
  std::vector<std::string> not_joints;
  std::map<Role, std::string> given;
  for (const HumanBone& b : humanoid.bones) {
    const auto it = std::find(joint_nodes.begin(), joint_nodes.end(), b.node);
    if (it == joint_nodes.end()) {
      not_joints.push_back(Cat(QuotedName(b.bone), " (", c.NodeLabel(b.node), ")"));
      continue;
    }
    const Role role = RoleOfName(family, b.bone);
    if (role == Role::kCount) continue;  // eyes, jaw...: humanoid bones no Role stands for
    Role& slot = roles[static_cast<size_t>(it - joint_nodes.begin())];
    if (given.count(role) != 0 || slot != Role::kCount) {
      c.Warn(Cat("VRM humanoid bone ", QuotedName(b.bone), " (", c.NodeLabel(b.node),
                 ") repeats a bone or a node; the first is kept"));
      continue;
    }
    slot = role;
    given[role] = b.bone;
  }
  if (!not_joints.empty()) {
    c.Warn(Cat("VRM humanoid bones that are not joints of ", c.SkinLabel(skin), " have no role: ", List(not_joints)));
  }
  return roles;
}

AxisConvention CharacterAxes(const std::optional<Humanoid>& humanoid) {
  AxisConvention axes{Axis::kPosY, Axis::kPosZ, Handedness::kRight, 1.0};
  if (humanoid && humanoid->version == 0) axes.forward = Axis::kNegZ;
  return axes;
}

}  // namespace animera::gltf
