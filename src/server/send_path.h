// SPDX-License-Identifier: MIT
//
// The send path: the shell's Transmitter (engine/outbox.h). Each datagram leaves from its socket (a
// subscriber's from the socket the subscriber spoke to, a destination's from a socket bound to the
// address the kernel routes to it from, so a server kept on loopback opens no port beyond it; a
// multicast group's from a socket of its own that carries the group's TTL and interface), keyed
// ones carry the shared key's tag (computed once per frame, however many addresses it goes to, and sent
// as a second iovec), and each socket's share goes in sendmmsg batches. A destination of a format with a
// transport of its own (DDS) is a sink instead: its frames are offered to it and never reach a socket.
#pragma once

#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "base/result.h"
#include "engine/engine_config.h"
#include "engine/outbox.h"
#include "server/config.h"
#include "net/udp_socket.h"
#include "protocols/shared_key/shared_key.h"
#include "server/config.h"

namespace animera::server {

class SendPath final : public engine::Transmitter {
 public:
  // `subscribers`: the subscriber sockets, by index (Outbound::socket), which must outlive the path;
  // `key`: the shell's shared key, read at each send (unset: nothing is tagged). `capacity`: the most
  // datagrams one Transmit gets (the outbox's capacity).
  static Result<std::unique_ptr<SendPath>> Open(std::vector<net::UdpSocket*> subscribers, const std::optional<SharedKey>& key,
                                                size_t capacity);

  // Opens a socket for each local address the destinations are reached from (keeping those already
  // open) and closes the rest, and a socket for each multicast group with its `groups` entry's TTL and
  // interface (else one hop, the route's interface): at start and on each reload, never on the frame
  // path. Returns a line per destination no route leads to; its frames are counted as not sent. Sinks
  // likewise: one per entry of `sinks`, kept when unchanged.
  std::vector<std::string> Aim(std::span<const engine::Destination> destinations, std::span<const MulticastGroup> groups = {},
                               std::span<const DestinationSink> sinks = {});
  // A line per sink with something to say, for the summary.
  std::vector<std::string> SinkSummaries() const;

  uint64_t Now() override;
  void Transmit(std::span<const engine::Outbound> datagrams, std::span<char> sent) override;

 private:
  SendPath(std::vector<net::UdpSocket*> subscribers, const std::optional<SharedKey>& key);
  void Flush(size_t sender, std::span<char> sent);

  const std::optional<SharedKey>& key_;
  struct Route {
    net::Endpoint host;  // a destination's address, port 0
    size_t sender;
  };
  size_t SenderFor(const net::Endpoint& destination);
  struct SinkRoute {
    DestinationSink route;
    std::unique_ptr<FrameSink> sink;
  };
  void AimSinks(std::span<const DestinationSink> sinks, std::vector<std::string>& unopened);
  FrameSink* SinkFor(const net::Endpoint& address) const;

  // Sockets frames leave from: the subscriber sockets, then the destination sockets (one per local
  // address), each with its batch and the outbound index of each entry.
  size_t subscriber_count_;
  std::vector<net::UdpSocket*> senders_;
  std::vector<std::unique_ptr<net::UdpSocket>> destination_sockets_;
  std::vector<Route> routes_;
  std::vector<SinkRoute> sinks_;
  size_t last_route_ = 0;
  std::vector<net::SendBatch> batches_;
  std::vector<std::vector<size_t>> index_;
  std::vector<SharedKey::Tag> tags_;  // per outbound datagram, when tagged
};

}  // namespace animera::server
