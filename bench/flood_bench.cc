// SPDX-License-Identifier: MIT
#include "flood_bench.h"

#include <poll.h>
#include <unistd.h>
#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <thread>

#include "client/sender.h"
#include "client/subscriber.h"
#include "io/formats.h"
#include "net/udp_socket.h"
#include "protocols/native/messages.h"
#include "server_process.h"
#include "subscriptions.h"
#include "synthetic_rig.h"
#include "throughput_bench.h"
#include "timing/delivery.h"

namespace animera::bench {
namespace {

using net::MonotonicNowNs;

// A live stream and its subscriber: the built-in cmu skeleton at `rate_hz` into the server, retargeted
// onto humanik, and every frame the subscriber's reader sees recorded with its capture and receipt
// times (one host: one clock). Phases are cut from the record afterwards.
class LiveProbe {
 public:
  struct Seen {
    uint64_t capture_ns, receive_ns;
  };

  Status Start(const ServerProcess& server, double rate_hz) {
    Result<CharacterFile> cmu = LoadCharacter("cmu", SkeletonOnly());
    if (!cmu) return cmu.error();
    skeleton_ = std::move(cmu->skeleton);
    Result<client::Sender> sender = client::Sender::Open(server.ingress(), "mocap");
    if (!sender) return sender.error();
    sender_.emplace(std::move(*sender));
    if (Status a = sender_->Announce(skeleton_); !a) return a.error();
    seen_.reserve(1 << 20);
    sends_.reserve(1 << 20);
    period_ns_ = static_cast<uint64_t>(1e9 / rate_hz);
    source_ = std::thread([this] { RunSource(); });
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    SubscriptionRequest request;
    request.stream = "mocap";
    request.character = "humanik";
    Result<client::Subscriber> live = client::Subscriber::Subscribe(server.subscribers(), request);
    if (!live) return live.error();
    live_.emplace(std::move(*live));
    receiver_ = std::thread([this] { RunReceiver(); });
    return Ok{};
  }
  void Stop() {
    stop_ = true;
    if (source_.joinable()) source_.join();
    if (receiver_.joinable()) receiver_.join();
  }
  ~LiveProbe() { Stop(); }

  client::Subscriber& subscriber() { return *live_; }
  // After Stop: the frames sent (capture times) and the frames seen, each in order.
  const std::vector<uint64_t>& sends() const { return sends_; }
  const std::vector<Seen>& seen() const { return seen_; }

  // The frames captured in [start, end): sent, seen, the largest gap between receipts and the latency.
  FloodPhase Phase(uint64_t start, uint64_t end) const {
    FloodPhase p;
    for (uint64_t c : sends_) p.sent += c >= start && c < end;
    uint64_t last = 0;
    for (const Seen& f : seen_) {
      if (f.capture_ns < start || f.capture_ns >= end) continue;
      ++p.kept;
      p.latency.Record(f.receive_ns - f.capture_ns);
      if (last != 0) p.max_gap_ns = std::max(p.max_gap_ns, f.receive_ns - last);
      last = f.receive_ns;
    }
    return p;
  }

 private:
  void RunSource() {
    std::vector<Quat> pose(skeleton_.size(), kIdentityQuat);
    uint64_t next = MonotonicNowNs(), next_announce = next + 1'000'000'000;
    while (!stop_.load(std::memory_order_relaxed)) {
      const uint64_t now = MonotonicNowNs();
      if (now < next) {
        std::this_thread::sleep_for(std::chrono::nanoseconds(std::min<uint64_t>(next - now, 1'000'000)));
        continue;
      }
      if (now >= next_announce) (void)sender_->Announce(skeleton_), next_announce += 1'000'000'000;
      (void)sender_->SendFrame(pose, Vec3(0, 90, 0), now);  // a refused send is a lost frame, counted as one
      if (sends_.size() < sends_.capacity()) sends_.push_back(now);
      next += period_ns_;
    }
  }
  void RunReceiver() {
    client::TargetFrame frame;
    frame.rotations.reserve(kMaxJoints);
    uint64_t last = 0;
    while (!stop_.load(std::memory_order_relaxed)) {
      if (!live_->WaitForFrame(last, std::chrono::milliseconds(50), frame) || frame.sequence == last) continue;
      last = frame.sequence;
      if (seen_.size() < seen_.capacity()) seen_.push_back({frame.capture_time_ns, frame.client_receive_time_ns});
    }
  }

  Skeleton skeleton_;
  std::optional<client::Sender> sender_;
  std::optional<client::Subscriber> live_;
  uint64_t period_ns_ = 0;
  std::atomic<bool> stop_{false};
  std::vector<uint64_t> sends_;  // written by the source thread, read after Stop
  std::vector<Seen> seen_;       // written by the receiver thread, read after Stop
  std::thread source_, receiver_;
};

// The flooder: one socket per Subscribe, each bound to its own 127.1.x.y address, and each Subscribe a
// client::SubscriptionSession sent once (Subscriptions, subscriptions.h).
class Flooder {
 public:
  Status Open(const FloodBenchOptions& o, const net::Endpoint& server) {
    // One descriptor per socket: raise the soft limit as far as the hard one allows.
    rlimit limit{};
    if (getrlimit(RLIMIT_NOFILE, &limit) == 0 && limit.rlim_cur < limit.rlim_max) {
      limit.rlim_cur = limit.rlim_max;
      setrlimit(RLIMIT_NOFILE, &limit);
    }
    const SyntheticPair pair = MakeSyntheticPair(o.joints, 77, false);
    for (size_t i = 0; i < o.subscribes; ++i) {
      const size_t host = i % std::max<size_t>(1, o.hosts);
      const std::string address = "127.1." + std::to_string(host / 250) + "." + std::to_string(1 + host % 250) + ":0";
      Result<net::UdpSocket> s = net::UdpSocket::Bind(net::Endpoint::Parse(address).value(), {});
      if (!s) return MakeError("flooder: " + s.message());
      sockets_.push_back(std::move(*s));
    }
    // Sent once when the flood begins, however long after this, and not resent for want of an answer;
    // a challenge or a busy server's answer is acted on as a real client would (proven only).
    client::SessionOptions once;
    once.attempts = 1;
    once.ack_timeout_ns = 3'600'000'000'000ull;
    for (size_t i = 0; i < o.subscribes; ++i) {
      SubscriptionRequest r;
      r.stream = "mocap";  // the live stream itself: the worst case
      r.request_id = i + 1;
      r.target = MakeSyntheticTarget(pair.parents, static_cast<uint32_t>(1000 + i));
      // Another delay each, so that no two share an output.
      if (o.clock_hz > 0) r.delivery = timing::ClockDelivery(o.clock_hz, std::fmod(0.001 * static_cast<double>(i), 16.0));
      if (Status added = subscriptions_.Add(sockets_[i], server, std::move(r), once); !added) return added;
    }
    return Ok{};
  }

  // Every Subscribe once, as fast as the sockets take them.
  void Send(FloodReport& report) { Count(subscriptions_.SendDue(MonotonicNowNs()), report); }

  // Until `until_ns`: reads what comes back and, proven, hands it to the sessions, sending what they
  // then have due (a Challenge's Subscribe again, heartbeats once Ok).
  void Answer(bool proven, uint64_t until_ns, FloodReport& report) {
    net::ReceiveBatch batch(8, net::ReceiveBatch::kDefaultSlotCapacity);
    std::vector<pollfd> fds;
    for (const net::UdpSocket& s : sockets_) fds.push_back({s.fd(), POLLIN, 0});
    while (MonotonicNowNs() < until_ns) {
      if (proven) Count(subscriptions_.SendDue(MonotonicNowNs()), report);
      if (::poll(fds.data(), fds.size(), 10) <= 0) continue;
      for (size_t i = 0; i < fds.size(); ++i) {
        if (fds[i].revents == 0) continue;
        const int n = sockets_[i].Receive(batch);
        for (int k = 0; k < n; ++k) {
          const net::ReceivedDatagram& d = batch[static_cast<size_t>(k)];
          ++report.answers;
          report.answer_bytes += d.bytes.size();
          if (proven) subscriptions_.OnDatagram(i, d.bytes, d.receive_time_ns);
        }
      }
    }
  }

 private:
  static void Count(const Subscriptions::Sent& sent, FloodReport& report) {
    report.flood_datagrams += sent.datagrams;
    report.flood_bytes += sent.bytes;
  }

  std::vector<net::UdpSocket> sockets_;
  Subscriptions subscriptions_;  // subscription i on socket i
};

std::string Ms(uint64_t ns) {
  char text[32];
  std::snprintf(text, sizeof text, "%.2f ms", static_cast<double>(ns) / 1e6);
  return text;
}

}  // namespace

Result<FloodReport> RunFloodBench(const FloodBenchOptions& options) {
  FloodReport report;
  report.options = options;
  std::vector<std::string> serve_args;
  if (options.realtime_priority > 0) serve_args = {"--realtime-priority", std::to_string(options.realtime_priority)};
  Result<ServerProcess> server = ServerProcess::Start(serve_args);
  if (!server) return server.error();
  Flooder flooder;
  if (Status s = flooder.Open(options, server->subscribers()); !s) return s.error();
  LiveProbe probe;
  if (Status s = probe.Start(*server, options.rate_hz); !s) return s.error();

  // Control traffic while frames flow (the server is in its blocking fast path by now).
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  for (int i = 0; i < 100; ++i) {  // within the per-host request rate (100 a second)
    const uint64_t start = MonotonicNowNs();
    if (probe.subscriber().RequestStats()) report.stats_round_trip.Record(MonotonicNowNs() - start);
    std::this_thread::sleep_for(std::chrono::microseconds(9000 + 37 * i % 5000));  // at every phase of the frame interval
  }
  SubscriptionRequest request;
  request.stream = "mocap";
  request.character = "humanik";
  for (int i = 0; i < 30; ++i) {
    const uint64_t start = MonotonicNowNs();
    if (Result<client::Subscriber> other = client::Subscriber::Subscribe(server->subscribers(), request); other) {
      report.subscribe_to_ok.Record(MonotonicNowNs() - start);
    }
    std::this_thread::sleep_for(std::chrono::microseconds(9100 + 53 * i % 5000));
  }

  const auto sleep_until = [](uint64_t t) {
    while (MonotonicNowNs() < t) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  };
  const uint64_t t0 = MonotonicNowNs() + 300'000'000;
  const uint64_t t1 = t0 + static_cast<uint64_t>(options.quiet_seconds * 1e9);
  const uint64_t t2 = t1 + static_cast<uint64_t>(options.flood_seconds * 1e9);
  sleep_until(t1);
  flooder.Send(report);
  flooder.Answer(options.proven, t2, report);
  sleep_until(t2);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the phase's last frames in flight
  report.peak_rss = server->PeakRss();
  report.rss_after = server->Rss();
  if (Result<StatsInfo> stats = probe.subscriber().RequestStats(); stats) {
    for (const auto& [reason, count] : stats->drops) {
      if (reason == DropReasonName(DropReason::kUnproven)) report.unproven = count;
      if (reason == DropReasonName(DropReason::kSubscriptionLimit)) report.limited = count;
    }
    report.subscribers_after = stats->subscribers;
  }
  probe.Stop();
  report.quiet = probe.Phase(t0, t1);
  report.flood = probe.Phase(t1, t2);
  return report;
}

Result<OverloadReport> RunOverloadBench(const OverloadBenchOptions& options) {
  OverloadReport report;
  report.options = options;
  // The load's subscriptions heartbeat, but at twice the rate the server sustains a heartbeat may wait
  // behind frames past the default expiry: a long one keeps the load from ending for that alone.
  Result<ServerProcess> server = ServerProcess::StartWithSettings("subscription_expiry_ms 3600000\n");
  if (!server) return server.error();

  // The sustained rate first, unless given: the most the server delivered in rising 1 s steps, each
  // on a fresh server process (the load's sender starts its sequences anew each time), until delivery
  // stops growing.
  report.sustained_fps = options.sustained_fps;
  for (double rate = 5'000; options.sustained_fps == 0 && rate < 4e6; rate *= 1.5) {
    Result<ServerProcess> step = ServerProcess::Start();
    if (!step) return step.error();
    Result<RatePoint> p = OfferLoad(step->ingress(), step->subscribers(), 1, 1, options.joints, rate, 1.0);
    if (!p) return p.error();
    const bool growing = p->delivered > 1.1 * report.sustained_fps;
    report.sustained_fps = std::max(report.sustained_fps, p->delivered);
    if (!growing) break;
  }
  if (report.sustained_fps == 0) return MakeError("overload: nothing was delivered");
  const uint64_t rss_before = server->Rss();

  LiveProbe probe;
  if (Status s = probe.Start(*server, options.probe_rate_hz); !s) return s.error();
  const uint64_t t0 = MonotonicNowNs() + 300'000'000;
  const uint64_t t1 = t0 + 2'000'000'000;  // quiet
  while (MonotonicNowNs() < t1) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::atomic<bool> loading{true};
  Result<RatePoint> load = MakeError("no load");
  std::thread loader([&] {
    load = OfferLoad(server->ingress(), server->subscribers(), 1, 1, options.joints, 2 * report.sustained_fps, options.seconds);
    loading = false;
  });
  while (loading.load()) {
    report.rss_samples.push_back(server->Rss());
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  }
  loader.join();
  const uint64_t t2 = MonotonicNowNs();
  std::this_thread::sleep_for(std::chrono::milliseconds(2000));  // after
  const uint64_t t3 = MonotonicNowNs();
  probe.Stop();
  if (!load) return load.error();
  report.offered_fps = load->offered;
  report.delivered_fps = load->delivered;
  report.rss_before = rss_before;
  report.rss_after = server->Rss();
  report.quiet = probe.Phase(t0, t1);
  report.overload = probe.Phase(t1 + 1'000'000'000, t2);
  report.after = probe.Phase(t2 + 200'000'000, t3);
  // Recovery: from the load's end to the first frame of the live stream back at its quiet p99 or below
  // (frames are sent at the probe's rate, so to within one frame interval); `after` shows it stays there.
  const uint64_t baseline = report.quiet.latency.Percentile(0.99);
  uint64_t recovered = t3;
  for (const LiveProbe::Seen& f : probe.seen()) {
    if (f.capture_ns >= t2 && f.receive_ns - f.capture_ns <= baseline) {
      recovered = f.capture_ns;
      break;
    }
  }
  report.recovery_ns = recovered > t2 ? recovered - t2 : 0;
  return report;
}

std::string FormatFloodReport(const FloodReport& r) {
  const FloodBenchOptions& o = r.options;
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line,
                "flood: %zu %s Subscribes with %zu-joint skeletons from %zu addresses%s, against a %.0f fps stream to one "
                "live subscriber\n",
                o.subscribes, o.proven ? "proven (challenges answered)" : "forged", o.joints, o.hosts,
                o.clock_hz > 0 ? (", each for its own " + std::to_string(std::lround(o.clock_hz)) + " Hz clock").c_str() : "", o.rate_hz);
  out += line;
  out += "phase   frames sent  kept     kept %   max gap     latency p50 / p99 / max\n";
  for (const auto& [name, p] : {std::pair{"quiet", &r.quiet}, std::pair{"flood", &r.flood}}) {
    std::snprintf(line, sizeof line, "%-7s %11llu %6llu %9.2f   %-10s  %s / %s / %s\n", name, static_cast<unsigned long long>(p->sent),
                  static_cast<unsigned long long>(p->kept), p->sent ? 100.0 * static_cast<double>(p->kept) / static_cast<double>(p->sent) : 0.0,
                  Ms(p->max_gap_ns).c_str(), Ms(p->latency.Percentile(0.5)).c_str(), Ms(p->latency.Percentile(0.99)).c_str(),
                  Ms(p->latency.max()).c_str());
    out += line;
  }
  const double p99_ratio = r.quiet.latency.Percentile(0.99) > 0
                               ? static_cast<double>(r.flood.latency.Percentile(0.99)) / static_cast<double>(r.quiet.latency.Percentile(0.99))
                               : 0.0;
  std::snprintf(line, sizeof line,
                "flood sent %llu datagrams (%.1f MB); %llu answers came back (%llu bytes, %.4f of what was sent); server "
                "counted %llu unproven, %llu over limits; %u subscribers after; server RSS peak %.1f MB, after %.1f MB; "
                "flood p99 / quiet p99 = %.2f\n",
                static_cast<unsigned long long>(r.flood_datagrams), static_cast<double>(r.flood_bytes) / 1e6,
                static_cast<unsigned long long>(r.answers), static_cast<unsigned long long>(r.answer_bytes),
                r.flood_bytes ? static_cast<double>(r.answer_bytes) / static_cast<double>(r.flood_bytes) : 0.0,
                static_cast<unsigned long long>(r.unproven), static_cast<unsigned long long>(r.limited), r.subscribers_after,
                static_cast<double>(r.peak_rss) / 1e6, static_cast<double>(r.rss_after) / 1e6, p99_ratio);
  out += line;
  const LatencyHistogram& st = r.stats_round_trip;
  const LatencyHistogram& so = r.subscribe_to_ok;
  std::snprintf(line, sizeof line,
                "control with the stream live: StatsRequest -> Stats p50 %s p99 %s max %s (%llu); Subscribe -> Ok (with its "
                "Challenge) p50 %s p99 %s max %s (%llu)\n",
                Ms(st.Percentile(0.5)).c_str(), Ms(st.Percentile(0.99)).c_str(), Ms(st.max()).c_str(),
                static_cast<unsigned long long>(st.count()), Ms(so.Percentile(0.5)).c_str(), Ms(so.Percentile(0.99)).c_str(),
                Ms(so.max()).c_str(), static_cast<unsigned long long>(so.count()));
  out += line;
  const auto phase_json = [](const FloodPhase& p) {
    char text[256];
    std::snprintf(text, sizeof text, "{\"sent\":%llu,\"kept\":%llu,\"max_gap_ms\":%.3f,\"p50_ms\":%.3f,\"p99_ms\":%.3f,\"max_ms\":%.3f}",
                  static_cast<unsigned long long>(p.sent), static_cast<unsigned long long>(p.kept), static_cast<double>(p.max_gap_ns) / 1e6,
                  static_cast<double>(p.latency.Percentile(0.5)) / 1e6, static_cast<double>(p.latency.Percentile(0.99)) / 1e6,
                  static_cast<double>(p.latency.max()) / 1e6);
    return std::string(text);
  };
  std::snprintf(line, sizeof line,
                "{\"benchmark\":\"flood\",\"mode\":\"%s\",\"subscribes\":%zu,\"joints\":%zu,\"hosts\":%zu,\"rate_hz\":%.0f,\"quiet\":%s,"
                "\"flood\":%s,\"p99_ratio\":%.3f,\"flood_bytes\":%llu,\"answer_bytes\":%llu,\"unproven\":%llu,\"limited\":%llu,"
                "\"subscribers_after\":%u,\"peak_rss\":%llu,\"rss_after\":%llu,\"stats_rtt_p99_ms\":%.3f,\"subscribe_ok_p99_ms\":%.3f}\n",
                o.proven ? "proven" : "forged", o.subscribes, o.joints, o.hosts, o.rate_hz, phase_json(r.quiet).c_str(),
                phase_json(r.flood).c_str(), p99_ratio, static_cast<unsigned long long>(r.flood_bytes),
                static_cast<unsigned long long>(r.answer_bytes), static_cast<unsigned long long>(r.unproven),
                static_cast<unsigned long long>(r.limited), r.subscribers_after, static_cast<unsigned long long>(r.peak_rss),
                static_cast<unsigned long long>(r.rss_after), static_cast<double>(st.Percentile(0.99)) / 1e6,
                static_cast<double>(so.Percentile(0.99)) / 1e6);
  out += line;
  return out;
}

std::string FormatOverloadReport(const OverloadReport& r) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line,
                "overload: %.0f s at %.0f frames/s offered (2x the %.0f sustained, %zu joints, one subscriber), %.0f delivered; a "
                "%.0f fps live subscriber alongside\n",
                r.options.seconds, r.offered_fps, r.sustained_fps, r.options.joints, r.delivered_fps, r.options.probe_rate_hz);
  out += line;
  out += "phase     frames sent  kept     kept %   max gap     latency p50 / p99 / max\n";
  for (const auto& [name, p] : {std::pair{"quiet", &r.quiet}, std::pair{"overload", &r.overload}, std::pair{"after", &r.after}}) {
    std::snprintf(line, sizeof line, "%-9s %11llu %6llu %9.2f   %-10s  %s / %s / %s\n", name, static_cast<unsigned long long>(p->sent),
                  static_cast<unsigned long long>(p->kept), p->sent ? 100.0 * static_cast<double>(p->kept) / static_cast<double>(p->sent) : 0.0,
                  Ms(p->max_gap_ns).c_str(), Ms(p->latency.Percentile(0.5)).c_str(), Ms(p->latency.Percentile(0.99)).c_str(),
                  Ms(p->latency.max()).c_str());
    out += line;
  }
  uint64_t lo = UINT64_MAX, hi = 0;
  for (uint64_t v : r.rss_samples) lo = std::min(lo, v), hi = std::max(hi, v);
  if (r.rss_samples.empty()) lo = 0;
  std::snprintf(line, sizeof line,
                "server RSS: %.1f MB before, %.1f to %.1f MB during (%zu samples), %.1f MB after; latency back at its quiet p99 "
                "%s after the overload ended\n",
                static_cast<double>(r.rss_before) / 1e6, static_cast<double>(lo) / 1e6, static_cast<double>(hi) / 1e6,
                r.rss_samples.size(), static_cast<double>(r.rss_after) / 1e6, Ms(r.recovery_ns).c_str());
  out += line;
  std::snprintf(line, sizeof line,
                "{\"benchmark\":\"overload\",\"seconds\":%.0f,\"sustained_fps\":%.0f,\"offered_fps\":%.0f,\"delivered_fps\":%.0f,"
                "\"quiet_p99_ms\":%.3f,\"overload_p99_ms\":%.3f,\"after_p99_ms\":%.3f,\"overload_kept\":%.4f,\"rss_before\":%llu,"
                "\"rss_min\":%llu,\"rss_max\":%llu,\"rss_after\":%llu,\"recovery_ms\":%.3f}\n",
                r.options.seconds, r.sustained_fps, r.offered_fps, r.delivered_fps,
                static_cast<double>(r.quiet.latency.Percentile(0.99)) / 1e6, static_cast<double>(r.overload.latency.Percentile(0.99)) / 1e6,
                static_cast<double>(r.after.latency.Percentile(0.99)) / 1e6,
                r.overload.sent ? static_cast<double>(r.overload.kept) / static_cast<double>(r.overload.sent) : 0.0,
                static_cast<unsigned long long>(r.rss_before), static_cast<unsigned long long>(lo), static_cast<unsigned long long>(hi),
                static_cast<unsigned long long>(r.rss_after), static_cast<double>(r.recovery_ns) / 1e6);
  out += line;
  return out;
}

}  // namespace animera::bench
