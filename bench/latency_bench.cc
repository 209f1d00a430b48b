// SPDX-License-Identifier: MIT
#include "latency_bench.h"

#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <thread>

#include <flatbuffers/flatbuffers.h>

#include "io/formats.h"
#include "net/udp_socket.h"
#include "raw_relay.h"
#include "server/server.h"
#include "synthetic_rig.h"
#include "base/text_reader.h"
#include "subscriptions.h"
#include "svg_plot.h"
#include "protocols/native/messages.h"
#include "viewer/viewer.h"
#include "protocols/registry/output_formats.h"

namespace animera::bench {
namespace {

using net::MonotonicNowNs;

constexpr uint64_t kTimeoutNs = 100'000'000;  // a frame without an answer by then is lost

// One client socket. Blocking, with a receive timeout: one system call per answer, like the relay. Or,
// in busy-poll mode, spinning on a non-blocking socket as a latency-sensitive client would; the phases
// then keep only two spinners (client, and server or relay) on the machine at a time.
class Client {
 public:
  static Result<Client> Open(bool spin = false) {
    net::SocketOptions options;
    options.nonblocking = spin;
    options.kernel_timestamps = false;
    options.receive_buffer_bytes = 1 << 20;
    Result<net::UdpSocket> socket = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0), options);
    if (!socket) return socket.error();
    if (!spin) {
      const timeval timeout{0, 100'000};
      setsockopt(socket->fd(), SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
    }
    Client c;
    c.socket_ = std::move(*socket);
    return c;
  }
  int Send(std::span<const uint8_t> bytes, const net::Endpoint& to) { return socket_.SendTo(bytes, to); }
  net::Endpoint local() const { return socket_.LocalEndpoint(); }
  net::UdpSocket& socket() { return socket_; }
  // Receives one datagram into `buffer`: its length, or -1 past the deadline.
  ssize_t Receive(uint8_t* buffer, size_t capacity, uint64_t deadline_ns) {
    for (;;) {
      const ssize_t n = recv(socket_.fd(), buffer, capacity, 0);
      if (n >= 0) return n;
      if (MonotonicNowNs() >= deadline_ns) return -1;
    }
  }
  // Empties the socket of answers that came after their frame was given up.
  void Drain(uint8_t* buffer, size_t capacity) {
    while (recv(socket_.fd(), buffer, capacity, MSG_DONTWAIT) >= 0) {
    }
  }

 private:
  net::UdpSocket socket_;
};

// The path through the server: ours (started here) or a running one, subscribed with the target
// skeleton inline. One round trip sends a frame and waits for the answer with its sequence.
// A page of the viewer: a WebSocket connection on its own thread that takes every byte the viewer sends.
class ViewerPage {
 public:
  Status Open(const net::Endpoint& viewer) {
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    if (fd_ < 0 || connect(fd_, viewer.sockaddr_ptr(), viewer.sockaddr_length()) != 0) return MakeError("viewer page: cannot connect");
    const std::string upgrade = "GET / HTTP/1.1\r\nHost: " + viewer.ToString() +
                                "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                                "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: animera-viewer\r\n\r\n";
    if (send(fd_, upgrade.data(), upgrade.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(upgrade.size())) return MakeError("viewer page: cannot send");
    char head[512];
    const ssize_t n = recv(fd_, head, sizeof head - 1, 0);
    if (n <= 0 || std::string_view(head, static_cast<size_t>(n)).find(" 101 ") == std::string_view::npos) {
      return MakeError("viewer page: the viewer refused the WebSocket");
    }
    reader_ = std::thread([this] {
      char buffer[65536];
      for (;;) {
        const ssize_t got = recv(fd_, buffer, sizeof buffer, 0);
        if (got <= 0) return;
        bytes_.fetch_add(static_cast<uint64_t>(got), std::memory_order_relaxed);
      }
    });
    return Ok{};
  }
  ~ViewerPage() {
    if (fd_ >= 0) shutdown(fd_, SHUT_RDWR);
    if (reader_.joinable()) reader_.join();
    if (fd_ >= 0) close(fd_);
  }
  uint64_t bytes() const { return bytes_.load(std::memory_order_relaxed); }

 private:
  int fd_ = -1;
  std::thread reader_;
  std::atomic<uint64_t> bytes_{0};
};

class ServerPath {
 public:
  // `with_viewer`: the server publishes to a pose board, and the web viewer serves it to one page.
  Status Start(const LatencyBenchOptions& options, const Skeleton& source, const Skeleton& target, bool with_viewer = false) {
    with_viewer_ = with_viewer;
    vmc_ = options.vmc;
    Result<Client> client = Client::Open(options.busy_poll);
    if (!client) return client.error();
    client_ = std::move(*client);
    if (options.to && vmc_) return MakeError("--vmc measures our own server (it sends VMC to the benchmark's socket)");
    if (options.to) {
      ingress_ = *options.to;
      subscribers_ = options.to_subscribers.value_or(options.to->WithPort(static_cast<uint16_t>(options.to->port() + 1)));
    } else {
      server::ServerConfig config = server::DefaultServerConfig();
      config.listeners = server::ServerConfig::EphemeralListeners();
      config.stats_interval_ms = 3'600'000;
      if (vmc_) {
        engine::Destination vmc;
        vmc.address = client_.local();
        vmc.stream = "latency";
        vmc.character = "unity";
        vmc.format = FindOutputFormat("vmc").value();
        config.destinations.push_back(std::move(vmc));
      }
      server::ServeOptions serve;
      serve.handle_signals = false;
      serve.summary = false;
      serve.busy_poll = options.busy_poll;
      serve.pose_board = with_viewer;
      Result<std::unique_ptr<server::Server>> started = server::Server::Start(std::move(config), serve);
      if (!started) return started.error();
      own_ = std::move(*started);
      if (with_viewer) {
        viewer::ViewerOptions viewing;
        viewing.address = net::Endpoint::LoopbackV4(0);
        Result<std::unique_ptr<viewer::Viewer>> v = viewer::Viewer::Of(*own_, viewing);
        if (!v) return v.error();
        viewer_ = std::move(*v);
        page_ = std::make_unique<ViewerPage>();
        if (Status opened = page_->Open(viewer_->address()); !opened) return opened;
      }
      ingress_ = own_->Bound("ingress")[0];
      subscribers_ = own_->Bound("subscribers")[0];
      thread_ = std::thread([this] { own_->Run(); });
    }
    flatbuffers::FlatBufferBuilder announcement;
    native::BuildSkeletonAnnouncement(announcement, "latency", 1, source);
    if (vmc_) {
      // A destination: no subscription, frames flow once the announced skeleton's retarget is built.
      const std::vector<Quat> rest(source.size(), kIdentityQuat);
      for (int attempt = 0; attempt < 20; ++attempt) {
        client_.Send(native::Bytes(announcement), ingress_);
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        if (RoundTrip(rest, nullptr)) return Ok{};
      }
      return MakeError("no VMC from the server at " + ingress_.ToString());
    }
    SubscriptionRequest request;
    request.stream = "latency";
    request.target = target;
    client::SessionOptions session;
    session.attempts = 20;  // one Subscribe every 100 ms within the default 2 s
    subscription_ = Subscriptions();
    if (Status added = subscription_.Add(client_.socket(), subscribers_, std::move(request), session); !added) return added;
    return subscription_.WaitUntilActive([&] { client_.Send(native::Bytes(announcement), ingress_); },
                                         MonotonicNowNs() + session.ack_timeout_ns);
  }

  void Stop() {
    subscription_.Unsubscribe();
    page_.reset();
    viewer_.reset();
    if (own_) {
      own_->Stop();
      thread_.join();
      own_.reset();
    }
  }
  ~ServerPath() { Stop(); }

  // The frame as sent, for the relay to send the same bytes.
  std::span<const uint8_t> frame() const { return native::Bytes(builder_); }

  // One frame there and back; false when no answer came within the timeout.
  bool RoundTrip(std::span<const Quat> pose, LatencyReport* report) {
    ++sequence_;
    // Built before the clock is read, so the round trip starts where the relay's does: at the send
    // call. The send time goes into the finished buffer in place.
    native::BuildSourceFrame(builder_, {"latency", sequence_, 1, 1, 1, Vec3(0, 90, 0)}, pose);
    auto* frame = flatbuffers::GetMutableRoot<fb::SourceFrame>(builder_.GetBufferPointer());
    const uint64_t sent = MonotonicNowNs();
    frame->mutate_capture_time_ns(sent);
    frame->mutate_send_time_ns(sent);
    client_.Send(native::Bytes(builder_), ingress_);
    ssize_t n;
    while ((n = client_.Receive(buffer_.data(), buffer_.size(), sent + kTimeoutNs)) >= 0) {
      const uint64_t received = MonotonicNowNs();
      const std::span<const uint8_t> d(buffer_.data(), static_cast<size_t>(n));
      if (!subscription_.empty()) subscription_.OnDatagram(0, d, received);
      if (vmc_) {
        // The frame's last bundle ends with Apply; the others are its bones.
        if (!EndsFrame(d)) continue;
        reply_bytes_ = d.size();
        if (report == nullptr) return true;
        ++report->server.sent;
        report->server.round_trip.Record(received - sent);
        return true;
      }
      if (native::Inspect(d).kind != native::MessageKind::kTargetFrame) continue;
      const fb::TargetFrame* answer = fb::GetTargetFrame(d.data());
      if (answer->sequence() != sequence_) continue;
      reply_bytes_ = d.size();
      if (report == nullptr) return true;
      if (with_viewer_) {
        ++report->with_viewer.sent;
        report->with_viewer.round_trip.Record(received - sent);
        if (answer->server_send_time_ns() >= answer->server_receive_time_ns()) {
          report->with_viewer_stage.Record(answer->server_send_time_ns() - answer->server_receive_time_ns());
        }
        KeepAlive(received);
        return true;
      }
      ++report->server.sent;
      report->server.round_trip.Record(received - sent);
      if (answer->server_receive_time_ns() >= sent) report->network_in.Record(answer->server_receive_time_ns() - sent);
      if (answer->server_send_time_ns() >= answer->server_receive_time_ns()) {
        report->server_stage.Record(answer->server_send_time_ns() - answer->server_receive_time_ns());
      }
      if (received >= answer->server_send_time_ns()) report->network_out.Record(received - answer->server_send_time_ns());
      if (last_send_ != 0) {
        const int64_t out = static_cast<int64_t>(received - last_receive_), in = static_cast<int64_t>(sent - last_send_);
        report->jitter.Record(static_cast<uint64_t>(std::llabs(out - in)));
      }
      last_send_ = sent;
      last_receive_ = received;
      KeepAlive(received);
      return true;
    }
    if (report != nullptr) {
      PathLatency& path = with_viewer_ ? report->with_viewer : report->server;
      ++path.sent, ++path.lost;
    }
    client_.Drain(buffer_.data(), buffer_.size());
    last_send_ = 0;
    return false;
  }
  size_t reply_bytes() const { return reply_bytes_; }
  // Heartbeats (and anything else the session has due), after a round trip rather than within one.
  void KeepAlive(uint64_t now_ns) { subscription_.SendDue(now_ns); }
  // A new phase starts a new output-interval series.
  void BreakJitterSeries() { last_send_ = 0; }
  // With a viewer: what it did while the server ran.
  void ReportViewer(LatencyReport& report) const {
    if (!viewer_) return;
    const viewer::ViewerCounters c = viewer_->counters();
    report.viewer_ticks = c.ticks;
    report.viewer_frames_sent = c.frames_sent;
    report.viewer_frames_skipped = c.frames_skipped;
    report.page_bytes = page_->bytes();
  }

 private:
  static bool EndsFrame(std::span<const uint8_t> d) {
    constexpr std::string_view kApply = "/VMC/Ext/Blend/Apply";
    return std::string_view(reinterpret_cast<const char*>(d.data()), d.size()).find(kApply) != std::string_view::npos;
  }

  std::unique_ptr<server::Server> own_;
  std::thread thread_;
  std::unique_ptr<viewer::Viewer> viewer_;
  std::unique_ptr<ViewerPage> page_;  // declared after the viewer: closed before it
  net::Endpoint ingress_, subscribers_;
  bool vmc_ = false;
  bool with_viewer_ = false;
  Client client_;
  flatbuffers::FlatBufferBuilder builder_;
  std::vector<uint8_t> buffer_ = std::vector<uint8_t>(65536);
  uint64_t sequence_ = 0;
  size_t reply_bytes_ = 0;
  uint64_t last_send_ = 0, last_receive_ = 0;
  Subscriptions subscription_;  // none with VMC out
};

// The path through the raw relay, sending the same bytes and getting as many back.
class RelayPath {
 public:
  Status Start(RelayMode mode, size_t reply_bytes) {
    Result<std::unique_ptr<RawRelay>> relay = RawRelay::Start(mode, reply_bytes);
    if (!relay) return relay.error();
    relay_ = std::move(*relay);
    Result<Client> client = Client::Open(mode == RelayMode::kBusyPoll);
    if (!client) return client.error();
    client_ = std::move(*client);
    return Ok{};
  }
  void Stop() { relay_.reset(); }
  bool RoundTrip(std::span<const uint8_t> bytes, LatencyReport* report) {
    const uint64_t sent = MonotonicNowNs();
    client_.Send(bytes, relay_->endpoint());
    const ssize_t n = client_.Receive(buffer_.data(), buffer_.size(), sent + kTimeoutNs);
    const uint64_t received = MonotonicNowNs();
    if (report != nullptr) ++report->raw.sent;
    if (n < 0) {
      if (report != nullptr) ++report->raw.lost;
      client_.Drain(buffer_.data(), buffer_.size());
      return false;
    }
    if (report != nullptr) report->raw.round_trip.Record(received - sent);
    return true;
  }

 private:
  std::unique_ptr<RawRelay> relay_;
  Client client_;
  std::vector<uint8_t> buffer_ = std::vector<uint8_t>(65536);
};

}  // namespace

Result<LatencyReport> RunLatencyBench(const LatencyBenchOptions& options) {
  LatencyReport report;
  report.options = options;
  const SyntheticPair pair = MakeSyntheticPair(options.joints, 150, /*source_axes=*/false);
  const Skeleton cmu = options.vmc ? LoadCharacter("cmu", SkeletonOnly()).value().skeleton : Skeleton();
  const Skeleton& source = options.vmc ? cmu : pair.source;
  const size_t joints = source.size();
  std::vector<Quat> pose(joints, kIdentityQuat);
  const uint64_t period = static_cast<uint64_t>(1e9 / options.rate_hz);
  const uint64_t frames = static_cast<uint64_t>(options.seconds * options.rate_hz);
  const uint64_t warmup = static_cast<uint64_t>(options.warmup_seconds * options.rate_hz);
  const RelayMode relay_mode = options.busy_poll ? RelayMode::kBusyPoll : RelayMode::kBlocking;
  auto wait = [&](uint64_t i, uint64_t start) {
    const uint64_t deadline = start + i * period;
    const timespec t{static_cast<time_t>(deadline / 1'000'000'000), static_cast<long>(deadline % 1'000'000'000)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, nullptr) != 0) {
    }
  };
  auto move = [&](uint64_t i) { pose[i % joints] = FromGlm(glm::angleAxis(0.001 * static_cast<double>(i), glm::dvec3(0, 1, 0))); };

  ServerPath server_path;
  if (Status s = server_path.Start(options, source, pair.target); !s) return s.error();
  server_path.RoundTrip(pose, nullptr);  // learn the answer's size for the relay
  report.request_bytes = server_path.frame().size();
  report.reply_bytes = server_path.reply_bytes();
  const std::vector<uint8_t> request(server_path.frame().begin(), server_path.frame().end());
  RelayPath relay_path;

  if (options.viewer && (options.busy_poll || options.to || options.vmc)) {
    return MakeError("--viewer compares two servers of our own in blocking mode with native output");
  }
  ServerPath viewer_path;
  if (options.viewer) {
    if (Status s = viewer_path.Start(options, source, pair.target, /*with_viewer=*/true); !s) return s.error();
  }

  if (!options.busy_poll) {
    // Blocking: every path up at once, frames taking turns between them.
    if (Status s = relay_path.Start(relay_mode, report.reply_bytes); !s) return s.error();
    const uint64_t start = MonotonicNowNs() + 10'000'000;
    const uint64_t paths = options.viewer ? 3 : 2;
    for (uint64_t i = 0; i < warmup + frames; ++i) {
      wait(i, start);
      move(i);
      LatencyReport* counted = i >= warmup ? &report : nullptr;
      // With three paths the order turns each round, so no path always follows the same one.
      const uint64_t turn = options.viewer ? (i + i / paths) % paths : i % paths;
      if (turn == 0) {
        server_path.RoundTrip(pose, counted);
      } else if (turn == 1 && options.viewer) {
        viewer_path.RoundTrip(pose, counted);
      } else {
        relay_path.RoundTrip(request, counted);
      }
    }
    viewer_path.ReportViewer(report);
    return report;
  }

  // Busy-poll: a spinning server and a spinning relay would need more cores than a small machine has
  // next to the client, so they take turns in short phases of the same run, each spinning alone.
  constexpr int kPhases = 40;  // short phases, so a disturbance falls on both paths alike
  const uint64_t per_phase = std::max<uint64_t>(1, frames / kPhases), warm_per_phase = std::max<uint64_t>(10, warmup / kPhases);
  server_path.Stop();
  for (int phase = 0; phase < 2 * kPhases; ++phase) {
    const bool on_server = phase % 2 == 0;
    if (on_server) {
      if (Status s = server_path.Start(options, source, pair.target); !s) return s.error();
      server_path.BreakJitterSeries();
    } else {
      if (Status s = relay_path.Start(relay_mode, report.reply_bytes); !s) return s.error();
    }
    const uint64_t start = MonotonicNowNs() + 5'000'000;
    for (uint64_t i = 0; i < warm_per_phase + per_phase; ++i) {
      wait(i, start);
      move(i);
      LatencyReport* counted = i >= warm_per_phase ? &report : nullptr;
      if (on_server) {
        server_path.RoundTrip(pose, counted);
      } else {
        relay_path.RoundTrip(request, counted);
      }
    }
    on_server ? server_path.Stop() : relay_path.Stop();
  }
  return report;
}

namespace {

struct Quantiles {
  uint64_t p50, p90, p99, p999, max;
};
Quantiles Of(const LatencyHistogram& h) {
  return {h.Percentile(0.5), h.Percentile(0.9), h.Percentile(0.99), h.Percentile(0.999), h.max()};
}
double Us(uint64_t ns) { return static_cast<double>(ns) / 1e3; }
double Ratio(uint64_t a, uint64_t b) { return b ? static_cast<double>(a) / static_cast<double>(b) : 0.0; }

std::string QuantilesJson(const Quantiles& q) {
  char s[256];
  std::snprintf(s, sizeof s, "{\"p50\":%.2f,\"p90\":%.2f,\"p99\":%.2f,\"p99_9\":%.2f,\"max\":%.2f}", Us(q.p50), Us(q.p90),
                Us(q.p99), Us(q.p999), Us(q.max));
  return s;
}

}  // namespace

std::string FormatLatencyReport(const LatencyReport& r) {
  std::string out;
  char line[512];
  const Quantiles s = Of(r.server.round_trip), w = Of(r.raw.round_trip);
  std::snprintf(line, sizeof line,
                "latency benchmark: %s, %.0f Hz (%s), %.1f s, %s mode\n"
                "  datagrams: %zu bytes in, %zu bytes out%s\n",
                r.options.vmc ? "VMC out (cmu to the unity character, 55 bones)" : (std::to_string(r.options.joints) + " joints").c_str(),
                r.options.rate_hz, r.options.viewer ? "server, server with a viewer and raw relay in turn" : "alternating server and raw relay",
                r.options.seconds, r.options.busy_poll ? "busy-poll" : "blocking", r.request_bytes, r.reply_bytes,
                r.options.vmc ? " (the last of the frame's bundles; the round trip ends when it arrives)" : "");
  out += line;
  out += "  round trip (us)        p50      p90      p99    p99.9      max   frames  lost\n";
  std::snprintf(line, sizeof line, "  server           %8.2f %8.2f %8.2f %8.2f %8.2f %8" PRIu64 " %5" PRIu64 "\n", Us(s.p50), Us(s.p90),
                Us(s.p99), Us(s.p999), Us(s.max), r.server.sent, r.server.lost);
  out += line;
  std::snprintf(line, sizeof line, "  raw relay        %8.2f %8.2f %8.2f %8.2f %8.2f %8" PRIu64 " %5" PRIu64 "\n", Us(w.p50), Us(w.p90),
                Us(w.p99), Us(w.p999), Us(w.max), r.raw.sent, r.raw.lost);
  out += line;
  std::snprintf(line, sizeof line, "  server / raw     %8.3f %8.3f %8.3f %8.3f %8.3f\n", Ratio(s.p50, w.p50), Ratio(s.p90, w.p90),
                Ratio(s.p99, w.p99), Ratio(s.p999, w.p999), Ratio(s.max, w.max));
  out += line;
  const Quantiles v = Of(r.with_viewer.round_trip), vs = Of(r.with_viewer_stage), ss = Of(r.server_stage);
  if (r.options.viewer) {
    std::snprintf(line, sizeof line, "  server + viewer  %8.2f %8.2f %8.2f %8.2f %8.2f %8" PRIu64 " %5" PRIu64 "\n", Us(v.p50), Us(v.p90),
                  Us(v.p99), Us(v.p999), Us(v.max), r.with_viewer.sent, r.with_viewer.lost);
    out += line;
    std::snprintf(line, sizeof line, "  viewer / none    %8.3f %8.3f %8.3f %8.3f %8.3f   (round trip)\n", Ratio(v.p50, s.p50),
                  Ratio(v.p90, s.p90), Ratio(v.p99, s.p99), Ratio(v.p999, s.p999), Ratio(v.max, s.max));
    out += line;
    std::snprintf(line, sizeof line, "  viewer / none    %8.3f %8.3f %8.3f %8.3f %8.3f   (server stage: %.2f us p50 with, %.2f us without)\n",
                  Ratio(vs.p50, ss.p50), Ratio(vs.p90, ss.p90), Ratio(vs.p99, ss.p99), Ratio(vs.p999, ss.p999), Ratio(vs.max, ss.max),
                  Us(vs.p50), Us(ss.p50));
    out += line;
    std::snprintf(line, sizeof line, "  viewer: %" PRIu64 " frame messages composed, %" PRIu64 " sent to its page (%" PRIu64
                  " skipped), %" PRIu64 " bytes read by the page\n",
                  r.viewer_ticks, r.viewer_frames_sent, r.viewer_frames_skipped, r.page_bytes);
    out += line;
  }
  if (r.options.vmc) out += "  server stages: VMC carries no timestamps, so only round trips are timed\n";
  if (!r.options.vmc) out += "  server stages (us)     p50      p90      p99    p99.9      max\n";
  for (const auto& [name, h] : {std::pair{"network in", &r.network_in}, std::pair{"server", &r.server_stage},
                                std::pair{"network out", &r.network_out}, std::pair{"jitter", &r.jitter}}) {
    if (r.options.vmc) break;
    const Quantiles q = Of(*h);
    std::snprintf(line, sizeof line, "  %-15s %8.2f %8.2f %8.2f %8.2f %8.2f\n", name, Us(q.p50), Us(q.p90), Us(q.p99), Us(q.p999),
                  Us(q.max));
    out += line;
  }
  std::snprintf(line, sizeof line,
                "{\"benchmark\":\"latency\",\"mode\":\"%s\",\"output\":\"%s\",\"joints\":%zu,\"rate_hz\":%.0f,\"seconds\":%.2f,"
                "\"request_bytes\":%zu,\"reply_bytes\":%zu,\"unit\":\"us\",",
                r.options.busy_poll ? "busy-poll" : "blocking", r.options.vmc ? "vmc" : "native", r.options.joints, r.options.rate_hz,
                r.options.seconds, r.request_bytes, r.reply_bytes);
  out += line;
  out += "\"server\":" + QuantilesJson(s) + ",\"raw\":" + QuantilesJson(w) + ",";
  std::snprintf(line, sizeof line,
                "\"ratio\":{\"p50\":%.3f,\"p90\":%.3f,\"p99\":%.3f,\"p99_9\":%.3f,\"max\":%.3f},", Ratio(s.p50, w.p50),
                Ratio(s.p90, w.p90), Ratio(s.p99, w.p99), Ratio(s.p999, w.p999), Ratio(s.max, w.max));
  out += line;
  out += "\"stages\":{\"network_in\":" + QuantilesJson(Of(r.network_in)) + ",\"server\":" + QuantilesJson(Of(r.server_stage)) +
         ",\"network_out\":" + QuantilesJson(Of(r.network_out)) + "},\"jitter\":" + QuantilesJson(Of(r.jitter)) + ",";
  if (r.options.viewer) {
    out += "\"with_viewer\":" + QuantilesJson(v) + ",\"with_viewer_stage\":" + QuantilesJson(vs) + ",";
    std::snprintf(line, sizeof line,
                  "\"viewer_ratio\":{\"p50\":%.3f,\"p99\":%.3f,\"stage_p50\":%.3f,\"stage_p99\":%.3f},\"viewer\":{\"ticks\":%" PRIu64
                  ",\"frames_sent\":%" PRIu64 ",\"frames_skipped\":%" PRIu64 ",\"page_bytes\":%" PRIu64 ",\"frames\":%" PRIu64
                  ",\"lost\":%" PRIu64 "},",
                  Ratio(v.p50, s.p50), Ratio(v.p99, s.p99), Ratio(vs.p50, ss.p50), Ratio(vs.p99, ss.p99), r.viewer_ticks,
                  r.viewer_frames_sent, r.viewer_frames_skipped, r.page_bytes, r.with_viewer.sent, r.with_viewer.lost);
    out += line;
  }
  std::snprintf(line, sizeof line, "\"frames\":{\"server\":%" PRIu64 ",\"raw\":%" PRIu64 "},\"lost\":{\"server\":%" PRIu64
                ",\"raw\":%" PRIu64 "}}\n",
                r.server.sent, r.raw.sent, r.server.lost, r.raw.lost);
  out += line;
  return out;
}

}  // namespace animera::bench

namespace animera::bench {

Status WriteLatencySvg(const std::string& path, const LatencyReport& r) {
  // x: -log10(1 - p), so p50, p90, p99, p99.9 are evenly spaced; y: microseconds.
  auto curve = [](const LatencyHistogram& h) {
    std::vector<std::pair<double, double>> points;
    for (double x = 0.0; x <= 3.0001; x += 0.05) {
      const double p = 1.0 - std::pow(10.0, -x);
      points.emplace_back(x, static_cast<double>(h.Percentile(p)) / 1e3);
    }
    return points;
  };
  Chart chart;
  chart.title = "round trip, " + std::to_string(r.options.joints) + " joints at " + std::to_string(static_cast<int>(r.options.rate_hz)) +
                " Hz (" + (r.options.busy_poll ? "busy-poll" : "blocking") + ")";
  chart.x_label = "percentile";
  chart.y_label = "microseconds";
  chart.x_ticks = {{0.0, "p0"}, {0.30103, "p50"}, {1.0, "p90"}, {2.0, "p99"}, {3.0, "p99.9"}};
  chart.series.push_back({"server", "#d62728", curve(r.server.round_trip)});
  chart.series.push_back({"raw relay", "#1f77b4", curve(r.raw.round_trip)});
  return WriteFile(path, RenderSvg(chart));
}

}  // namespace animera::bench
