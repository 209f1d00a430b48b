// SPDX-License-Identifier: MIT
#include "server/sockets.h"

#include <algorithm>
#include <string>

namespace animera::server {

Result<std::vector<std::unique_ptr<ListeningSocket>>> BindListeners(const ServerConfig& config, FILE* log) {
  std::vector<std::unique_ptr<ListeningSocket>> sockets;
  uint8_t sources = 0, subscribers = 0;
  for (const Listener& listener : config.listeners) {
    Result<net::Endpoint> address = ParseListenAddress(*listener.kind, listener.address);
    if (!address) return MakeError(config.source + ": " + address.message());
    net::SocketOptions options;
    options.receive_buffer_bytes = 4 << 20;
    options.send_buffer_bytes = 4 << 20;
    options.kernel_timestamps = false;  // the receive time is read after recvmmsg; the kernel's is unused
    // A multicast group is joined on the wildcard address of its port, shared with other programs that
    // listen to the group (Motive's own clients on this machine), so unicast replies reach it too.
    const bool group = address->is_multicast();
    options.reuse_address = group;
    Result<net::UdpSocket> socket = net::UdpSocket::Bind(group ? net::Endpoint::AnyV4(address->port()) : *address, options);
    if (socket && group) {
      if (Status joined = socket->JoinGroup(*address); !joined) return MakeError(config.source + ": " + joined.message());
    }
    if (!socket) {
      const auto same_kind = [&](const Listener& l) { return l.kind == listener.kind; };
      const bool optional_v6 = address->is_v6() && listener.address.rfind("[::1]", 0) == 0 &&
                               std::count_if(config.listeners.begin(), config.listeners.end(), same_kind) > 1;
      if (optional_v6) {
        std::fprintf(log, "animera serve: warning: %s (continuing without IPv6)\n", socket.message().c_str());
        continue;
      }
      return socket.error();
    }
    auto s = std::make_unique<ListeningSocket>();
    s->socket = std::move(*socket);
    s->local = s->socket.LocalEndpoint();
    s->kind = listener.kind;
    Result<std::unique_ptr<IngressDecoder>> decoder = listener.kind->make(listener.settings);
    if (!decoder) return MakeError("listen " + std::string(listener.kind->name) + " " + listener.address + ": " + decoder.message());
    s->decoder = std::move(*decoder);
    s->subscribers = s->decoder->serves_subscribers();
    s->index = s->subscribers ? subscribers++ : sources++;
    sockets.push_back(std::move(s));
  }
  return sockets;
}

void WarnIfOpen(const std::vector<std::unique_ptr<ListeningSocket>>& sockets, const ServerConfig& config, FILE* log) {
  for (const auto& s : sockets) {
    const char* side = s->subscribers ? "subscribers" : "sources";
    const bool allowlisted = !(s->subscribers ? config.allow_subscribers : config.allow_sources).empty();
    const bool keyed = s->kind->keyed && config.key.has_value();
    if (s->local.is_loopback() || allowlisted || keyed) continue;
    std::fprintf(log,
                 "animera serve: warning: %s %s is reachable beyond this machine and any host may send to it; "
                 "limit who with `allow %s`%s (docs/server.md, Security)\n",
                 std::string(s->kind->name).c_str(), s->local.ToString().c_str(), side, s->kind->keyed ? " or a shared `key`" : "");
  }
}

}  // namespace animera::server
