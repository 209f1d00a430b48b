// SPDX-License-Identifier: MIT
#include "viewer/connection_caps.h"

namespace animera::viewer {

bool ConnectionCaps::Admit(const net::Endpoint& peer) const {
  return open() < total_ && open_from(peer) < per_host_;
}

uint32_t ConnectionCaps::open_from(const net::Endpoint& peer) const {
  const auto it = open_per_host_.find(peer.WithPort(0));
  return it == open_per_host_.end() ? 0 : it->second;
}

void ConnectionCaps::Opened(const void* handle, const net::Endpoint& peer) {
  const net::Endpoint host = peer.WithPort(0);
  if (!hosts_of_.emplace(handle, host).second) return;
  ++open_per_host_[host];
}

void ConnectionCaps::Closed(const void* handle) {
  const auto it = hosts_of_.find(handle);
  if (it == hosts_of_.end()) return;
  const auto count = open_per_host_.find(it->second);
  if (--count->second == 0) open_per_host_.erase(count);
  hosts_of_.erase(it);
}

}  // namespace animera::viewer
