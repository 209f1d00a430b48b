// SPDX-License-Identifier: MIT
//
// The listening sockets: every configured listener bound, each with the decoder its registry row makes
// (protocols/registry/listeners.h), and a warning for each that any host on the network may send to.
#pragma once

#include <cstdint>
#include <cstdio>
#include <memory>
#include <vector>

#include "base/result.h"
#include "net/udp_socket.h"
#include "protocols/ingress.h"
#include "server/config.h"

namespace animera::server {

struct ListeningSocket {
  net::UdpSocket socket;
  net::Endpoint local;
  const ListenerKind* kind = nullptr;
  std::unique_ptr<IngressDecoder> decoder;
  // Subscribers speak here (control traffic, and their frames leave from it); else sources send frames.
  bool subscribers = false;
  uint8_t index = 0;        // among the sockets of its side: a subscriber socket's is Datagram::socket
  size_t wake_target = 0;   // a source socket's index among the fast-path waker's targets
};

// Binds every listener, in the configuration's order. An address that cannot be bound is an error,
// except IPv6 loopback when its kind has other addresses: on a machine without IPv6 it is skipped with
// a warning on `log`.
Result<std::vector<std::unique_ptr<ListeningSocket>>> BindListeners(const ServerConfig& config, FILE* log);

// Beyond loopback, anyone on the network can send: warns on `log` of each socket that nothing limits
// (no allowlist for its side, and no shared key where its kind takes one).
void WarnIfOpen(const std::vector<std::unique_ptr<ListeningSocket>>& sockets, const ServerConfig& config, FILE* log);

}  // namespace animera::server
