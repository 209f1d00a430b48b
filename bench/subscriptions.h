// SPDX-License-Identifier: MIT
//
// The benchmarks' subscriptions, held as client::Subscriber holds its own: each one a
// client::SubscriptionSession (client/session.h) on a socket of the benchmark's, so challenges, busy
// answers (retry_after_ms), heartbeats and subscribing again run the real clients' code, while the
// benchmark keeps its sockets and its receive loops.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "base/result.h"
#include "client/session.h"
#include "net/endpoint.h"
#include "net/udp_socket.h"

namespace animera::bench {

class Subscriptions {
 public:
  struct Sent {
    uint64_t datagrams = 0, bytes = 0;
  };

  // A subscription to `server`, sent from `socket`, which must stay where it is while this holds it.
  Status Add(net::UdpSocket& socket, const net::Endpoint& server, SubscriptionRequest request,
             const client::SessionOptions& options = {});
  bool empty() const { return entries_.empty(); }

  // Until every subscription is Ok: sends what each has due and reads the answers, calling `announce`
  // at once and every 100 ms meanwhile (a subscription is Pending until its stream is announced).
  // Fails with a session's failure (refused, or no answer within its ack timeout), or at `deadline_ns`
  // naming how many were acknowledged. Datagrams other than answers that arrive meanwhile are dropped.
  Status WaitUntilActive(const std::function<void()>& announce, uint64_t deadline_ns);

  // For the benchmark's own receive loop: a datagram that arrived on the `i`-th subscription's socket
  // (a frame shows the server is there; answers go to the session).
  void OnDatagram(size_t i, std::span<const uint8_t> datagram, uint64_t now_ns) {
    entries_[i].session.OnDatagram(datagram, now_ns);
  }
  // Sends what is due at `now_ns`: Subscribes (a challenge answered, a busy server asked again,
  // subscribing again) and heartbeats.
  Sent SendDue(uint64_t now_ns);
  // The Unsubscribe of every subscription the server holds, once.
  void Unsubscribe();

 private:
  struct Entry {
    net::UdpSocket* socket;
    net::Endpoint server;
    client::SubscriptionSession session;
  };
  std::vector<Entry> entries_;
};

}  // namespace animera::bench
