// SPDX-License-Identifier: MIT
#include "throughput_bench.h"

#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <thread>

#include <flatbuffers/flatbuffers.h>

#include "base/text_reader.h"
#include "net/udp_socket.h"
#include "raw_relay.h"
#include "server_process.h"
#include "subscriptions.h"
#include "server/server.h"
#include "synthetic_rig.h"
#include "protocols/native/messages.h"

namespace animera::bench {
namespace {

using net::MonotonicNowNs;

// Pins the calling thread to one CPU when the machine has more than one.
void PinTo(int cpu) {
  if (std::thread::hardware_concurrency() < 2) return;
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  pthread_setaffinity_np(pthread_self(), sizeof set, &set);
}

void SleepUntil(uint64_t deadline_ns) {
  const timespec t{static_cast<time_t>(deadline_ns / 1'000'000'000), static_cast<long>(deadline_ns % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, nullptr) != 0) {
  }
}

Result<net::UdpSocket> OpenSocket() {
  net::SocketOptions options;
  options.kernel_timestamps = false;
  options.receive_buffer_bytes = 8 << 20;
  options.send_buffer_bytes = 8 << 20;
  return net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0), options);
}

// The receiving side: one socket per subscriber, counted by a thread on the load generator's CPU, which
// also keeps the subscriptions alive.
class Receivers {
 public:
  Status Open(size_t count) {
    for (size_t i = 0; i < count; ++i) {
      Result<net::UdpSocket> s = OpenSocket();
      if (!s) return s.error();
      sockets_.push_back(std::move(*s));
    }
    return Ok{};
  }
  void Start(int cpu) {
    thread_ = std::thread([this, cpu] {
      PinTo(cpu);
      net::ReceiveBatch batch(64, 4096);
      std::vector<pollfd> fds;
      for (auto& s : sockets_) fds.push_back({s.fd(), POLLIN, 0});
      while (!stop_.load(std::memory_order_relaxed)) {
        subscriptions_.SendDue(MonotonicNowNs());
        if (poll(fds.data(), fds.size(), 20) <= 0) continue;
        for (size_t i = 0; i < fds.size(); ++i) {
          if (!(fds[i].revents & POLLIN)) continue;
          int n;
          while ((n = sockets_[i].Receive(batch)) > 0) {
            received_.fetch_add(static_cast<uint64_t>(n), std::memory_order_relaxed);
            last_bytes_.store(batch[0].bytes.size(), std::memory_order_relaxed);
            if (subscriptions_.empty()) continue;
            for (const net::ReceivedDatagram& d : batch.datagrams()) subscriptions_.OnDatagram(i, d.bytes, d.receive_time_ns);
          }
        }
      }
    });
  }
  void Stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    subscriptions_.Unsubscribe();
  }
  ~Receivers() { Stop(); }
  uint64_t received() const { return received_.load(std::memory_order_relaxed); }
  size_t last_bytes() const { return last_bytes_.load(std::memory_order_relaxed); }  // of a datagram received
  std::vector<net::UdpSocket>& sockets() { return sockets_; }
  // Subscription i is on socket i; once Start is called, only the receiving thread touches them.
  Subscriptions& subscriptions() { return subscriptions_; }

 private:
  std::vector<net::UdpSocket> sockets_;
  Subscriptions subscriptions_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> received_{0};
  std::atomic<size_t> last_bytes_{0};
  std::thread thread_;
};

// Offered load: frames for `streams` streams, sent round-robin with increasing sequence numbers, in
// sendmmsg batches paced to `rate` frames per second in all. Each stream has a batch's worth of
// prebuilt frames, so no frame is rewritten before the batch holding it has gone.
class Sender {
 public:
  static constexpr size_t kBatch = 32;

  Status Open(const SyntheticPair& pair, size_t streams) {
    Result<net::UdpSocket> s = OpenSocket();
    if (!s) return s.error();
    socket_ = std::move(*s);
    std::vector<Quat> pose(pair.source.size(), kIdentityQuat);
    flatbuffers::FlatBufferBuilder b;
    frames_.resize(streams);
    for (size_t i = 0; i < streams; ++i) {
      native::BuildSourceFrame(b, {"stream" + std::to_string(i), 1, 1, 1, 1, Vec3(0, 90, 0)}, pose);
      const std::span<const uint8_t> frame = native::Bytes(b);
      frames_[i].assign(kBatch, std::vector<uint8_t>(frame.begin(), frame.end()));
    }
    sequences_.assign(streams, 1);
    return Ok{};
  }
  net::UdpSocket& socket() { return socket_; }

  // Sends for `seconds` at `rate` frames per second; returns the frames the kernel took.
  uint64_t Run(const net::Endpoint& to, double rate, double seconds) {
    net::SendBatch batch(kBatch);
    // Evenly spaced single frames while the clock can pace them (about 20 kHz); batches above that.
    const size_t burst = static_cast<size_t>(std::clamp(std::ceil(rate / 20000.0), 1.0, static_cast<double>(kBatch)));
    const uint64_t total = static_cast<uint64_t>(rate * seconds);
    const double ns_per_frame = 1e9 / rate;
    const uint64_t start = MonotonicNowNs();
    uint64_t offered = 0, sent = 0;
    size_t stream = 0;
    while (offered < total) {
      SleepUntil(start + static_cast<uint64_t>(static_cast<double>(offered) * ns_per_frame));
      batch.Clear();
      const size_t n = static_cast<size_t>(std::min<uint64_t>(burst, total - offered));
      for (size_t k = 0; k < n; ++k) {
        std::vector<uint8_t>& f = frames_[stream][k];
        auto* frame = flatbuffers::GetMutableRoot<fb::SourceFrame>(f.data());
        frame->mutate_sequence(++sequences_[stream]);
        frame->mutate_send_time_ns(MonotonicNowNs());
        batch.Add(f, to);
        stream = (stream + 1) % frames_.size();
      }
      offered += n;
      sent += socket_.Send(batch).sent;
    }
    return sent;
  }

 private:
  net::UdpSocket socket_;
  std::vector<std::vector<std::vector<uint8_t>>> frames_;  // [stream][slot]
  std::vector<uint64_t> sequences_;
};

// What one load step measured.
struct Step {
  double offered = 0, delivered = 0, loss = 0;
};

// A system under test: something that takes frames on `ingress()` and delivers them to receivers.
struct Target {
  virtual ~Target() = default;
  virtual net::Endpoint ingress() const = 0;
};

// Capacity is what is measured here, not the defences against load: every subscriber comes from this
// one host, 256 of them at 16 x 16, each with an output of its own (150 joints), so the per-host limits
// and the output budget are raised past that.
constexpr const char* kCapacitySettings =
    "max_subscriptions_per_address 1024\n"
    "subscribe_requests_per_second 100000\n"
    "max_builds_per_host 1024\n"
    "max_output_joints 1000000\n";

class ServerTarget : public Target {
 public:
  Status Start(int cpu) {
    Result<server::ServerConfig> settings = server::ParseServerConfig(kCapacitySettings, "the throughput benchmark's settings");
    if (!settings) return settings.error();
    server::ServerConfig config = std::move(*settings);
    config.listeners = server::ServerConfig::EphemeralListeners();
    config.stats_interval_ms = 3'600'000;
    config.publish_every_frame = true;  // capacity: every frame retargeted and sent, none skipped
    server::ServeOptions serve;
    serve.handle_signals = false;
    serve.summary = false;
    Result<std::unique_ptr<server::Server>> s = server::Server::Start(std::move(config), serve);
    if (!s) return s.error();
    server_ = std::move(*s);
    thread_ = std::thread([this, cpu] {
      PinTo(cpu);
      server_->Run();
    });
    return Ok{};
  }
  ~ServerTarget() override {
    if (server_) {
      server_->Stop();
      thread_.join();
    }
  }
  net::Endpoint ingress() const override { return server_->Bound("ingress")[0]; }
  net::Endpoint subscribers() const { return server_->Bound("subscribers")[0]; }

 private:
  std::unique_ptr<server::Server> server_;
  std::thread thread_;
};

// Announces every stream and subscribes each receiver socket to its stream with its own target
// skeleton (different joint axes each, so every subscriber has its own retarget), or, `identical`,
// all with the same one (one shared output).
Status Subscribe(const SyntheticPair& pair, size_t streams, size_t per_stream, Sender& sender, Receivers& receivers,
                 const net::Endpoint& ingress, const net::Endpoint& subscribers, bool identical = false) {
  flatbuffers::FlatBufferBuilder b;
  std::vector<std::vector<uint8_t>> announcements;
  for (size_t i = 0; i < streams; ++i) {
    native::BuildSkeletonAnnouncement(b, "stream" + std::to_string(i), 1, pair.source);
    const std::span<const uint8_t> bytes = native::Bytes(b);
    announcements.emplace_back(bytes.begin(), bytes.end());
  }
  // Every subscription is a rig build on the server: allow for many, and for slow (sanitizer) builds. A
  // server process that is still starting, or a datagram lost to a full buffer, only delays the run:
  // each Subscribe goes again every half second until answered.
  const size_t count = streams * per_stream;
  client::SessionOptions options;
  options.ack_timeout_ns = 5'000'000'000ull + 50'000'000ull * count;
  options.attempts = static_cast<int>(options.ack_timeout_ns / 500'000'000ull);
  for (size_t i = 0; i < count; ++i) {
    SubscriptionRequest request;
    request.stream = "stream" + std::to_string(i / per_stream);
    request.target = i == 0 || identical ? pair.target : MakeSyntheticTarget(pair.parents, static_cast<uint32_t>(1000 + i));
    if (Status s = receivers.subscriptions().Add(receivers.sockets()[i], subscribers, std::move(request), options); !s) return s;
  }
  return receivers.subscriptions().WaitUntilActive(
      [&] {
        for (const auto& a : announcements) sender.socket().SendTo(a, ingress);
      },
      MonotonicNowNs() + options.ack_timeout_ns);
}

constexpr double kLowestRate = 100;  // frames per second, all streams: below this, nothing is sustained

// Offers rising rates until the loss passes the limit (falling ones first while the starting rate
// already loses frames), then narrows the edge; returns the curve and the highest rate sustained.
ThroughputCase Sweep(const std::string& name, size_t streams, size_t subscribers, Sender& sender, Receivers& receivers,
                     const net::Endpoint& ingress, const ThroughputBenchOptions& options) {
  ThroughputCase c;
  c.name = name;
  c.streams = streams;
  c.subscribers = subscribers;
  // One step: the offered rate actually achieved (the generator may fall short), what arrived, and
  // the share lost; it passes when the loss stayed under the limit.
  auto step = [&](double rate) {
    const uint64_t before = receivers.received();
    const uint64_t start = MonotonicNowNs();
    const uint64_t sent = sender.Run(ingress, rate, options.step_seconds);
    const double send_seconds = static_cast<double>(MonotonicNowNs() - start) * 1e-9;
    std::this_thread::sleep_for(std::chrono::milliseconds(30));  // in flight
    const uint64_t got = receivers.received() - before;
    const double expected = static_cast<double>(sent) * static_cast<double>(subscribers) / static_cast<double>(streams);
    RatePoint p{static_cast<double>(sent) / send_seconds, static_cast<double>(got) / send_seconds,
                expected > 0 ? std::max(0.0, 1.0 - static_cast<double>(got) / expected) : 1.0};
    c.curve.push_back(p);
    return p.loss < options.loss_limit;
  };
  double good = 0, bad = 0;
  for (double rate = options.quick ? 5000 : 10000; rate < 5e6 && rate >= kLowestRate;) {
    if (!step(rate)) {
      bad = rate;
      if (good > 0) break;
      rate /= 4;  // the first rate already lost frames (a wide fan-out, a loaded machine): look below it
      continue;
    }
    good = std::max(good, c.curve.back().offered);
    // Short of the asked rate with nothing lost: the generator offered all it could. A short step that
    // lost frames says nothing about the generator, and the edge search below goes on.
    if (c.curve.back().offered < 0.97 * rate) {
      c.generator_limited = true;
      break;
    }
    if (bad > 0) break;  // passed below a rate that failed: the edge lies between them
    rate *= options.quick ? 4 : 1.6;
  }
  for (int i = 0; i < (options.quick ? 1 : 4) && good > 0 && bad > 0 && !c.generator_limited; ++i) {
    const double mid = (good + bad) / 2;
    if (step(mid)) {
      good = std::max(good, c.curve.back().offered);
    } else {
      bad = mid;
    }
  }
  c.sustained = good;
  std::sort(c.curve.begin(), c.curve.end(), [](const RatePoint& a, const RatePoint& b) { return a.offered < b.offered; });
  return c;
}

}  // namespace

Result<ThroughputReport> RunThroughputBench(const ThroughputBenchOptions& options) {
  ThroughputReport report;
  report.options = options;
  const SyntheticPair pair = MakeSyntheticPair(options.joints, 150, false);
  const int server_cpu = 0, load_cpu = std::thread::hardware_concurrency() > 1 ? 1 : 0;

  // The relay answers with as many bytes as the server did: the size of the TargetFrames the server
  // cases received (measured, so it follows the protocol), before any server case ran an estimate.
  size_t reply_bytes = 64 + 16 * options.joints + 48;
  auto server_case = [&](const std::string& name, size_t streams, size_t per_stream, bool identical = false) -> Result<ThroughputCase> {
    ServerTarget target;
    if (Status s = target.Start(server_cpu); !s) return s.error();
    Sender sender;
    if (Status s = sender.Open(pair, streams); !s) return s.error();
    Receivers receivers;
    if (Status s = receivers.Open(streams * per_stream); !s) return s.error();
    if (Status s = Subscribe(pair, streams, per_stream, sender, receivers, target.ingress(), target.subscribers(), identical); !s) {
      return s.error();
    }
    receivers.Start(load_cpu);
    PinTo(load_cpu);
    ThroughputCase c = Sweep(name, streams, streams * per_stream, sender, receivers, target.ingress(), options);
    if (receivers.last_bytes() > 0) reply_bytes = receivers.last_bytes();
    return c;
  };
  auto raw_case = [&](const std::string& name, size_t fan_out) -> Result<ThroughputCase> {
    Receivers receivers;
    if (Status s = receivers.Open(fan_out); !s) return s.error();
    std::vector<net::Endpoint> destinations;
    for (auto& s : receivers.sockets()) destinations.push_back(s.LocalEndpoint());
    Result<std::unique_ptr<RawRelay>> relay = RawRelay::Start(RelayMode::kBatched, reply_bytes, destinations, server_cpu);
    if (!relay) return relay.error();
    Sender sender;
    if (Status s = sender.Open(pair, 1); !s) return s.error();
    receivers.Start(load_cpu);
    PinTo(load_cpu);
    return Sweep(name, 1, fan_out, sender, receivers, (*relay)->endpoint(), options);
  };

  // Distinct fan-outs first, then identical ones, each server case followed by the raw relay at its fan-out.
  std::vector<std::pair<size_t, bool>> fan_outs;
  for (size_t f : options.fan_outs) fan_outs.emplace_back(f, false);
  for (size_t f : options.identical_fan_outs) fan_outs.emplace_back(f, true);
  for (const auto& [fan_out, identical] : fan_outs) {
    for (bool raw : {false, true}) {
      const std::string name = std::string(raw ? "raw" : "server") + " 1 stream x " + std::to_string(fan_out) +
                               (identical && !raw ? " identical" : "");
      Result<ThroughputCase> c = raw ? raw_case(name, fan_out) : server_case(name, 1, fan_out, identical);
      if (!c) return c.error();
      report.cases.push_back(std::move(*c));
    }
    const ThroughputCase& server = report.cases[report.cases.size() - 2];
    const ThroughputCase& raw = report.cases.back();
    ThroughputRatio ratio;
    ratio.subscribers = fan_out;
    ratio.identical = identical;
    ratio.server_over_raw = raw.sustained > 0 ? server.sustained / raw.sustained : 0;
    if (server.generator_limited && raw.generator_limited) ratio.bound = RatioBound::kUnknown;
    else if (server.generator_limited) ratio.bound = RatioBound::kAtLeast;
    else if (raw.generator_limited) ratio.bound = RatioBound::kAtMost;
    report.ratios.push_back(ratio);
  }
  for (size_t streams : options.stream_counts) {
    if (streams == 1) continue;  // measured above
    Result<ThroughputCase> c = server_case("server " + std::to_string(streams) + " streams x 1", streams, 1);
    if (!c) return c.error();
    report.cases.push_back(std::move(*c));
  }
  Result<uint64_t> rss = MeasureServerPeakRss(report.rss_streams, report.rss_subscribers, options.joints,
                                              options.quick ? 100 : 250, options.quick ? 0.5 : 2.0);
  if (!rss) return rss.error();
  report.peak_rss_bytes = *rss;
  return report;
}


Result<RatePoint> OfferLoad(const net::Endpoint& ingress, const net::Endpoint& subscribers, size_t streams, size_t per_stream,
                            size_t joints, double rate, double seconds, bool identical) {
  const SyntheticPair pair = MakeSyntheticPair(joints, 150, false);
  Sender sender;
  Receivers receivers;
  if (Status s = sender.Open(pair, streams); !s) return s.error();
  if (Status s = receivers.Open(streams * per_stream); !s) return s.error();
  if (Status s = Subscribe(pair, streams, per_stream, sender, receivers, ingress, subscribers, identical); !s) return s.error();
  receivers.Start(std::thread::hardware_concurrency() > 1 ? 1 : 0);
  const uint64_t start = MonotonicNowNs();
  const uint64_t sent = sender.Run(ingress, rate, seconds);
  const double send_seconds = static_cast<double>(MonotonicNowNs() - start) * 1e-9;
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const double expected = static_cast<double>(sent) * static_cast<double>(per_stream);
  const double got = static_cast<double>(receivers.received());
  receivers.Stop();
  return RatePoint{static_cast<double>(sent) / send_seconds, got / send_seconds, expected > 0 ? std::max(0.0, 1.0 - got / expected) : 1.0};
}

Result<uint64_t> MeasureServerPeakRss(size_t streams, size_t per_stream, size_t joints, double rate_per_stream, double seconds) {
  // The server as its own process, so its resident memory is its own.
  Result<ServerProcess> server = ServerProcess::StartWithSettings(kCapacitySettings);
  if (!server) return server.error();
  Result<RatePoint> load = OfferLoad(server->ingress(), server->subscribers(), streams, per_stream, joints,
                                     rate_per_stream * static_cast<double>(streams), seconds);
  if (!load) return load.error();
  return server->PeakRss();
}

}  // namespace animera::bench
