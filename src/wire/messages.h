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
#include "protocol/skeleton_announcement_generated.h"
#include "protocol/source_frame_generated.h"
#include "protocol/stats_generated.h"
#include "protocol/stats_request_generated.h"
#include "protocol/subscription_ack_generated.h"
#include "protocol/subscription_generated.h"
#include "protocol/target_frame_generated.h"
#include "rig/skeleton.h"
#include "wire/drop_reason.h"

namespace animera::wire {

static_assert(sizeof(fb::Quat) == sizeof(animera::Quat) && alignof(fb::Quat) == alignof(animera::Quat),
              "fb::Quat and animera::Quat must share their bytes");

inline constexpr uint16_t kDefaultIngressPort = 47800;     // sources send frames and skeletons here
inline constexpr uint16_t kDefaultSubscriberPort = 47801;  // clients subscribe here; frames come from here
inline constexpr size_t kMaxDatagram = 65507;               // the largest UDP payload over IPv4
inline constexpr size_t kMaxJoints = 1024;
// Rotations within this of unit length are renormalised; farther ones drop the frame.
inline constexpr float kNormTolerance = 1e-3f;

enum class MessageKind : uint8_t {
  kSourceFrame,
  kSkeletonAnnouncement,
  kSubscription,
  kSubscriptionAck,
  kTargetFrame,
  kStatsRequest,
  kStats,
  kUnknown
};

struct Inspection {
  MessageKind kind = MessageKind::kUnknown;
  DropReason drop = DropReason::kNone;  // kNone: a verified message of `kind`
};

// Checks size, identifier and structure (the FlatBuffers verifier, with depth and table limits). Only
// a datagram this accepts may be read with the accessors below.
Inspection Inspect(std::span<const uint8_t> datagram);

// --- Frames (read in place) -------------------------------------------------------------------------

inline std::span<const animera::Quat> Rotations(const fb::SourceFrame& frame) {
  return {reinterpret_cast<const animera::Quat*>(frame.rotations()->data()), frame.rotations()->size()};
}
inline std::span<const animera::Quat> Rotations(const fb::TargetFrame& frame) {
  if (frame.rotations() == nullptr) return {};
  return {reinterpret_cast<const animera::Quat*>(frame.rotations()->data()), frame.rotations()->size()};
}
inline animera::Vec3 ToVec3(const fb::Vec3* v) { return v ? animera::Vec3(v->x(), v->y(), v->z()) : animera::Vec3(0.0f); }

// Checks rotations and renormalises, in place, any within kNormTolerance of unit length. Returns
// kNonFinite, kNotNormalized or kNone.
DropReason CheckRotations(std::span<animera::Quat> rotations);

struct SourceFrameFields {
  std::string_view stream;
  uint64_t sequence = 0;
  uint64_t session = 0;
  uint64_t capture_time_ns = 0;
  uint64_t send_time_ns = 0;
  animera::Vec3 root_position{0.0f};
};
// Builds a finished SourceFrame in `builder` (cleared first).
void BuildSourceFrame(flatbuffers::FlatBufferBuilder& builder, const SourceFrameFields& fields,
                      std::span<const animera::Quat> rotations);

// --- Skeletons --------------------------------------------------------------------------------------

flatbuffers::Offset<fb::Skeleton> WriteSkeleton(flatbuffers::FlatBufferBuilder& builder, const animera::Skeleton& skeleton);
// Validates like any skeleton file; `where` names the sender in messages.
Result<animera::Skeleton> ReadSkeleton(const fb::Skeleton& skeleton, const std::string& where);

void BuildSkeletonAnnouncement(flatbuffers::FlatBufferBuilder& builder, std::string_view stream, uint64_t session,
                               const animera::Skeleton& skeleton);

// --- Subscriptions ----------------------------------------------------------------------------------

struct SubscriptionRequest {
  fb::SubscriptionAction action = fb::SubscriptionAction::Subscribe;
  std::string stream;
  uint64_t request_id = 0;
  std::string rig_name;                       // a configured rig, or
  std::optional<animera::Skeleton> target;    // the client's skeleton
  std::string joint_map;                      // map file text, or
  std::string preset;                         // family ids; neither: automatic
  bool align_rest_pose = true;
  float root_scale = 0.0f;                    // 0: hip height ratio
  std::optional<animera::AxisConvention> target_axes;
};

void BuildSubscription(flatbuffers::FlatBufferBuilder& builder, const SubscriptionRequest& request);
// The three datagrams a subscriber sends for one subscription, built once before it starts: the
// whole request, and the small Heartbeat and Unsubscribe that name the same stream and request id.
struct SubscriptionDatagrams {
  uint64_t request_id = 0;  // the request's, or a random non-zero one when it had none
  std::vector<uint8_t> subscribe, heartbeat, unsubscribe;
};
// Fails, prefixed with `where`, when the request does not fit one datagram.
Result<SubscriptionDatagrams> BuildSubscriptionDatagrams(SubscriptionRequest request, const std::string& where);
// Errors (an inline skeleton that does not validate) name the sender.
Result<SubscriptionRequest> ReadSubscription(const fb::Subscription& subscription, const std::string& where);

struct AckInfo {
  std::string stream;
  uint64_t request_id = 0;
  fb::AckStatus status = fb::AckStatus::Ok;
  std::string message;
  uint32_t mapped = 0, target_joint_count = 0, source_joint_count = 0;
  std::vector<std::string> unmapped_targets, unused_sources;
  std::string coverage_report;
  std::vector<std::string> target_joints;
  uint32_t heartbeat_interval_ms = 0, expiry_ms = 0;
};
void BuildSubscriptionAck(flatbuffers::FlatBufferBuilder& builder, const AckInfo& ack);
AckInfo ReadSubscriptionAck(const fb::SubscriptionAck& ack);

// --- Stats ------------------------------------------------------------------------------------------

struct StageLatencyInfo {
  std::string stage;
  uint64_t count = 0, p50_ns = 0, p90_ns = 0, p99_ns = 0, max_ns = 0;
};
struct StreamInfo {
  std::string name;
  uint64_t frames = 0, gaps = 0, restarts = 0;
  bool stale = false;
  uint32_t subscribers = 0;
};
struct StatsInfo {
  uint64_t request_id = 0, uptime_ns = 0, datagrams_in = 0, frames_in = 0, frames_out = 0;
  uint32_t subscribers = 0;
  std::vector<std::pair<std::string, uint64_t>> drops;  // reason name, count (non-zero only)
  std::vector<StageLatencyInfo> latency;
  std::vector<StreamInfo> streams;
};
void BuildStatsRequest(flatbuffers::FlatBufferBuilder& builder, uint64_t request_id);
void BuildStats(flatbuffers::FlatBufferBuilder& builder, const StatsInfo& stats);
StatsInfo ReadStats(const fb::Stats& stats);

// --- Axis conventions -------------------------------------------------------------------------------

flatbuffers::Offset<fb::AxisConvention> WriteAxes(flatbuffers::FlatBufferBuilder& builder, const animera::AxisConvention& axes);
animera::AxisConvention ReadAxes(const fb::AxisConvention* axes);  // null: BVH's convention

inline std::span<const uint8_t> Bytes(const flatbuffers::FlatBufferBuilder& builder) {
  return {builder.GetBufferPointer(), builder.GetSize()};
}

}  // namespace animera::wire
