// SPDX-License-Identifier: MIT
//
// The latency benchmark's path through our own protocol: a SourceFrame to a server (ours, started here,
// or a running one) and the TargetFrame that answers it, to a subscription with the target skeleton
// inline; or, with `vmc`, the frame's VMC bundles to the benchmark's socket as a destination. A round
// trip ends at the answer carrying the frame's sequence (VMC: at the bundle holding Apply).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <span>
#include <thread>
#include <vector>

#include <flatbuffers/flatbuffers.h>

#include "base/result.h"
#include "latency_bench.h"
#include "latency_client.h"
#include "math/quat.h"
#include "net/endpoint.h"
#include "net/udp_socket.h"
#include "rig/skeleton.h"
#include "server/server.h"
#include "subscriptions.h"
#include "viewer/viewer.h"
#include "viewer_page.h"

namespace animera::bench {

class ServerPath {
 public:
  ServerPath() = default;
  ServerPath(const ServerPath&) = delete;
  ServerPath& operator=(const ServerPath&) = delete;
  ~ServerPath() { Stop(); }

  // What a second server of ours adds, beside the plain one, and is measured apart: a viewer (the
  // server publishes to a pose board and the web viewer serves it to one page), or contacts on in the
  // subscription.
  enum class Extra { kNone, kViewer, kContacts };
  Status Start(const LatencyBenchOptions& options, const Skeleton& source, const Skeleton& target, Extra extra = Extra::kNone);
  void Stop();

  // The frame as sent, for the relay to send the same bytes.
  std::span<const uint8_t> frame() const;
  // One frame there and back, counted in `report` unless it is null; false when no answer came within
  // the timeout.
  bool RoundTrip(std::span<const Quat> pose, LatencyReport* report);
  size_t reply_bytes() const { return reply_bytes_; }
  // Heartbeats (and anything else the session has due), after a round trip rather than within one.
  void KeepAlive(uint64_t now_ns) { subscription_.SendDue(now_ns); }
  // A new phase starts a new output-interval series.
  void BreakJitterSeries() { last_send_ = 0; }
  // With a viewer: what it did while the server ran.
  void ReportViewer(LatencyReport& report) const;
  // With a viewer: where a browser opens its page.
  std::string viewer_url() const { return viewer_ ? viewer_->Url() : ""; }

 private:
  std::unique_ptr<server::Server> own_;
  std::thread thread_;
  std::unique_ptr<viewer::Viewer> viewer_;
  std::unique_ptr<ViewerPage> page_;  // declared after the viewer: closed before it
  std::optional<net::UdpSocket> page_sink_;  // where the page's characters are sent; nobody reads it
  net::Endpoint ingress_, subscribers_;
  bool vmc_ = false;
  Extra extra_ = Extra::kNone;
  LatencyClient client_;
  flatbuffers::FlatBufferBuilder builder_;
  std::vector<uint8_t> buffer_ = std::vector<uint8_t>(65536);
  uint64_t sequence_ = 0;
  size_t reply_bytes_ = 0;
  uint64_t last_send_ = 0, last_receive_ = 0;
  Subscriptions subscription_;  // none with VMC out
};

}  // namespace animera::bench
