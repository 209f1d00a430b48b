// SPDX-License-Identifier: MIT
#include "protocols/native/decoder.h"

#include <cstring>

#include "protocols/native/messages.h"

namespace animera::native {
namespace {

uint64_t Fnv1a(std::span<const uint8_t> bytes) {
  uint64_t h = 1469598103934665603ull;
  for (uint8_t b : bytes) h = (h ^ b) * 1099511628211ull;
  return h;
}

std::string_view View(const flatbuffers::String* s) { return {s->data(), s->size()}; }

Result<Skeleton> ReadAnnounced(const void* context, const std::string& where) {
  return ReadSkeleton(*static_cast<const fb::SkeletonAnnouncement*>(context)->skeleton(), where);
}

// The whole Subscription, verified now: the engine asks only once its sender has proven its address.
Result<SubscriptionRequest> ReadRequest(const void* context, const std::string& where) {
  const std::span<const uint8_t> bytes = static_cast<const Datagram*>(context)->bytes;
  const Inspection inspection = Inspect(bytes);
  if (inspection.drop != DropReason::kNone) {
    return MakeError(where + ": the subscription does not verify (" + std::string(DropReasonDescription(inspection.drop)) + ")");
  }
  return ReadSubscription(*fb::GetSubscription(bytes.data()), where);
}

bool IsSubscription(std::span<const uint8_t> d) {
  return d.size() >= 8 && std::memcmp(d.data() + 4, fb::SubscriptionIdentifier(), 4) == 0;
}

void Copy(const flatbuffers::FlatBufferBuilder& builder, std::vector<uint8_t>& out) {
  const std::span<const uint8_t> bytes = Bytes(builder);
  out.assign(bytes.begin(), bytes.end());
}

}  // namespace

void ControlReplies::EncodeAck(const AckInfo& ack, std::vector<uint8_t>& out) const {
  flatbuffers::FlatBufferBuilder builder(512);
  BuildSubscriptionAck(builder, ack);
  Copy(builder, out);
}

void ControlReplies::EncodeStats(const StatsInfo& stats, std::vector<uint8_t>& out) const {
  flatbuffers::FlatBufferBuilder builder(1024);
  BuildStats(builder, stats);
  Copy(builder, out);
}

void ControlReplies::EncodeChallenge(uint64_t request_id, std::span<const uint8_t> token, std::vector<uint8_t>& out) const {
  BuildChallenge(challenge_builder_, request_id, token);
  Copy(challenge_builder_, out);
}

void Decoder::Decode(Datagram& d, IngressSink& sink) {
  if (d.truncated) return sink.OnDrop(DropReason::kTooLarge);
  // A Subscription is verified in two steps: its header now, its body (an inline skeleton may be 4000
  // tables) only when the engine reads it, after the sender proved its address. A flood of forged
  // Subscribes then costs the verification of a few fields each.
  if (port_ == Port::kSubscribers && IsSubscription(d.bytes)) {
    if (const DropReason drop = InspectSubscriptionHeader(d.bytes); drop != DropReason::kNone) return sink.OnDrop(drop);
    return DecodeSubscription(d, sink);
  }
  const Inspection inspection = Inspect(d.bytes);
  if (inspection.drop != DropReason::kNone) return sink.OnDrop(inspection.drop);
  const bool ingress = port_ == Port::kIngress;
  switch (inspection.kind) {
    case MessageKind::kSourceFrame: {
      if (!ingress) break;
      const fb::SourceFrame* frame = fb::GetSourceFrame(d.bytes.data());
      SourcePose pose;
      pose.stream = View(frame->stream());
      pose.session = frame->session();
      pose.sequence = frame->sequence();
      pose.capture_time_ns = frame->capture_time_ns();
      pose.send_time_ns = frame->send_time_ns();
      pose.receive_ns = d.receive_ns;
      // The datagram is our receive buffer, so the verified rotations may be renormalised where they lie.
      pose.rotations = std::span<Quat>(const_cast<Quat*>(Rotations(*frame).data()), frame->rotations()->size());
      pose.root_position = ToVec3(frame->root_position());
      if (const std::optional<timing::Timecode> timecode = FromWire(frame->timecode())) pose.timecode = timing::SourceTimecode::Fields(*timecode);
      return sink.OnPose(pose, d);
    }
    case MessageKind::kSkeletonAnnouncement: {
      if (!ingress) break;
      const fb::SkeletonAnnouncement* a = fb::GetSkeletonAnnouncement(d.bytes.data());
      // Sources repeat their announcement; identical bytes are the same announcement.
      return sink.OnSkeleton({View(a->stream()), a->session(), Fnv1a(d.bytes), &ReadAnnounced, a}, d);
    }
    case MessageKind::kStatsRequest: {
      if (ingress) break;
      ControlRequest request;
      request.kind = ControlRequest::Kind::kStats;
      const fb::StatsRequest* stats = fb::GetStatsRequest(d.bytes.data());
      request.request_id = stats->request_id();
      if (stats->token() != nullptr) request.token = {stats->token()->data(), stats->token()->size()};
      request.replies = &replies_;
      return sink.OnControl(request, d);
    }
    default: break;
  }
  sink.OnDrop(DropReason::kWrongPort);
}

void Decoder::DecodeSubscription(Datagram& d, IngressSink& sink) {
  const fb::Subscription* s = fb::GetSubscription(d.bytes.data());  // only the header's fields are read
  ControlRequest request;
  switch (s->action()) {
    case fb::SubscriptionAction::Subscribe: request.kind = ControlRequest::Kind::kSubscribe; break;
    case fb::SubscriptionAction::Heartbeat: request.kind = ControlRequest::Kind::kHeartbeat; break;
    case fb::SubscriptionAction::Unsubscribe: request.kind = ControlRequest::Kind::kUnsubscribe; break;
    default: return sink.OnDrop(DropReason::kBadSubscription);  // an action from a newer protocol
  }
  request.stream = View(s->stream());
  request.request_id = s->request_id();
  if (s->token() != nullptr) request.token = {s->token()->data(), s->token()->size()};
  request.replies = &replies_;
  request.frames = frames_;
  request.read = &ReadRequest;
  request.context = &d;
  sink.OnControl(request, d);
}

}  // namespace animera::native
