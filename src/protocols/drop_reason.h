// SPDX-License-Identifier: MIT
//
// Why a datagram, a request or (for protocols that bundle several messages in a datagram, such as VMC)
// a message was dropped. Every drop is counted under exactly one reason, and each reason has a name for
// the stats line and a sentence for people. The list is shared by every protocol: the engine counts
// them without knowing which protocol reported them.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

namespace animera {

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
  kRetargetBuilding,       // a frame an output of its stream missed: that output's retarget was still building
  kBadSkeleton,            // an announced or inline skeleton that does not validate
  kBadSubscription,        // a subscription missing its target, naming an unknown character, or with a bad map
  kSubscriptionLimit,      // too many subscriptions, or from one address too often
  kUnknownSubscription,    // a heartbeat or unsubscribe for no subscription
  kSendFailed,             // the socket refused an outgoing datagram (never queued: the next pose replaces it)
  kOutOfRange,             // finite but absurd: a root position beyond kMaxCoordinate (rig/skeleton.h)
  // OSC (protocols/osc): a datagram that is not valid OSC 1.0 delivers none of its messages.
  kOscNotOsc,              // neither a message ('/') nor a bundle ("#bundle")
  kOscTruncated,           // a string, argument or bundle element runs past the end
  kOscPadding,             // non-zero padding bytes
  kOscTypeTags,            // type tags missing, without ',', or with an unknown tag
  kOscElementSize,         // a bundle element size that lies
  kOscTrailing,            // bytes after a message's last argument
  kOscTooDeep,             // bundles nested too deep
  kOscTooMany,             // too many messages in one datagram
  // VMC (protocols/vmc), per message; the other messages of the datagram are still used.
  kVmcAddress,             // an address VMC does not define: ignored, as the specification says
  kVmcArguments,           // too few arguments, or of the wrong types: ignored, as the specification says
  kVmcExtraArguments,      // more arguments than the message takes: the extra ones were ignored, the message used
  kVmcBone,                // a bone name the stream's skeleton does not have
  kVmcSenders,             // a new sender while the listener already follows as many as it may
  // Mocap systems (protocols/mocopi, ...): a datagram that breaks the system's format is dropped whole.
  kMocopiNotMocopi,        // not a mocopi packet: no head field of type "sony motion format"
  kMocopiTruncated,        // a field's length runs past the end of the packet or of its container
  kMocopiVersion,          // a head version other than 1
  kMocopiBones,            // a definition or frame whose bones are missing, repeated or out of range
  kXsensNotXsens,          // not an MVN datagram: no "MXTP" and a message type of two hex digits
  kXsensTruncated,         // shorter than its header, or with a payload size, items or strings that disagree with its size
  kXsensType,              // a message type the decoder does not use, or a character's second pose type
  kXsensSegments,          // a pose whose segment ids are missing, repeated or out of range, or whose header counts are not MVN's
  kXsensIncomplete,        // a sample split over datagrams that did not all arrive, in order
  kXsensTimeCode,          // a time code datagram that is not "HH:MM:SS.mmm"
  kXsensCharacter,         // a character the listener is not set to follow
  kAxisNotAxis,            // Axis Neuron BVH: neither a binary frame (FF DD) nor text that begins with an avatar index
  kAxisHeader,             // a binary header cut short, without its tokens, or with flags that are not 0 or 1 or disagree with DataCount
  kAxisVersion,            // a binary frame of a data version other than 1.x
  kAxisLength,             // a binary frame longer than its header says, or a frame that outgrows the reassembly buffer
  kAxisIncomplete,         // a frame split over datagrams whose rest never came before the next frame began
  kAxisText,               // a text frame with a missing or malformed avatar index, name or float
  kRokokoNotRokoko,        // neither an LZ4 frame nor a JSON object
  kRokokoLz4,              // an LZ4 frame that does not decompress, or decompresses past the bound
  kRokokoJson,             // JSON that does not parse
  kRokokoVersion,          // a JSON version other than 3 (v2, or Studio 1's v2.5: version 3 with trackers)
  kRokokoLayout,           // a field missing or of the wrong type
  kRokokoNoBody,           // an actor with neither suit nor gloves: no pose (its other actors are used)
  kRokokoFace,             // an actor's face: ignored
  kRokokoProp,             // a prop: ignored
  kSourceSenders,          // a new sender or actor while the listener already follows as many as it may
  // OptiTrack NatNet (protocols/natnet).
  kNatNetNotNatNet,        // shorter than a message header, or a message id NatNet does not define
  kNatNetIgnored,          // a message a client does not use (requests, responses, strings; frames of markers only)
  kNatNetTruncated,        // shorter than its header's payload size
  kNatNetLayout,           // a message that does not parse to its last byte with its NatNet version's layout
  kNatNetVersion,          // a server info of a NatNet version we do not decode (2.0 to 4.x)
  kNatNetBones,            // a frame's skeleton with a bone its definition does not have, or one twice
  kNatNetUntracked,        // a skeleton or rigid body Motive did not track in the frame
  // Who may send what (engine/engine_config.h).
  kNotAllowed,             // from an address outside the allowlist of the port it came to
  kForeignSource,          // a frame or announcement for a live stream another sender owns
  kStreamLimit,            // an announcement for a new stream while the server has max_streams
  kStreamName,             // an empty stream name, or one longer than kMaxStreamName
  kUnproven,               // a request without a valid address token: answered with a Challenge at most
  kUnauthenticated,        // with a shared key set: a native datagram without a good tag (protocols/shared_key/shared_key.h)
  kReplayed,               // a keyed datagram taken already (protocols/shared_key/replay_guard.h)
  kUntimely,               // a keyed datagram sent before the server started or too far from its clock
  kUndescribed,            // a multicast frame of a retarget generation its group's description has not named yet
  kCount
};

std::string_view DropReasonName(DropReason reason);         // short, for the stats line: "nan"
std::string_view DropReasonDescription(DropReason reason);  // a sentence for people
// The sentence for a reason given by its short name (as stats carry them); empty for an unknown name.
std::string_view DropReasonDescription(std::string_view name);

using DropCounts = std::array<uint64_t, static_cast<size_t>(DropReason::kCount)>;

}  // namespace animera
