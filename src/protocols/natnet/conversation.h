// SPDX-License-Identifier: MIT
//
// The client's side of NatNet's conversation with Motive, without sockets: what to send to Motive's
// command port and when, from what Motive has said and the time. The decoder drives it from the
// datagrams of Motive's host and the shell sends what Due returns from the listener's own socket, so
// Motive's replies (and, in unicast, its frames) come back there. Tests drive it with invented times.
//
//   passive ---- (no server configured: nothing is ever sent)
//
//   connecting --NAT_SERVERINFO--> describing --NAT_MODELDEF--> streaming
//      ^  NAT_CONNECT every retry       NAT_REQUEST_MODELDEF         | NAT_KEEPALIVE every keep_alive (unicast)
//      |                                every retry                  | NAT_REQUEST_MODELDEF when a frame's params
//      +--------------- silence: nothing from Motive's host ---------+ say the models changed (at most every refresh)
//
// [NatNet SDK 4.3 PacketClient.cpp and PythonClient/NatNetClient.py: connect, then request the
// definitions; keep-alives for unicast only; python_natnet: definitions again when params bit 0x02 is set.]
#pragma once

#include <cstdint>
#include <optional>
#include <span>

#include "net/endpoint.h"
#include "protocols/ingress.h"

namespace animera::natnet {

class Conversation {
 public:
  struct Timing {
    uint64_t retry_ns = 1'000'000'000;       // an unanswered request is sent again after this
    uint64_t keep_alive_ns = 1'000'000'000;  // unicast: a keep-alive this often (the SDK's: at most 2 s apart)
    uint64_t silence_ns = 3'000'000'000;     // nothing from Motive's host this long: connect again
    uint64_t refresh_ns = 250'000'000;       // definitions asked for again at most this often
  };
  enum class State : uint8_t { kPassive, kConnecting, kDescribing, kStreaming };

  explicit Conversation(std::optional<net::Endpoint> server, Timing timing);

  // Whether `from` is Motive's host (any port: replies and frames may leave from different sockets).
  bool FromServer(const net::Endpoint& from) const { return server_ && server_->SameHost(from); }
  // Anything from Motive's host.
  void OnHeard(uint64_t now_ns) { last_heard_ns_ = now_ns; }
  void OnServerInfo(uint64_t now_ns, bool multicast);
  void OnDefinitions(uint64_t now_ns);
  void OnModelsChanged();
  // What is due now, written to `out` (as much as fits); returns how many.
  size_t Due(uint64_t now_ns, std::span<OutgoingDatagram> out);

  State state() const { return state_; }
  const std::optional<net::Endpoint>& server() const { return server_; }
  uint64_t sent() const { return sent_; }  // requests handed to the shell

 private:
  std::optional<net::Endpoint> server_;
  Timing timing_;
  State state_;
  bool unicast_ = true;
  bool refresh_ = false;         // definitions to ask for again
  uint64_t next_ns_ = 0;         // when the connect or definitions request is next due (0: now)
  uint64_t next_keep_alive_ns_ = 0, next_refresh_ns_ = 0, last_heard_ns_ = 0;
  uint64_t sent_ = 0;
};

}  // namespace animera::natnet
