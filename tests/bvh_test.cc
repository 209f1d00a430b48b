// SPDX-License-Identifier: MIT
//
// The BVH reader and writer (io/bvh.h; bvh_harness.h): real captures (CMU's, Boxing_Toes' undercounted
// frames), synthetic files with unusual layouts, and writing that reads back the same clip. Bad input:
// bvh_bad_input_test.cc.
#include "io/bvh.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "base/text_reader.h"
#include "test_support.h"
#include "bvh_harness.h"

namespace animera {
namespace {

using namespace bvh_harness;
using test::Capture;
using test::RotationNear;

// Read rotations are floats; expected ones are built in double.
::testing::AssertionResult RotationNear(const Quat& a, const glm::dquat& b, double radians) {
  return test::RotationNear(ToGlmD(a), b, radians);
}

// A rotation about one axis ('X', 'Y' or 'Z') in degrees, built with GLM alone.
glm::dquat Rot(char axis, double degrees) {
  glm::dvec3 v(0.0);
  v[axis - 'X'] = 1.0;
  return glm::angleAxis(degrees * 3.14159265358979323846 / 180.0, v);
}

void ExpectVec3Near(const Vec3& actual, const Vec3& expected, float tolerance = 1e-5f) {
  EXPECT_NEAR(actual.x, expected.x, tolerance);
  EXPECT_NEAR(actual.y, expected.y, tolerance);
  EXPECT_NEAR(actual.z, expected.z, tolerance);
}

// --- Real captures ---------------------------------------------------------------------------------

TEST(Bvh, ReadsCmuHierarchy) {
  Result<BvhFile> file = LoadBvh(Capture("01_01.bvh"));
  ASSERT_TRUE(file.ok()) << file.message();
  const Skeleton& s = file->skeleton;
  // 1 ROOT and 30 JOINT lines in the file.
  ASSERT_EQ(s.size(), 31u);
  EXPECT_EQ(s.axes(), kBvhAxes);
  const char* names[] = {"Hips", "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RHipJoint",
                         "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase", "LowerBack", "Spine", "Spine1",
                         "Neck", "Neck1", "Head", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand",
                         "LeftFingerBase", "LFingers", "LThumb", "RightShoulder", "RightArm", "RightForeArm",
                         "RightHand", "RightFingerBase", "RFingers", "RThumb"};
  for (size_t j = 0; j < 31; ++j) EXPECT_EQ(s[j].name, names[j]) << j;
  auto parent = [&](const char* joint) {
    const int j = s.Find(joint);
    EXPECT_GE(j, 0) << joint;
    return j < 0 || s[j].parent == kNoParent ? std::string("-") : s[s[j].parent].name;
  };
  EXPECT_EQ(parent("Hips"), "-");
  EXPECT_EQ(parent("LHipJoint"), "Hips");
  EXPECT_EQ(parent("LeftUpLeg"), "LHipJoint");
  EXPECT_EQ(parent("RHipJoint"), "Hips");
  EXPECT_EQ(parent("LowerBack"), "Hips");
  EXPECT_EQ(parent("Neck"), "Spine1");
  EXPECT_EQ(parent("Head"), "Neck1");
  EXPECT_EQ(parent("LeftShoulder"), "Spine1");
  EXPECT_EQ(parent("RightShoulder"), "Spine1");
  EXPECT_EQ(parent("LFingers"), "LeftFingerBase");
  EXPECT_EQ(parent("LThumb"), "LeftHand");
  EXPECT_EQ(parent("RThumb"), "RightHand");

  // OFFSET lines copied from the file.
  ExpectVec3Near(s[s.Find("LeftUpLeg")].offset, Vec3(1.36306f, -1.79463f, 0.83929f));
  ExpectVec3Near(s[s.Find("RightArm")].offset, Vec3(-3.13660f, 1.37405f, -0.40465f));
  ExpectVec3Near(s[s.Find("Spine")].offset, Vec3(0.02827f, 2.03559f, -0.19338f));
  // End Sites belong to the joint that holds them; 7 in the file.
  size_t end_sites = 0;
  for (const Joint& joint : s.joints()) end_sites += joint.end_site.has_value();
  EXPECT_EQ(end_sites, 7u);
  ASSERT_TRUE(s[s.Find("LeftToeBase")].end_site.has_value());
  ExpectVec3Near(*s[s.Find("LeftToeBase")].end_site, Vec3(0.0f, 0.0f, 1.18966f));
  ASSERT_TRUE(s[s.Find("LThumb")].end_site.has_value());
  ExpectVec3Near(*s[s.Find("LThumb")].end_site, Vec3(0.58547f, 0.0f, 0.58547f));
  EXPECT_FALSE(s[s.Find("LeftHand")].end_site.has_value());
  for (const Joint& joint : s.joints()) EXPECT_EQ(joint.rest_rotation, kIdentityQuat) << joint.name;

  using enum Channel;
  ASSERT_EQ(file->channels.size(), 31u);
  EXPECT_EQ(file->channels[0].channels,
            (std::vector<Channel>{kXposition, kYposition, kZposition, kZrotation, kYrotation, kXrotation}));
  EXPECT_EQ(file->channels[1].channels, (std::vector<Channel>{kZrotation, kYrotation, kXrotation}));
  EXPECT_TRUE(file->warnings.empty());
}

TEST(Bvh, ReadsCmuMotion) {
  Result<BvhFile> file = LoadBvh(Capture("01_01.bvh"));
  ASSERT_TRUE(file.ok()) << file.message();
  const Motion& m = file->motion;
  EXPECT_EQ(m.frame_count(), 2752u);
  EXPECT_EQ(m.joint_count, 31u);
  EXPECT_EQ(m.rotations.size(), 2752u * 31u);
  EXPECT_DOUBLE_EQ(m.frame_time, 0.0083333);  // written ".0083333"
  const int hips = 0, left_up_leg = file->skeleton.Find("LeftUpLeg"), right_up_leg = file->skeleton.Find("RightUpLeg");
  const int left_arm = file->skeleton.Find("LeftArm");

  // Frame 0 (line 188): "9.3722 17.8693 -17.3198 0 0 0 0 0 0 -17 0 0 ..." with LeftUpLeg Z = -17,
  // RightUpLeg Z = 17, LeftArm Z = -5.
  ExpectVec3Near(m.root_positions[0], Vec3(9.3722f, 17.8693f, -17.3198f));
  EXPECT_TRUE(RotationNear(m.Frame(0)[hips], glm::dquat(1, 0, 0, 0), 1e-7));
  EXPECT_TRUE(RotationNear(m.Frame(0)[left_up_leg], Rot('Z', -17), 1e-6));
  EXPECT_TRUE(RotationNear(m.Frame(0)[right_up_leg], Rot('Z', 17), 1e-6));
  EXPECT_TRUE(RotationNear(m.Frame(0)[left_arm], Rot('Z', -5), 1e-6));

  // Frame 1 (line 189): Hips "Zrotation Yrotation Xrotation" = -3.2316 -7.5970 -2.0168, LeftUpLeg
  // -13.8102 2.5002 3.3502; the product in listed order.
  EXPECT_TRUE(RotationNear(m.Frame(1)[hips], Rot('Z', -3.2316) * Rot('Y', -7.5970) * Rot('X', -2.0168), 1e-6));
  EXPECT_TRUE(
      RotationNear(m.Frame(1)[left_up_leg], Rot('Z', -13.8102) * Rot('Y', 2.5002) * Rot('X', 3.3502), 1e-6));

  // Last frame (line 2939): "8.8787 17.8124 38.5426 -186.9220 -158.2450 178.1360 ...".
  const size_t last = m.frame_count() - 1;
  ExpectVec3Near(m.root_positions[last], Vec3(8.8787f, 17.8124f, 38.5426f));
  EXPECT_TRUE(
      RotationNear(m.Frame(last)[hips], Rot('Z', -186.9220) * Rot('Y', -158.2450) * Rot('X', 178.1360), 1e-6));
  for (const Quat& q : m.rotations) ASSERT_NEAR(Norm(q), 1.0f, 1e-5f);
}

TEST(Bvh, ReadsSecondCmuCapture) {
  Result<BvhFile> file = LoadBvh(Capture("01_03.bvh"));
  ASSERT_TRUE(file.ok()) << file.message();
  EXPECT_EQ(file->skeleton.size(), 31u);
  EXPECT_EQ(file->motion.frame_count(), 4511u);
  EXPECT_DOUBLE_EQ(file->motion.frame_time, 0.0083333);
  EXPECT_TRUE(file->warnings.empty());
}

// Boxing_Toes.bvh says "Frames: 3069" on line 128 and holds 3070 frame lines (130 to 3199).
TEST(Bvh, ReadsEveryFrameWhenHeaderUndercounts) {
  const std::string path = Capture("Boxing_Toes.bvh");
  Result<BvhFile> file = LoadBvh(path);
  ASSERT_TRUE(file.ok()) << file.message();
  const Skeleton& s = file->skeleton;
  ASSERT_EQ(s.size(), 21u);
  EXPECT_EQ(s[0].name, "Hips");
  EXPECT_EQ(s[1].name, "Ab");
  EXPECT_EQ(s[20].name, "RightToes");
  EXPECT_EQ(s[s[s.Find("LeftCollar")].parent].name, "Chest");
  EXPECT_EQ(s[s[s.Find("RightHip")].parent].name, "Hips");
  ExpectVec3Near(s[s.Find("LeftElbow")].offset, Vec3(25.590265f, 0.0f, 0.0f));
  ExpectVec3Near(s[s.Find("LeftToes")].offset, Vec3(0.0f, -6.5f, 15.000001f));
  ASSERT_TRUE(s[s.Find("Head")].end_site.has_value());
  ExpectVec3Near(*s[s.Find("Head")].end_site, Vec3(0.0f, 17.0f, 0.0f));

  const Motion& m = file->motion;
  EXPECT_EQ(m.frame_count(), 3070u);
  EXPECT_DOUBLE_EQ(m.frame_time, 0.01);
  ASSERT_EQ(file->warnings.size(), 1u);
  EXPECT_EQ(file->warnings[0], path + ":128: 3070 frame lines, header says 3069; reading all 3070");

  // Frame 0 (line 130), channels "Zrotation Xrotation Yrotation".
  ExpectVec3Near(m.root_positions[0], Vec3(-6.101614f, 91.753342f, 50.165031f));
  EXPECT_TRUE(
      RotationNear(m.Frame(0)[0], Rot('Z', 1.327254) * Rot('X', -1.993820) * Rot('Y', 179.842245), 1e-6));
  EXPECT_TRUE(
      RotationNear(m.Frame(0)[1], Rot('Z', 0.259081) * Rot('X', -14.845615) * Rot('Y', 0.399020), 1e-6));
}

TEST(Bvh, LoadNamesMissingFile) {
  Result<BvhFile> file = LoadBvh("/nonexistent/walk.bvh");
  ASSERT_FALSE(file.ok());
  EXPECT_TRUE(Mentions(file.message(), "/nonexistent/walk.bvh"));
}

// --- Synthetic files -------------------------------------------------------------------------------

// CRLF, tabs mixed with spaces, a joint with no channels, a non-root joint with six channels, channel
// orders nobody uses, and joints with one and two rotation channels.
const std::string kOdd =
    "HIERARCHY\r\n"                                                                    // 1
    "ROOT Pelvis\r\n"                                                                  // 2
    "{\r\n"                                                                            // 3
    "\tOFFSET 1 2 3\r\n"                                                               // 4
    "\tCHANNELS 6 Xposition Zrotation Yposition Xrotation Zposition Yrotation\r\n"     // 5
    "\tJOINT Fixed\r\n"                                                                // 6
    "\t{\r\n"                                                                          // 7
    "\t\tOFFSET 0 5 0\r\n"                                                             // 8
    "\t\tCHANNELS 0\r\n"                                                               // 9
    "\t\tJOINT Free\r\n"                                                               // 10
    "  \t\t{\r\n"                                                                      // 11
    " \t \t OFFSET\t0  0\t7 \r\n"                                                      // 12
    "\t\t\tCHANNELS 6 Zrotation Xposition Yposition Zposition Yrotation Xrotation\r\n" // 13
    "\t\t\tEnd Site\r\n"                                                               // 14
    "\t\t\t{\r\n"                                                                      // 15
    "\t\t\t\tOFFSET 0 0 2\r\n"                                                         // 16
    "\t\t\t}\r\n"                                                                      // 17
    "\t\t}\r\n"                                                                        // 18
    "\t}\r\n"                                                                          // 19
    "\tJOINT Arm\r\n"                                                                  // 20
    "\t{\r\n"                                                                          // 21
    "\t\tOFFSET -4 0 0\r\n"                                                            // 22
    "\t\tCHANNELS 3 Yrotation Xrotation Zrotation\r\n"                                 // 23
    "\t\tJOINT Hand\r\n"                                                               // 24
    "\t\t{\r\n"                                                                        // 25
    "\t\t\tOFFSET -3 0 0\r\n"                                                          // 26
    "\t\t\tCHANNELS 1 Xrotation\r\n"                                                   // 27
    "\t\t\tJOINT Finger\r\n"                                                           // 28
    "\t\t\t{\r\n"                                                                      // 29
    "\t\t\t\tOFFSET -1 0 0\r\n"                                                        // 30
    "\t\t\t\tCHANNELS 2 Zrotation Yrotation\r\n"                                       // 31
    "\t\t\t}\r\n"                                                                      // 32
    "\t\t}\r\n"                                                                        // 33
    "\t}\r\n"                                                                          // 34
    "}\r\n"                                                                            // 35
    "MOTION\r\n"                                                                       // 36
    "Frames:\t2\r\n"                                                                   // 37
    "Frame Time:\t.04\r\n"                                                             // 38
    // Pelvis: Xp Zr Yp Xr Zp Yr | Free: Zr Xp Yp Zp Yr Xr | Arm: Yr Xr Zr | Hand: Xr | Finger: Zr Yr
    "10 30 20 45 -5 60\t70 100 200 300 -20 15\t5 -15 25\t-90\t12 34\r\n"
    "-1.5 -30 +2.5 1e1 .5 -170 0 0 0 0 0 0 0 0 0 33.5 -12 -34\r\n";

TEST(Bvh, ReadsUnusualChannelLayouts) {
  Result<BvhFile> file = ParseBvh(kOdd, "odd.bvh");
  ASSERT_TRUE(file.ok()) << file.message();
  const Skeleton& s = file->skeleton;
  ASSERT_EQ(s.size(), 6u);
  const char* names[] = {"Pelvis", "Fixed", "Free", "Arm", "Hand", "Finger"};
  const int parents[] = {kNoParent, 0, 1, 0, 3, 4};
  for (size_t j = 0; j < 6; ++j) {
    EXPECT_EQ(s[j].name, names[j]);
    EXPECT_EQ(s[j].parent, parents[j]);
  }
  ExpectVec3Near(s[2].offset, Vec3(0, 0, 7));
  ASSERT_TRUE(s[2].end_site.has_value());
  ExpectVec3Near(*s[2].end_site, Vec3(0, 0, 2));
  EXPECT_EQ(file->channels[1].channels.size(), 0u);
  EXPECT_EQ(file->channels[4].channels, std::vector<Channel>{Channel::kXrotation});

  const Motion& m = file->motion;
  ASSERT_EQ(m.frame_count(), 2u);
  EXPECT_DOUBLE_EQ(m.frame_time, 0.04);
  // Frame 0. Pelvis position from Xposition, Yposition, Zposition wherever they sit in the line.
  ExpectVec3Near(m.root_positions[0], Vec3(10, 20, -5));
  EXPECT_TRUE(RotationNear(m.Frame(0)[0], Rot('Z', 30) * Rot('X', 45) * Rot('Y', 60), 1e-6));
  EXPECT_TRUE(RotationNear(m.Frame(0)[1], glm::dquat(1, 0, 0, 0), 1e-7));
  EXPECT_TRUE(RotationNear(m.Frame(0)[2], Rot('Z', 70) * Rot('Y', -20) * Rot('X', 15), 1e-6));
  EXPECT_TRUE(RotationNear(m.Frame(0)[3], Rot('Y', 5) * Rot('X', -15) * Rot('Z', 25), 1e-6));
  EXPECT_TRUE(RotationNear(m.Frame(0)[4], Rot('X', -90), 1e-6));
  EXPECT_TRUE(RotationNear(m.Frame(0)[5], Rot('Z', 12) * Rot('Y', 34), 1e-6));
  // Frame 1: "+2.5", "1e1" and ".5" are numbers too.
  ExpectVec3Near(m.root_positions[1], Vec3(-1.5f, 2.5f, 0.5f));
  EXPECT_TRUE(RotationNear(m.Frame(1)[0], Rot('Z', -30) * Rot('X', 10) * Rot('Y', -170), 1e-6));
  EXPECT_TRUE(RotationNear(m.Frame(1)[2], glm::dquat(1, 0, 0, 0), 1e-7));
  EXPECT_TRUE(RotationNear(m.Frame(1)[4], Rot('X', 33.5), 1e-6));
  EXPECT_TRUE(RotationNear(m.Frame(1)[5], Rot('Z', -12) * Rot('Y', -34), 1e-6));

  // Free's position channels are read and dropped, with one warning at its CHANNELS line.
  ASSERT_EQ(file->warnings.size(), 1u);
  EXPECT_TRUE(Mentions(file->warnings[0], "odd.bvh:13:"));
  EXPECT_TRUE(Mentions(file->warnings[0], "'Free'"));
}

TEST(Bvh, RootWithoutPositionChannelsStaysAtOffset) {
  std::string text = Replace(kSmall, "CHANNELS 6 Xposition Yposition Zposition Zrotation", "CHANNELS 4 Yposition Zrotation");
  text = Replace(text, "OFFSET 0 0 0", "OFFSET 7 8 9");
  text = Replace(text, "1 2 3 10 20 30 40 50 60", "2 10 20 30 40 50 60");
  text = Replace(text, "4 5 6 11 21 31 41 51 61", "5 11 21 31 41 51 61");
  Result<BvhFile> file = ParseBvh(text, "partial.bvh");
  ASSERT_TRUE(file.ok()) << file.message();
  ExpectVec3Near(file->motion.root_positions[0], Vec3(7, 2, 9));
  ExpectVec3Near(file->motion.root_positions[1], Vec3(7, 5, 9));

  text = Replace(kSmall, "CHANNELS 6 Xposition Yposition Zposition Zrotation", "CHANNELS 3 Zrotation");
  text = Replace(text, "OFFSET 0 0 0", "OFFSET 7 8 9");
  text = Replace(text, "1 2 3 10 20 30 40 50 60", "10 20 30 40 50 60");
  text = Replace(text, "4 5 6 11 21 31 41 51 61", "11 21 31 41 51 61");
  file = ParseBvh(text, "still.bvh");
  ASSERT_TRUE(file.ok()) << file.message();
  ExpectVec3Near(file->motion.root_positions[1], Vec3(7, 8, 9));
  EXPECT_TRUE(RotationNear(file->motion.Frame(1)[0], Rot('Z', 11) * Rot('X', 21) * Rot('Y', 31), 1e-6));
}

TEST(Bvh, AcceptsOpeningBraceOnJointLine) {
  std::string text = Replace(kSmall, "ROOT Hips\n{\n", "ROOT Hips {\n");
  text = Replace(text, "JOINT Spine\n  {\n", "JOINT Spine\t{\n");
  text = Replace(text, "End Site\n    {\n", "End Site {\n");
  Result<BvhFile> file = ParseBvh(text, "braces.bvh");
  ASSERT_TRUE(file.ok()) << file.message();
  ASSERT_EQ(file->skeleton.size(), 2u);
  EXPECT_EQ(file->skeleton[1].name, "Spine");
  ASSERT_TRUE(file->skeleton[1].end_site.has_value());
  EXPECT_EQ(file->motion.frame_count(), 2u);
  // A closing brace still stands alone.
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "      OFFSET 0 5 0\n    }", "      OFFSET 0 5 0 }")), "bad.bvh:12:"));
}

TEST(Bvh, KeepsSpacesInJointNames) {
  const std::string text = Replace(kSmall, "JOINT Spine", "JOINT Bip01 L  Thigh");
  Result<BvhFile> file = ParseBvh(text, "max.bvh");
  ASSERT_TRUE(file.ok()) << file.message();
  EXPECT_EQ(file->skeleton[1].name, "Bip01 L Thigh");
}

TEST(Bvh, ReadsZeroFrames) {
  std::string text = kSmall.substr(0, kSmall.find("Frames: 2"));
  text += "Frames: 0\nFrame Time: 0.1\n";
  Result<BvhFile> file = ParseBvh(text, "empty_motion.bvh");
  ASSERT_TRUE(file.ok()) << file.message();
  EXPECT_EQ(file->motion.frame_count(), 0u);
  EXPECT_EQ(file->motion.joint_count, 2u);
}

TEST(Bvh, ReadsHierarchyAloneAsSkeleton) {
  const std::string text = "\xEF\xBB\xBF" + kSmall.substr(0, kSmall.find("MOTION"));
  Result<BvhFile> skeleton = ParseBvhSkeleton(text, "rig.bvh");
  ASSERT_TRUE(skeleton.ok()) << skeleton.message();
  EXPECT_EQ(skeleton->skeleton.size(), 2u);
  EXPECT_EQ(skeleton->channels.size(), 2u);
  EXPECT_EQ(skeleton->motion.frame_count(), 0u);
  // As a clip it is incomplete.
  EXPECT_TRUE(Mentions(ErrorOf(text, "rig.bvh"), "rig.bvh:15:"));
}

// --- Writing ---------------------------------------------------------------------------------------

void ExpectSameClip(const BvhFile& a, const BvhFile& b) {
  ASSERT_EQ(a.skeleton.size(), b.skeleton.size());
  for (size_t j = 0; j < a.skeleton.size(); ++j) {
    EXPECT_EQ(a.skeleton[j].name, b.skeleton[j].name);
    EXPECT_EQ(a.skeleton[j].parent, b.skeleton[j].parent);
    ExpectVec3Near(a.skeleton[j].offset, b.skeleton[j].offset, 1e-4f);
    ASSERT_EQ(a.skeleton[j].end_site.has_value(), b.skeleton[j].end_site.has_value());
    if (a.skeleton[j].end_site) ExpectVec3Near(*a.skeleton[j].end_site, *b.skeleton[j].end_site, 1e-4f);
  }
  ASSERT_EQ(a.motion.frame_count(), b.motion.frame_count());
  ASSERT_EQ(a.motion.rotations.size(), b.motion.rotations.size());
  EXPECT_DOUBLE_EQ(a.motion.frame_time, b.motion.frame_time);
  double worst = 0;
  for (size_t i = 0; i < a.motion.rotations.size(); ++i) {
    worst = std::max(worst, AngleBetween(a.motion.rotations[i], b.motion.rotations[i]));
  }
  EXPECT_LE(worst, 1e-5);
  for (size_t f = 0; f < a.motion.frame_count(); ++f) {
    ExpectVec3Near(a.motion.root_positions[f], b.motion.root_positions[f], 1e-4f);
  }
}

TEST(Bvh, WriteReadRoundTripsCmuCapture) {
  Result<BvhFile> original = LoadBvh(Capture("01_01.bvh"));
  ASSERT_TRUE(original.ok()) << original.message();
  const std::string text = FormatBvh(original->skeleton, original->motion, &original->channels);
  Result<BvhFile> again = ParseBvh(text, "rewritten.bvh");
  ASSERT_TRUE(again.ok()) << again.message();
  EXPECT_EQ(again->channels.size(), original->channels.size());
  for (size_t j = 0; j < original->channels.size(); ++j) {
    EXPECT_EQ(again->channels[j].channels, original->channels[j].channels) << j;
  }
  EXPECT_TRUE(again->warnings.empty());
  ExpectSameClip(*original, *again);
}

TEST(Bvh, WritesDefaultChannels) {
  Result<BvhFile> original = LoadBvh(Capture("Boxing_Toes.bvh"));
  ASSERT_TRUE(original.ok()) << original.message();
  const std::string text = FormatBvh(original->skeleton, original->motion);
  EXPECT_TRUE(Mentions(text, "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"));
  EXPECT_TRUE(Mentions(text, "Frames: 3070\n"));
  Result<BvhFile> again = ParseBvh(text, "rewritten.bvh");
  ASSERT_TRUE(again.ok()) << again.message();
  using enum Channel;
  EXPECT_EQ(again->channels[3].channels, (std::vector<Channel>{kZrotation, kXrotation, kYrotation}));
  EXPECT_TRUE(again->warnings.empty());
  ExpectSameClip(*original, *again);
}

// Writing in the file's own unusual layout reads back the same rotations; the non-root position
// channels carry the joint's OFFSET.
TEST(Bvh, WritesUnusualChannelLayouts) {
  Result<BvhFile> original = ParseBvh(kOdd, "odd.bvh");
  ASSERT_TRUE(original.ok()) << original.message();
  const std::string text = FormatBvh(original->skeleton, original->motion, &original->channels);
  Result<BvhFile> again = ParseBvh(text, "rewritten.bvh");
  ASSERT_TRUE(again.ok()) << again.message();
  ExpectSameClip(*original, *again);
  // The first frame line: Pelvis 6 values, then Free's "Zr Xp Yp Zp ..." with Xp Yp Zp = OFFSET 0 0 7.
  TextReader reader(text, "rewritten.bvh");
  while (reader.NextLine() && reader.tokens()[0] != "Frame") {
  }
  ASSERT_TRUE(reader.NextLine());
  ASSERT_EQ(reader.tokens().size(), 18u);
  float x = -1, y = -1, z = -1;
  ASSERT_TRUE(ParseFloat(reader.tokens()[7], x));
  ASSERT_TRUE(ParseFloat(reader.tokens()[8], y));
  ASSERT_TRUE(ParseFloat(reader.tokens()[9], z));
  EXPECT_EQ(Vec3(x, y, z), Vec3(0, 0, 7));
}

TEST(Bvh, SavesAndLoadsFile) {
  Result<BvhFile> original = ParseBvh(kSmall, "small.bvh");
  ASSERT_TRUE(original.ok()) << original.message();
  const std::string path = ::testing::TempDir() + "/animera_bvh_test_small.bvh";
  Status saved = SaveBvh(path, original->skeleton, original->motion, &original->channels);
  ASSERT_TRUE(saved.ok()) << saved.message();
  Result<BvhFile> loaded = LoadBvh(path);
  ASSERT_TRUE(loaded.ok()) << loaded.message();
  ExpectSameClip(*original, *loaded);
  std::filesystem::remove(path);

  Motion short_motion = original->motion;
  short_motion.rotations.pop_back();
  Status rejected = SaveBvh(path, original->skeleton, short_motion);
  ASSERT_FALSE(rejected.ok());
  EXPECT_TRUE(Mentions(rejected.message(), path));
  EXPECT_FALSE(std::filesystem::exists(path));

  const std::vector<BvhJointChannels> one_list(1);
  EXPECT_FALSE(SaveBvh(path, original->skeleton, original->motion, &one_list).ok());
}

}  // namespace
}  // namespace animera
