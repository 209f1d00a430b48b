// SPDX-License-Identifier: MIT
//
// What a client does with the server's address Challenge, for tests that drive the engine directly:
// read the token out of a Challenge, and send a request again carrying it. WithToken copies every field
// of the request as it is on the wire, unchecked, so a deliberately bad request stays as bad.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include <flatbuffers/flatbuffers.h>

#include "protocols/native/messages.h"

namespace animera::test {

// The token of a Challenge datagram; nothing for any other datagram.
inline std::optional<std::vector<uint8_t>> ChallengeTokenOf(std::span<const uint8_t> datagram) {
  if (native::Inspect(datagram).kind != native::MessageKind::kChallenge) return std::nullopt;
  const std::span<const uint8_t> token = native::ChallengeToken(*fb::GetChallenge(datagram.data()));
  return std::vector<uint8_t>(token.begin(), token.end());
}

inline flatbuffers::Offset<fb::AxisConvention> CopyAxes(flatbuffers::FlatBufferBuilder& b, const fb::AxisConvention* a) {
  if (a == nullptr) return 0;
  return fb::CreateAxisConvention(b, a->up(), a->forward(), a->handedness(), a->units_per_meter());
}

inline flatbuffers::Offset<flatbuffers::String> CopyString(flatbuffers::FlatBufferBuilder& b, const flatbuffers::String* s) {
  return s == nullptr ? 0 : b.CreateString(s->string_view());
}

// A Subscription or StatsRequest again, with `token`; any other datagram unchanged.
inline std::vector<uint8_t> WithToken(std::span<const uint8_t> request, std::span<const uint8_t> token) {
  flatbuffers::FlatBufferBuilder b;
  const native::Inspection inspection = native::Inspect(request);
  const native::MessageKind kind = inspection.drop == DropReason::kNone ? inspection.kind : native::MessageKind::kUnknown;
  if (kind == native::MessageKind::kStatsRequest) {
    native::BuildStatsRequest(b, fb::GetStatsRequest(request.data())->request_id(), token);
  } else if (kind == native::MessageKind::kSubscription) {
    const fb::Subscription& s = *fb::GetSubscription(request.data());
    flatbuffers::Offset<fb::Skeleton> target = 0;
    if (const fb::Skeleton* t = s.target()) {
      std::vector<flatbuffers::Offset<fb::Joint>> joints;
      for (const fb::Joint* j : *t->joints()) {
        joints.push_back(fb::CreateJoint(b, CopyString(b, j->name()), j->parent(), j->offset(), j->rest_rotation(), j->end_site()));
      }
      const auto vector = b.CreateVector(joints);
      target = fb::CreateSkeleton(b, CopyString(b, t->name()), vector, CopyAxes(b, t->axes()));
    }
    flatbuffers::Offset<fb::RetargetOptions> options = 0;
    if (const fb::RetargetOptions* o = s.options()) {
      options = fb::CreateRetargetOptions(b, o->align_rest_pose(), o->root_scale(), CopyAxes(b, o->target_axes()), o->contacts(),
                                          o->contact_blend());
    }
    const auto stream = CopyString(b, s.stream()), character = CopyString(b, s.character());
    const auto map = CopyString(b, s.joint_map()), preset = CopyString(b, s.preset());
    flatbuffers::Offset<fb::Delivery> delivery = 0;
    if (const fb::Delivery* d = s.delivery()) {
      delivery = fb::CreateDelivery(b, d->mode(), d->rate_hz(), d->delay_frames(), d->horizon_frames(), d->smooth(),
                                    d->smooth_min_cutoff_hz(), d->smooth_beta(), d->horizon_auto(), d->display_latency_ms(),
                                    d->align_realtime());
    }
    const auto t = b.CreateVector(token.data(), token.size());
    b.Finish(fb::CreateSubscription(b, s.action(), stream, s.request_id(), character, target, map, preset, options, t, delivery),
             fb::SubscriptionIdentifier());
  } else {
    return {request.begin(), request.end()};
  }
  return {b.GetBufferPointer(), b.GetBufferPointer() + b.GetSize()};
}

}  // namespace animera::test
