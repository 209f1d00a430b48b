// SPDX-License-Identifier: MIT
//
// The checks after verification (native_test_messages.h): rotations, the skeleton and subscription errors
// that name their sender and joint, and the drop reasons' names.
#include "native_test_messages.h"

namespace animera::native {
namespace {

using namespace wire_test;

// --- CheckRotations ---------------------------------------------------------------------------------

double NormD(const Quat& q) {
  return std::sqrt(double(q.x) * q.x + double(q.y) * q.y + double(q.z) * q.z + double(q.w) * q.w);
}

TEST(WireCheckRotations, UnitRotationsPassUntouched) {
  // Exactly unit in float arithmetic, so nothing may change, not even a bit.
  std::vector<Quat> q = {Quat{0, 0, 0, 1}, Quat{1, 0, 0, 0}, Quat{0, -1, 0, 0}, Quat{0, 0, 1, 0},
                         Quat{0.5f, -0.5f, 0.5f, -0.5f}, Quat{-0.0f, 0, 0, -1}};
  const std::vector<Quat> before = q;
  EXPECT_EQ(CheckRotations(q), DropReason::kNone);
  EXPECT_EQ(std::memcmp(q.data(), before.data(), q.size() * sizeof(Quat)), 0);
  std::vector<Quat> none;
  EXPECT_EQ(CheckRotations(none), DropReason::kNone);
}

TEST(WireCheckRotations, NormalisedRandomRotationsPass) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<Quat> q(1000), before;
  for (Quat& r : q) {
    const glm::dquat d = glm::normalize(glm::dquat(n(rng), n(rng), n(rng), n(rng)));
    r = FromGlm(d);
  }
  before = q;
  ASSERT_EQ(CheckRotations(q), DropReason::kNone);
  for (size_t i = 0; i < q.size(); ++i) {
    EXPECT_LE(std::abs(NormD(q[i]) - 1.0), 1e-7) << i;
    EXPECT_TRUE(test::RotationNear(q[i], before[i], 1e-6)) << i;
  }
}

TEST(WireCheckRotations, SlightlyOffIsRenormalised) {
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  for (double scale : {1.0 + 0.99 * kNormTolerance, 1.0 - 0.99 * kNormTolerance, 1.0 + 0.5 * kNormTolerance,
                       1.0 - 0.5 * kNormTolerance, 1.0 + 1e-6, 1.0 - 1e-6}) {
    std::vector<Quat> q(500), unit(500);
    for (size_t i = 0; i < q.size(); ++i) {
      const glm::dquat d = glm::normalize(glm::dquat(n(rng), n(rng), n(rng), n(rng)));
      unit[i] = FromGlm(d);
      q[i] = FromGlm(d * scale);
    }
    ASSERT_EQ(CheckRotations(q), DropReason::kNone) << "scale " << scale;
    for (size_t i = 0; i < q.size(); ++i) {
      EXPECT_LE(std::abs(NormD(q[i]) - 1.0), 1e-7) << "scale " << scale << " joint " << i;
      EXPECT_TRUE(test::RotationNear(q[i], unit[i], 1e-6)) << "scale " << scale << " joint " << i;
    }
  }
}

TEST(WireCheckRotations, FarFromUnitIsNotNormalized) {
  for (double scale : {1.0 + 1.1 * kNormTolerance, 1.0 - 1.1 * kNormTolerance, 2.0, 0.5, 1e-3, 1e30}) {
    std::vector<Quat> q = {Quat{0, 0, 0, 1}, FromGlm(glm::dquat(0.5, 0.5, 0.5, 0.5) * scale)};
    EXPECT_EQ(CheckRotations(q), DropReason::kNotNormalized) << "scale " << scale;
  }
  std::vector<Quat> zero = {Quat{0, 0, 0, 0}};
  EXPECT_EQ(CheckRotations(zero), DropReason::kNotNormalized);
  // Finite but squaring to infinity, and so small that squaring underflows to zero.
  std::vector<Quat> huge = {Quat{3e38f, 0, 0, 0}}, tiny = {Quat{1e-30f, 0, 0, 1e-30f}};
  EXPECT_EQ(CheckRotations(huge), DropReason::kNotNormalized);
  EXPECT_EQ(CheckRotations(tiny), DropReason::kNotNormalized);
}

TEST(WireCheckRotations, NonFiniteInAnyComponent) {
  const float bad[] = {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::signaling_NaN(),
                       std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity()};
  for (float v : bad) {
    for (int component = 0; component < 4; ++component) {
      std::vector<Quat> q(9, Quat{0, 0, 0, 1});
      float* lanes = &q[5].x;
      lanes[component] = v;
      EXPECT_EQ(CheckRotations(q), DropReason::kNonFinite) << v << " in component " << component;
    }
  }
}

// --- ReadSkeleton errors ----------------------------------------------------------------------------

struct WireJoint {
  std::string name;
  int parent;
  fb::Quat rest{0, 0, 0, 1};
  fb::Vec3 offset{0, 0, 0};
};

// An announcement built straight from the schema, so it can carry what SkeletonBuilder would refuse.
Buffer RawAnnouncement(const std::vector<WireJoint>& joints) {
  flatbuffers::FlatBufferBuilder fbb;
  std::vector<flatbuffers::Offset<fb::Joint>> offsets;
  for (const WireJoint& j : joints) {
    offsets.push_back(fb::CreateJoint(fbb, fbb.CreateString(j.name), j.parent, &j.offset, &j.rest));
  }
  const auto skeleton = fb::CreateSkeleton(fbb, fbb.CreateString("raw"), fbb.CreateVector(offsets));
  fbb.Finish(fb::CreateSkeletonAnnouncement(fbb, fbb.CreateString("s"), 1, skeleton), fb::SkeletonAnnouncementIdentifier());
  return Copy(fbb);
}

Result<Skeleton> ReadRaw(const Buffer& bytes, const std::string& where) {
  EXPECT_EQ(InspectBytes(bytes).drop, DropReason::kNone) << "bad content must still verify";
  return ReadSkeleton(*fb::GetSkeletonAnnouncement(bytes.data())->skeleton(), where);
}

const std::string kSender = "source 10.0.0.7:5555";

TEST(WireReadSkeleton, BadParentNamesSenderAndJoint) {
  for (int parent : {7, -2, 2}) {  // out of range, negative, after the child
    Result<Skeleton> s = ReadRaw(RawAnnouncement({{"Hips", -1}, {"Spine", parent}, {"Head", 1}}), kSender);
    ASSERT_FALSE(s.ok()) << parent;
    EXPECT_TRUE(Mentions(s.message(), kSender));
    EXPECT_TRUE(Mentions(s.message(), "'Spine'"));
  }
  Result<Skeleton> two_roots = ReadRaw(RawAnnouncement({{"Hips", -1}, {"Prop", -1}}), kSender);
  ASSERT_FALSE(two_roots.ok());
  EXPECT_TRUE(Mentions(two_roots.message(), kSender));
  EXPECT_TRUE(Mentions(two_roots.message(), "'Prop'"));
}

TEST(WireReadSkeleton, DuplicateNamesNameSenderAndJoint) {
  Result<Skeleton> s = ReadRaw(RawAnnouncement({{"Hips", -1}, {"Arm", 0}, {"Arm", 0}}), kSender);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Mentions(s.message(), kSender));
  EXPECT_TRUE(Mentions(s.message(), "'Arm'"));
  EXPECT_TRUE(Mentions(s.message(), "more than one"));
}

TEST(WireReadSkeleton, NonUnitRestRotationNamesSenderAndJoint) {
  for (const fb::Quat& rest : {fb::Quat(0, 0, 0, 2), fb::Quat(0, 0, 0, 0),
                               fb::Quat(std::numeric_limits<float>::quiet_NaN(), 0, 0, 1)}) {
    Result<Skeleton> s = ReadRaw(RawAnnouncement({{"Hips", -1}, {"Knee", 0, rest}}), kSender);
    ASSERT_FALSE(s.ok());
    EXPECT_TRUE(Mentions(s.message(), kSender));
    EXPECT_TRUE(Mentions(s.message(), "'Knee'"));
    EXPECT_TRUE(Mentions(s.message(), "rest rotation"));
  }
}

TEST(WireReadSkeleton, NonFiniteOffsetNamesSenderAndJoint) {
  WireJoint knee{"Knee", 0};
  knee.offset = fb::Vec3(0, std::numeric_limits<float>::infinity(), 0);
  Result<Skeleton> s = ReadRaw(RawAnnouncement({{"Hips", -1}, knee}), kSender);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Mentions(s.message(), kSender));
  EXPECT_TRUE(Mentions(s.message(), "'Knee'"));
}

TEST(WireReadSkeleton, EmptyOrUnnamedJointsNameSender) {
  Result<Skeleton> empty = ReadRaw(RawAnnouncement({}), kSender);
  ASSERT_FALSE(empty.ok());
  EXPECT_TRUE(Mentions(empty.message(), kSender));
  EXPECT_TRUE(Mentions(empty.message(), "no joints"));
  Result<Skeleton> unnamed = ReadRaw(RawAnnouncement({{"Hips", -1}, {"", 0}}), kSender);
  ASSERT_FALSE(unnamed.ok());
  EXPECT_TRUE(Mentions(unnamed.message(), kSender));
  EXPECT_TRUE(Mentions(unnamed.message(), "#1"));
}

TEST(WireReadSkeleton, TooManyJointsNamesSenderAndCount) {
  std::vector<WireJoint> joints = {{"j0", -1}};
  for (int i = 1; i <= static_cast<int>(kMaxJoints); ++i) joints.push_back({"j" + std::to_string(i), i - 1});
  ASSERT_EQ(joints.size(), kMaxJoints + 1);
  // Built and read without Inspect: with these names it slightly exceeds one datagram, and the limit
  // must hold for any buffer a reader is handed.
  const Buffer bytes = RawAnnouncement(joints);
  Result<Skeleton> s = ReadSkeleton(*fb::GetSkeletonAnnouncement(bytes.data())->skeleton(), kSender);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Mentions(s.message(), kSender));
  EXPECT_TRUE(Mentions(s.message(), std::to_string(kMaxJoints + 1)));
  EXPECT_TRUE(Mentions(s.message(), std::to_string(kMaxJoints)));
}

Buffer AnnouncementWithAxes(fb::Axis up, fb::Axis forward, fb::Handedness hand, double units) {
  flatbuffers::FlatBufferBuilder fbb;
  std::vector<flatbuffers::Offset<fb::Joint>> joints = {fb::CreateJoint(fbb, fbb.CreateString("Root"))};
  const auto axes = fb::CreateAxisConvention(fbb, up, forward, hand, units);
  const auto skeleton = fb::CreateSkeleton(fbb, 0, fbb.CreateVector(joints), axes);
  fbb.Finish(fb::CreateSkeletonAnnouncement(fbb, fbb.CreateString("s"), 1, skeleton), fb::SkeletonAnnouncementIdentifier());
  return Copy(fbb);
}

TEST(WireReadSkeleton, BadAxisConventionNamesSender) {
  // The wire must not accept an axis convention the text formats would refuse (ParseAxisConvention):
  // it would make a singular or NaN conversion matrix in the rig.
  const fb::Axis y = fb::Axis::PosY, z = fb::Axis::PosZ;
  const fb::Handedness right = fb::Handedness::Right;
  const Buffer bad[] = {
      AnnouncementWithAxes(y, fb::Axis::NegY, right, 100),  // up and forward on one axis
      AnnouncementWithAxes(z, z, right, 100),
      AnnouncementWithAxes(y, z, right, 0),
      AnnouncementWithAxes(y, z, right, -1),
      AnnouncementWithAxes(y, z, right, std::numeric_limits<double>::quiet_NaN()),
      AnnouncementWithAxes(y, z, right, std::numeric_limits<double>::infinity()),
      AnnouncementWithAxes(static_cast<fb::Axis>(17), z, right, 100),  // an enum value from the future
      AnnouncementWithAxes(y, z, static_cast<fb::Handedness>(5), 100),
  };
  for (size_t i = 0; i < std::size(bad); ++i) {
    Result<Skeleton> s = ReadRaw(bad[i], kSender);
    ASSERT_FALSE(s.ok()) << i;
    EXPECT_TRUE(Mentions(s.message(), kSender)) << i;
    EXPECT_TRUE(Mentions(s.message(), "axis")) << i;
  }
  Result<Skeleton> good = ReadRaw(AnnouncementWithAxes(z, fb::Axis::NegY, right, 1), kSender);
  ASSERT_TRUE(good.ok()) << good.message();
  EXPECT_EQ(good->axes(), (AxisConvention{Axis::kPosZ, Axis::kNegY, Handedness::kRight, 1.0}));
}

TEST(WireReadSubscription, BadInlineSkeletonNamesSender) {
  flatbuffers::FlatBufferBuilder fbb;
  std::vector<flatbuffers::Offset<fb::Joint>> joints = {fb::CreateJoint(fbb, fbb.CreateString("A")),
                                                        fb::CreateJoint(fbb, fbb.CreateString("A"), 0)};
  const auto skeleton = fb::CreateSkeleton(fbb, 0, fbb.CreateVector(joints));
  fbb.Finish(fb::CreateSubscription(fbb, fb::SubscriptionAction::Subscribe, fbb.CreateString("s"), 1, 0, skeleton),
             fb::SubscriptionIdentifier());
  ASSERT_EQ(Inspect(Bytes(fbb)).drop, DropReason::kNone);
  Result<SubscriptionRequest> r = ReadSubscription(*fb::GetSubscription(fbb.GetBufferPointer()), "client 10.0.0.9:4000");
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Mentions(r.message(), "client 10.0.0.9:4000"));
  EXPECT_TRUE(Mentions(r.message(), "'A'"));
}

TEST(WireReadSubscription, BadOptionsNameSender) {
  const std::string where = "client 10.0.0.9:4000";
  {
    flatbuffers::FlatBufferBuilder fbb;
    const auto axes = fb::CreateAxisConvention(fbb, fb::Axis::PosX, fb::Axis::NegX);
    const auto options = fb::CreateRetargetOptions(fbb, true, 0, axes);
    fbb.Finish(fb::CreateSubscription(fbb, fb::SubscriptionAction::Subscribe, fbb.CreateString("s"), 1,
                                      fbb.CreateString("humanik"), 0, 0, 0, options),
               fb::SubscriptionIdentifier());
    Result<SubscriptionRequest> r = ReadSubscription(*fb::GetSubscription(fbb.GetBufferPointer()), where);
    ASSERT_FALSE(r.ok());
    EXPECT_TRUE(Mentions(r.message(), where));
    EXPECT_TRUE(Mentions(r.message(), "target axes"));
  }
  for (float scale : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(), -2.0f}) {
    flatbuffers::FlatBufferBuilder fbb;
    const auto options = fb::CreateRetargetOptions(fbb, true, scale);
    fbb.Finish(fb::CreateSubscription(fbb, fb::SubscriptionAction::Subscribe, fbb.CreateString("s"), 1,
                                      fbb.CreateString("humanik"), 0, 0, 0, options),
               fb::SubscriptionIdentifier());
    Result<SubscriptionRequest> r = ReadSubscription(*fb::GetSubscription(fbb.GetBufferPointer()), where);
    ASSERT_FALSE(r.ok()) << scale;
    EXPECT_TRUE(Mentions(r.message(), where));
    EXPECT_TRUE(Mentions(r.message(), "root_scale"));
  }
}

// --- Drop reasons -----------------------------------------------------------------------------------

TEST(WireDropReason, EveryReasonHasAUniqueNameAndADescription) {
  std::set<std::string_view> names;
  for (size_t i = 0; i < static_cast<size_t>(DropReason::kCount); ++i) {
    const DropReason r = static_cast<DropReason>(i);
    EXPECT_FALSE(DropReasonName(r).empty()) << i;
    EXPECT_FALSE(DropReasonDescription(r).empty()) << i;
    EXPECT_EQ(DropReasonName(r).find(' '), std::string_view::npos) << "one word for the stats line: " << i;
    EXPECT_TRUE(names.insert(DropReasonName(r)).second) << DropReasonName(r);
  }
  // Names travel in Stats messages, so the ones Inspect and CheckRotations produce are pinned.
  EXPECT_EQ(DropReasonName(DropReason::kNone), "none");
  EXPECT_EQ(DropReasonName(DropReason::kEmpty), "empty");
  EXPECT_EQ(DropReasonName(DropReason::kTooShort), "short");
  EXPECT_EQ(DropReasonName(DropReason::kTooLarge), "oversize");
  EXPECT_EQ(DropReasonName(DropReason::kUnknownIdentifier), "identifier");
  EXPECT_EQ(DropReasonName(DropReason::kMalformed), "malformed");
  EXPECT_EQ(DropReasonName(DropReason::kNonFinite), "nan");
  EXPECT_EQ(DropReasonName(DropReason::kNotNormalized), "norm");
  EXPECT_EQ(DropReasonName(DropReason::kSendFailed), "send");
}

}  // namespace
}  // namespace animera::native
