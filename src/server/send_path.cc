// SPDX-License-Identifier: MIT
#include "server/send_path.h"

namespace animera::server {

SendPath::SendPath(std::vector<net::UdpSocket*> subscribers, const std::optional<SharedKey>& key)
    : key_(key), senders_(std::move(subscribers)) {}

Result<std::unique_ptr<SendPath>> SendPath::Open(std::vector<net::UdpSocket*> subscribers, const std::optional<SharedKey>& key,
                                                 size_t capacity) {
  std::unique_ptr<SendPath> path(new SendPath(std::move(subscribers), key));
  net::SocketOptions send_only;
  send_only.send_buffer_bytes = 4 << 20;
  send_only.receive_buffer_bytes = 4096;  // nothing is read from it
  send_only.kernel_timestamps = false;
  Result<net::UdpSocket> v4 = net::UdpSocket::Bind(net::Endpoint::AnyV4(0), send_only);
  if (!v4) return MakeError("destination socket: " + v4.message());
  path->destination_v4_ = std::move(*v4);
  path->senders_.push_back(&path->destination_v4_);
  Result<net::UdpSocket> v6 = net::UdpSocket::Bind(net::Endpoint::AnyV6(0), send_only);
  if (v6) path->destination_v6_ = std::move(*v6);
  path->senders_.push_back(v6 ? &path->destination_v6_ : nullptr);
  for (size_t i = 0; i < path->senders_.size(); ++i) {
    path->batches_.emplace_back(256);
    path->index_.emplace_back().reserve(256);
  }
  path->tags_.reserve(capacity);
  return path;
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
  const size_t destinations = senders_.size() - 2;  // the first destination socket
  for (size_t i = 0; i < out.size(); ++i) {
    size_t sender = out[i].socket < destinations ? out[i].socket : 0;  // IPv4 clients of an IPv6 socket are fine
    if (out[i].socket == engine::kDestinationSocket) sender = destinations + (out[i].to->is_v6() ? 1 : 0);
    if (senders_[sender] == nullptr) continue;  // no IPv6 on this machine: counted as not sent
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
