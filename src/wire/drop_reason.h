// SPDX-License-Identifier: MIT
//
// Why a datagram (or a request) was dropped. Every drop is counted under exactly one reason, and each
// reason has a name for the stats line and a sentence for people.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

namespace animera::wire {

enum class DropReason : uint8_t {
  kNone,
  kEmpty,                  // a zero-length datagram
  kTooShort,               // shorter than a FlatBuffers root offset and identifier
  kTooLarge,               // larger than the receive buffer: truncated by the kernel
  kUnknownIdentifier,      // not one of our file identifiers
  kWrongPort,              // a valid message sent to the port that does not take it
  kMalformed,              // the FlatBuffers verifier rejected it (offsets or lengths that lie)
  kUnknownStream,          // a frame for a stream with no announced or configured skeleton
  kJointCountMismatch,     // rotations do not match the stream's skeleton
  kNonFinite,              // a NaN or infinite rotation or position
  kNotNormalized,          // a rotation too far from unit length to renormalise
  kStale,                  // older than the newest frame of its stream
  kDuplicate,              // the same sequence number again
  kSupersededInBatch,      // an older frame of a stream that had a newer one in the same receive batch
  kBadSkeleton,            // an announced or inline skeleton that does not validate
  kBadSubscription,        // a subscription missing its target, naming an unknown rig, or with a bad map
  kSubscriptionLimit,      // too many subscriptions, or from one address too often
  kUnknownSubscription,    // a heartbeat or unsubscribe for no subscription
  kSendFailed,             // the socket refused an outgoing datagram (never queued: the next pose replaces it)
  kCount
};

std::string_view DropReasonName(DropReason reason);         // short, for the stats line: "nan"
std::string_view DropReasonDescription(DropReason reason);  // a sentence for people

using DropCounts = std::array<uint64_t, static_cast<size_t>(DropReason::kCount)>;

}  // namespace animera::wire
