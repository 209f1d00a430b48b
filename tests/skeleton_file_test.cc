// SPDX-License-Identifier: MIT
#include "io/skeleton_file.h"
#include "io/formats.h"

#include <cmath>
#include <filesystem>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "io/bvh.h"
#include "base/text_reader.h"
#include "test_support.h"

namespace animera {
namespace {

using test::Capture;
using test::TestData;

constexpr double kPi = 3.14159265358979323846;

::testing::AssertionResult Mentions(const std::string& message, const std::string& part) {
  if (message.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << message << "\" does not mention \"" << part << "\"";
}

::testing::AssertionResult RotationNear(const Quat& a, const glm::dquat& b, double radians) {
  return test::RotationNear(ToGlmD(a), b, radians);
}

glm::dquat Rot(char axis, double degrees) {
  glm::dvec3 v(0.0);
  v[axis - 'X'] = 1.0;
  return glm::angleAxis(degrees * kPi / 180.0, v);
}

void ExpectVec3Near(const glm::dvec3& actual, const glm::dvec3& expected, double tolerance = 1e-6) {
  EXPECT_NEAR(actual.x, expected.x, tolerance);
  EXPECT_NEAR(actual.y, expected.y, tolerance);
  EXPECT_NEAR(actual.z, expected.z, tolerance);
}

std::string ErrorOf(const std::string& text, const std::string& where = "bad.skel") {
  Result<SkeletonFile> parsed = ParseSkeletonFile(text, where);
  EXPECT_FALSE(parsed.ok()) << "parsed without error:\n" << text;
  return parsed.ok() ? std::string() : parsed.message();
}

// The example from the header comment and docs/formats.md.
const std::string kExample =
    "animera-skeleton 1\n"
    "name HumanIK\n"
    "axes up=y,forward=z,hand=right,unit=cm\n"
    "joint Hips      -      offset 0 95 0   orient 0 0 90\n"
    "joint LeftUpLeg Hips   offset -6 -9 0  rotation 0 0 1 0   end 0 0 5\n";

TEST(SkeletonFile, ParsesDocumentedExample) {
  Result<SkeletonFile> file = ParseSkeletonFile(kExample, "example.skel");
  ASSERT_TRUE(file.ok()) << file.message();
  const Skeleton& s = file->skeleton;
  EXPECT_EQ(s.name(), "HumanIK");
  EXPECT_EQ(s.axes(), kBvhAxes);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].name, "Hips");
  EXPECT_EQ(s[0].parent, kNoParent);
  EXPECT_EQ(s[0].offset, Vec3(0, 95, 0));
  EXPECT_TRUE(RotationNear(s[0].rest_rotation, Rot('Z', 90), 1e-6));
  EXPECT_FALSE(s[0].end_site.has_value());
  EXPECT_EQ(s[1].name, "LeftUpLeg");
  EXPECT_EQ(s[1].parent, 0);
  EXPECT_EQ(s[1].offset, Vec3(-6, -9, 0));
  EXPECT_TRUE(RotationNear(s[1].rest_rotation, Rot('Z', 180), 1e-6));
  ASSERT_TRUE(s[1].end_site.has_value());
  EXPECT_EQ(*s[1].end_site, Vec3(0, 0, 5));
  ASSERT_EQ(file->channel_orders.size(), 2u);
  EXPECT_EQ(file->channel_orders[0], kEulerZXY);
}

TEST(SkeletonFile, LoadsDataFileWithCommentsAndChannels) {
  Result<SkeletonFile> file = LoadSkeletonFile(TestData("formats/humanoid.skel"));
  ASSERT_TRUE(file.ok()) << file.message();
  const Skeleton& s = file->skeleton;
  ASSERT_EQ(s.size(), 6u);
  EXPECT_EQ(s[s.Find("LeftFoot")].parent, s.Find("LeftLeg"));
  EXPECT_EQ(file->channel_orders[0], kEulerZXY);
  EXPECT_EQ(file->channel_orders[4], (EulerOrder{{1, 0, 2}}));
  EXPECT_EQ(file->channel_orders[5], kEulerZXY);
  EXPECT_TRUE(RotationNear(s[4].rest_rotation, Rot('X', 10), 1e-6));
  ASSERT_TRUE(s[2].end_site.has_value());
  EXPECT_EQ(*s[2].end_site, Vec3(15, 0, 0));
  // Spine is turned 90 degrees about Z, so Head, 40 along Spine's X, sits 40 above it.
  const RestPose pose = ComputeRestPose(s);
  ExpectVec3Near(pose.world_position[2], glm::dvec3(0, 145, 0), 1e-4);
}

// Maya's jointOrient: orient 0 0 90 turns the joint's X axis onto the parent's +Y.
TEST(SkeletonFile, OrientTurnsXOntoY) {
  Result<SkeletonFile> file = ParseSkeletonFile("animera-skeleton 1\njoint A - offset 0 0 0 orient 0 0 90\n", "o.skel");
  ASSERT_TRUE(file.ok()) << file.message();
  ExpectVec3Near(ToGlmD(file->skeleton[0].rest_rotation) * glm::dvec3(1, 0, 0), glm::dvec3(0, 1, 0));
}

// orient RX RY RZ applies X first: R = Rz * Ry * Rx. With (90, 90, 0), X stays put under Rx and goes
// to -Z under Ry; Y goes to Z under Rx, then to X under Ry. Applying Y first would send X to +Y.
TEST(SkeletonFile, OrientAppliesXFirst) {
  Result<SkeletonFile> file = ParseSkeletonFile("animera-skeleton 1\njoint A - offset 0 0 0 orient 90 90 0\n", "o.skel");
  ASSERT_TRUE(file.ok()) << file.message();
  const glm::dquat r = ToGlmD(file->skeleton[0].rest_rotation);
  ExpectVec3Near(r * glm::dvec3(1, 0, 0), glm::dvec3(0, 0, -1));
  ExpectVec3Near(r * glm::dvec3(0, 1, 0), glm::dvec3(1, 0, 0));
  // Three different angles against the product written out with GLM.
  file = ParseSkeletonFile("animera-skeleton 1\njoint A - offset 0 0 0 orient 10 -20 35\n", "o.skel");
  ASSERT_TRUE(file.ok()) << file.message();
  EXPECT_TRUE(RotationNear(file->skeleton[0].rest_rotation, Rot('Z', 35) * Rot('Y', -20) * Rot('X', 10), 1e-6));
}

TEST(SkeletonFile, RotationKeyIsXYZWAndRenormalised) {
  const double h = std::sqrt(0.5);
  Result<SkeletonFile> file =
      ParseSkeletonFile("animera-skeleton 1\njoint A - offset 0 0 0 rotation 0 0.7074 0 0.7071\n", "r.skel");
  ASSERT_TRUE(file.ok()) << file.message();
  const Quat& q = file->skeleton[0].rest_rotation;
  EXPECT_NEAR(Norm(q), 1.0f, 1e-6f);
  EXPECT_TRUE(RotationNear(q, glm::dquat(h, 0, h, 0), 1e-3));
  EXPECT_GT(q.y, 0.7f);
  EXPECT_GT(q.w, 0.7f);
}

TEST(SkeletonFile, ReadsAxes) {
  Result<SkeletonFile> file = ParseSkeletonFile("animera-skeleton 1\naxes unity, unit=cm\njoint A - offset 0 0 0\n", "a.skel");
  ASSERT_TRUE(file.ok()) << file.message();
  EXPECT_EQ(file->skeleton.axes().handedness, Handedness::kLeft);
  EXPECT_EQ(file->skeleton.axes().units_per_meter, 100.0);
  file = ParseSkeletonFile("animera-skeleton 1\naxes up=z,forward=-y,hand=right,unit=m\njoint A - offset 0 0 0\n", "a.skel");
  ASSERT_TRUE(file.ok()) << file.message();
  EXPECT_EQ(file->skeleton.axes().up, Axis::kPosZ);
  EXPECT_EQ(file->skeleton.axes().forward, Axis::kNegY);
  EXPECT_EQ(file->skeleton.axes().units_per_meter, 1.0);
  // Without an axes line: BVH's.
  file = ParseSkeletonFile("animera-skeleton 1\njoint A - offset 0 0 0\n", "a.skel");
  ASSERT_TRUE(file.ok()) << file.message();
  EXPECT_EQ(file->skeleton.axes(), kBvhAxes);
}

TEST(SkeletonFile, AcceptsCrlfTabsCommentsAndBom) {
  const std::string text =
      "\xEF\xBB\xBF# comment first\r\n\r\n\tanimera-skeleton\t1   # trailing comment\r\n"
      "joint\tA\t-\toffset 1 2 3\r\n  joint B A offset 4 5 6 # B\r\n";
  Result<SkeletonFile> file = ParseSkeletonFile(text, "c.skel");
  ASSERT_TRUE(file.ok()) << file.message();
  ASSERT_EQ(file->skeleton.size(), 2u);
  EXPECT_EQ(file->skeleton[1].offset, Vec3(4, 5, 6));
}

void ExpectSameSkeleton(const Skeleton& a, const Skeleton& b) {
  EXPECT_EQ(a.name(), b.name());
  EXPECT_EQ(a.axes(), b.axes());
  ASSERT_EQ(a.size(), b.size());
  for (size_t j = 0; j < a.size(); ++j) {
    EXPECT_EQ(a[j].name, b[j].name);
    EXPECT_EQ(a[j].parent, b[j].parent);
    ExpectVec3Near(a[j].offset, b[j].offset, 1e-6);
    EXPECT_TRUE(test::RotationNear(a[j].rest_rotation, b[j].rest_rotation, 1e-6)) << a[j].name;
    EXPECT_NEAR(a[j].rest_rotation.x, b[j].rest_rotation.x, 1e-6f);
    EXPECT_NEAR(a[j].rest_rotation.w, b[j].rest_rotation.w, 1e-6f);
    ASSERT_EQ(a[j].end_site.has_value(), b[j].end_site.has_value());
    if (a[j].end_site) ExpectVec3Near(*a[j].end_site, *b[j].end_site, 1e-6);
  }
}

TEST(SkeletonFile, FormatRoundTrips) {
  Result<SkeletonFile> file = LoadSkeletonFile(TestData("formats/humanoid.skel"));
  ASSERT_TRUE(file.ok()) << file.message();
  const std::string text = FormatSkeletonFile(file->skeleton);
  EXPECT_EQ(text.rfind("animera-skeleton 1\n", 0), 0u);
  Result<SkeletonFile> again = ParseSkeletonFile(text, "again.skel");
  ASSERT_TRUE(again.ok()) << again.message() << "\n" << text;
  ExpectSameSkeleton(file->skeleton, again->skeleton);
}

TEST(SkeletonFile, FormatRoundTripsRandomRotationsAndOddAxes) {
  std::mt19937 random(7);
  std::uniform_real_distribution<double> angle(-kPi, kPi), length(-50.0, 50.0);
  SkeletonBuilder builder("random rig");
  builder.SetAxes(AxisConvention{Axis::kPosZ, Axis::kNegX, Handedness::kLeft, 39.37007874015748});
  for (int j = 0; j < 40; ++j) {
    const glm::dquat q = glm::normalize(Rot('Z', angle(random) * 57.3) * Rot('X', angle(random) * 57.3) *
                                        Rot('Y', angle(random) * 57.3));
    const Vec3 offset(static_cast<float>(length(random)), static_cast<float>(length(random) * 1e-3),
                      static_cast<float>(length(random) * 1e3));
    const std::optional<Vec3> end = j % 3 == 0 ? std::optional<Vec3>(Vec3(1e-7f, -2.5f, 1e6f)) : std::nullopt;
    std::string name = "j";  // not "j" + to_string(j), which trips GCC 12's false -Wrestrict
    name += std::to_string(j);
    builder.Add(Joint{std::move(name), j == 0 ? kNoParent : static_cast<int>(random() % j), offset,
                      FromGlm(q), end});
  }
  Result<Skeleton> skeleton = builder.Build();
  ASSERT_TRUE(skeleton.ok()) << skeleton.message();
  const std::string text = FormatSkeletonFile(*skeleton);
  Result<SkeletonFile> again = ParseSkeletonFile(text, "random.skel");
  ASSERT_TRUE(again.ok()) << again.message();
  ExpectSameSkeleton(*skeleton, again->skeleton);
  // Offsets are written to read back exactly.
  for (size_t j = 0; j < skeleton->size(); ++j) EXPECT_EQ((*skeleton)[j].offset, again->skeleton[j].offset);
}

TEST(SkeletonFile, FormatRoundTripsBvhSkeleton) {
  Result<BvhFile> bvh = LoadBvh(Capture("01_01.bvh"));
  ASSERT_TRUE(bvh.ok()) << bvh.message();
  Result<SkeletonFile> again = ParseSkeletonFile(FormatSkeletonFile(bvh->skeleton), "cmu.skel");
  ASSERT_TRUE(again.ok()) << again.message();
  ExpectSameSkeleton(bvh->skeleton, again->skeleton);
}

// --- Bad input -------------------------------------------------------------------------------------

TEST(SkeletonFile, RejectsOtherFiles) {
  EXPECT_TRUE(Mentions(ErrorOf("", "e.skel"), "e.skel:1:"));
  EXPECT_TRUE(Mentions(ErrorOf("# only a comment\n\n", "e.skel"), "e.skel:2:"));
  std::string message = ErrorOf("HIERARCHY\nROOT Hips\n", "walk.skel");
  EXPECT_TRUE(Mentions(message, "walk.skel:1:"));
  EXPECT_TRUE(Mentions(message, "not an animera skeleton file"));
  message = ErrorOf("# header below\njoint A - offset 0 0 0\n");
  EXPECT_TRUE(Mentions(message, "bad.skel:2:"));
  EXPECT_TRUE(Mentions(message, "not an animera skeleton file"));
}

TEST(SkeletonFile, RejectsUnknownVersion) {
  std::string message = ErrorOf("animera-skeleton 2\njoint A - offset 0 0 0\n");
  EXPECT_TRUE(Mentions(message, "bad.skel:1:"));
  EXPECT_TRUE(Mentions(message, "version 2"));
  EXPECT_TRUE(Mentions(ErrorOf("animera-skeleton\njoint A - offset 0 0 0\n"), "bad.skel:1:"));
  EXPECT_TRUE(Mentions(ErrorOf("animera-skeleton one\njoint A - offset 0 0 0\n"), "bad.skel:1:"));
  EXPECT_TRUE(Mentions(ErrorOf("animera-skeleton 1 2\njoint A - offset 0 0 0\n"), "bad.skel:1:"));
}

// Each bad joint line, on line 3 after a good root; the message names the file, the line and the joint.
TEST(SkeletonFile, RejectsBadJointLines) {
  const std::string head = "animera-skeleton 1\njoint Hips - offset 0 0 0\n";
  const char* bad[] = {
      "joint Knee Hips offset 0 1 0 color red",            // unknown key
      "joint Knee Hips offset 0 1",                        // missing value
      "joint Knee Hips offset 0 1 orient 0 0 0",           // missing value before the next key
      "joint Knee Hips offset 0 one 0",                    // non-numeric
      "joint Knee Hips offset 0 nan 0",                    // not finite
      "joint Knee Hips offset 0 1e39 0",                   // beyond float
      "joint Knee Hips offset 0 1 0 offset 0 2 0",         // duplicate key
      "joint Knee Hips offset 0 1 0 end 0 1 0 end 0 1 0",  // duplicate key
      "joint Knee Hips offset 0 1 0 orient 0 0 0 rotation 0 0 0 1",  // both
      "joint Knee Hips orient 0 0 0",                      // no offset
      "joint Knee Hips offset 0 1 0 rotation 0 0 0 2",     // not unit
      "joint Knee Hips offset 0 1 0 rotation 0 0 0",       // three numbers
      "joint Knee Hips offset 0 1 0 rotation 0 0 0 inf",   // not finite
      "joint Knee Hips offset 0 1 0 channels ZZY",         // not an order
      "joint Knee Hips offset 0 1 0 channels",             // no order
      "joint Knee Hips offset 0 1 0 orient 0 0",           // two numbers
      "joint Knee Pelvis offset 0 1 0",                    // unknown parent
      "joint Knee - offset 0 1 0",                         // second root
      "joint Knee offset 0 1 0",                           // no parent
  };
  for (const char* line : bad) {
    const std::string message = ErrorOf(head + line + "\n", "legs.skel");
    EXPECT_TRUE(Mentions(message, "legs.skel:3:")) << line;
    EXPECT_TRUE(Mentions(message, "joint 'Knee'")) << line;
  }
  std::string message = ErrorOf(head + "joint Knee Hips offset 0 1 0 color red\n");
  EXPECT_TRUE(Mentions(message, "'color'"));
  message = ErrorOf(head + "joint Knee Hips offset 0 one 0\n");
  EXPECT_TRUE(Mentions(message, "'one'"));
  message = ErrorOf(head + "joint Knee Hips offset 0 1 0 rotation 0 0 0 2\n");
  EXPECT_TRUE(Mentions(message, "unit"));
  message = ErrorOf(head + "joint Knee Pelvis offset 0 1 0\n");
  EXPECT_TRUE(Mentions(message, "'Pelvis'"));
  message = ErrorOf(head + "joint Knee - offset 0 1 0\n");
  EXPECT_TRUE(Mentions(message, "'Hips'"));
}

TEST(SkeletonFile, RejectsDuplicateJoint) {
  const std::string message =
      ErrorOf("animera-skeleton 1\njoint Hips - offset 0 0 0\njoint Leg Hips offset 1 0 0\njoint Leg Hips offset 2 0 0\n");
  EXPECT_TRUE(Mentions(message, "bad.skel:4:"));
  EXPECT_TRUE(Mentions(message, "joint 'Leg'"));
  EXPECT_TRUE(Mentions(message, "line 3"));
}

TEST(SkeletonFile, RejectsParentDefinedLater) {
  const std::string message =
      ErrorOf("animera-skeleton 1\njoint Hips - offset 0 0 0\njoint Foot Leg offset 1 0 0\njoint Leg Hips offset 2 0 0\n");
  EXPECT_TRUE(Mentions(message, "bad.skel:3:"));
  EXPECT_TRUE(Mentions(message, "joint 'Foot'"));
  EXPECT_TRUE(Mentions(message, "'Leg'"));
}

TEST(SkeletonFile, RejectsBadHeaderLines) {
  const std::string magic = "animera-skeleton 1\n";
  const std::string joint = "joint A - offset 0 0 0\n";
  EXPECT_TRUE(Mentions(ErrorOf(magic + "name a\nname b\n" + joint), "bad.skel:3:"));
  EXPECT_TRUE(Mentions(ErrorOf(magic + "name\n" + joint), "bad.skel:2:"));
  std::string message = ErrorOf(magic + "axes up=q\n" + joint);
  EXPECT_TRUE(Mentions(message, "bad.skel:2:"));
  EXPECT_TRUE(Mentions(message, "up=q"));
  EXPECT_TRUE(Mentions(ErrorOf(magic + "axes up=y,forward=y\n" + joint), "bad.skel:2:"));
  EXPECT_TRUE(Mentions(ErrorOf(magic + joint + "axes maya\n"), "bad.skel:3:"));
  EXPECT_TRUE(Mentions(ErrorOf(magic + "bone A - offset 0 0 0\n"), "bad.skel:2:"));
  EXPECT_TRUE(Mentions(ErrorOf(magic + "joint A\n"), "bad.skel:2:"));
  EXPECT_TRUE(Mentions(ErrorOf(magic + "joint - - offset 0 0 0\n"), "bad.skel:2:"));
  message = ErrorOf(magic + "name empty\n");
  EXPECT_TRUE(Mentions(message, "bad.skel:2:"));
  EXPECT_TRUE(Mentions(message, "no joint"));
}

TEST(SkeletonFile, SurvivesRandomEdits) {
  Result<std::string> text = ReadFile(TestData("formats/humanoid.skel"));
  ASSERT_TRUE(text.ok()) << text.message();
  const std::vector<std::string> words = {"joint", "-", "offset", "orient", "rotation", "end", "channels", "#",
                                          "\n", "nan", "1e40", "0", "Hips", "ZXY", "axes", "name", "2"};
  std::mt19937 random(5);
  for (int trial = 0; trial < 2000; ++trial) {
    std::string edited = *text;
    for (int edit = 0; edit < 3; ++edit) {
      const size_t at = random() % edited.size();
      edited.replace(at, std::min<size_t>(random() % 6, edited.size() - at), words[random() % words.size()]);
    }
    Result<SkeletonFile> file = ParseSkeletonFile(edited, "edited.skel");
    if (!file.ok()) {
      EXPECT_EQ(file.message().rfind("edited.skel:", 0), 0u) << file.message();
    } else {
      EXPECT_EQ(file->channel_orders.size(), file->skeleton.size());
    }
  }
}

}  // namespace
}  // namespace animera
