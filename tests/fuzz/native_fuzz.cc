// SPDX-License-Identifier: MIT
//
// The native protocol (protocol/*.fbs): any bytes as one UDP datagram.
//   1. native::Inspect, and for a message it verifies, every reader of its kind (ReadSkeleton,
//      ReadSubscription, ReadSubscriptionAck, ReadStats, the frames' views), as the server and the client
//      library read them. Whatever a reader accepts is written again with the Build* functions and must
//      verify and read back: the writers are checked against the readers.
//   2. The engine's admission of it (a primed engine, fixtures.h: the one of earlier inputs when this
//      one does not verify, else a new one: PrimedReuse): the datagram through the ingress port's
//      decoder from the source, then through the subscriber port's decoder from the subscribed client,
//      the retarget builds it starts run at once, and, when it verified, a Tick past every timeout.
#include <algorithm>
#include <cstdio>
#include <cstdlib>

#include "fuzz/engine_driver.h"
#include "fuzz/fixtures.h"
#include "protocols/native/messages.h"
#include "protocols/native/output_description.h"

namespace animera::fuzz {
namespace {

[[noreturn]] void Mismatch(const char* what) {
  std::fprintf(stderr, "native_fuzz: %s\n", what);
  std::abort();
}

volatile float g_sink;  // keeps the values read from being optimised away

void Consume(std::span<const Quat> rotations) {
  float sum = 0;
  for (const Quat& q : rotations) sum += q.x + q.y + q.z + q.w;
  g_sink = sum;
}

void Consume(const Vec3& v) { g_sink = v.x + v.y + v.z; }

template <class Read, class Build>
void MustReadBack(Read&& read, Build&& build, native::MessageKind kind, const char* what) {
  flatbuffers::FlatBufferBuilder builder;
  build(builder);
  const AlignedCopy copy(native::Bytes(builder));
  const native::Inspection again = native::Inspect(copy.bytes());
  if (again.drop != DropReason::kNone || again.kind != kind) Mismatch(what);
  read(copy.bytes().data());
}

void ReadEveryField(std::span<const uint8_t> bytes) {
  const native::Inspection inspection = native::Inspect(bytes);
  if (inspection.drop != DropReason::kNone) return;
  const uint8_t* data = bytes.data();
  switch (inspection.kind) {
    case native::MessageKind::kSourceFrame: {
      const fb::SourceFrame& f = *fb::GetSourceFrame(data);
      Consume(native::Rotations(f));
      Consume(native::ToVec3(f.root_position()));
      break;
    }
    case native::MessageKind::kTargetFrame: {
      const fb::TargetFrame& f = *fb::GetTargetFrame(data);
      Consume(native::Rotations(f));
      Consume(native::ToVec3(f.root_position()));
      break;
    }
    case native::MessageKind::kSkeletonAnnouncement: {
      const fb::SkeletonAnnouncement& a = *fb::GetSkeletonAnnouncement(data);
      Result<Skeleton> skeleton = native::ReadSkeleton(*a.skeleton(), "fuzz");
      if (!skeleton) break;
      MustReadBack(
          [&](const uint8_t* written) {
            Result<Skeleton> back = native::ReadSkeleton(*fb::GetSkeletonAnnouncement(written)->skeleton(), "again");
            if (!back || back->size() != skeleton->size()) Mismatch("an announced skeleton does not read back");
          },
          [&](flatbuffers::FlatBufferBuilder& b) {
            native::BuildSkeletonAnnouncement(b, std::string_view(a.stream()->c_str(), a.stream()->size()), a.session(),
                                              *skeleton);
          },
          native::MessageKind::kSkeletonAnnouncement, "an announced skeleton does not verify once written again");
      break;
    }
    case native::MessageKind::kSubscription: {
      Result<SubscriptionRequest> request = native::ReadSubscription(*fb::GetSubscription(data), "fuzz");
      if (!request) break;
      MustReadBack(
          [&](const uint8_t* written) {
            Result<SubscriptionRequest> back = native::ReadSubscription(*fb::GetSubscription(written), "again");
            if (!back || back->stream != request->stream || back->character != request->character ||
                back->retarget != request->retarget || back->target.has_value() != request->target.has_value()) {
              Mismatch("a subscription does not read back");
            }
          },
          [&](flatbuffers::FlatBufferBuilder& b) { native::BuildSubscription(b, *request); },
          native::MessageKind::kSubscription, "a subscription does not verify once written again");
      break;
    }
    case native::MessageKind::kSubscriptionAck: {
      const AckInfo ack = native::ReadSubscriptionAck(*fb::GetSubscriptionAck(data));
      MustReadBack(
          [&](const uint8_t* written) {
            const AckInfo back = native::ReadSubscriptionAck(*fb::GetSubscriptionAck(written));
            if (back.message != ack.message || back.target_joints != ack.target_joints) Mismatch("an ack does not read back");
          },
          [&](flatbuffers::FlatBufferBuilder& b) { native::BuildSubscriptionAck(b, ack); },
          native::MessageKind::kSubscriptionAck, "an ack does not verify once written again");
      break;
    }
    case native::MessageKind::kStats: {
      const StatsInfo stats = native::ReadStats(*fb::GetStats(data));
      MustReadBack(
          [&](const uint8_t* written) {
            const StatsInfo back = native::ReadStats(*fb::GetStats(written));
            if (back.drops != stats.drops || back.streams.size() != stats.streams.size()) Mismatch("stats do not read back");
          },
          [&](flatbuffers::FlatBufferBuilder& b) { native::BuildStats(b, stats); }, native::MessageKind::kStats,
          "stats do not verify once written again");
      break;
    }
    case native::MessageKind::kStatsRequest: g_sink = static_cast<float>(fb::GetStatsRequest(data)->request_id()); break;
    case native::MessageKind::kChallenge: {
      const std::span<const uint8_t> token = native::ChallengeToken(*fb::GetChallenge(data));
      const uint64_t request_id = fb::GetChallenge(data)->request_id();
      MustReadBack(
          [&](const uint8_t* written) {
            const std::span<const uint8_t> back = native::ChallengeToken(*fb::GetChallenge(written));
            if (!std::equal(back.begin(), back.end(), token.begin(), token.end())) Mismatch("a challenge does not read back");
          },
          [&](flatbuffers::FlatBufferBuilder& b) { native::BuildChallenge(b, request_id, token); }, native::MessageKind::kChallenge,
          "a challenge does not verify once written again");
      break;
    }
    case native::MessageKind::kOutputDescription: {
      Result<native::OutputDescriptionInfo> d = native::ReadOutputDescription(*fb::GetOutputDescription(data), "fuzz");
      if (!d) break;
      const std::vector<uint8_t> written = native::BuildOutputDescription(d->stream, d->target, d->retarget_generation, d->root_joint);
      if (written.empty()) break;  // larger once written again (a skeleton's defaults spelled out): nothing to read back
      Result<native::OutputDescriptionInfo> back = native::ReadOutputDescription(*fb::GetOutputDescription(written.data()), "again");
      if (!back || back->target.size() != d->target.size() || back->stream != d->stream) Mismatch("a description does not read back");
      break;
    }
    case native::MessageKind::kUnknown: break;
  }
}

}  // namespace
}  // namespace animera::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace animera;
  if (size > kMaxDatagram) return -1;  // no UDP datagram is larger
  const std::span<const uint8_t> bytes(data, size);
  bool inert = false;  // both decoders drop a datagram Inspect does not verify before anything else looks at it
  {
    const fuzz::AlignedCopy copy(bytes);
    fuzz::ReadEveryField(copy.bytes());
    inert = native::Inspect(copy.bytes()).drop != DropReason::kNone;
  }
  static fuzz::PrimedReuse<fuzz::PrimedNativeEngine> engines;
  fuzz::PrimedNativeEngine& primed = engines.Get(inert);
  primed.driver.Receive(primed.ingress, bytes, fuzz::SourceAddress());
  primed.driver.Receive(primed.control, bytes, fuzz::ClientAddress());
  engines.Done();
  return 0;
}
