// SPDX-License-Identifier: MIT
//
// What the engine is configured with: the characters it knows, the skeletons of streams that do not
// announce one, static destinations, limits and timeouts. The server's configuration file
// (server/config.h, docs/server.md) fills it in.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "net/address_range.h"
#include "net/endpoint.h"
#include "protocols/egress.h"
#include "rig/retarget_builder.h"
#include "rig/skeleton.h"
#include "timing/delivery.h"
#include "timing/timecode.h"

namespace animera::engine {

// Frames sent to an address nobody subscribed from: no acknowledgements, no heartbeats, no expiry.
struct Destination {
  net::Endpoint address;  // SinkAddress(n) for a format with a sink of its own: the shell's name for the sink
  std::string stream;  // kEveryStream: each stream the server has, as it appears
  std::string character;
  RetargetOptions retarget;              // the map and the builder's options
  const OutputFormat* format = nullptr;  // a row of protocols/registry/output_formats.h; required
  timing::Delivery delivery;             // when frames go out and which pose each is (default: latest)

  friend bool operator==(const Destination&, const Destination&) = default;
};
// The address of the configuration's n-th destination with a sink (from 1): [100::]:n, in the
// discard-only prefix (RFC 6666), so the engine routes its frames like any destination's, the shell
// hands them to the sink, and nothing is ever sent there.
net::Endpoint SinkAddress(uint16_t n);
inline constexpr const char* kEveryStream = "*";
inline constexpr uint32_t kMinClockJoints = 32;

struct EngineConfig {
  std::map<std::string, std::shared_ptr<const Skeleton>> characters;  // name -> skeleton
  std::map<std::string, std::string> stream_skeletons;                // stream -> character name
  std::vector<Destination> destinations;

  uint32_t stream_timeout_ms = 1000;         // a stream with no frame for this long is reported stale
  // A stream with no frame and no subscriber for this long is forgotten (configured ones never are).
  uint32_t stream_forget_ms = 60'000;
  uint32_t max_streams = 64;
  uint32_t heartbeat_interval_ms = 1000;     // told to subscribers
  uint32_t subscription_expiry_ms = 5000;    // a subscription without a heartbeat for this long ends
  uint32_t max_subscriptions = 1024;
  uint32_t max_subscriptions_per_address = 64;   // per host: every port of one IP address counts
  uint32_t subscribe_requests_per_second = 100;  // per host; more are dropped as a flood
  // What serving costs: each output runs the kernel and sends its frame every source frame, in
  // proportion to its target's joints. A Subscribe that needs a new output is refused when the outputs
  // would have more target joints than this in all, or when its host already has this many builds
  // queued or running.
  uint32_t max_output_joints = 16'384;
  uint32_t max_builds_per_host = 4;
  // A clock delivery sends on its own clock whatever the source's rate: each of its frames is a wake, a
  // sample of every target joint, an encoding and a send. A Subscribe that needs a new clock output is
  // refused when the clock outputs would cost more than this many joints per second in all, or those
  // its host asked for more than the per-host figure. An output costs its rate times its target's
  // joints, at least kMinClockJoints of them (a frame of one joint still costs a send).
  // The defaults allow 2000 clock frames a second (22 humanik outputs at 90 Hz): measured in docs/server.md.
  uint32_t max_clock_joint_rate = 64'000;
  uint32_t max_clock_joint_rate_per_host = 32'000;
  // Off (the default): of several frames of one stream in one receive batch only the newest is
  // retargeted, so a server that fell behind catches up at once. On: every frame is retargeted and sent
  // (for recording every pose; under overload the backlog then grows instead).
  bool publish_every_frame = false;
  // Set (`timecode RATE [drop]`): every frame carries a SMPTE timecode at this rate (docs/timing.md,
  // Timecode): the source's where it sends one, else the server clock's. Unset (the default): none, and
  // frames are the bytes they were.
  std::optional<timing::TimecodeRate> timecode;

  // Who may send. Empty: anyone (the default, for loopback). A stream belongs to the sender (address and
  // port) that announced it (or sent its first frame); others may take it over only once it is stale, or
  // at any time when listed in `takeover`.
  std::vector<net::AddressRange> allow_sources, allow_subscribers, takeover;

  // Address validation (engine/address_tokens.h): a control request is served only when it carries a
  // token the server sent to its address and port; any other gets at most a Challenge three times its
  // size. Off: every request is served as it comes, for clients older than protocol 0.3 on a network
  // where source addresses cannot be forged.
  bool validate_addresses = true;
  uint32_t token_period_ms = 30'000;  // a token is valid for one to two periods

  // Bytes the shell appends to every datagram it sends (a shared key's tag, protocols/shared_key/shared_key.h):
  // answers are kept this much under the largest datagram. Set by the server, not the file.
  size_t datagram_trailer = 0;
};

// The outbox (engine/outbox.h) a configuration needs so that a batch is sent in few parts: room for every
// subscription's frame of a few datagrams, and replies.
inline size_t OutboxCapacity(const EngineConfig& config) { return 8 * (size_t{config.max_subscriptions} + 64); }

}  // namespace animera::engine
