// SPDX-License-Identifier: MIT
#include "flood_bench.h"

#include <poll.h>
#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>

#include <flatbuffers/flatbuffers.h>

#include "client/sender.h"
#include "client/subscriber.h"
#include "io/formats.h"
#include "net/udp_socket.h"
#include "protocols/native/messages.h"
#include "server_process.h"
#include "synthetic_rig.h"

namespace animera::bench {
namespace {

using net::MonotonicNowNs;

// The live subscriber's view of one phase, filled by the receiving thread.
struct Watch {
  uint64_t start_ns = 0, end_ns = 0;  // capture times the phase covers
  uint64_t last_receive_ns = 0;
  FloodPhase* phase = nullptr;
};

// The flooder: one socket per Subscribe, each bound to its own 127.1.x.y address.
class Flooder {
 public:
  Status Open(const FloodBenchOptions& o) {
    // One descriptor per socket: raise the soft limit as far as the hard one allows.
    rlimit limit{};
    if (getrlimit(RLIMIT_NOFILE, &limit) == 0 && limit.rlim_cur < limit.rlim_max) {
      limit.rlim_cur = limit.rlim_max;
      setrlimit(RLIMIT_NOFILE, &limit);
    }
    const SyntheticPair pair = MakeSyntheticPair(o.joints, 77, false);
    parents_ = pair.parents;
    flatbuffers::FlatBufferBuilder b;
    for (size_t i = 0; i < o.subscribes; ++i) {
      const size_t host = i % std::max<size_t>(1, o.hosts);
      const std::string address = "127.1." + std::to_string(host / 250) + "." + std::to_string(1 + host % 250) + ":0";
      Result<net::UdpSocket> s = net::UdpSocket::Bind(net::Endpoint::Parse(address).value(), {});
      if (!s) return MakeError("flooder: " + s.message());
      sockets_.push_back(std::move(*s));
      requests_.push_back(Request(i, {}));
    }
    return Ok{};
  }

  // Every Subscribe once, as fast as the sockets take them.
  void Send(const net::Endpoint& server, FloodReport& report) {
    for (size_t i = 0; i < sockets_.size(); ++i) Send(i, server, report);
  }

  // Until `until_ns`: reads what comes back and, proven, answers each Challenge with the Subscribe again.
  void Answer(const net::Endpoint& server, bool proven, uint64_t until_ns, FloodReport& report) {
    net::ReceiveBatch batch(8, net::ReceiveBatch::kDefaultSlotCapacity);
    std::vector<pollfd> fds;
    for (const net::UdpSocket& s : sockets_) fds.push_back({s.fd(), POLLIN, 0});
    while (MonotonicNowNs() < until_ns) {
      if (::poll(fds.data(), fds.size(), 10) <= 0) continue;
      for (size_t i = 0; i < fds.size(); ++i) {
        if (fds[i].revents == 0) continue;
        const int n = sockets_[i].Receive(batch);
        for (int k = 0; k < n; ++k) {
          const std::span<const uint8_t> d = batch[static_cast<size_t>(k)].bytes;
          ++report.answers;
          report.answer_bytes += d.size();
          if (!proven || native::Inspect(d).kind != native::MessageKind::kChallenge) continue;
          const std::span<const uint8_t> token = native::ChallengeToken(*fb::GetChallenge(d.data()));
          requests_[i] = Request(i, {token.begin(), token.end()});
          Send(i, server, report);
        }
      }
    }
  }

 private:
  std::vector<uint8_t> Request(size_t i, std::vector<uint8_t> token) {
    SubscriptionRequest r;
    r.stream = "mocap";  // the live stream itself: the worst case
    r.request_id = i + 1;
    r.target = MakeSyntheticTarget(parents_, static_cast<uint32_t>(1000 + i));
    r.token = std::move(token);
    flatbuffers::FlatBufferBuilder b;
    native::BuildSubscription(b, r);
    return {b.GetBufferPointer(), b.GetBufferPointer() + b.GetSize()};
  }
  void Send(size_t i, const net::Endpoint& server, FloodReport& report) {
    if (sockets_[i].SendTo(requests_[i], server) >= 0) {
      ++report.flood_datagrams;
      report.flood_bytes += requests_[i].size();
    }
  }

  std::vector<int> parents_;
  std::vector<net::UdpSocket> sockets_;
  std::vector<std::vector<uint8_t>> requests_;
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
  Result<ServerProcess> server = ServerProcess::Start();
  if (!server) return server.error();
  Result<CharacterFile> cmu = LoadCharacter("cmu", SkeletonOnly());
  if (!cmu) return cmu.error();
  Flooder flooder;
  if (Status s = flooder.Open(options); !s) return s.error();

  // The live source, at the rate asked, announcing again every second.
  Result<client::Sender> sender = client::Sender::Open(server->ingress(), "mocap");
  if (!sender) return sender.error();
  if (Status a = sender->Announce(cmu->skeleton); !a) return a.error();
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> frames_sent{0};
  const uint64_t period = static_cast<uint64_t>(1e9 / options.rate_hz);
  std::thread source([&] {
    std::vector<Quat> pose(cmu->skeleton.size(), kIdentityQuat);
    uint64_t next = MonotonicNowNs(), next_announce = next + 1'000'000'000;
    while (!stop.load(std::memory_order_relaxed)) {
      const uint64_t now = MonotonicNowNs();
      if (now < next) {
        std::this_thread::sleep_for(std::chrono::nanoseconds(std::min<uint64_t>(next - now, 1'000'000)));
        continue;
      }
      if (now >= next_announce) (void)sender->Announce(cmu->skeleton), next_announce += 1'000'000'000;
      (void)sender->SendFrame(pose, Vec3(0, 90, 0), now);  // a refused send is a lost frame, counted as one
      frames_sent.fetch_add(1, std::memory_order_relaxed);
      next += period;
    }
  });

  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  SubscriptionRequest request;
  request.stream = "mocap";
  request.character = "humanik";
  Result<client::Subscriber> live = client::Subscriber::Subscribe(server->subscribers(), request);
  if (!live) {
    stop = true;
    source.join();
    return live.error();
  }

  // Control traffic while frames flow (the server is in its blocking fast path by now).
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  for (int i = 0; i < 100; ++i) {  // within the per-host request rate (100 a second)
    const uint64_t start = MonotonicNowNs();
    if (live->RequestStats()) report.stats_round_trip.Record(MonotonicNowNs() - start);
    std::this_thread::sleep_for(std::chrono::microseconds(9000 + 37 * i % 5000));  // at every phase of the frame interval
  }
  for (int i = 0; i < 30; ++i) {
    const uint64_t start = MonotonicNowNs();
    if (Result<client::Subscriber> other = client::Subscriber::Subscribe(server->subscribers(), request); other) {
      report.subscribe_to_ok.Record(MonotonicNowNs() - start);
    }
    std::this_thread::sleep_for(std::chrono::microseconds(9100 + 53 * i % 5000));
  }

  // The phases, by capture time: fixed before the receiving thread starts, which only reads them.
  const uint64_t t0 = MonotonicNowNs() + 300'000'000;  // past the subscription's own start
  const uint64_t t1 = t0 + static_cast<uint64_t>(options.quiet_seconds * 1e9);
  const uint64_t t2 = t1 + static_cast<uint64_t>(options.flood_seconds * 1e9);
  Watch watches[2] = {{t0, t1, 0, &report.quiet}, {t1, t2, 0, &report.flood}};
  std::thread receiver([&] {
    client::TargetFrame frame;
    frame.rotations.reserve(kMaxJoints);
    uint64_t last = 0;
    while (!stop.load(std::memory_order_relaxed)) {
      if (!live->WaitForFrame(last, std::chrono::milliseconds(50), frame) || frame.sequence == last) continue;
      last = frame.sequence;
      for (Watch& w : watches) {
        if (frame.capture_time_ns < w.start_ns || frame.capture_time_ns >= w.end_ns) continue;
        ++w.phase->kept;
        w.phase->latency.Record(frame.client_receive_time_ns - frame.capture_time_ns);
        if (w.last_receive_ns != 0) w.phase->max_gap_ns = std::max(w.phase->max_gap_ns, frame.client_receive_time_ns - w.last_receive_ns);
        w.last_receive_ns = frame.client_receive_time_ns;
      }
    }
  });
  const auto sleep_until = [](uint64_t t) {
    while (MonotonicNowNs() < t) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  };
  // Frames sent per phase, by the source's count at the boundaries; frames kept are those the live
  // reader saw (WaitForFrame), by capture time.
  sleep_until(t0);
  uint64_t sent0 = frames_sent.load();
  sleep_until(t1);
  report.quiet.sent = frames_sent.load() - sent0;
  sent0 = frames_sent.load();
  flooder.Send(server->subscribers(), report);
  flooder.Answer(server->subscribers(), options.proven, t2, report);
  sleep_until(t2);
  report.flood.sent = frames_sent.load() - sent0;
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the phase's last frames in flight
  report.peak_rss = server->PeakRss();
  report.rss_after = server->Rss();
  if (Result<StatsInfo> stats = live->RequestStats(); stats) {
    for (const auto& [reason, count] : stats->drops) {
      if (reason == DropReasonName(DropReason::kUnproven)) report.unproven = count;
      if (reason == DropReasonName(DropReason::kSubscriptionLimit)) report.limited = count;
    }
    report.subscribers_after = stats->subscribers;
  }
  stop = true;
  source.join();
  receiver.join();
  return report;
}

std::string FormatFloodReport(const FloodReport& r) {
  const FloodBenchOptions& o = r.options;
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line,
                "flood: %zu %s Subscribes with %zu-joint skeletons from %zu addresses, against a %.0f fps stream to one "
                "live subscriber\n",
                o.subscribes, o.proven ? "proven (challenges answered)" : "forged", o.joints, o.hosts, o.rate_hz);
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

}  // namespace animera::bench
