// SPDX-License-Identifier: MIT
//
// Control traffic in protocol-neutral terms: what a client asks for (a subscription, stats) and what the
// engine answers (an acknowledgement, a stats snapshot). A control protocol (today only the native one,
// protocols/native) turns its datagrams into these and these back into datagrams through a
// ControlEncoder; the engine sees only these structs. Control traffic may allocate.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "rig/retarget_builder.h"
#include "rig/skeleton.h"
#include "timing/delivery.h"

namespace animera {

enum class SubscriptionAction : uint8_t { kSubscribe, kHeartbeat, kUnsubscribe };
// kPending: the stream has no skeleton yet; the retarget is built when it has one, and a second
// acknowledgement follows.
enum class AckStatus : uint8_t { kOk, kPending, kError };
inline std::string_view AckStatusName(AckStatus s) {
  return s == AckStatus::kOk ? "Ok" : s == AckStatus::kPending ? "Pending" : "Error";
}

struct SubscriptionRequest {
  SubscriptionAction action = SubscriptionAction::kSubscribe;
  std::string stream;
  uint64_t request_id = 0;
  std::string character;                      // a character of the server's configuration, or
  std::optional<Skeleton> target;             // the client's own skeleton
  RetargetOptions retarget;                   // the map and the builder's options (source_axes and isa unused)
  timing::Delivery delivery;                  // when frames go out and which pose each is (default: latest)
  std::vector<uint8_t> token;                 // the server's address token (a Challenge's), or empty
};

struct AckInfo {
  std::string stream;
  uint64_t request_id = 0;
  AckStatus status = AckStatus::kOk;
  std::string message;
  uint32_t mapped = 0, target_joint_count = 0, source_joint_count = 0;
  std::vector<std::string> unmapped_targets, unused_sources;
  std::string coverage_report;
  std::vector<std::string> target_joints;
  uint32_t heartbeat_interval_ms = 0, expiry_ms = 0;
  uint32_t retry_after_ms = 0;  // kError: 0, refused; else busy, and the same request may succeed after this long
};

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
  uint32_t outputs = 0;   // distinct retargets computed per source frame (identical subscriptions share one)
  std::vector<std::pair<std::string, uint64_t>> drops;  // reason name, count (non-zero only)
  std::vector<StageLatencyInfo> latency;
  std::vector<StreamInfo> streams;
  uint32_t streams_total = 0;  // streams on the server; `streams` may list fewer, to fit one datagram
};

// How a control protocol writes its answers. Implementations are long-lived (they outlive every
// subscription that refers to them) and used by the loop thread alone.
class ControlEncoder {
 public:
  virtual ~ControlEncoder() = default;
  // Whether a shared key (protocols/shared_key.h) tags these answers, as it tags the requests.
  virtual bool keyed() const = 0;
  // Each replaces `out` with one datagram.
  virtual void EncodeAck(const AckInfo& ack, std::vector<uint8_t>& out) const = 0;
  virtual void EncodeStats(const StatsInfo& stats, std::vector<uint8_t>& out) const = 0;
  // Asks the client at an unproven address to send request `request_id` again carrying `token`.
  // Allocates nothing once `out` and the encoder have held a challenge: renewals are steady traffic.
  virtual void EncodeChallenge(uint64_t request_id, std::span<const uint8_t> token, std::vector<uint8_t>& out) const = 0;
};

}  // namespace animera
