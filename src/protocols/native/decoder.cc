// SPDX-License-Identifier: MIT
#include "protocols/native/decoder.h"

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

Result<SubscriptionRequest> ReadRequest(const void* context, const std::string& where) {
  return ReadSubscription(*static_cast<const fb::Subscription*>(context), where);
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
  flatbuffers::FlatBufferBuilder builder(64);
  BuildChallenge(builder, request_id, token);
  Copy(builder, out);
}

void Decoder::Decode(Datagram& d, IngressSink& sink) {
  if (d.truncated) return sink.OnDrop(DropReason::kTooLarge);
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
      return sink.OnPose(pose, d);
    }
    case MessageKind::kSkeletonAnnouncement: {
      if (!ingress) break;
      const fb::SkeletonAnnouncement* a = fb::GetSkeletonAnnouncement(d.bytes.data());
      // Sources repeat their announcement; identical bytes are the same announcement.
      return sink.OnSkeleton({View(a->stream()), a->session(), Fnv1a(d.bytes), &ReadAnnounced, a}, d);
    }
    case MessageKind::kSubscription: {
      if (ingress) break;
      const fb::Subscription* s = fb::GetSubscription(d.bytes.data());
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
      request.read = &ReadRequest;
      request.context = s;
      return sink.OnControl(request, d);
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

}  // namespace animera::native
