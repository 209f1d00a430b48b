// SPDX-License-Identifier: MIT
#include "subscriptions.h"

#include <poll.h>

#include <algorithm>
#include <string>
#include <utility>

namespace animera::bench {

using State = client::SubscriptionSession::State;

Status Subscriptions::Add(net::UdpSocket& socket, const net::Endpoint& server, SubscriptionRequest request,
                          const client::SessionOptions& options) {
  const std::string where = "benchmark subscription to stream '" + request.stream + "' at " + server.ToString();
  Result<client::SubscriptionSession> session =
      client::SubscriptionSession::Create(std::move(request), where, options, net::MonotonicNowNs());
  if (!session) return session.error();
  entries_.push_back({&socket, server, std::move(*session)});
  return Ok{};
}

Status Subscriptions::WaitUntilActive(const std::function<void()>& announce, uint64_t deadline_ns) {
  constexpr uint64_t kAnnounceEveryNs = 100'000'000;
  net::ReceiveBatch batch(8);
  std::vector<pollfd> fds;
  for (const Entry& e : entries_) fds.push_back({e.socket->fd(), POLLIN, 0});
  uint64_t next_announce = 0;
  for (;;) {
    const uint64_t now = net::MonotonicNowNs();
    if (now >= next_announce) {
      announce();
      next_announce = now + kAnnounceEveryNs;
    }
    SendDue(now);
    size_t active = 0;
    uint64_t wake = std::min(deadline_ns, next_announce);
    for (const Entry& e : entries_) {
      if (e.session.state() == State::kFailed) return MakeError(e.session.failure());
      active += e.session.state() == State::kActive;
      wake = std::min(wake, e.session.next_wake_ns());
    }
    if (active == entries_.size()) return Ok{};
    if (now >= deadline_ns) {
      return MakeError("only " + std::to_string(active) + " of " + std::to_string(entries_.size()) + " subscriptions to " +
                       entries_[0].server.ToString() + " acknowledged in time");
    }
    const int timeout_ms = wake > now ? static_cast<int>((wake - now + 999'999) / 1'000'000) : 0;
    if (::poll(fds.data(), fds.size(), timeout_ms) <= 0) continue;
    for (size_t i = 0; i < fds.size(); ++i) {
      if (fds[i].revents == 0) continue;
      while (entries_[i].socket->Receive(batch) > 0) {
        for (const net::ReceivedDatagram& d : batch.datagrams()) OnDatagram(i, d.bytes, d.receive_time_ns);
      }
    }
  }
}

Subscriptions::Sent Subscriptions::SendDue(uint64_t now_ns) {
  Sent sent;
  for (Entry& e : entries_) {
    for (;;) {
      const client::SubscriptionSession::Outgoing out = e.session.Next(now_ns);
      if (out.bytes.empty()) break;
      if (e.socket->SendTo(out.bytes, e.server) >= 0) {
        ++sent.datagrams;
        sent.bytes += out.bytes.size();
      }
    }
  }
  return sent;
}

void Subscriptions::Unsubscribe() {
  for (Entry& e : entries_) {
    if (const std::span<const uint8_t> bye = e.session.Unsubscribe(); !bye.empty()) e.socket->SendTo(bye, e.server);
  }
}

}  // namespace animera::bench
