// SPDX-License-Identifier: MIT
#include "protocols/native/messages.h"
#include "protocols/ingress.h"
#include "protocols/native/output_description.h"

#include <sys/mman.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <tuple>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test_support.h"

namespace animera::native {
namespace {

using Buffer = std::vector<uint8_t>;

::testing::AssertionResult Mentions(const std::string& message, const std::string& part) {
  if (message.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << message << "\" does not mention \"" << part << "\"";
}

Buffer Copy(const flatbuffers::FlatBufferBuilder& builder) {
  const std::span<const uint8_t> b = Bytes(builder);
  return Buffer(b.begin(), b.end());
}

Inspection InspectBytes(const Buffer& bytes) { return Inspect(std::span<const uint8_t>(bytes.data(), bytes.size())); }

bool SameBits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// A copy of a datagram that ends where an inaccessible page begins (start rounded to 8 bytes, as a
// receive slab is aligned), so a read past the end faults even without a sanitizer.
class Guarded {
 public:
  explicit Guarded(std::span<const uint8_t> bytes) {
    const size_t page = static_cast<size_t>(sysconf(_SC_PAGESIZE));
    const size_t padded = (bytes.size() + 7) / 8 * 8;
    const size_t data_pages = (padded + page - 1) / page;
    length_ = (data_pages + 1) * page;
    void* mapping = mmap(nullptr, length_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (mapping == MAP_FAILED) {
      ADD_FAILURE() << "mmap failed";
      return;
    }
    base_ = static_cast<uint8_t*>(mapping);
    uint8_t* guard = base_ + data_pages * page;
    if (mprotect(guard, page, PROT_NONE) != 0) ADD_FAILURE() << "mprotect failed";
    data_ = guard - padded;
    if (!bytes.empty()) std::memcpy(data_, bytes.data(), bytes.size());
    size_ = bytes.size();
  }
  ~Guarded() {
    if (base_ != nullptr) munmap(base_, length_);
  }
  Guarded(const Guarded&) = delete;
  Guarded& operator=(const Guarded&) = delete;

  std::span<const uint8_t> span() const { return {data_, size_}; }

 private:
  uint8_t* base_ = nullptr;
  uint8_t* data_ = nullptr;
  size_t size_ = 0, length_ = 0;
};

// Reads every field of an accepted datagram through the codec's readers, as the server and clients
// would; a verified buffer must survive this whatever its contents.
void ReadEverything(std::span<const uint8_t> d, MessageKind kind) {
  const std::string where = "fuzz";
  switch (kind) {
    case MessageKind::kSourceFrame: {
      const fb::SourceFrame* f = fb::GetSourceFrame(d.data());
      std::vector<Quat> rotations(Rotations(*f).begin(), Rotations(*f).end());
      (void)CheckRotations(rotations);
      (void)ToVec3(f->root_position());
      EXPECT_LE(f->stream()->size(), d.size());
      break;
    }
    case MessageKind::kSkeletonAnnouncement: {
      const fb::SkeletonAnnouncement* a = fb::GetSkeletonAnnouncement(d.data());
      (void)ReadSkeleton(*a->skeleton(), where);
      EXPECT_LE(a->stream()->size(), d.size());
      break;
    }
    case MessageKind::kSubscription: (void)ReadSubscription(*fb::GetSubscription(d.data()), where); break;
    case MessageKind::kSubscriptionAck: (void)ReadSubscriptionAck(*fb::GetSubscriptionAck(d.data())); break;
    case MessageKind::kTargetFrame: {
      const fb::TargetFrame* f = fb::GetTargetFrame(d.data());
      std::vector<Quat> rotations(Rotations(*f).begin(), Rotations(*f).end());
      (void)CheckRotations(rotations);
      (void)ToVec3(f->root_position());
      if (f->stream() != nullptr) {
        EXPECT_LE(f->stream()->size(), d.size());
      }
      break;
    }
    case MessageKind::kStatsRequest: (void)fb::GetStatsRequest(d.data())->request_id(); break;
    case MessageKind::kStats: (void)ReadStats(*fb::GetStats(d.data())); break;
    case MessageKind::kChallenge: EXPECT_LE(ChallengeToken(*fb::GetChallenge(d.data())).size(), d.size()); break;
    case MessageKind::kOutputDescription: (void)ReadOutputDescription(*fb::GetOutputDescription(d.data()), where); break;
    case MessageKind::kUnknown: ADD_FAILURE() << "an unknown message was accepted"; break;
  }
}

// The generated verifier with FlatBuffers' default limits; ours adds tighter limits, so anything we
// accept it must accept too.
bool GeneratedVerifierAccepts(std::span<const uint8_t> d, MessageKind kind) {
  flatbuffers::Verifier v(d.data(), d.size());
  switch (kind) {
    case MessageKind::kSourceFrame: return fb::VerifySourceFrameBuffer(v);
    case MessageKind::kSkeletonAnnouncement: return fb::VerifySkeletonAnnouncementBuffer(v);
    case MessageKind::kSubscription: return fb::VerifySubscriptionBuffer(v);
    case MessageKind::kSubscriptionAck: return fb::VerifySubscriptionAckBuffer(v);
    case MessageKind::kTargetFrame: return fb::VerifyTargetFrameBuffer(v);
    case MessageKind::kStatsRequest: return fb::VerifyStatsRequestBuffer(v);
    case MessageKind::kStats: return fb::VerifyStatsBuffer(v);
    case MessageKind::kChallenge: return fb::VerifyChallengeBuffer(v);
    case MessageKind::kOutputDescription: return fb::VerifyOutputDescriptionBuffer(v);
    case MessageKind::kUnknown: return false;
  }
  return false;
}

const char* IdentifierOf(MessageKind kind) {
  switch (kind) {
    case MessageKind::kSourceFrame: return "AMSF";
    case MessageKind::kSkeletonAnnouncement: return "AMSK";
    case MessageKind::kSubscription: return "AMSU";
    case MessageKind::kSubscriptionAck: return "AMAK";
    case MessageKind::kTargetFrame: return "AMTF";
    case MessageKind::kStatsRequest: return "AMSQ";
    case MessageKind::kStats: return "AMST";
    case MessageKind::kChallenge: return "AMCH";
    case MessageKind::kOutputDescription: return "AMOD";
    case MessageKind::kUnknown: return nullptr;
  }
  return nullptr;
}

// What any verdict must satisfy, whatever the input.
void ExpectConsistent(std::span<const uint8_t> d, const Inspection& got) {
  const Inspection again = Inspect(d);
  EXPECT_EQ(again.kind, got.kind);
  EXPECT_EQ(again.drop, got.drop);
  if (got.kind == MessageKind::kUnknown) {
    EXPECT_TRUE(got.drop == DropReason::kEmpty || got.drop == DropReason::kTooShort ||
                got.drop == DropReason::kTooLarge || got.drop == DropReason::kUnknownIdentifier)
        << DropReasonName(got.drop);
    return;
  }
  ASSERT_GE(d.size(), 8u);
  EXPECT_EQ(std::memcmp(d.data() + 4, IdentifierOf(got.kind), 4), 0);
  EXPECT_TRUE(got.drop == DropReason::kNone || got.drop == DropReason::kMalformed) << DropReasonName(got.drop);
  if (got.drop == DropReason::kNone) {
    EXPECT_TRUE(GeneratedVerifierAccepts(d, got.kind));
    ReadEverything(d, got.kind);
  }
}

// --- Test messages ----------------------------------------------------------------------------------

Skeleton TestSkeleton() {
  SkeletonBuilder b("Hero");
  b.SetAxes(AxisConvention{Axis::kPosZ, Axis::kPosX, Handedness::kLeft, 100.0});
  const float h = 0.70710678f;
  b.Add("Hips", "", Vec3(0, 0, 95));
  b.Add("Spine", "Hips", Vec3(0, 0, 10), Quat{0, 0, h, h});
  b.Add("Head", "Spine", Vec3(1.5f, -2.25f, 40));
  b.Add("LeftUpLeg", "Hips", Vec3(9, -5, 0), Quat{0.5f, 0.5f, 0.5f, 0.5f});
  Result<Skeleton> s = b.Build("test");
  EXPECT_TRUE(s.ok()) << s.message();
  return s.ok() ? std::move(*s) : Skeleton();
}

std::vector<Quat> TestRotations() {
  // Values whose bits must survive exactly, including a negative zero, a subnormal and a NaN payload
  // (the codec copies rotations as bytes; CheckRotations is what rejects the NaN).
  float nan_payload;
  const uint32_t bits = 0x7fc12345u;
  std::memcpy(&nan_payload, &bits, sizeof bits);
  return {Quat{0, 0, 0, 1}, Quat{-0.0f, 0.1f, -0.2f, 0.97467943f}, Quat{1e-40f, 0.5f, 0.5f, 0.70710677f},
          Quat{nan_payload, 0, 0, 1}, Quat{0.18257418f, 0.36514837f, 0.5477226f, 0.73029673f}};
}

SourceFrameFields TestFrameFields() {
  SourceFrameFields f;
  f.stream = "mocap-1";  // 7 characters: with its terminator, no padding after the string
  f.sequence = 0x0123456789abcdefull;
  f.session = 0xfedcba9876543210ull;
  f.capture_time_ns = 1'700'000'000'123'456'789ull;
  f.send_time_ns = 1'700'000'000'124'000'000ull;
  f.root_position = Vec3(1.25f, -97.5f, 3e-7f);
  return f;
}

Buffer SourceFrameBytes() {
  flatbuffers::FlatBufferBuilder b;
  BuildSourceFrame(b, TestFrameFields(), TestRotations());
  return Copy(b);
}

Buffer AnnouncementBytes() {
  flatbuffers::FlatBufferBuilder b;
  BuildSkeletonAnnouncement(b, "mocap-1", 42, TestSkeleton());
  return Copy(b);
}

SubscriptionRequest TestSubscription() {
  SubscriptionRequest r;
  r.action = SubscriptionAction::kSubscribe;
  r.stream = "mocap-1";
  r.request_id = 77;
  r.target = TestSkeleton();
  r.retarget.joint_map = "Hips = hip\nSpine = abdomen\n";
  r.retarget.preset = "cmu:humanik";
  r.retarget.align_rest_pose = false;
  r.retarget.root_scale = 1.5;
  r.retarget.target_axes = AxisConvention{Axis::kPosY, Axis::kPosZ, Handedness::kLeft, 1.0};
  r.token = {9, 8, 7, 6, 5, 4, 3, 2, 1, 0, 1, 2, 3, 4, 5, 6};
  return r;
}

Buffer SubscriptionBytes() {
  flatbuffers::FlatBufferBuilder b;
  BuildSubscription(b, TestSubscription());
  return Copy(b);
}

AckInfo TestAck() {
  AckInfo a;
  a.stream = "mocap-1";
  a.request_id = 77;
  a.status = AckStatus::kOk;
  a.message = "mapped 3/4 target joints";
  a.mapped = 3;
  a.target_joint_count = 4;
  a.source_joint_count = 31;
  a.unmapped_targets = {"LeftUpLeg"};
  a.unused_sources = {"lhipjoint", "rhipjoint", ""};
  a.coverage_report = "Hips <- hip\nSpine <- abdomen\nHead <- head\n";
  a.target_joints = {"Hips", "Spine", "Head", "LeftUpLeg"};
  a.heartbeat_interval_ms = 1000;
  a.expiry_ms = 5000;
  return a;
}

Buffer AckBytes() {
  flatbuffers::FlatBufferBuilder b;
  BuildSubscriptionAck(b, TestAck());
  return Copy(b);
}

StatsInfo TestStats() {
  StatsInfo s;
  s.request_id = 9;
  s.uptime_ns = 123'456'789'000ull;
  s.datagrams_in = 100000;
  s.frames_in = 99000;
  s.frames_out = 297000;
  s.subscribers = 3;
  s.drops = {{"nan", 2}, {"stale", 17}};
  s.latency = {{"server", 99000, 20'000, 35'000, 80'000, 1'000'000}, {"network_in", 99000, 1, 2, 3, 4}};
  s.streams = {{"mocap-1", 99000, 12, 1, false, 3}, {"idle", 0, 0, 0, true, 0}};
  return s;
}

Buffer StatsBytes() {
  flatbuffers::FlatBufferBuilder b;
  BuildStats(b, TestStats());
  return Copy(b);
}

const std::vector<uint8_t> kToken = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};

Buffer StatsRequestBytes() {
  flatbuffers::FlatBufferBuilder b;
  BuildStatsRequest(b, 0xabcdef, kToken);
  return Copy(b);
}

Buffer ChallengeBytes() {
  flatbuffers::FlatBufferBuilder b;
  BuildChallenge(b, 0x1234, kToken);
  return Copy(b);
}

Buffer DescriptionBytes() {
  const std::vector<uint8_t> bytes = BuildOutputDescription("mocap-1", TestSkeleton(), 3, 0);
  return Buffer(bytes.begin(), bytes.end());
}

Buffer TargetFrameBytes(bool with_rotations) {
  flatbuffers::FlatBufferBuilder b;
  const auto stream = b.CreateString("mocap-1");
  const std::vector<fb::Quat> q = {fb::Quat(0, 0, 0, 1), fb::Quat(0.5f, 0.5f, 0.5f, 0.5f)};
  const auto rotations = with_rotations ? b.CreateVectorOfStructs(q) : 0;
  const fb::Vec3 root(1, 2, 3);
  b.Finish(fb::CreateTargetFrame(b, stream, 5, 6, 7, 8, 9, rotations, &root, 0, 2), fb::TargetFrameIdentifier());
  return Copy(b);
}

struct Sample {
  const char* name;
  MessageKind kind;
  Buffer bytes;
};

std::vector<Sample> AllSamples() {
  return {{"SourceFrame", MessageKind::kSourceFrame, SourceFrameBytes()},
          {"SkeletonAnnouncement", MessageKind::kSkeletonAnnouncement, AnnouncementBytes()},
          {"Subscription", MessageKind::kSubscription, SubscriptionBytes()},
          {"SubscriptionAck", MessageKind::kSubscriptionAck, AckBytes()},
          {"TargetFrame", MessageKind::kTargetFrame, TargetFrameBytes(true)},
          {"StatsRequest", MessageKind::kStatsRequest, StatsRequestBytes()},
          {"Stats", MessageKind::kStats, StatsBytes()},
          {"Challenge", MessageKind::kChallenge, ChallengeBytes()},
          {"OutputDescription", MessageKind::kOutputDescription, DescriptionBytes()}};
}

// --- Round trips ------------------------------------------------------------------------------------

TEST(WireRoundTrip, SourceFrameFieldsAndRotationsAreBitExact) {
  const Buffer bytes = SourceFrameBytes();
  const Inspection in = InspectBytes(bytes);
  ASSERT_EQ(in.kind, MessageKind::kSourceFrame);
  ASSERT_EQ(in.drop, DropReason::kNone);
  const fb::SourceFrame* f = fb::GetSourceFrame(bytes.data());
  const SourceFrameFields want = TestFrameFields();
  EXPECT_EQ(f->stream()->string_view(), want.stream);
  EXPECT_EQ(f->sequence(), want.sequence);
  EXPECT_EQ(f->session(), want.session);
  EXPECT_EQ(f->capture_time_ns(), want.capture_time_ns);
  EXPECT_EQ(f->send_time_ns(), want.send_time_ns);
  const Vec3 root = ToVec3(f->root_position());
  EXPECT_TRUE(SameBits(root.x, want.root_position.x) && SameBits(root.y, want.root_position.y) &&
              SameBits(root.z, want.root_position.z));
  const std::vector<Quat> rotations = TestRotations();
  const std::span<const Quat> got = Rotations(*f);
  ASSERT_EQ(got.size(), rotations.size());
  EXPECT_EQ(std::memcmp(got.data(), rotations.data(), got.size_bytes()), 0);
  // Read in place: the span points into the datagram.
  EXPECT_GE(reinterpret_cast<const uint8_t*>(got.data()), bytes.data());
  EXPECT_LE(reinterpret_cast<const uint8_t*>(got.data() + got.size()), bytes.data() + bytes.size());
}

TEST(WireRoundTrip, SourceFrameWithNoRotationsVerifies) {
  flatbuffers::FlatBufferBuilder b;
  SourceFrameFields fields;
  fields.stream = "empty";
  BuildSourceFrame(b, fields, {});
  ASSERT_EQ(Inspect(Bytes(b)).drop, DropReason::kNone);
  const fb::SourceFrame* f = fb::GetSourceFrame(b.GetBufferPointer());
  EXPECT_TRUE(Rotations(*f).empty());
  EXPECT_EQ(f->sequence(), 0u);
  EXPECT_EQ(ToVec3(f->root_position()), Vec3(0.0f));
}

TEST(WireRoundTrip, BuilderIsReusable) {
  // One builder for every frame: each Build clears it first.
  flatbuffers::FlatBufferBuilder b;
  BuildSkeletonAnnouncement(b, "other", 1, TestSkeleton());
  BuildSourceFrame(b, TestFrameFields(), TestRotations());
  const std::span<const uint8_t> once = Bytes(b);
  EXPECT_EQ(Buffer(once.begin(), once.end()), SourceFrameBytes());
}

void ExpectSameSkeleton(const Skeleton& got, const Skeleton& want) {
  EXPECT_EQ(got.name(), want.name());
  EXPECT_EQ(got.axes(), want.axes());
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < got.size(); ++i) {
    SCOPED_TRACE(want[i].name);
    EXPECT_EQ(got[i].name, want[i].name);
    EXPECT_EQ(got[i].parent, want[i].parent);
    EXPECT_EQ(got[i].offset, want[i].offset);
    // ReadSkeleton renormalises through SkeletonBuilder, which may move the last bit.
    EXPECT_NEAR(got[i].rest_rotation.x, want[i].rest_rotation.x, 1e-7);
    EXPECT_NEAR(got[i].rest_rotation.y, want[i].rest_rotation.y, 1e-7);
    EXPECT_NEAR(got[i].rest_rotation.z, want[i].rest_rotation.z, 1e-7);
    EXPECT_NEAR(got[i].rest_rotation.w, want[i].rest_rotation.w, 1e-7);
  }
}

TEST(WireRoundTrip, SkeletonAnnouncementKeepsRestRotationsAxesAndOffsets) {
  const Buffer bytes = AnnouncementBytes();
  const Inspection in = InspectBytes(bytes);
  ASSERT_EQ(in.kind, MessageKind::kSkeletonAnnouncement);
  ASSERT_EQ(in.drop, DropReason::kNone);
  const fb::SkeletonAnnouncement* a = fb::GetSkeletonAnnouncement(bytes.data());
  EXPECT_EQ(a->stream()->string_view(), "mocap-1");
  EXPECT_EQ(a->session(), 42u);
  Result<Skeleton> s = ReadSkeleton(*a->skeleton(), "source 127.0.0.1:9000");
  ASSERT_TRUE(s.ok()) << s.message();
  ExpectSameSkeleton(*s, TestSkeleton());
}

TEST(WireRoundTrip, SkeletonWithoutAxesReadsAsBvh) {
  flatbuffers::FlatBufferBuilder b;
  std::vector<flatbuffers::Offset<fb::Joint>> joints = {fb::CreateJoint(b, b.CreateString("Root"))};
  const auto skeleton = fb::CreateSkeleton(b, 0, b.CreateVector(joints), 0);
  b.Finish(fb::CreateSkeletonAnnouncement(b, b.CreateString("s"), 0, skeleton), fb::SkeletonAnnouncementIdentifier());
  ASSERT_EQ(Inspect(Bytes(b)).drop, DropReason::kNone);
  Result<Skeleton> s = ReadSkeleton(*fb::GetSkeletonAnnouncement(b.GetBufferPointer())->skeleton(), "s");
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(s->axes(), kBvhAxes);
  EXPECT_EQ((*s)[0].parent, kNoParent);
  EXPECT_EQ((*s)[0].offset, Vec3(0.0f));
  EXPECT_EQ((*s)[0].rest_rotation, kIdentityQuat);
  EXPECT_EQ(ReadAxes(nullptr), kBvhAxes);
}

TEST(WireRoundTrip, SubscriptionWithInlineSkeletonMapPresetAndOptions) {
  const Buffer bytes = SubscriptionBytes();
  const Inspection in = InspectBytes(bytes);
  ASSERT_EQ(in.kind, MessageKind::kSubscription);
  ASSERT_EQ(in.drop, DropReason::kNone);
  Result<SubscriptionRequest> r = ReadSubscription(*fb::GetSubscription(bytes.data()), "client 127.0.0.1:5000");
  ASSERT_TRUE(r.ok()) << r.message();
  const SubscriptionRequest want = TestSubscription();
  EXPECT_EQ(r->action, want.action);
  EXPECT_EQ(r->stream, want.stream);
  EXPECT_EQ(r->request_id, want.request_id);
  EXPECT_EQ(r->character, "");
  ASSERT_TRUE(r->target.has_value());
  ExpectSameSkeleton(*r->target, *want.target);
  EXPECT_EQ(r->retarget.joint_map, want.retarget.joint_map);
  EXPECT_EQ(r->retarget.preset, want.retarget.preset);
  EXPECT_EQ(r->retarget.align_rest_pose, false);
  EXPECT_EQ(r->retarget.root_scale, 1.5);
  ASSERT_TRUE(r->retarget.target_axes.has_value());
  EXPECT_EQ(*r->retarget.target_axes, *want.retarget.target_axes);
  EXPECT_EQ(r->token, want.token);
}

TEST(WireRoundTrip, SubscriptionByRigNameKeepsDefaults) {
  SubscriptionRequest want;
  want.action = SubscriptionAction::kHeartbeat;
  want.stream = "mocap-1";
  want.request_id = 3;
  want.character = "humanik";
  flatbuffers::FlatBufferBuilder b;
  BuildSubscription(b, want);
  ASSERT_EQ(Inspect(Bytes(b)).drop, DropReason::kNone);
  Result<SubscriptionRequest> r = ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c");
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->action, SubscriptionAction::kHeartbeat);
  EXPECT_EQ(r->character, "humanik");
  EXPECT_FALSE(r->target.has_value());
  EXPECT_EQ(r->retarget.joint_map, "");
  EXPECT_EQ(r->retarget.preset, "");
  EXPECT_TRUE(r->retarget.align_rest_pose);
  EXPECT_FALSE(r->retarget.root_scale.has_value()) << "0 on the wire: automatic";
  EXPECT_FALSE(r->retarget.target_axes.has_value());
  EXPECT_FALSE(r->retarget.contacts);
  EXPECT_TRUE(r->token.empty());
}

TEST(WireRoundTrip, SubscriptionContactsAndTheirBlendRoundTrip) {
  SubscriptionRequest want;
  want.stream = "mocap";
  want.character = "humanik";
  want.retarget.contacts = true;
  want.retarget.contact_blend_seconds = 0.25;
  flatbuffers::FlatBufferBuilder b;
  BuildSubscription(b, want);
  Result<SubscriptionRequest> r = ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c");
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_TRUE(r->retarget.contacts);
  EXPECT_EQ(r->retarget.contact_blend_seconds, 0.25);
  // The default blend travels as 0 and reads back as the default.
  want.retarget.contact_blend_seconds = RetargetOptions{}.contact_blend_seconds;
  BuildSubscription(b, want);
  EXPECT_EQ(ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c")->retarget, want.retarget);
  // A blend out of range is refused, saying why.
  b.Clear();
  const auto stream = b.CreateString("mocap");
  b.Finish(fb::CreateSubscription(b, fb::SubscriptionAction::Subscribe, stream, 1, 0, 0, 0, 0,
                                  fb::CreateRetargetOptions(b, true, 0, 0, true, 1e9f)),
           fb::SubscriptionIdentifier());
  Result<SubscriptionRequest> bad = ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("contact_blend"), std::string::npos) << bad.message();
}

TEST(WireRoundTrip, SubscriptionDeliveryRoundTripsAndLatestIsLeftOut) {
  SubscriptionRequest want;
  want.stream = "mocap";
  want.character = "humanik";
  want.delivery = timing::ClockDelivery(144, 1.5);
  want.delivery.smooth = true;
  want.delivery.smoothing.min_cutoff_hz = 2.5;
  want.delivery.smoothing.beta = 0.25;
  flatbuffers::FlatBufferBuilder b;
  BuildSubscription(b, want);
  ASSERT_EQ(Inspect(Bytes(b)).drop, DropReason::kNone);
  Result<SubscriptionRequest> r = ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c");
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->delivery, want.delivery);
  want.delivery = timing::PredictDelivery(0.5);
  BuildSubscription(b, want);
  EXPECT_EQ(ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c")->delivery, want.delivery);
  want.delivery = timing::PredictAutoDelivery(20);
  BuildSubscription(b, want);
  EXPECT_EQ(ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c")->delivery, want.delivery);
  // Latest is what an absent table means, so it is not written: an older server reads the same bytes.
  want.delivery = timing::Delivery{};
  BuildSubscription(b, want);
  EXPECT_EQ(fb::GetSubscription(b.GetBufferPointer())->delivery(), nullptr);
  EXPECT_EQ(ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c")->delivery, timing::Delivery{});
}

TEST(WireRoundTrip, AnOutOfRangeDeliveryIsRefusedSayingWhy) {
  for (const auto& [mode, rate, delay, horizon, says] :
       {std::tuple{fb::DeliveryMode::Clock, 0.0f, 1.0f, 0.0f, "clock rate"}, std::tuple{fb::DeliveryMode::Clock, 90.0f, -1.0f, 0.0f, "delay"},
        std::tuple{fb::DeliveryMode::Predict, 0.0f, 1.0f, 99.0f, "horizon"},
        std::tuple{fb::DeliveryMode::Clock, std::numeric_limits<float>::quiet_NaN(), 1.0f, 0.0f, "clock rate"},
        std::tuple{static_cast<fb::DeliveryMode>(7), 0.0f, 1.0f, 0.0f, "unknown mode 7"}}) {
    flatbuffers::FlatBufferBuilder b;
    const auto stream = b.CreateString("s");
    const auto delivery = fb::CreateDelivery(b, mode, rate, delay, horizon);
    b.Finish(fb::CreateSubscription(b, fb::SubscriptionAction::Subscribe, stream, 1, 0, 0, 0, 0, 0, 0, delivery),
             fb::SubscriptionIdentifier());
    Result<SubscriptionRequest> r = ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "from 127.0.0.1:5");
    ASSERT_FALSE(r.ok()) << says;
    EXPECT_NE(r.message().find("from 127.0.0.1:5: delivery: "), std::string::npos) << r.message();
    EXPECT_NE(r.message().find(says), std::string::npos) << r.message();
  }
}

TEST(WireRoundTrip, SubscriptionWithoutOptionsTableUsesSchemaDefaults) {
  // A minimal client (another language) may leave options out entirely.
  flatbuffers::FlatBufferBuilder b;
  b.Finish(fb::CreateSubscription(b, fb::SubscriptionAction::Unsubscribe, b.CreateString("s"), 8),
           fb::SubscriptionIdentifier());
  ASSERT_EQ(Inspect(Bytes(b)).drop, DropReason::kNone);
  Result<SubscriptionRequest> r = ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c");
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->action, SubscriptionAction::kUnsubscribe);
  EXPECT_EQ(r->request_id, 8u);
  EXPECT_TRUE(r->retarget.align_rest_pose);
  EXPECT_FALSE(r->retarget.root_scale.has_value()) << "0 on the wire: automatic";
  EXPECT_FALSE(r->retarget.target_axes.has_value());
}

TEST(WireRoundTrip, AckWithCoverage) {
  for (AckStatus status : {AckStatus::kOk, AckStatus::kPending, AckStatus::kError}) {
    AckInfo want = TestAck();
    want.status = status;
    flatbuffers::FlatBufferBuilder b;
    BuildSubscriptionAck(b, want);
    const Inspection in = Inspect(Bytes(b));
    ASSERT_EQ(in.kind, MessageKind::kSubscriptionAck);
    ASSERT_EQ(in.drop, DropReason::kNone);
    const AckInfo got = ReadSubscriptionAck(*fb::GetSubscriptionAck(b.GetBufferPointer()));
    EXPECT_EQ(got.stream, want.stream);
    EXPECT_EQ(got.request_id, want.request_id);
    EXPECT_EQ(got.status, status);
    EXPECT_EQ(got.message, want.message);
    EXPECT_EQ(got.mapped, want.mapped);
    EXPECT_EQ(got.target_joint_count, want.target_joint_count);
    EXPECT_EQ(got.source_joint_count, want.source_joint_count);
    EXPECT_EQ(got.unmapped_targets, want.unmapped_targets);
    EXPECT_EQ(got.unused_sources, want.unused_sources);
    EXPECT_EQ(got.coverage_report, want.coverage_report);
    EXPECT_EQ(got.target_joints, want.target_joints);
    EXPECT_EQ(got.heartbeat_interval_ms, want.heartbeat_interval_ms);
    EXPECT_EQ(got.expiry_ms, want.expiry_ms);
  }
}

TEST(WireRoundTrip, AckWithoutCoverageReadsEmpty) {
  flatbuffers::FlatBufferBuilder b;
  b.Finish(fb::CreateSubscriptionAck(b, 0, 4, fb::AckStatus::Error, b.CreateString("no rig named 'x'")),
           fb::SubscriptionAckIdentifier());
  ASSERT_EQ(Inspect(Bytes(b)).drop, DropReason::kNone);
  const AckInfo got = ReadSubscriptionAck(*fb::GetSubscriptionAck(b.GetBufferPointer()));
  EXPECT_EQ(got.stream, "");
  EXPECT_EQ(got.status, AckStatus::kError);
  EXPECT_EQ(got.message, "no rig named 'x'");
  EXPECT_EQ(got.mapped, 0u);
  EXPECT_TRUE(got.target_joints.empty());
  EXPECT_TRUE(got.unmapped_targets.empty());
}

TEST(WireRoundTrip, StatsRequest) {
  const Buffer bytes = StatsRequestBytes();
  const Inspection in = InspectBytes(bytes);
  ASSERT_EQ(in.kind, MessageKind::kStatsRequest);
  ASSERT_EQ(in.drop, DropReason::kNone);
  EXPECT_EQ(fb::GetStatsRequest(bytes.data())->request_id(), 0xabcdefu);
  const auto* token = fb::GetStatsRequest(bytes.data())->token();
  ASSERT_NE(token, nullptr);
  EXPECT_EQ(std::vector<uint8_t>(token->begin(), token->end()), kToken);
}

TEST(WireRoundTrip, Challenge) {
  const Buffer bytes = ChallengeBytes();
  const Inspection in = InspectBytes(bytes);
  ASSERT_EQ(in.kind, MessageKind::kChallenge);
  ASSERT_EQ(in.drop, DropReason::kNone);
  const fb::Challenge& c = *fb::GetChallenge(bytes.data());
  EXPECT_EQ(c.request_id(), 0x1234u);
  const std::span<const uint8_t> token = ChallengeToken(c);
  EXPECT_EQ(std::vector<uint8_t>(token.begin(), token.end()), kToken);
}

TEST(WireRoundTrip, Stats) {
  const Buffer bytes = StatsBytes();
  const Inspection in = InspectBytes(bytes);
  ASSERT_EQ(in.kind, MessageKind::kStats);
  ASSERT_EQ(in.drop, DropReason::kNone);
  const StatsInfo got = ReadStats(*fb::GetStats(bytes.data()));
  const StatsInfo want = TestStats();
  EXPECT_EQ(got.request_id, want.request_id);
  EXPECT_EQ(got.uptime_ns, want.uptime_ns);
  EXPECT_EQ(got.datagrams_in, want.datagrams_in);
  EXPECT_EQ(got.frames_in, want.frames_in);
  EXPECT_EQ(got.frames_out, want.frames_out);
  EXPECT_EQ(got.subscribers, want.subscribers);
  EXPECT_EQ(got.drops, want.drops);
  ASSERT_EQ(got.latency.size(), want.latency.size());
  for (size_t i = 0; i < got.latency.size(); ++i) {
    EXPECT_EQ(got.latency[i].stage, want.latency[i].stage);
    EXPECT_EQ(got.latency[i].count, want.latency[i].count);
    EXPECT_EQ(got.latency[i].p50_ns, want.latency[i].p50_ns);
    EXPECT_EQ(got.latency[i].p90_ns, want.latency[i].p90_ns);
    EXPECT_EQ(got.latency[i].p99_ns, want.latency[i].p99_ns);
    EXPECT_EQ(got.latency[i].max_ns, want.latency[i].max_ns);
  }
  ASSERT_EQ(got.streams.size(), want.streams.size());
  for (size_t i = 0; i < got.streams.size(); ++i) {
    EXPECT_EQ(got.streams[i].name, want.streams[i].name);
    EXPECT_EQ(got.streams[i].frames, want.streams[i].frames);
    EXPECT_EQ(got.streams[i].gaps, want.streams[i].gaps);
    EXPECT_EQ(got.streams[i].restarts, want.streams[i].restarts);
    EXPECT_EQ(got.streams[i].stale, want.streams[i].stale);
    EXPECT_EQ(got.streams[i].subscribers, want.streams[i].subscribers);
  }
}

TEST(WireRoundTrip, TargetFrameRotationsReadInPlace) {
  const Buffer bytes = TargetFrameBytes(true);
  ASSERT_EQ(InspectBytes(bytes).kind, MessageKind::kTargetFrame);
  ASSERT_EQ(InspectBytes(bytes).drop, DropReason::kNone);
  const fb::TargetFrame* f = fb::GetTargetFrame(bytes.data());
  ASSERT_EQ(Rotations(*f).size(), 2u);
  EXPECT_EQ(Rotations(*f)[1], (Quat{0.5f, 0.5f, 0.5f, 0.5f}));
  EXPECT_EQ(f->root_joint(), 0);
  EXPECT_EQ(f->retarget_generation(), 2u);
  // rotations is optional in a TargetFrame: absent reads as none.
  const Buffer bare = TargetFrameBytes(false);
  ASSERT_EQ(InspectBytes(bare).drop, DropReason::kNone);
  EXPECT_TRUE(Rotations(*fb::GetTargetFrame(bare.data())).empty());
}

// --- Inspect: identification ------------------------------------------------------------------------

TEST(WireInspect, GoodMessagesHaveTheirKind) {
  for (const Sample& s : AllSamples()) {
    SCOPED_TRACE(s.name);
    const Inspection in = InspectBytes(s.bytes);
    EXPECT_EQ(in.kind, s.kind);
    EXPECT_EQ(in.drop, DropReason::kNone);
    EXPECT_EQ(std::memcmp(s.bytes.data() + 4, IdentifierOf(s.kind), 4), 0);
  }
}

TEST(WireInspect, EmptyDatagram) {
  const Inspection in = Inspect({});
  EXPECT_EQ(in.kind, MessageKind::kUnknown);
  EXPECT_EQ(in.drop, DropReason::kEmpty);
}

TEST(WireInspect, ShortDatagrams) {
  const Buffer frame = SourceFrameBytes();
  for (size_t n = 1; n <= 7; ++n) {
    const Inspection in = Inspect(std::span<const uint8_t>(frame.data(), n));
    EXPECT_EQ(in.kind, MessageKind::kUnknown) << n;
    EXPECT_EQ(in.drop, DropReason::kTooShort) << n;
  }
  // Eight bytes hold a root offset and an identifier, so they reach the verifier.
  Buffer eight = {0, 0, 0, 0, 'A', 'M', 'S', 'F'};
  EXPECT_EQ(InspectBytes(eight).kind, MessageKind::kSourceFrame);
  EXPECT_EQ(InspectBytes(eight).drop, DropReason::kMalformed);
}

TEST(WireInspect, OversizeDatagram) {
  // A valid frame followed by padding: accepted up to the largest UDP payload, refused past it.
  Buffer bytes = SourceFrameBytes();
  bytes.resize(kMaxDatagram, 0);
  EXPECT_EQ(InspectBytes(bytes).drop, DropReason::kNone);
  bytes.push_back(0);
  EXPECT_EQ(InspectBytes(bytes).kind, MessageKind::kUnknown);
  EXPECT_EQ(InspectBytes(bytes).drop, DropReason::kTooLarge);
  bytes.resize(1 << 20);
  EXPECT_EQ(InspectBytes(bytes).drop, DropReason::kTooLarge);
}

TEST(WireInspect, UnknownIdentifiers) {
  for (const char* id : {"AMXX", "amsf", "AMS\0", "FSMA", "\xff\xff\xff\xff"}) {
    Buffer bytes = SourceFrameBytes();
    std::memcpy(bytes.data() + 4, id, 4);
    const Inspection in = InspectBytes(bytes);
    EXPECT_EQ(in.kind, MessageKind::kUnknown) << id;
    EXPECT_EQ(in.drop, DropReason::kUnknownIdentifier) << id;
  }
  // A FlatBuffer finished without an identifier is not ours either.
  flatbuffers::FlatBufferBuilder b;
  b.Finish(fb::CreateStatsRequest(b, 1));
  EXPECT_EQ(Inspect(Bytes(b)).drop, DropReason::kUnknownIdentifier);
}

TEST(WireInspect, IdentifierOfAnotherMessageIsMalformed) {
  // An announcement stamped as a frame: the identifier decides the kind, and the verifier finds the
  // frame's required rotations missing.
  Buffer bytes = AnnouncementBytes();
  std::memcpy(bytes.data() + 4, "AMSF", 4);
  const Inspection in = InspectBytes(bytes);
  EXPECT_EQ(in.kind, MessageKind::kSourceFrame);
  EXPECT_EQ(in.drop, DropReason::kMalformed);
}

// --- Inspect: malformed buffers ---------------------------------------------------------------------

TEST(WireInspect, TruncatedAtEveryLengthIsRejectedWithoutCrashing) {
  for (const Sample& s : AllSamples()) {
    SCOPED_TRACE(s.name);
    size_t malformed = 0;
    for (size_t n = 0; n < s.bytes.size(); ++n) {
      const Guarded g(std::span<const uint8_t>(s.bytes.data(), n));
      const Inspection in = Inspect(g.span());
      ExpectConsistent(g.span(), in);
      if (n == 0) {
        EXPECT_EQ(in.drop, DropReason::kEmpty);
      } else if (n < 8) {
        EXPECT_EQ(in.drop, DropReason::kTooShort) << n;
      } else {
        EXPECT_EQ(in.kind, s.kind) << n;
      }
      if (n < 8) continue;
      if (in.drop == DropReason::kMalformed) {
        ++malformed;
        continue;
      }
      // The builder pads after the first object it writes (which ends the buffer), and cutting only
      // padding leaves a whole message: that is the one truncation allowed to verify.
      EXPECT_EQ(in.drop, DropReason::kNone) << n;
      for (size_t i = n; i < s.bytes.size(); ++i) EXPECT_EQ(s.bytes[i], 0) << "cut at " << n << " dropped data";
    }
    EXPECT_GT(malformed, 0u);
    EXPECT_GE(malformed + 8 + 3, s.bytes.size());  // at most 3 bytes of trailing padding
  }
}

TEST(WireInspect, SourceFrameTruncationsAreAllMalformed) {
  // The frame's last object is a 7-character stream name plus terminator: no padding to cut.
  const Buffer bytes = SourceFrameBytes();
  for (size_t n = 8; n < bytes.size(); ++n) {
    const Guarded g(std::span<const uint8_t>(bytes.data(), n));
    EXPECT_EQ(Inspect(g.span()).drop, DropReason::kMalformed) << n;
  }
}

size_t OffsetIn(const Buffer& bytes, const void* p) {
  return static_cast<size_t>(static_cast<const uint8_t*>(p) - bytes.data());
}

void PatchU32(Buffer& bytes, size_t at, uint32_t value) { std::memcpy(bytes.data() + at, &value, sizeof value); }

TEST(WireInspect, VectorLengthThatLiesIsMalformed) {
  const Buffer good = SourceFrameBytes();
  const fb::SourceFrame* f = fb::GetSourceFrame(good.data());
  // A Vector's address is its 32-bit length field.
  const size_t rotations_at = OffsetIn(good, f->rotations());
  const size_t stream_at = OffsetIn(good, f->stream());
  const uint32_t rotations_len = f->rotations()->size();
  // The most rotations that fit between the vector's data and the end of the buffer.
  const uint32_t room = static_cast<uint32_t>((good.size() - rotations_at - 4) / sizeof(fb::Quat));
  for (uint32_t lie : {room + 1, static_cast<uint32_t>(good.size()), 0x0fffffffu, 0x7fffffffu, 0xffffffffu}) {
    Buffer bad = good;
    PatchU32(bad, rotations_at, lie);
    EXPECT_EQ(InspectBytes(bad).drop, DropReason::kMalformed) << "rotations length " << lie;
  }
  const uint32_t chars = static_cast<uint32_t>(good.size() - stream_at - 4);  // room for text and terminator
  for (uint32_t lie : {chars, chars + 1, 0x7fffffffu, 0xffffffffu}) {
    Buffer bad = good;
    PatchU32(bad, stream_at, lie);
    EXPECT_EQ(InspectBytes(bad).drop, DropReason::kMalformed) << "stream length " << lie;
  }
  // A length that still ends inside the buffer verifies: the verifier checks bounds, not meaning, and
  // the server's joint count check is what catches it (kJointCountMismatch).
  for (uint32_t within : {rotations_len - 1, room}) {
    Buffer other = good;
    PatchU32(other, rotations_at, within);
    ASSERT_EQ(InspectBytes(other).drop, DropReason::kNone) << within;
    EXPECT_EQ(Rotations(*fb::GetSourceFrame(other.data())).size(), within);
  }
}

TEST(WireInspect, OffsetsThatLieAreMalformed) {
  const Buffer good = SourceFrameBytes();
  uint32_t root;
  std::memcpy(&root, good.data(), sizeof root);
  for (uint32_t lie : {static_cast<uint32_t>(good.size()), static_cast<uint32_t>(good.size() - 2), 0xfffffff0u, 1u, 0u}) {
    Buffer bad = good;
    PatchU32(bad, 0, lie);
    EXPECT_EQ(InspectBytes(bad).drop, DropReason::kMalformed) << "root offset " << lie;
  }
  // The root table's vtable offset (a signed distance back to the vtable) pointing outside.
  for (int32_t lie : {int32_t{1} << 30, -(int32_t{1} << 30), static_cast<int32_t>(good.size())}) {
    Buffer bad = good;
    std::memcpy(bad.data() + root, &lie, sizeof lie);
    EXPECT_EQ(InspectBytes(bad).drop, DropReason::kMalformed) << "vtable offset " << lie;
  }
}

// Tables missing a required field are ended with EndTable(start_) rather than the generated Finish(),
// which asserts (in a debug build) that required fields are present.
TEST(WireInspect, SourceFrameMissingRequiredFieldIsMalformed) {
  {
    flatbuffers::FlatBufferBuilder fbb;
    const std::vector<fb::Quat> q(3, fb::Quat(0, 0, 0, 1));
    const auto rotations = fbb.CreateVectorOfStructs(q);
    fb::SourceFrameBuilder frame(fbb);
    frame.add_sequence(5);
    frame.add_rotations(rotations);
    fbb.Finish(flatbuffers::Offset<fb::SourceFrame>(fbb.EndTable(frame.start_)), fb::SourceFrameIdentifier());
    const Inspection in = Inspect(Bytes(fbb));
    EXPECT_EQ(in.kind, MessageKind::kSourceFrame);
    EXPECT_EQ(in.drop, DropReason::kMalformed) << "no stream";
  }
  {
    flatbuffers::FlatBufferBuilder fbb;
    const auto stream = fbb.CreateString("s");
    fb::SourceFrameBuilder frame(fbb);
    frame.add_stream(stream);
    fbb.Finish(flatbuffers::Offset<fb::SourceFrame>(fbb.EndTable(frame.start_)), fb::SourceFrameIdentifier());
    EXPECT_EQ(Inspect(Bytes(fbb)).drop, DropReason::kMalformed) << "no rotations";
  }
}

TEST(WireInspect, NestedMissingRequiredFieldIsMalformed) {
  {  // An announcement without its skeleton.
    flatbuffers::FlatBufferBuilder fbb;
    const auto stream = fbb.CreateString("s");
    fb::SkeletonAnnouncementBuilder a(fbb);
    a.add_stream(stream);
    fbb.Finish(flatbuffers::Offset<fb::SkeletonAnnouncement>(fbb.EndTable(a.start_)),
               fb::SkeletonAnnouncementIdentifier());
    EXPECT_EQ(Inspect(Bytes(fbb)).drop, DropReason::kMalformed) << "no skeleton";
  }
  {  // A skeleton without joints, inline in a subscription.
    flatbuffers::FlatBufferBuilder fbb;
    const auto stream = fbb.CreateString("s");
    fb::SkeletonBuilder sk(fbb);
    const auto skeleton = flatbuffers::Offset<fb::Skeleton>(fbb.EndTable(sk.start_));
    fbb.Finish(fb::CreateSubscription(fbb, fb::SubscriptionAction::Subscribe, stream, 0, 0, skeleton),
               fb::SubscriptionIdentifier());
    EXPECT_EQ(Inspect(Bytes(fbb)).drop, DropReason::kMalformed) << "no joints";
  }
  {  // A joint without a name.
    flatbuffers::FlatBufferBuilder fbb;
    const auto stream = fbb.CreateString("s");
    fb::JointBuilder j(fbb);
    j.add_parent(-1);
    std::vector<flatbuffers::Offset<fb::Joint>> joints = {flatbuffers::Offset<fb::Joint>(fbb.EndTable(j.start_))};
    const auto skeleton = fb::CreateSkeleton(fbb, 0, fbb.CreateVector(joints));
    fbb.Finish(fb::CreateSkeletonAnnouncement(fbb, stream, 1, skeleton), fb::SkeletonAnnouncementIdentifier());
    EXPECT_EQ(Inspect(Bytes(fbb)).drop, DropReason::kMalformed) << "joint without a name";
  }
}

Buffer StatsWithRepeatedDrop(size_t entries) {
  // Every element of the vector points at the same table: legal FlatBuffers (a DAG), small on the
  // wire, and each element costs the verifier a table.
  flatbuffers::FlatBufferBuilder fbb;
  const auto drop = fb::CreateDropCount(fbb, 0, 1);
  const std::vector<flatbuffers::Offset<fb::DropCount>> drops(entries, drop);
  const auto vector = fbb.CreateVector(drops);
  fbb.Finish(fb::CreateStats(fbb, 1, 0, 0, 0, 0, 0, vector), fb::StatsIdentifier());
  return Copy(fbb);
}

TEST(WireInspect, TableBudgetStopsCraftedFanOut) {
  const Buffer within = StatsWithRepeatedDrop(4000);
  EXPECT_EQ(InspectBytes(within).drop, DropReason::kNone);
  const Buffer over = StatsWithRepeatedDrop(15000);
  ASSERT_LE(over.size(), kMaxDatagram);
  const Inspection in = InspectBytes(over);
  EXPECT_EQ(in.kind, MessageKind::kStats);
  EXPECT_EQ(in.drop, DropReason::kMalformed);
  // FlatBuffers' default budget (a million tables) would have let it through.
  EXPECT_TRUE(GeneratedVerifierAccepts(std::span<const uint8_t>(over.data(), over.size()), MessageKind::kStats));
}

TEST(WireInspect, LargestAnnouncementFitsTheBudget) {
  // kMaxJoints joints with short names fit one datagram and stay within the verifier's table budget.
  SkeletonBuilder sb("big");
  sb.Add("j0", "", Vec3(0.0f));
  for (size_t i = 1; i < kMaxJoints; ++i) sb.Add("j" + std::to_string(i), "j" + std::to_string(i - 1), Vec3(0, 1, 0));
  Result<Skeleton> s = sb.Build();
  ASSERT_TRUE(s.ok()) << s.message();
  flatbuffers::FlatBufferBuilder fbb;
  BuildSkeletonAnnouncement(fbb, "big", 1, *s);
  ASSERT_LE(fbb.GetSize(), kMaxDatagram);
  ASSERT_EQ(Inspect(Bytes(fbb)).drop, DropReason::kNone);
  Result<Skeleton> read = ReadSkeleton(*fb::GetSkeletonAnnouncement(fbb.GetBufferPointer())->skeleton(), "big");
  ASSERT_TRUE(read.ok()) << read.message();
  EXPECT_EQ(read->size(), kMaxJoints);
}

// --- Inspect: random input --------------------------------------------------------------------------

TEST(WireInspect, RandomBytesNeverCrash) {
  std::mt19937 rng(20240611);
  std::uniform_int_distribution<int> byte(0, 255);
  const std::vector<Sample> samples = AllSamples();
  size_t reached_verifier = 0;
  for (int round = 0; round < 20000; ++round) {
    const size_t size = round % 100 == 0 ? std::uniform_int_distribution<size_t>(0, kMaxDatagram + 16)(rng)
                                         : std::uniform_int_distribution<size_t>(0, 600)(rng);
    Buffer bytes(size);
    for (uint8_t& b : bytes) b = static_cast<uint8_t>(byte(rng));
    // Most rounds carry one of our identifiers and a plausible root offset, so the verifier sees them.
    if (size >= 8 && round % 4 != 0) {
      std::memcpy(bytes.data() + 4, IdentifierOf(samples[round % samples.size()].kind), 4);
      PatchU32(bytes, 0, static_cast<uint32_t>(std::uniform_int_distribution<size_t>(8, size)(rng) & ~size_t{3}));
    }
    const Guarded g(std::span<const uint8_t>(bytes.data(), bytes.size()));
    const Inspection in = Inspect(g.span());
    ExpectConsistent(g.span(), in);
    if (in.kind != MessageKind::kUnknown) ++reached_verifier;
    if (::testing::Test::HasFailure()) FAIL() << "round " << round;
  }
  EXPECT_GT(reached_verifier, 10000u);
}

TEST(WireInspect, MutatedMessagesNeverCrash) {
  // Flipping bytes of real messages reaches much deeper into the verifier than random bytes do, and
  // whatever it still accepts must be readable by every reader.
  std::mt19937 rng(7);
  size_t accepted = 0, rejected = 0;
  for (const Sample& s : AllSamples()) {
    SCOPED_TRACE(s.name);
    for (int round = 0; round < 4000; ++round) {
      Buffer bytes = s.bytes;
      const int flips = std::uniform_int_distribution<int>(1, 4)(rng);
      for (int k = 0; k < flips; ++k) {
        // Leave the identifier alone, so the mutation tests the verifier rather than identification.
        size_t at = std::uniform_int_distribution<size_t>(0, bytes.size() - 1)(rng);
        if (at >= 4 && at < 8) at = 0;
        bytes[at] = static_cast<uint8_t>(std::uniform_int_distribution<int>(0, 255)(rng));
      }
      const Guarded g(std::span<const uint8_t>(bytes.data(), bytes.size()));
      const Inspection in = Inspect(g.span());
      ExpectConsistent(g.span(), in);
      EXPECT_EQ(in.kind, s.kind);
      (in.drop == DropReason::kNone ? accepted : rejected) += 1;
      if (::testing::Test::HasFailure()) FAIL() << "round " << round;
    }
  }
  EXPECT_GT(accepted, 0u);
  EXPECT_GT(rejected, 0u);
}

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
