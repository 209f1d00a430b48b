// SPDX-License-Identifier: MIT
#include "server/send_path.h"

#include <algorithm>

namespace animera::server {

namespace {

constexpr size_t kBatch = 256;

// The address the kernel sends to `to` from (what a connected socket is bound to), port 0.
Result<net::Endpoint> SourceAddressFor(const net::Endpoint& to) {
  Result<net::UdpSocket> probe = net::UdpSocket::Bind(net::Endpoint::Any(to.family(), 0));
  if (!probe) return probe.error();
  if (Status s = probe->Connect(to); !s) return s.error();
  return probe->LocalEndpoint().WithPort(0);
}

// A multicast group's socket: bound where the kernel sends the group's datagrams from (out of the
// group's interface when it names one), with its TTL; one per group, since the socket carries them.
Result<net::UdpSocket> OpenGroupSocket(const net::Endpoint& address, const MulticastGroup& group, const net::SocketOptions& options) {
  unsigned interface_index = 0;
  if (!group.interface.empty()) {
    Result<unsigned> index = net::InterfaceIndex(group.interface);
    if (!index) return index.error();
    interface_index = *index;
  }
  const int family = address.family();
  Result<net::UdpSocket> probe = net::UdpSocket::Bind(net::Endpoint::Any(family, 0));
  if (!probe) return probe.error();
  if (Status s = probe->SetMulticastSending(family, group.ttl, interface_index); !s) return s.error();
  if (Status s = probe->Connect(address); !s) return MakeError("no route (" + s.message() + ")");
  Result<net::UdpSocket> socket = net::UdpSocket::Bind(probe->LocalEndpoint().WithPort(0), options);
  if (!socket) return socket.error();
  if (Status s = socket->SetMulticastSending(family, group.ttl, interface_index); !s) return s.error();
  return socket;
}

}  // namespace

SendPath::SendPath(std::vector<net::UdpSocket*> subscribers, const std::optional<SharedKey>& key)
    : key_(key), subscriber_count_(subscribers.size()), senders_(std::move(subscribers)) {}

Result<std::unique_ptr<SendPath>> SendPath::Open(std::vector<net::UdpSocket*> subscribers, const std::optional<SharedKey>& key,
                                                 size_t capacity) {
  std::unique_ptr<SendPath> path(new SendPath(std::move(subscribers), key));
  for (size_t i = 0; i < path->senders_.size(); ++i) {
    path->batches_.emplace_back(kBatch);
    path->index_.emplace_back().reserve(kBatch);
  }
  path->tags_.reserve(capacity);
  return path;
}

std::vector<std::string> SendPath::Aim(std::span<const engine::Destination> destinations, std::span<const MulticastGroup> groups,
                                       std::span<const DestinationSink> sinks) {
  net::SocketOptions send_only;
  send_only.send_buffer_bytes = 4 << 20;
  send_only.receive_buffer_bytes = 4096;  // nothing is read from it
  send_only.kernel_timestamps = false;
  std::vector<std::unique_ptr<net::UdpSocket>> sockets;
  std::vector<Route> routes;
  std::vector<std::string> unreachable;
  AimSinks(sinks, unreachable);
  for (const engine::Destination& d : destinations) {
    if (d.format->open_sink != nullptr) continue;
    const net::Endpoint host = d.address.WithPort(0);
    if (std::any_of(routes.begin(), routes.end(), [&](const Route& r) { return r.host == host; })) continue;
    if (d.address.is_multicast()) {
      const auto given = std::find_if(groups.begin(), groups.end(), [&](const MulticastGroup& g) { return g.address.SameHost(host); });
      Result<net::UdpSocket> opened = OpenGroupSocket(d.address, given != groups.end() ? *given : MulticastGroup{}, send_only);
      if (!opened) {
        unreachable.push_back("destination " + d.address.ToString() + ": " + opened.message() + "; its frames are not sent");
        continue;
      }
      sockets.push_back(std::make_unique<net::UdpSocket>(std::move(*opened)));
      routes.push_back({host, subscriber_count_ + sockets.size() - 1});
      continue;
    }
    Result<net::Endpoint> local = SourceAddressFor(d.address);
    if (!local) {
      unreachable.push_back("destination " + d.address.ToString() + ": no route (" + local.message() + "); its frames are not sent");
      continue;
    }
    const auto bound_there = [&](const std::unique_ptr<net::UdpSocket>& s) { return s->LocalEndpoint().WithPort(0) == *local; };
    auto socket = std::find_if(sockets.begin(), sockets.end(), bound_there);
    if (socket == sockets.end()) {
      // One already open keeps its port: a receiver that filters by sender sees no change on reload.
      auto kept = std::find_if(destination_sockets_.begin(), destination_sockets_.end(),
                               [&](const std::unique_ptr<net::UdpSocket>& s) { return s && bound_there(s); });
      if (kept != destination_sockets_.end()) {
        sockets.push_back(std::move(*kept));
      } else {
        Result<net::UdpSocket> opened = net::UdpSocket::Bind(*local, send_only);
        if (!opened) {
          unreachable.push_back("destination " + d.address.ToString() + ": " + opened.message() + "; its frames are not sent");
          continue;
        }
        sockets.push_back(std::make_unique<net::UdpSocket>(std::move(*opened)));
      }
      socket = sockets.end() - 1;
    }
    routes.push_back({host, subscriber_count_ + static_cast<size_t>(socket - sockets.begin())});
  }
  destination_sockets_ = std::move(sockets);
  routes_ = std::move(routes);
  last_route_ = 0;
  senders_.resize(subscriber_count_);
  for (const auto& s : destination_sockets_) senders_.push_back(s.get());
  batches_.erase(batches_.begin() + static_cast<std::ptrdiff_t>(subscriber_count_), batches_.end());
  index_.resize(subscriber_count_);
  for (size_t i = subscriber_count_; i < senders_.size(); ++i) {
    batches_.emplace_back(kBatch);
    index_.emplace_back().reserve(kBatch);
  }
  return unreachable;
}

void SendPath::AimSinks(std::span<const DestinationSink> wanted, std::vector<std::string>& unopened) {
  std::vector<SinkRoute> sinks;
  for (const DestinationSink& s : wanted) {
    // One kept open is not discovered again: its readers see no gap on reload.
    auto kept = std::find_if(sinks_.begin(), sinks_.end(), [&](const SinkRoute& r) { return r.sink && r.route == s; });
    if (kept != sinks_.end()) {
      sinks.push_back(std::move(*kept));
      continue;
    }
    Result<std::unique_ptr<FrameSink>> opened = s.format->open_sink(s.setup);
    if (!opened) {
      unopened.push_back("destination " + std::string(s.format->name) + " topic " + s.setup.topic + ": " + opened.message() + "; its frames are not sent");
      continue;
    }
    sinks.push_back({s, std::move(*opened)});
  }
  sinks_ = std::move(sinks);
}

FrameSink* SendPath::SinkFor(const net::Endpoint& address) const {
  for (const SinkRoute& r : sinks_) {
    if (r.route.address == address) return r.sink.get();
  }
  return nullptr;
}

std::vector<std::string> SendPath::SinkSummaries() const {
  std::vector<std::string> lines;
  for (const SinkRoute& r : sinks_) {
    if (std::string line = r.sink->Summary(); !line.empty()) lines.push_back(std::move(line));
  }
  return lines;
}

size_t SendPath::SenderFor(const net::Endpoint& destination) {
  // A handful of destinations, and an output's frame goes to its addresses in a row: the last route
  // found is tried first.
  if (last_route_ < routes_.size() && routes_[last_route_].host.SameHost(destination)) return routes_[last_route_].sender;
  for (size_t k = 0; k < routes_.size(); ++k) {
    if (routes_[k].host.SameHost(destination)) return routes_[last_route_ = k].sender;
  }
  return senders_.size();  // no route: not sent
}

uint64_t SendPath::Now() { return net::MonotonicNowNs(); }

void SendPath::Flush(size_t sender, std::span<char> sent) {
  net::SendBatch& batch = batches_[sender];
  senders_[sender]->Send(batch);
  // Credited datagram by datagram: one refused in the middle does not stop the ones after it.
  for (size_t k = 0; k < batch.size(); ++k) sent[index_[sender][k]] = batch.sent(k) ? 1 : 0;
  batch.Clear();
  index_[sender].clear();
}

void SendPath::Transmit(std::span<const engine::Outbound> out, std::span<char> sent) {
  const bool tagging = key_.has_value();
  if (tagging) {
    // The send times are stamped by now, so the tag covers the bytes that leave. An output's frame goes
    // to each of its addresses in a row: its tag is computed once.
    tags_.resize(out.size());
    for (size_t i = 0; i < out.size(); ++i) {
      if (!out[i].keyed) continue;
      const bool same = i > 0 && out[i - 1].keyed && out[i - 1].bytes.data() == out[i].bytes.data() &&
                        out[i - 1].bytes.size() == out[i].bytes.size();
      tags_[i] = same ? tags_[i - 1] : key_->TagOf(out[i].bytes);
    }
  }
  for (size_t i = 0; i < out.size(); ++i) {
    size_t sender = out[i].socket < subscriber_count_ ? out[i].socket : 0;  // IPv4 clients of an IPv6 socket are fine
    if (out[i].socket == engine::kDestinationSocket) {
      if (!sinks_.empty()) {
        if (FrameSink* sink = SinkFor(*out[i].to)) {
          sent[i] = sink->Offer(out[i].bytes) ? 1 : 0;
          continue;
        }
      }
      sender = SenderFor(*out[i].to);
    }
    if (sender >= senders_.size()) continue;  // no route to it: counted as not sent
    const std::span<const uint8_t> tag = tagging && out[i].keyed ? std::span<const uint8_t>(tags_[i]) : std::span<const uint8_t>();
    if (!batches_[sender].Add(out[i].bytes, *out[i].to, tag)) {
      Flush(sender, sent);  // batch full: send what we have and start again
      batches_[sender].Add(out[i].bytes, *out[i].to, tag);
    }
    index_[sender].push_back(i);
  }
  for (size_t sender = 0; sender < batches_.size(); ++sender) {
    if (batches_[sender].size() != 0) Flush(sender, sent);
  }
}

}  // namespace animera::server
