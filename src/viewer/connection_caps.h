// SPDX-License-Identifier: MIT
//
// How many connections the viewer holds: at most `total`, and at most `per_host` from one address, so
// one host opening connections it never finishes cannot take the slots page loads from elsewhere
// need. Touched only on the viewer's thread: libwebsockets asks Admit before it adopts a connection,
// and reports each adopted connection's life by an opaque handle (its wsi).
#pragma once

#include <cstdint>
#include <unordered_map>

#include "net/endpoint.h"

namespace animera::viewer {

class ConnectionCaps {
 public:
  ConnectionCaps(uint32_t total, uint32_t per_host) : total_(total), per_host_(per_host) {}

  // Whether a connection from `peer` may be adopted now (its port is ignored).
  bool Admit(const net::Endpoint& peer) const;
  void Opened(const void* handle, const net::Endpoint& peer);
  void Closed(const void* handle);  // a handle never opened is ignored

  uint32_t open() const { return static_cast<uint32_t>(hosts_of_.size()); }
  uint32_t open_from(const net::Endpoint& peer) const;

 private:
  uint32_t total_, per_host_;
  std::unordered_map<const void*, net::Endpoint> hosts_of_;  // per open connection, its host (port 0)
  std::unordered_map<net::Endpoint, uint32_t> open_per_host_;
};

}  // namespace animera::viewer
