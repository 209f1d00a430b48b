// SPDX-License-Identifier: MIT
//
// The wire protocol in C++ terms: identifying and verifying datagrams, and building and reading each
// message (protocol/*.fbs, documented in protocol/README.md). Frames are read in place (zero copy);
// everything else is converted to plain structs.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <flatbuffers/flatbuffers.h>

#include "base/result.h"
#include "math/quat.h"
#include "protocol/challenge_generated.h"
#include "protocol/output_description_generated.h"
#include "protocol/skeleton_announcement_generated.h"
#include "protocol/source_frame_generated.h"
#include "protocol/stats_generated.h"
#include "protocol/stats_request_generated.h"
#include "protocol/subscription_ack_generated.h"
#include "protocol/subscription_generated.h"
#include "protocol/target_frame_generated.h"
#include "protocols/control.h"
#include "protocols/datagram.h"
#include "rig/skeleton.h"
#include "timing/timecode.h"
#include "protocols/drop_reason.h"

namespace animera::native {

static_assert(sizeof(fb::Quat) == sizeof(animera::Quat) && alignof(fb::Quat) == alignof(animera::Quat),
              "fb::Quat and animera::Quat must share their bytes");

inline constexpr uint16_t kDefaultIngressPort = 47800;     // sources send frames and skeletons here
inline constexpr uint16_t kDefaultSubscriberPort = 47801;  // clients subscribe here; frames come from here

enum class MessageKind : uint8_t {
  kSourceFrame,
  kSkeletonAnnouncement,
  kSubscription,
  kSubscriptionAck,
  kTargetFrame,
  kStatsRequest,
  kStats,
  kChallenge,
  kOutputDescription,
  kUnknown
};

struct Inspection {
  MessageKind kind = MessageKind::kUnknown;
  DropReason drop = DropReason::kNone;  // kNone: a verified message of `kind`
};

// Checks size, identifier and structure (the FlatBuffers verifier, with depth and table limits). Only
// a datagram this accepts may be read with the accessors below.
Inspection Inspect(std::span<const uint8_t> datagram);

// A Subscription's own fields alone (action, stream, request_id, token), whatever its size: what the
// server needs to decide whether to read the rest. A datagram it accepts may be read through those four
// accessors only; everything else needs Inspect. kNone, or the reason Inspect would give.
DropReason InspectSubscriptionHeader(std::span<const uint8_t> datagram);

// --- Frames (read in place) -------------------------------------------------------------------------

inline std::span<const animera::Quat> Rotations(const fb::SourceFrame& frame) {
  return {reinterpret_cast<const animera::Quat*>(frame.rotations()->data()), frame.rotations()->size()};
}
inline std::span<const animera::Quat> Rotations(const fb::TargetFrame& frame) {
  if (frame.rotations() == nullptr) return {};
  return {reinterpret_cast<const animera::Quat*>(frame.rotations()->data()), frame.rotations()->size()};
}
inline animera::Vec3 ToVec3(const fb::Vec3* v) { return v ? animera::Vec3(v->x(), v->y(), v->z()) : animera::Vec3(0.0f); }

// Timecodes between the wire and timing::Timecode; a null pointer is none.
inline fb::Timecode ToWire(const animera::timing::Timecode& t) {
  return fb::Timecode(t.hours, t.minutes, t.seconds, t.frames, static_cast<uint16_t>(t.rate.numerator),
                      static_cast<uint16_t>(t.rate.denominator), t.rate.drop_frame);
}
inline std::optional<animera::timing::Timecode> FromWire(const fb::Timecode* t) {
  if (t == nullptr) return std::nullopt;
  return animera::timing::Timecode{t->hours(), t->minutes(), t->seconds(), t->frames(),
                                   {t->rate_numerator(), t->rate_denominator(), t->drop_frame()}};
}

struct SourceFrameFields {
  std::string_view stream;
  uint64_t sequence = 0;
  uint64_t session = 0;
  uint64_t capture_time_ns = 0;
  uint64_t send_time_ns = 0;
  animera::Vec3 root_position{0.0f};
};
// Builds a finished SourceFrame in `builder` (cleared first); `timecode`: the source's own (a rate of
// 0: it counts at the server's).
void BuildSourceFrame(flatbuffers::FlatBufferBuilder& builder, const SourceFrameFields& fields,
                      std::span<const animera::Quat> rotations,
                      const std::optional<animera::timing::Timecode>& timecode = std::nullopt);

// --- Skeletons --------------------------------------------------------------------------------------

flatbuffers::Offset<fb::Skeleton> WriteSkeleton(flatbuffers::FlatBufferBuilder& builder, const animera::Skeleton& skeleton);
// Validates like any skeleton file; `where` names the sender in messages.
Result<animera::Skeleton> ReadSkeleton(const fb::Skeleton& skeleton, const std::string& where);

void BuildSkeletonAnnouncement(flatbuffers::FlatBufferBuilder& builder, std::string_view stream, uint64_t session,
                               const animera::Skeleton& skeleton);

// --- Subscriptions ----------------------------------------------------------------------------------

void BuildSubscription(flatbuffers::FlatBufferBuilder& builder, const SubscriptionRequest& request);
// The three datagrams a subscriber sends for one subscription, built again whenever its token changes:
// the whole request, and the small Heartbeat and Unsubscribe that name the same stream, request id and
// token.
struct SubscriptionDatagrams {
  uint64_t request_id = 0;  // the request's, or a random non-zero one when it had none
  std::vector<uint8_t> subscribe, heartbeat, unsubscribe;
};
// Fails, prefixed with `where`, when the request does not fit one datagram.
Result<SubscriptionDatagrams> BuildSubscriptionDatagrams(SubscriptionRequest request, const std::string& where);
// Errors (an inline skeleton that does not validate) name the sender.
Result<SubscriptionRequest> ReadSubscription(const fb::Subscription& subscription, const std::string& where);

void BuildSubscriptionAck(flatbuffers::FlatBufferBuilder& builder, const AckInfo& ack);
AckInfo ReadSubscriptionAck(const fb::SubscriptionAck& ack);

// --- Stats ------------------------------------------------------------------------------------------

void BuildStatsRequest(flatbuffers::FlatBufferBuilder& builder, uint64_t request_id, std::span<const uint8_t> token = {});
void BuildStats(flatbuffers::FlatBufferBuilder& builder, const StatsInfo& stats);
StatsInfo ReadStats(const fb::Stats& stats);

// --- Address validation -----------------------------------------------------------------------------

void BuildChallenge(flatbuffers::FlatBufferBuilder& builder, uint64_t request_id, std::span<const uint8_t> token);
inline std::span<const uint8_t> ChallengeToken(const fb::Challenge& challenge) {
  return challenge.token() ? std::span<const uint8_t>(challenge.token()->data(), challenge.token()->size())
                           : std::span<const uint8_t>();
}

// --- Axis conventions -------------------------------------------------------------------------------

flatbuffers::Offset<fb::AxisConvention> WriteAxes(flatbuffers::FlatBufferBuilder& builder, const animera::AxisConvention& axes);
animera::AxisConvention ReadAxes(const fb::AxisConvention* axes);  // null: BVH's convention

inline std::span<const uint8_t> Bytes(const flatbuffers::FlatBufferBuilder& builder) {
  return {builder.GetBufferPointer(), builder.GetSize()};
}

}  // namespace animera::native
