// SPDX-License-Identifier: MIT
//
// OptiTrack NatNet in (docs/suits.md, "OptiTrack NatNet"): Motive's NAT_SERVERINFO, NAT_MODELDEF and
// NAT_FRAMEOFDATA, from NatNet 2.0 to 4.x. The listener is a NatNet client: with a `server` (Motive's
// command address) it connects, asks for the model definitions and, in unicast, keeps the connection alive
// (conversation.h), sending from the listener's own socket so that Motive's replies come back to it.
// Without one it is passive: it takes whatever server info and definitions reach it (a Motive another
// client asked, our emulator), with the `version` setting until a server info says otherwise.
//
// The version: NAT_SERVERINFO's, else the `version` setting, else 4.2. Layouts: wire.h, frame.h,
// model_definitions.h.
//
// Streams. Each skeleton and each rigid body Motive describes is a stream, "natnet:NAME" (its name in
// Motive), announced whenever definitions arrive (an unchanged one keeps its fingerprint). Poses: the
// frame number is the sequence, the frame's timestamp the capture time, rotations as actor.h says
// (`coordinates local|global`, or decided from the first frame), the root's position as root motion.
// A frame without an actor that was in the last one is simply a frame without its pose; the actor's
// stream goes on when it comes back. Several Motive hosts are followed apart (at most max_servers; one
// silent for server_timeout_ns makes room), each with at most max_actors actors.
//
// Restart (a new session for every stream of that Motive): a frame number that goes backwards, or a
// server info that differs from the last (Motive restarted, or switched versions). A definition that
// changes is a new session of that actor's stream. A frame whose params say the tracked models changed
// has the definitions asked for again (with a server).
//
// A message dropped whole changes nothing the decoder follows: a host is followed from its first used
// message, definitions none of whose actors can be used leave the last ones in place, and a frame counts
// (its number, a restart) once it gives a pose.
//
// Frame path: Decode reads frames in place and allocates nothing once the definitions have been read.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "base/result.h"
#include "protocols/ingress.h"
#include "protocols/natnet/actor.h"
#include "protocols/natnet/conversation.h"
#include "protocols/natnet/frame.h"
#include "protocols/natnet/messages.h"
#include "protocols/natnet/model_definitions.h"
#include "protocols/source_slots.h"

namespace animera::natnet {

inline constexpr Version kDefaultVersion{4, 2};

struct DecoderOptions {
  std::optional<net::Endpoint> server;  // Motive's command address: connect to it
  std::optional<Version> version;       // the stream's version until a server info says
  Coordinates coordinates = Coordinates::kAuto;
  size_t max_servers = 4;                           // Motive hosts followed at once
  size_t max_actors = 64;                           // skeletons and rigid bodies per host
  uint64_t server_timeout_ns = 10'000'000'000ull;   // a host silent this long makes room for a new one
  Conversation::Timing timing;
};

// A `listen natnet` line's settings: `server HOST[:PORT]` (port 1510 unless given), `version M.m`
// (2.0 to 4.x), `coordinates local|global|auto`. The error names the setting.
Result<DecoderOptions> ParseDecoderOptions(std::span<const std::pair<std::string, std::string>> settings);

class Decoder final : public IngressDecoder {
 public:
  explicit Decoder(DecoderOptions options = {});
  void Decode(Datagram& datagram, IngressSink& sink) override;
  size_t Outgoing(uint64_t now_ns, std::span<OutgoingDatagram> out) override;
  // A line per Motive host (application, version, frames) and per actor (stream, bones, frames, coordinates).
  std::string Summary() const override;

  const Conversation& conversation() const { return conversation_; }

 private:
  struct Server {
    std::optional<ServerInfo> info;
    uint64_t definitions = 0;  // fingerprint of the last NAT_MODELDEF taken; 0: none
    std::vector<std::unique_ptr<Actor>> actors;
    bool numbered = false;     // last_frame holds a frame number
    uint32_t last_frame = 0;
    uint64_t frames = 0;
  };
  using Servers = SourceSlots<net::Endpoint, Server>;

  Version VersionOf(const Server& s) const;
  // `slot`: the sender's host, or null for one not followed yet (Follow makes it, once it is used).
  Servers::Slot* Follow(Servers::Slot* slot, const Datagram& d, IngressSink& sink);
  void OnServerInfo(Servers::Slot* slot, std::span<const uint8_t> payload, const Datagram& d, IngressSink& sink);
  void OnDefinitions(Servers::Slot* slot, std::span<const uint8_t> payload, const Datagram& d, IngressSink& sink);
  void OnFrame(Servers::Slot* slot, std::span<const uint8_t> payload, Datagram& d, IngressSink& sink);
  void Emit(Servers::Slot& slot, Actor& actor, const FrameView& frame, Vec3 root, Datagram& d, IngressSink& sink);

  DecoderOptions options_;
  Conversation conversation_;
  Servers servers_;
  ModelDefinitions read_;  // the definitions being read, reused
};

}  // namespace animera::natnet
