// SPDX-License-Identifier: MIT
//
// The hand-written FBX rig (tools/make_test_fbx.py; fbx_harness.h): pivots, pre and post rotations, a scaled
// parent, Z up and inches, its rest and its take against the FBX SDK's transform formula written out here,
// clips picked by name, and an animation-only file.
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "math/axes.h"
#include "fbx_harness.h"

namespace animera {
namespace {

using namespace fbx_harness;

constexpr double kPi = 3.14159265358979323846;

std::string PivotsTakeOnly() { return TestData("characters/pivots_take_only.fbx"); }

// World rotations of one frame of a clip, root first.
std::vector<dquat> FrameWorld(const Skeleton& skeleton, const Motion& motion, size_t frame) {
  std::vector<dquat> world(skeleton.size());
  for (size_t j = 0; j < skeleton.size(); ++j) {
    const dquat local = ToGlmD(motion.Frame(frame)[j]);
    world[j] = skeleton[j].parent == kNoParent ? local : world[skeleton[j].parent] * local;
  }
  return world;
}

// --- The hand-written rig: pivots, pre and post rotations, a scaled parent, Z up, inches ---------------------------
// The same nodes as tools/make_test_fbx.py, and the FBX SDK's formula for a node's local transform:
//   T * Roff * Rp * Rpre * R * Rpost^-1 * Rp^-1 * Soff * Sp * S * Sp^-1,
// with R in the node's rotation order and Rpre, Rpost always XYZ (X applied first).

struct FbxNode {
  std::string name;
  int parent;
  dvec3 t{0.0}, r{0.0}, s{1.0};
  std::string order = "XYZ";
  dvec3 pre{0.0}, post{0.0}, roff{0.0}, rpivot{0.0}, soff{0.0}, spivot{0.0};
};

dmat4 Euler(const dvec3& degrees, const std::string& order) {
  dmat4 m(1.0);
  for (char axis : order) {
    dvec3 unit(0.0);
    unit[axis - 'X'] = 1;
    m = glm::rotate(dmat4(1.0), degrees[axis - 'X'] * kPi / 180, unit) * m;
  }
  return m;
}

dmat4 FbxLocal(const FbxNode& n) {
  const auto tr = [](const dvec3& v) { return glm::translate(dmat4(1.0), v); };
  return tr(n.t) * tr(n.roff) * tr(n.rpivot) * Euler(n.pre, "XYZ") * Euler(n.r, n.order) *
         glm::inverse(Euler(n.post, "XYZ")) * tr(-n.rpivot) * tr(n.soff) * tr(n.spivot) * glm::scale(dmat4(1.0), n.s) *
         tr(-n.spivot);
}

struct PivotRig {
  std::vector<FbxNode> nodes;

  PivotRig() {
    nodes.push_back({"Rig", -1, {0, 0, 0}, {90, 0, 0}, {2, 2, 2}});
    FbxNode hips{"Hips", 0, {0, 40, 0}, {0, 30, 0}};
    hips.pre = {-90, 0, 0};
    FbxNode spine{"Spine", 1, {0, 0, 10}, {10, 0, 0}};
    spine.pre = {0, 0, 90};
    spine.post = {0, 45, 0};
    spine.roff = {1, 2, 3};
    spine.rpivot = {0.5, -1, 0.25};
    spine.soff = {0.25, 0, 0};
    spine.spivot = {0.1, 0.2, 0.3};
    FbxNode head{"Head", 2, {12, 0, 0}, {5, 10, 15}};
    head.order = "ZYX";
    head.pre = {0, 0, -90};
    FbxNode arm{"Arm", 2, {10, 2, 0}};
    arm.pre = {0, 0, -60};
    arm.post = {30, 0, 0};
    nodes.insert(nodes.end(), {hips, spine, head, arm});
  }

  FbxNode& operator[](const std::string& name) {
    return *std::find_if(nodes.begin(), nodes.end(), [&](const FbxNode& n) { return n.name == name; });
  }

  dmat4 World(const std::string& name) {
    const FbxNode& n = (*this)[name];
    return n.parent < 0 ? FbxLocal(n) : World(nodes[n.parent].name) * FbxLocal(n);
  }

  // The take "Wave" at `seconds`: Hips rises 40 -> 50, Spine turns about X 10 -> 40, Arm about Z 0 -> 30
  // -> 90 (keys at 0, 0.5 and 1 s).
  void Wave(double seconds) {
    (*this)["Hips"].t.y = 40 + 10 * seconds;
    (*this)["Spine"].r.x = 10 + 30 * seconds;
    (*this)["Arm"].r.z = seconds <= 0.5 ? 60 * seconds : 30 + 120 * (seconds - 0.5);
  }
};

void ExpectRestIsTheFbxFormula(const Skeleton& s, const std::vector<std::string>& joints) {
  PivotRig rig;
  const RestPose rest = ComputeRestPose(s);
  ASSERT_EQ(s.size(), joints.size());
  for (size_t j = 0; j < joints.size(); ++j) {
    SCOPED_TRACE(joints[j]);
    EXPECT_EQ(s[j].name, joints[j]);
    const dmat4 expected = rig.World(joints[j]);
    EXPECT_LT(glm::length(rest.world_position[j] - dvec3(expected[3])), 1e-4);
    EXPECT_TRUE(RotationNear(rest.world_rotation[j], RotationOf(expected), 1e-6));
  }
}

TEST(FbxPivots, RestTransformsAreTheFbxFormulaWithHelperNodesFolded) {
  Result<CharacterFile> file = LoadCharacter(Pivots());
  ASSERT_TRUE(file) << file.message();
  ExpectWellFormed(file->skeleton);
  // Z up, facing -Y, right-handed, inches: as GlobalSettings says, with the data left in those axes.
  EXPECT_EQ(file->skeleton.axes(), (AxisConvention{Axis::kPosZ, Axis::kNegY, Handedness::kRight, 100.0 / 2.54}));
  // The scaled "Rig" null above the one top bone is folded into it.
  ExpectRestIsTheFbxFormula(file->skeleton, {"Hips", "Spine", "Head", "Arm"});
  // The bind pose (the clusters' TransformLink, the FBX formula computed by the script) and the node pose
  // (assimp's helper nodes folded here) agree: no warning about them.
  EXPECT_FALSE(Mentions(AllWarnings(*file), "bind pose")) << AllWarnings(*file);
  // Head_end is Head's end site, 8 units along its Y, in world units (Rig scales by 2).
  const Joint& head = file->skeleton[file->skeleton.Find("Head")];
  ASSERT_TRUE(head.end_site.has_value());
  EXPECT_LT(glm::length(dvec3(*head.end_site) - dvec3(0, 16, 0)), 1e-4);
}

TEST(FbxPivots, TheTakeTurnsEveryJointAsTheFbxFormulaSays) {
  Result<CharacterFile> file = LoadCharacter(Pivots());
  ASSERT_TRUE(file) << file.message();
  ExpectMotionShape(*file, 31, 30.0);
  const Skeleton& s = file->skeleton;
  for (size_t f = 0; f < 31; ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    PivotRig rig;
    rig.Wave(static_cast<double>(f) / 30.0);
    const std::vector<dquat> world = FrameWorld(s, *file->motion, f);
    for (size_t j = 0; j < s.size(); ++j) {
      // Arm turns through a pre and a post rotation (assimp's one-channel case), Spine through its pivot
      // chain (one channel per component), Head not at all.
      EXPECT_TRUE(RotationNear(world[j], RotationOf(rig.World(s[j].name)), 1e-5)) << s[j].name;
    }
    EXPECT_LT(glm::length(dvec3(file->motion->root_positions[f]) - dvec3(rig.World("Hips")[3])), 1e-4);
  }
  // Turning about a pivot moves Spine's origin, which a clip of rotations cannot hold.
  EXPECT_TRUE(Mentions(AllWarnings(*file), "take 'Wave': moves Spine away from the rest offset"));
}

TEST(FbxPivots, AClipIsPickedByName) {
  LoadOptions options;
  options.clip = "Still";
  Result<CharacterFile> file = LoadCharacter(Pivots(), options);
  ASSERT_TRUE(file) << file.message();
  ExpectMotionShape(*file, 1, 30.0);
  PivotRig rig;
  rig["Arm"].r.z = 20;
  const std::vector<dquat> world = FrameWorld(file->skeleton, *file->motion, 0);
  for (size_t j = 0; j < file->skeleton.size(); ++j) {
    EXPECT_TRUE(RotationNear(world[j], RotationOf(rig.World(file->skeleton[j].name)), 1e-5)) << file->skeleton[j].name;
  }

  options.clip = "Walk";
  Result<CharacterFile> missing = LoadCharacter(Pivots(), options);
  ASSERT_FALSE(missing);
  EXPECT_TRUE(Mentions(missing.message(), Pivots() + ": no take named 'Walk' (takes: 'Wave', 'Still')"));
}

TEST(FbxPivots, AnAnimationOnlyFileIsItsAnimatedNodes) {
  Result<CharacterFile> file = LoadCharacter(PivotsTakeOnly());
  ASSERT_TRUE(file) << file.message();
  ExpectWellFormed(file->skeleton);
  // No skin: the joints are the animated nodes (Hips, Spine, Arm) and the nodes between them; Head is
  // not animated and not between, so it is not a joint. The rest pose is the node pose.
  ExpectRestIsTheFbxFormula(file->skeleton, {"Hips", "Spine", "Arm"});
  ExpectMotionShape(*file, 31, 30.0);
  PivotRig rig;
  rig.Wave(1.0);
  const std::vector<dquat> world = FrameWorld(file->skeleton, *file->motion, 30);
  EXPECT_TRUE(RotationNear(world[2], RotationOf(rig.World("Arm")), 1e-5));
}

}  // namespace
}  // namespace animera
