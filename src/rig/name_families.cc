// SPDX-License-Identifier: MIT
#include "rig/name_families.h"

#include <array>
#include <unordered_map>

#include "rig/system_skeletons.h"

namespace animera {

namespace {

using enum Role;

// Alias rows are spelled through this so that primary rows can leave `alias` to its default.
constexpr FamilyJoint Alias(Role role, std::string_view joint) { return FamilyJoint{role, joint, true}; }

// CMU's BVH conversions (cgspeed), as in 01_01.bvh. LowerBack, LHipJoint, Neck1, LeftFingerBase and
// LFingers have no role: the rig builder composes such skipped joints into the next mapped child.
constexpr FamilyJoint kCmu[] = {
    {kHips, "Hips"},
    {kSpine, "Spine"},
    {kChest, "Spine1"},
    {kNeck, "Neck"},
    {kHead, "Head"},
    {kLeftShoulder, "LeftShoulder"},
    {kLeftUpperArm, "LeftArm"},
    {kLeftLowerArm, "LeftForeArm"},
    {kLeftHand, "LeftHand"},
    {kRightShoulder, "RightShoulder"},
    {kRightUpperArm, "RightArm"},
    {kRightLowerArm, "RightForeArm"},
    {kRightHand, "RightHand"},
    {kLeftUpperLeg, "LeftUpLeg"},
    {kLeftLowerLeg, "LeftLeg"},
    {kLeftFoot, "LeftFoot"},
    {kLeftToes, "LeftToeBase"},
    {kRightUpperLeg, "RightUpLeg"},
    {kRightLowerLeg, "RightLeg"},
    {kRightFoot, "RightFoot"},
    {kRightToes, "RightToeBase"},
    {kLeftThumb1, "LThumb"},
    {kRightThumb1, "RThumb"},
};

// Biovision-style BVH, as in Boxing_Toes.bvh. Its LeftShoulder is the upper arm (the clavicle is
// LeftCollar), unlike every other family here.
constexpr FamilyJoint kBiovision[] = {
    {kHips, "Hips"},
    {kSpine, "Ab"},
    {kChest, "Chest"},
    {kNeck, "Neck"},
    {kHead, "Head"},
    {kLeftShoulder, "LeftCollar"},
    {kLeftUpperArm, "LeftShoulder"},
    {kLeftLowerArm, "LeftElbow"},
    {kLeftHand, "LeftWrist"},
    {kRightShoulder, "RightCollar"},
    {kRightUpperArm, "RightShoulder"},
    {kRightLowerArm, "RightElbow"},
    {kRightHand, "RightWrist"},
    {kLeftUpperLeg, "LeftHip"},
    {kLeftLowerLeg, "LeftKnee"},
    {kLeftFoot, "LeftAnkle"},
    {kLeftToes, "LeftToes"},
    {kRightUpperLeg, "RightHip"},
    {kRightLowerLeg, "RightKnee"},
    {kRightFoot, "RightAnkle"},
    {kRightToes, "RightToes"},
};

// iPi Mocap Studio's default BVH export, as far as we know it (no captures to check against).
// LShoulder is the upper arm, as in Biovision.
constexpr FamilyJoint kIpi[] = {
    {kHips, "Hip"},
    Alias(kHips, "Hips"),
    {kSpine, "LowerSpine"},
    {kChest, "MiddleSpine"},
    {kUpperChest, "Chest"},
    {kNeck, "Neck"},
    {kHead, "Head"},
    {kLeftShoulder, "LClavicle"},
    {kLeftUpperArm, "LShoulder"},
    {kLeftLowerArm, "LForearm"},
    {kLeftHand, "LHand"},
    {kRightShoulder, "RClavicle"},
    {kRightUpperArm, "RShoulder"},
    {kRightLowerArm, "RForearm"},
    {kRightHand, "RHand"},
    {kLeftUpperLeg, "LThigh"},
    {kLeftLowerLeg, "LShin"},
    {kLeftFoot, "LFoot"},
    {kLeftToes, "LToe"},
    {kRightUpperLeg, "RThigh"},
    {kRightLowerLeg, "RShin"},
    {kRightFoot, "RFoot"},
    {kRightToes, "RToe"},
};

// Maya HumanIK and Mixamo (whose "mixamorig:" namespace and HumanIK's "Character1_" prefix are removed
// by NormalizeJointName). Spine, Spine1, Spine2 are spine, chest and upper chest, as Unity maps them.
constexpr FamilyJoint kHumanIk[] = {
    {kHips, "Hips"},
    {kSpine, "Spine"},
    {kChest, "Spine1"},
    {kUpperChest, "Spine2"},
    {kNeck, "Neck"},
    {kHead, "Head"},
    {kLeftShoulder, "LeftShoulder"},
    {kLeftUpperArm, "LeftArm"},
    {kLeftLowerArm, "LeftForeArm"},
    {kLeftHand, "LeftHand"},
    {kRightShoulder, "RightShoulder"},
    {kRightUpperArm, "RightArm"},
    {kRightLowerArm, "RightForeArm"},
    {kRightHand, "RightHand"},
    {kLeftUpperLeg, "LeftUpLeg"},
    {kLeftLowerLeg, "LeftLeg"},
    {kLeftFoot, "LeftFoot"},
    {kLeftToes, "LeftToeBase"},
    {kRightUpperLeg, "RightUpLeg"},
    {kRightLowerLeg, "RightLeg"},
    {kRightFoot, "RightFoot"},
    {kRightToes, "RightToeBase"},
    {kLeftThumb1, "LeftHandThumb1"},
    {kLeftThumb2, "LeftHandThumb2"},
    {kLeftThumb3, "LeftHandThumb3"},
    {kLeftIndex1, "LeftHandIndex1"},
    {kLeftIndex2, "LeftHandIndex2"},
    {kLeftIndex3, "LeftHandIndex3"},
    {kLeftMiddle1, "LeftHandMiddle1"},
    {kLeftMiddle2, "LeftHandMiddle2"},
    {kLeftMiddle3, "LeftHandMiddle3"},
    {kLeftRing1, "LeftHandRing1"},
    {kLeftRing2, "LeftHandRing2"},
    {kLeftRing3, "LeftHandRing3"},
    {kLeftLittle1, "LeftHandPinky1"},
    {kLeftLittle2, "LeftHandPinky2"},
    {kLeftLittle3, "LeftHandPinky3"},
    {kRightThumb1, "RightHandThumb1"},
    {kRightThumb2, "RightHandThumb2"},
    {kRightThumb3, "RightHandThumb3"},
    {kRightIndex1, "RightHandIndex1"},
    {kRightIndex2, "RightHandIndex2"},
    {kRightIndex3, "RightHandIndex3"},
    {kRightMiddle1, "RightHandMiddle1"},
    {kRightMiddle2, "RightHandMiddle2"},
    {kRightMiddle3, "RightHandMiddle3"},
    {kRightRing1, "RightHandRing1"},
    {kRightRing2, "RightHandRing2"},
    {kRightRing3, "RightHandRing3"},
    {kRightLittle1, "RightHandPinky1"},
    {kRightLittle2, "RightHandPinky2"},
    {kRightLittle3, "RightHandPinky3"},
};

// Unity Humanoid bone names; VRM's humanBone names are their camelCase and normalise to the same.
// VRoid's node names (J_Bip_L_UpperArm...) normalise to these too, except toes and fingers, which are
// listed as aliases. The thumb follows Unity and VRM 0.x (Proximal is the first joint); VRM 1.0 renamed
// it, see kVrm1.
constexpr FamilyJoint kUnity[] = {
    {kHips, "Hips"},
    {kSpine, "Spine"},
    {kChest, "Chest"},
    {kUpperChest, "UpperChest"},
    {kNeck, "Neck"},
    {kHead, "Head"},
    {kLeftShoulder, "LeftShoulder"},
    {kLeftUpperArm, "LeftUpperArm"},
    {kLeftLowerArm, "LeftLowerArm"},
    {kLeftHand, "LeftHand"},
    {kRightShoulder, "RightShoulder"},
    {kRightUpperArm, "RightUpperArm"},
    {kRightLowerArm, "RightLowerArm"},
    {kRightHand, "RightHand"},
    {kLeftUpperLeg, "LeftUpperLeg"},
    {kLeftLowerLeg, "LeftLowerLeg"},
    {kLeftFoot, "LeftFoot"},
    {kLeftToes, "LeftToes"},
    Alias(kLeftToes, "LeftToeBase"),
    {kRightUpperLeg, "RightUpperLeg"},
    {kRightLowerLeg, "RightLowerLeg"},
    {kRightFoot, "RightFoot"},
    {kRightToes, "RightToes"},
    Alias(kRightToes, "RightToeBase"),
    {kLeftThumb1, "LeftThumbProximal"},
    {kLeftThumb2, "LeftThumbIntermediate"},
    {kLeftThumb3, "LeftThumbDistal"},
    {kLeftIndex1, "LeftIndexProximal"},
    {kLeftIndex2, "LeftIndexIntermediate"},
    {kLeftIndex3, "LeftIndexDistal"},
    {kLeftMiddle1, "LeftMiddleProximal"},
    {kLeftMiddle2, "LeftMiddleIntermediate"},
    {kLeftMiddle3, "LeftMiddleDistal"},
    {kLeftRing1, "LeftRingProximal"},
    {kLeftRing2, "LeftRingIntermediate"},
    {kLeftRing3, "LeftRingDistal"},
    {kLeftLittle1, "LeftLittleProximal"},
    {kLeftLittle2, "LeftLittleIntermediate"},
    {kLeftLittle3, "LeftLittleDistal"},
    {kRightThumb1, "RightThumbProximal"},
    {kRightThumb2, "RightThumbIntermediate"},
    {kRightThumb3, "RightThumbDistal"},
    {kRightIndex1, "RightIndexProximal"},
    {kRightIndex2, "RightIndexIntermediate"},
    {kRightIndex3, "RightIndexDistal"},
    {kRightMiddle1, "RightMiddleProximal"},
    {kRightMiddle2, "RightMiddleIntermediate"},
    {kRightMiddle3, "RightMiddleDistal"},
    {kRightRing1, "RightRingProximal"},
    {kRightRing2, "RightRingIntermediate"},
    {kRightRing3, "RightRingDistal"},
    {kRightLittle1, "RightLittleProximal"},
    {kRightLittle2, "RightLittleIntermediate"},
    {kRightLittle3, "RightLittleDistal"},
    Alias(kLeftThumb1, "LeftThumb1"),
    Alias(kLeftThumb2, "LeftThumb2"),
    Alias(kLeftThumb3, "LeftThumb3"),
    Alias(kLeftIndex1, "LeftIndex1"),
    Alias(kLeftIndex2, "LeftIndex2"),
    Alias(kLeftIndex3, "LeftIndex3"),
    Alias(kLeftMiddle1, "LeftMiddle1"),
    Alias(kLeftMiddle2, "LeftMiddle2"),
    Alias(kLeftMiddle3, "LeftMiddle3"),
    Alias(kLeftRing1, "LeftRing1"),
    Alias(kLeftRing2, "LeftRing2"),
    Alias(kLeftRing3, "LeftRing3"),
    Alias(kLeftLittle1, "LeftLittle1"),
    Alias(kLeftLittle2, "LeftLittle2"),
    Alias(kLeftLittle3, "LeftLittle3"),
    Alias(kRightThumb1, "RightThumb1"),
    Alias(kRightThumb2, "RightThumb2"),
    Alias(kRightThumb3, "RightThumb3"),
    Alias(kRightIndex1, "RightIndex1"),
    Alias(kRightIndex2, "RightIndex2"),
    Alias(kRightIndex3, "RightIndex3"),
    Alias(kRightMiddle1, "RightMiddle1"),
    Alias(kRightMiddle2, "RightMiddle2"),
    Alias(kRightMiddle3, "RightMiddle3"),
    Alias(kRightRing1, "RightRing1"),
    Alias(kRightRing2, "RightRing2"),
    Alias(kRightRing3, "RightRing3"),
    Alias(kRightLittle1, "RightLittle1"),
    Alias(kRightLittle2, "RightLittle2"),
    Alias(kRightLittle3, "RightLittle3"),
};

// VRM 1.0: Unity's table with the thumb renamed. Its Metacarpal, Proximal, Distal are the bones Unity and
// VRM 0.x call Proximal, Intermediate, Distal, so "ThumbProximal" names the first thumb joint in one and
// the second in the other; which family a skeleton is decides it (a VRM 1.0 rig has ThumbMetacarpal).
constexpr auto kVrm1 = [] {
  std::array<FamilyJoint, std::size(kUnity)> rows{};
  for (size_t i = 0; i < rows.size(); ++i) {
    rows[i] = kUnity[i];
    if (rows[i].alias) continue;
    if (rows[i].role == kLeftThumb1) rows[i].joint = "LeftThumbMetacarpal";
    if (rows[i].role == kLeftThumb2) rows[i].joint = "LeftThumbProximal";
    if (rows[i].role == kRightThumb1) rows[i].joint = "RightThumbMetacarpal";
    if (rows[i].role == kRightThumb2) rows[i].joint = "RightThumbProximal";
  }
  return rows;
}();

// Unreal mannequin, UE4 and UE5. spine_01..03 are spine, chest and upper chest in both, so one table
// serves both and a UE4 and a UE5 rig map onto each other joint for joint; UE5's spine_04, spine_05
// and neck_02 have no role, like "root" above the pelvis and the twist, metacarpal and IK bones.
constexpr FamilyJoint kUnreal[] = {
    {kHips, "pelvis"},
    {kSpine, "spine_01"},
    {kChest, "spine_02"},
    {kUpperChest, "spine_03"},
    {kNeck, "neck_01"},
    {kHead, "head"},
    {kLeftShoulder, "clavicle_l"},
    {kLeftUpperArm, "upperarm_l"},
    {kLeftLowerArm, "lowerarm_l"},
    {kLeftHand, "hand_l"},
    {kRightShoulder, "clavicle_r"},
    {kRightUpperArm, "upperarm_r"},
    {kRightLowerArm, "lowerarm_r"},
    {kRightHand, "hand_r"},
    {kLeftUpperLeg, "thigh_l"},
    {kLeftLowerLeg, "calf_l"},
    {kLeftFoot, "foot_l"},
    {kLeftToes, "ball_l"},
    {kRightUpperLeg, "thigh_r"},
    {kRightLowerLeg, "calf_r"},
    {kRightFoot, "foot_r"},
    {kRightToes, "ball_r"},
    {kLeftThumb1, "thumb_01_l"},
    {kLeftThumb2, "thumb_02_l"},
    {kLeftThumb3, "thumb_03_l"},
    {kLeftIndex1, "index_01_l"},
    {kLeftIndex2, "index_02_l"},
    {kLeftIndex3, "index_03_l"},
    {kLeftMiddle1, "middle_01_l"},
    {kLeftMiddle2, "middle_02_l"},
    {kLeftMiddle3, "middle_03_l"},
    {kLeftRing1, "ring_01_l"},
    {kLeftRing2, "ring_02_l"},
    {kLeftRing3, "ring_03_l"},
    {kLeftLittle1, "pinky_01_l"},
    {kLeftLittle2, "pinky_02_l"},
    {kLeftLittle3, "pinky_03_l"},
    {kRightThumb1, "thumb_01_r"},
    {kRightThumb2, "thumb_02_r"},
    {kRightThumb3, "thumb_03_r"},
    {kRightIndex1, "index_01_r"},
    {kRightIndex2, "index_02_r"},
    {kRightIndex3, "index_03_r"},
    {kRightMiddle1, "middle_01_r"},
    {kRightMiddle2, "middle_02_r"},
    {kRightMiddle3, "middle_03_r"},
    {kRightRing1, "ring_01_r"},
    {kRightRing2, "ring_02_r"},
    {kRightRing3, "ring_03_r"},
    {kRightLittle1, "pinky_01_r"},
    {kRightLittle2, "pinky_02_r"},
    {kRightLittle3, "pinky_03_r"},
};

// Table order decides the ties DetectFamily's count of missing roles leaves: CMU before HumanIK, which
// share most body names.
constexpr NameFamily kFamilies[] = {
    {"cmu", "CMU motion capture BVH", kCmu},
    {"biovision", "Biovision-style BVH (Boxing_Toes.bvh)", kBiovision},
    {"ipi", "iPi Mocap Studio BVH", kIpi},
    {"humanik", "Maya HumanIK / Mixamo", kHumanIk},
    {"unity", "Unity Humanoid / VRM 0.x / VRoid", kUnity},
    {"vrm1", "VRM 1.0 humanoid", kVrm1},
    {"unreal", "Unreal Engine mannequin, UE4 and UE5", kUnreal},
};

// VRM's humanBone spelling, so messages and map comments use names people already know.
constexpr std::string_view kRoleNames[] = {
    "hips",          "spine",         "chest",        "upperChest",   "neck",          "head",
    "leftShoulder",  "leftUpperArm",  "leftLowerArm", "leftHand",     "rightShoulder", "rightUpperArm",
    "rightLowerArm", "rightHand",     "leftUpperLeg", "leftLowerLeg", "leftFoot",      "leftToes",
    "rightUpperLeg", "rightLowerLeg", "rightFoot",    "rightToes",    "leftThumb1",    "leftThumb2",
    "leftThumb3",    "leftIndex1",    "leftIndex2",   "leftIndex3",   "leftMiddle1",   "leftMiddle2",
    "leftMiddle3",   "leftRing1",     "leftRing2",    "leftRing3",    "leftLittle1",   "leftLittle2",
    "leftLittle3",   "rightThumb1",   "rightThumb2",  "rightThumb3",  "rightIndex1",   "rightIndex2",
    "rightIndex3",   "rightMiddle1",  "rightMiddle2", "rightMiddle3", "rightRing1",    "rightRing2",
    "rightRing3",    "rightLittle1",  "rightLittle2", "rightLittle3",
};
static_assert(std::size(kRoleNames) == static_cast<size_t>(kCount));

}  // namespace

std::string_view RoleName(Role role) {
  const auto i = static_cast<size_t>(role);
  return i < std::size(kRoleNames) ? kRoleNames[i] : std::string_view("none");
}

std::span<const NameFamily> NameFamilies() {
  // The mocap systems' families (rig/system_skeletons.h) after the file families, so ties go to these.
  static const std::vector<NameFamily> all = [] {
    std::vector<NameFamily> families(std::begin(kFamilies), std::end(kFamilies));
    for (const SystemSkeleton& s : SystemSkeletons()) families.push_back({s.name, s.description, s.joints});
    return families;
  }();
  return all;
}

const NameFamily* FindFamily(std::string_view id) {
  for (const NameFamily& family : NameFamilies()) {
    if (family.id == id) return &family;
  }
  return nullptr;
}


std::vector<Role> AssignRoles(const Skeleton& skeleton, const NameFamily& family) {
  std::unordered_map<std::string, std::vector<size_t>> joints_by_name;
  for (size_t j = 0; j < skeleton.size(); ++j) {
    joints_by_name[NormalizeJointName(skeleton[j].name)].push_back(j);
  }

  std::vector<Role> roles(skeleton.size(), kCount);
  std::array<bool, static_cast<size_t>(kCount)> taken{};
  for (const FamilyJoint& row : family.joints) {
    bool& role_taken = taken[static_cast<size_t>(row.role)];
    if (role_taken) continue;
    const auto it = joints_by_name.find(NormalizeJointName(row.joint));
    if (it == joints_by_name.end()) continue;
    for (const size_t j : it->second) {
      if (roles[j] != kCount) continue;
      roles[j] = row.role;
      role_taken = true;
      break;
    }
  }
  return roles;
}

FamilyMatch DetectFamily(const Skeleton& skeleton) {
  FamilyMatch best;
  const NameFamily* best_family = nullptr;
  size_t best_missing = 0;
  for (const NameFamily& family : NameFamilies()) {
    size_t matched = 0;
    for (const Role role : AssignRoles(skeleton, family)) matched += role != kCount ? 1 : 0;
    // On a tie the family with fewer roles the skeleton lacks fits it better: Axis Neuron's bones bear
    // HumanIK's names, but HumanIK has toes and Axis Neuron none.
    std::array<bool, static_cast<size_t>(kCount)> roles{};
    for (const FamilyJoint& row : family.joints) roles[static_cast<size_t>(row.role)] = true;
    size_t missing = 0;
    for (const bool has : roles) missing += has ? 1 : 0;
    missing -= matched;
    if (matched > best.matched || (matched == best.matched && best_family != nullptr && missing < best_missing)) {
      best.matched = matched;
      best_family = &family;
      best_missing = missing;
    }
  }
  if (best.matched >= kMinFamilyMatch) best.family = best_family;
  return best;
}

Role RoleOfName(const NameFamily& family, std::string_view name) {
  const std::string normalized = NormalizeJointName(name);
  for (const FamilyJoint& row : family.joints) {
    if (NormalizeJointName(row.joint) == normalized) return row.role;
  }
  return Role::kCount;
}

}  // namespace animera
