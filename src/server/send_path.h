// SPDX-License-Identifier: MIT
//
// The send path: the shell's Transmitter (engine/outbox.h). Each datagram leaves from its socket (a
// subscriber's from the socket the subscriber spoke to, a destination's from the wildcard socket of its
// family, which reaches any interface), keyed ones carry the shared key's tag (computed once per frame,
// however many addresses it goes to, and sent as a second iovec), and each socket's share goes in
// sendmmsg batches.
#pragma once

#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "base/result.h"
#include "engine/outbox.h"
#include "net/udp_socket.h"
#include "protocols/shared_key/shared_key.h"

namespace animera::server {

class SendPath final : public engine::Transmitter {
 public:
  // `subscribers`: the subscriber sockets, by index (Outbound::socket), which must outlive the path;
  // `key`: the shell's shared key, read at each send (unset: nothing is tagged). `capacity`: the most
  // datagrams one Transmit gets (the outbox's capacity).
  static Result<std::unique_ptr<SendPath>> Open(std::vector<net::UdpSocket*> subscribers, const std::optional<SharedKey>& key,
                                                size_t capacity);

  uint64_t Now() override;
  void Transmit(std::span<const engine::Outbound> datagrams, std::span<char> sent) override;

 private:
  SendPath(std::vector<net::UdpSocket*> subscribers, const std::optional<SharedKey>& key);
  void Flush(size_t sender, std::span<char> sent);

  const std::optional<SharedKey>& key_;
  // Sockets frames leave from: the subscriber sockets, then the IPv4 and IPv6 destination sockets (null
  // where the machine has no IPv6), each with its batch and the outbound index of each entry.
  std::vector<net::UdpSocket*> senders_;
  net::UdpSocket destination_v4_, destination_v6_;
  std::vector<net::SendBatch> batches_;
  std::vector<std::vector<size_t>> index_;
  std::vector<SharedKey::Tag> tags_;  // per outbound datagram, when tagged
};

}  // namespace animera::server
