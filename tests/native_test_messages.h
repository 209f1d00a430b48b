// SPDX-License-Identifier: MIT
//
// The native protocol's messages for the wire tests (native_*_test.cc): one sample of each message,
// built through the builders, and the checks the tests share (a read of every field, the generated
// verifier, datagrams at the end of a guarded page).
#pragma once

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

namespace animera::native::wire_test {

using Buffer = std::vector<uint8_t>;

inline ::testing::AssertionResult Mentions(const std::string& message, const std::string& part) {
  if (message.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << message << "\" does not mention \"" << part << "\"";
}

inline Buffer Copy(const flatbuffers::FlatBufferBuilder& builder) {
  const std::span<const uint8_t> b = Bytes(builder);
  return Buffer(b.begin(), b.end());
}

inline Inspection InspectBytes(const Buffer& bytes) { return Inspect(std::span<const uint8_t>(bytes.data(), bytes.size())); }

inline bool SameBits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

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
inline void ReadEverything(std::span<const uint8_t> d, MessageKind kind) {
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
inline bool GeneratedVerifierAccepts(std::span<const uint8_t> d, MessageKind kind) {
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

inline const char* IdentifierOf(MessageKind kind) {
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
inline void ExpectConsistent(std::span<const uint8_t> d, const Inspection& got) {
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

inline Skeleton TestSkeleton() {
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

inline std::vector<Quat> TestRotations() {
  // Values whose bits must survive exactly, including a negative zero, a subnormal and a NaN payload
  // (the codec copies rotations as bytes; CheckRotations is what rejects the NaN).
  float nan_payload;
  const uint32_t bits = 0x7fc12345u;
  std::memcpy(&nan_payload, &bits, sizeof bits);
  return {Quat{0, 0, 0, 1}, Quat{-0.0f, 0.1f, -0.2f, 0.97467943f}, Quat{1e-40f, 0.5f, 0.5f, 0.70710677f},
          Quat{nan_payload, 0, 0, 1}, Quat{0.18257418f, 0.36514837f, 0.5477226f, 0.73029673f}};
}

inline SourceFrameFields TestFrameFields() {
  SourceFrameFields f;
  f.stream = "mocap-1";  // 7 characters: with its terminator, no padding after the string
  f.sequence = 0x0123456789abcdefull;
  f.session = 0xfedcba9876543210ull;
  f.capture_time_ns = 1'700'000'000'123'456'789ull;
  f.send_time_ns = 1'700'000'000'124'000'000ull;
  f.root_position = Vec3(1.25f, -97.5f, 3e-7f);
  return f;
}

inline Buffer SourceFrameBytes() {
  flatbuffers::FlatBufferBuilder b;
  BuildSourceFrame(b, TestFrameFields(), TestRotations());
  return Copy(b);
}

inline Buffer AnnouncementBytes() {
  flatbuffers::FlatBufferBuilder b;
  BuildSkeletonAnnouncement(b, "mocap-1", 42, TestSkeleton());
  return Copy(b);
}

inline SubscriptionRequest TestSubscription() {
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

inline Buffer SubscriptionBytes() {
  flatbuffers::FlatBufferBuilder b;
  BuildSubscription(b, TestSubscription());
  return Copy(b);
}

inline AckInfo TestAck() {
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

inline Buffer AckBytes() {
  flatbuffers::FlatBufferBuilder b;
  BuildSubscriptionAck(b, TestAck());
  return Copy(b);
}

inline StatsInfo TestStats() {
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

inline Buffer StatsBytes() {
  flatbuffers::FlatBufferBuilder b;
  BuildStats(b, TestStats());
  return Copy(b);
}

inline const std::vector<uint8_t> kToken = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};

inline Buffer StatsRequestBytes() {
  flatbuffers::FlatBufferBuilder b;
  BuildStatsRequest(b, 0xabcdef, kToken);
  return Copy(b);
}

inline Buffer ChallengeBytes() {
  flatbuffers::FlatBufferBuilder b;
  BuildChallenge(b, 0x1234, kToken);
  return Copy(b);
}

inline Buffer DescriptionBytes() {
  const std::vector<uint8_t> bytes = BuildOutputDescription("mocap-1", TestSkeleton(), 3, 0);
  return Buffer(bytes.begin(), bytes.end());
}

inline Buffer TargetFrameBytes(bool with_rotations) {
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

inline std::vector<Sample> AllSamples() {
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

}  // namespace animera::native::wire_test
