// SPDX-License-Identifier: MIT
#include "dds_path.h"

#include <unistd.h>

#include <chrono>

#include "latency_client.h"
#include "net/udp_socket.h"
#include "protocols/registry/output_formats.h"

namespace animera::bench {
namespace {

using net::MonotonicNowNs;

constexpr const char* kStream = "latency";
constexpr const char* kCharacter = "bench_target";

}  // namespace

Status DdsPath::Start(const Skeleton& source, const Skeleton& target) {
  // A topic of the benchmark's own per process, so two runs on one machine never read each other.
  const std::string topic = "animera_bench_" + std::to_string(::getpid());
  server::ServerConfig config = server::DefaultServerConfig();
  config.listeners = server::ServerConfig::EphemeralListeners();
  config.stats_interval_ms = 3'600'000;
  config.characters[kCharacter] = std::make_shared<const Skeleton>(target);
  engine::Destination d;
  d.address = engine::SinkAddress(1);
  d.stream = kStream;
  d.character = kCharacter;
  d.format = FindOutputFormat("dds").value();
  config.sinks.push_back({d.address, d.format, SinkSetup{topic, kCharacter}});
  config.destinations.push_back(std::move(d));
  server::ServeOptions serve;
  serve.handle_signals = false;
  serve.summary = false;
  Result<client::DdsReader> reader = client::DdsReader::Open({topic});
  if (!reader) return reader.error();
  reader_ = std::make_unique<client::DdsReader>(std::move(*reader));
  Result<std::unique_ptr<server::Server>> started = server::Server::Start(std::move(config), serve);
  if (!started) return started.error();
  own_ = std::move(*started);
  thread_ = std::thread([this] { own_->Run(); });
  Result<client::Sender> sender = client::Sender::Open(own_->Bound("ingress")[0], kStream);
  if (!sender) return sender.error();
  sender_ = std::make_unique<client::Sender>(std::move(*sender));
  // Discovery, and the retarget's build: frames until one comes back.
  const std::vector<Quat> rest(source.size(), kIdentityQuat);
  for (int attempt = 0; attempt < 50; ++attempt) {
    if (Status s = sender_->Announce(source); !s) return s;
    if (RoundTrip(rest, nullptr)) return Ok{};
  }
  return MakeError("--dds: no Pose sample on topic " + topic + " within 5 s");
}

void DdsPath::Stop() {
  if (own_) {
    own_->Stop();
    thread_.join();
    own_.reset();
  }
  sender_.reset();
  reader_.reset();
}

bool DdsPath::RoundTrip(std::span<const Quat> pose, LatencyReport* report) {
  const uint64_t sent = MonotonicNowNs();
  const bool went = sender_->SendFrame(pose, Vec3(0.0f), sent).ok();
  const uint64_t sequence = sender_->sequence();
  for (uint64_t now = sent; went && now < sent + kLatencyTimeoutNs; now = MonotonicNowNs()) {
    taken_.clear();
    reader_->Take(taken_, sent + kLatencyTimeoutNs - now);
    const uint64_t received = MonotonicNowNs();
    for (const client::DdsPose& p : taken_) {
      if (p.sequence != sequence) continue;
      if (report != nullptr) {
        ++report->dds.sent;
        report->dds.round_trip.Record(received - sent);
        if (p.server_send_time_ns >= p.server_receive_time_ns) report->dds_stage.Record(p.server_send_time_ns - p.server_receive_time_ns);
        if (received >= p.server_send_time_ns) report->dds_out.Record(received - p.server_send_time_ns);
      }
      return true;
    }
  }
  if (report != nullptr) ++report->dds.sent, ++report->dds.lost;
  return false;
}

}  // namespace animera::bench
