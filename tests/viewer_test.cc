// SPDX-License-Identifier: MIT
//
// The viewer's model without sockets (viewer_harness.h): kinematics in the display frame, fidelity, the
// feed's JSON, the viewer's address, and the contact markers of a frame message.
#include <algorithm>
#include <cmath>

#include "io/bvh.h"
#include "kernel/retarget_job.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"
#include "viewer/contact_markers.h"
#include "viewer_harness.h"

namespace animera::viewer {
namespace {

using namespace harness;
using nlohmann::json;

TEST(ViewModel, WorldPoseMatchesTheSkeletonsOwnKinematicsInTheDisplayFrame) {
  const Skeleton cmu = Builtin("cmu.bvh");
  const std::vector<Quat> pose = SomePose(cmu.size());
  WorldPose world;
  ComputeWorldPose(cmu, cmu.axes(), pose, 0, Vec3(10, 20, 30), world);
  const std::vector<glm::dvec3> want = ReferencePositions(cmu, pose, 0, Vec3(10, 20, 30));
  ASSERT_EQ(world.positions.size(), cmu.size());
  for (size_t j = 0; j < cmu.size(); ++j) {
    EXPECT_NEAR(glm::distance(glm::dvec3(world.positions[j]), want[j]), 0.0, 1e-5) << cmu[j].name;
  }
  EXPECT_NEAR(world.positions[0].z, 0.30f, 1e-6) << "centimetres become metres";
}

TEST(ViewModel, AZUpMillimetreSkeletonStandsUpInMetres) {
  SkeletonBuilder b("zup");
  b.SetAxes(ParseAxisConvention("up=z,forward=x,hand=right,unit=mm").value());
  b.Add("root", "", Vec3(0.0f));
  b.Add("head", "root", Vec3(0, 0, 1500));
  const Skeleton s = b.Build().value();
  WorldPose world;
  ComputeWorldPose(s, s.axes(), {}, -1, Vec3(0.0f), world);
  EXPECT_NEAR(world.positions[1].x, 0.0f, 1e-6);
  EXPECT_NEAR(world.positions[1].y, 1.5f, 1e-6);
  EXPECT_NEAR(world.positions[1].z, 0.0f, 1e-6);
  // Its own up axis (z) is the display's up (y).
  const auto basis = DisplayBasis(s.axes());
  EXPECT_NEAR(basis[2].y, 1.0f, 1e-6);
}

TEST(ViewModel, FidelityIsTheAngleBetweenBoneDirections) {
  const Skeleton humanik = Builtin("humanik.skel");
  const Retarget same = BuildRetarget(humanik, humanik, AutoJointMap(humanik, humanik)).value();
  const std::vector<MappedBone> bones = MappedBones(humanik, humanik, same.coverage);
  ASSERT_GE(bones.size(), 10u);
  std::vector<Quat> pose(humanik.size());
  for (size_t j = 0; j < humanik.size(); ++j) pose[j] = humanik[j].rest_rotation;
  WorldPose source, target;
  ComputeWorldPose(humanik, humanik.axes(), pose, -1, Vec3(0.0f), source);
  ComputeWorldPose(humanik, humanik.axes(), pose, -1, Vec3(0.0f), target);
  std::vector<std::optional<float>> degrees = BoneAngles(source, target, bones, humanik.size());
  size_t measured = 0;
  for (const auto& d : degrees) {
    if (!d) continue;
    ++measured;
    EXPECT_NEAR(*d, 0.0f, 0.05f);
  }
  EXPECT_EQ(measured, bones.size());
  EXPECT_FALSE(degrees[0].has_value()) << "the hips branch: no one bone";

  // Turn the left forearm 40 degrees about an axis across its bone: its bone alone is 40 degrees off.
  const int forearm = humanik.Find("LeftForeArm");
  const int hand = humanik.Find("LeftHand");
  ASSERT_GE(forearm, 0);
  const glm::dvec3 along = glm::normalize(glm::dvec3(humanik[static_cast<size_t>(hand)].offset));
  const glm::dvec3 across = glm::normalize(glm::cross(along, std::abs(along.y) < 0.9 ? glm::dvec3(0, 1, 0) : glm::dvec3(1, 0, 0)));
  pose[static_cast<size_t>(forearm)] = FromGlm(ToGlmD(pose[static_cast<size_t>(forearm)]) * glm::angleAxis(glm::radians(40.0), across));
  ComputeWorldPose(humanik, humanik.axes(), pose, -1, Vec3(0.0f), target);
  degrees = BoneAngles(source, target, bones, humanik.size());
  ASSERT_TRUE(degrees[static_cast<size_t>(forearm)].has_value());
  EXPECT_NEAR(*degrees[static_cast<size_t>(forearm)], 40.0f, 0.05f);
  for (const char* name : {"LeftArm", "RightForeArm", "Spine", "LeftLeg"}) {
    EXPECT_NEAR(degrees[static_cast<size_t>(humanik.Find(name))].value_or(-1), 0.0f, 0.05f) << name;
  }
}

// A real capture retargeted with rest alignment: the target's bones point where the actor's do (every
// bone that is one bone in both). Without alignment, CMU's rest pose and HumanIK's differ, and it shows.
TEST(ViewModel, FidelityOfARealRetargetIsSmallAndAWrongRestPoseStandsOut) {
  Result<BvhFile> capture = LoadBvh(test::Capture("01_01.bvh"));
  ASSERT_TRUE(capture.ok()) << capture.message();
  const Skeleton& cmu = capture->skeleton;
  const Skeleton humanik = Builtin("humanik.skel");
  RetargetOptions unaligned;
  unaligned.align_rest_pose = false;
  float worst_aligned = 0, worst_unaligned = 0;
  for (const bool align : {true, false}) {
    const Retarget rig = BuildRetarget(cmu, humanik, AutoJointMap(cmu, humanik), align ? RetargetOptions{} : unaligned).value();
    const std::vector<MappedBone> bones = MappedBones(cmu, humanik, rig.coverage);
    ASSERT_GE(bones.size(), 12u);
    std::vector<Quat> out(humanik.size());
    WorldPose source, target;
    for (size_t f = 0; f < capture->motion.frame_count(); f += 50) {
      Vec3 root(0.0f);
      ASSERT_TRUE((RetargetJob{&rig.table, capture->motion.Frame(f), capture->motion.root_positions[f], out, &root}.Run()));
      ComputeWorldPose(cmu, cmu.axes(), capture->motion.Frame(f), 0, capture->motion.root_positions[f], source);
      ComputeWorldPose(humanik, humanik.axes(), out, rig.table.root.target_joint, root, target);
      const auto degrees = BoneAngles(source, target, bones, humanik.size());
      for (const MappedBone& b : bones) {
        // Where the target bone stands for several source bones (the neck: CMU's Neck and Neck1 onto
        // HumanIK's one Neck), the shorter chain departs from the actor's as the skipped joint turns.
        if (cmu[static_cast<size_t>(b.source_child)].parent != b.source_joint) continue;
        const float d = degrees[static_cast<size_t>(b.target_joint)].value_or(0);
        (align ? worst_aligned : worst_unaligned) = std::max(align ? worst_aligned : worst_unaligned, d);
      }
    }
  }
  RecordProperty("worst_aligned_degrees", std::to_string(worst_aligned));
  RecordProperty("worst_unaligned_degrees", std::to_string(worst_unaligned));
  EXPECT_LT(worst_aligned, 6.0f);
  EXPECT_GT(worst_unaligned, 20.0f);
}

TEST(ViewModel, JsonStringsAreEscaped) {
  EXPECT_EQ(JsonString("a\"b\\c\n"), "\"a\\\"b\\\\c\\u000a\"");
  EXPECT_EQ(json::parse(JsonString("joint \"1\"\t")).get<std::string>(), "joint \"1\"\t");
}

TEST(ViewerAddress, PortAloneIsLoopback) {
  EXPECT_EQ(ParseViewerAddress("8080").value(), net::Endpoint::LoopbackV4(8080));
  EXPECT_EQ(ParseViewerAddress("0.0.0.0:9000").value(), net::Endpoint::AnyV4(9000));
  EXPECT_FALSE(ParseViewerAddress("70000").ok());
  EXPECT_FALSE(ParseViewerAddress("nowhere:x").ok());
}

// --- Contact markers ---------------------------------------------------------------------------------

// A frame's target says which feet are planted, and where, for an output with contacts on; with
// contacts off it has none.
TEST(ViewModel, FrameMessageSaysWhichFeetArePlanted) {
  WorldPose pose;
  pose.positions.assign(2, glm::vec3(0.0f));
  pose.rotations.assign(2, glm::quat(1, 0, 0, 0));
  const std::vector<std::optional<float>> fidelity(2);
  engine::ObservedFeet observed;
  observed[0] = {true, false, 1.0f, Vec3(10, 0, 20), Vec3(0.0f)};  // the left heel down, in centimetres
  observed[1] = {false, false, 0.5f, Vec3(0.0f), Vec3(0.0f)};      // the right foot lifting
  const AxisConvention centimetres{Axis::kPosY, Axis::kPosZ, Handedness::kRight, 100.0};
  const FootMarkers feet = DisplayFeet(observed, centimetres);
  const PoseView targets[] = {{"1", 5, &pose, &fidelity, &feet}, {"2", 5, &pose, &fidelity, nullptr}};
  const json frame = json::parse(FrameMessage(7, {}, targets));
  const json& left = frame["targets"][0]["contacts"][0];
  EXPECT_EQ(left["side"], "left");
  EXPECT_EQ(left["planted"], true);
  EXPECT_EQ(left["heel"], true);
  EXPECT_EQ(left["toe"], false);
  EXPECT_DOUBLE_EQ(left["weight"].get<double>(), 1.0);
  EXPECT_NEAR(left["heel_lock"][0].get<double>(), 0.1, 1e-6) << "in the display frame: metres";
  EXPECT_NEAR(left["heel_lock"][2].get<double>(), 0.2, 1e-6);
  const json& right = frame["targets"][0]["contacts"][1];
  EXPECT_EQ(right["side"], "right");
  EXPECT_EQ(right["planted"], false);
  EXPECT_TRUE(frame["targets"][1]["contacts"].is_null()) << "contacts off";
}

}  // namespace
}  // namespace animera::viewer
