// SPDX-License-Identifier: MIT
#include "tools/player.h"

#include <signal.h>
#include <time.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include <flatbuffers/flatbuffers.h>

#include "base/text_reader.h"
#include "client/sender.h"
#include "net/udp_socket.h"
#include "protocols/native/messages.h"
#include "tools/playhead.h"

namespace animera::tools {
namespace {

std::atomic<bool> g_stop{false};

void OnStopSignal(int signal_number) {
  // A second signal means the clean stop is not wanted (or is stuck): die of it as usual.
  if (g_stop.exchange(true)) {
    ::signal(signal_number, SIG_DFL);
    ::raise(signal_number);
  }
}

}  // namespace

bool WaitUntilOrStop(const Pacer& pacer, uint64_t deadline_ns, const std::atomic<bool>* stop, uint64_t& now_ns) {
  constexpr uint64_t kSlice = 50'000'000;
  if (stop != nullptr) {
    for (;;) {
      now_ns = net::MonotonicNowNs();
      if (stop->load(std::memory_order_relaxed)) return false;
      if (deadline_ns <= now_ns + kSlice) break;
      const uint64_t wake = now_ns + kSlice;
      const timespec t{static_cast<time_t>(wake / 1'000'000'000), static_cast<long>(wake % 1'000'000'000)};
      // EINTR (a signal) returns early, which is the point: the flag is looked at again.
      ::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, nullptr);
    }
  }
  now_ns = pacer.WaitUntil(deadline_ns);
  return true;
}

const std::atomic<bool>* StopOnSignals() {
  static const bool installed = [] {
    struct sigaction action {};
    action.sa_handler = OnStopSignal;
    sigemptyset(&action.sa_mask);
    ::sigaction(SIGINT, &action, nullptr);
    ::sigaction(SIGTERM, &action, nullptr);
    return true;
  }();
  (void)installed;
  return &g_stop;
}

std::string PlayReport::Format() const {
  char text[256];
  const double seconds = static_cast<double>(duration_ns) / 1e9;
  std::snprintf(text, sizeof text, "sent %llu frames in %.3f s (%.2f fps intended), %llu announcements%s; ",
                static_cast<unsigned long long>(frames), seconds, period_ns ? 1e9 / static_cast<double>(period_ns) : 0.0,
                static_cast<unsigned long long>(announcements), stopped ? ", stopped" : "");
  std::string out = text + interval_error.Format();
  if (frames_failed > 0 || announcements_failed > 0) {
    std::snprintf(text, sizeof text, "\nsend failures: %llu of %llu frames, %llu of %llu announcements (first: ",
                  static_cast<unsigned long long>(frames_failed), static_cast<unsigned long long>(frames),
                  static_cast<unsigned long long>(announcements_failed), static_cast<unsigned long long>(announcements));
    out += text + first_failure + ")";
  }
  return out;
}

namespace {

// Where the frames go: our protocol through client::Sender, or an emulated system's datagrams.
class Outlet {
 public:
  virtual ~Outlet() = default;
  // The first announcement, then the repeats (the same bytes, or the emulator's description again).
  virtual Status Announce() = 0;
  virtual client::SendStatus Repeat() = 0;
  // Frame f of the motion, the k-th sent, due at `deadline`.
  virtual client::SendStatus Send(const Motion& motion, size_t f, uint64_t k, uint64_t deadline, uint64_t elapsed_ns) = 0;
  // Answers the requests waiting on the socket; returns how many there were.
  virtual uint64_t Answer() { return 0; }
  virtual uint64_t sequence() const = 0;
};

class NativeOutlet final : public Outlet {
 public:
  static Result<std::unique_ptr<Outlet>> Open(const Skeleton& skeleton, const PlayOptions& options, const std::string& where) {
    client::SenderOptions sender_options;
    sender_options.session = options.session;
    sender_options.key = options.key;
    std::vector<client::Sender> senders;
    std::vector<net::Endpoint> servers = {options.server};
    servers.insert(servers.end(), options.also_to.begin(), options.also_to.end());
    for (const net::Endpoint& server : servers) {
      Result<client::Sender> sender = client::Sender::Open(server, options.stream, sender_options);
      if (!sender) return MakeError(where + ": " + sender.message());
      sender_options.session = sender->session();  // every server sees the one source
      senders.push_back(std::move(*sender));
    }
    auto outlet = std::unique_ptr<NativeOutlet>(new NativeOutlet(skeleton, std::move(senders)));
    // Re-announcements send these bytes as they are, so the loop builds nothing.
    native::BuildSkeletonAnnouncement(outlet->announcement_, options.stream, outlet->senders_[0].session(), skeleton);
    if (outlet->announcement_.GetSize() > kMaxDatagram) {
      return MakeError(where + ": the announcement of " + QuotedName(skeleton.name()) + " (" + std::to_string(skeleton.size()) +
                       " joints) takes " + std::to_string(outlet->announcement_.GetSize()) + " bytes, more than one datagram");
    }
    return std::unique_ptr<Outlet>(std::move(outlet));
  }
  // Each returns the first server's failure, if any; every server is sent to regardless.
  Status Announce() override {
    Status first = Ok{};
    for (client::Sender& s : senders_) {
      if (Status sent = s.Announce(skeleton_); !sent && first) first = sent;
    }
    return first;
  }
  client::SendStatus Repeat() override {
    return ForEach([this](client::Sender& s) { return s.transport().Send(native::Bytes(announcement_)); });
  }
  client::SendStatus Send(const Motion& motion, size_t f, uint64_t, uint64_t deadline, uint64_t) override {
    return ForEach([&](client::Sender& s) { return s.SendFrame(motion.Frame(f), motion.root_positions[f], deadline); });
  }
  uint64_t sequence() const override { return senders_[0].sequence(); }

 private:
  NativeOutlet(const Skeleton& skeleton, std::vector<client::Sender> senders) : skeleton_(skeleton), senders_(std::move(senders)) {}
  template <class F>
  client::SendStatus ForEach(F send) {
    client::SendStatus first;
    for (client::Sender& s : senders_) {
      if (client::SendStatus sent = send(s); !sent && first) first = sent;
    }
    return first;
  }
  const Skeleton& skeleton_;
  std::vector<client::Sender> senders_;  // the first to options.server, then one per options.also_to
  flatbuffers::FlatBufferBuilder announcement_;
};

class EmulatedOutlet final : public Outlet {
 public:
  static Result<std::unique_ptr<Outlet>> Open(const PlayOptions& options, const std::string& where) {
    const net::Endpoint local = options.bind ? *options.bind : net::Endpoint::Any(options.server.family(), 0);
    Result<net::UdpSocket> socket = net::UdpSocket::Bind(local);
    if (!socket) return MakeError(where + ": " + socket.message());
    return std::unique_ptr<Outlet>(new EmulatedOutlet(*options.emulator, options.server, std::move(*socket)));
  }
  Status Announce() override {
    const client::SendStatus s = Repeat();
    if (s) return Ok{};
    return MakeError(s.message());
  }
  client::SendStatus Repeat() override {
    datagrams_.Clear();
    emulator_.Describe(datagrams_);
    return SendAll(server_);
  }
  client::SendStatus Send(const Motion& motion, size_t f, uint64_t k, uint64_t, uint64_t elapsed_ns) override {
    datagrams_.Clear();
    emulator_.Encode({motion.Frame(f), motion.root_positions[f], k, elapsed_ns}, datagrams_);
    sequence_ = k + 1;
    return SendAll(server_);
  }
  uint64_t Answer() override {
    uint64_t answered = 0;
    while (socket_.Receive(requests_) > 0) {
      for (const net::ReceivedDatagram& d : requests_.datagrams()) {
        datagrams_.Clear();
        emulator_.Answer(d.bytes, datagrams_);
        (void)SendAll(d.sender);  // a client that went away is no failure of the stream
        ++answered;
      }
    }
    return answered;
  }
  uint64_t sequence() const override { return sequence_; }

 private:
  EmulatedOutlet(emulators::Emulator& emulator, net::Endpoint server, net::UdpSocket socket)
      : emulator_(emulator), server_(server), socket_(std::move(socket)), requests_(8, kMaxDatagram) {}
  // Every datagram; the first failure is the one reported.
  client::SendStatus SendAll(const net::Endpoint& to) {
    int first = 0;
    for (size_t i = 0; i < datagrams_.size(); ++i) {
      const int r = socket_.SendTo(datagrams_[i], to);
      if (r < 0 && first == 0) first = r;
    }
    return first == 0 ? client::SendStatus() : client::SendStatus::System(-first, to);
  }
  emulators::Emulator& emulator_;
  net::Endpoint server_;
  net::UdpSocket socket_;
  net::ReceiveBatch requests_;
  emulators::Datagrams datagrams_;
  uint64_t sequence_ = 0;
};

}  // namespace

Result<PlayReport> Play(const Skeleton& skeleton, const Motion& motion, const PlayOptions& options,
                        const std::atomic<bool>* stop) {
  std::string where = "play to " + options.server.ToString();
  for (const net::Endpoint& also : options.also_to) where += ", " + also.ToString();
  if (options.stream.empty() && options.emulator == nullptr) return MakeError(where + ": the stream name is empty");
  if (options.emulator != nullptr && !options.also_to.empty()) return MakeError(where + ": an emulated system plays to one server");
  if (motion.frame_count() == 0) return MakeError(where + ": the capture has no frames");
  if (motion.joint_count != skeleton.size() || motion.rotations.size() != motion.frame_count() * motion.joint_count) {
    return MakeError(where + ": the motion has " + std::to_string(motion.joint_count) + " joints per frame, the skeleton " +
                     std::to_string(skeleton.size()));
  }
  if (!(options.fps >= 0) || !std::isfinite(options.fps)) return MakeError(where + ": the frame rate must be positive");
  if (!(options.speed > 0) || !std::isfinite(options.speed)) return MakeError(where + ": the speed must be positive");
  const double period_s = options.fps > 0 ? 1.0 / options.fps : motion.frame_time / options.speed;
  const double period_exact_ns = period_s * 1e9;
  if (!(period_exact_ns >= 1.0) || !std::isfinite(period_exact_ns)) {
    return MakeError(where + ": a frame period of " + std::to_string(period_s) + " s cannot be played");
  }
  Result<std::unique_ptr<Outlet>> opened =
      options.emulator != nullptr ? EmulatedOutlet::Open(options, where) : NativeOutlet::Open(skeleton, options, where);
  if (!opened) return opened.error();
  Outlet& outlet = **opened;

  PlayReport report;
  report.period_ns = static_cast<uint64_t>(std::llround(period_exact_ns));
  // A Status from the first announcement, a SendStatus from the rest: only the first failure is spelled
  // out, so a refusing server costs the frame loop a count, not an allocation per frame.
  const auto count_failure = [&report](const auto& s, uint64_t& failures) {
    if (s) return;
    ++failures;
    if (report.first_failure.empty()) report.first_failure = s.message();
  };
  ++report.announcements;
  count_failure(outlet.Announce(), report.announcements_failed);

  const size_t frame_count = motion.frame_count();
  const bool endless = options.loop || options.control != nullptr;
  uint64_t total = options.max_frames > 0 ? options.max_frames : (endless ? UINT64_MAX : frame_count);
  if (!endless && total > frame_count) total = frame_count;
  std::optional<Playhead> playhead;
  if (options.control != nullptr) playhead.emplace(frame_count);
  const uint64_t announce_ns = static_cast<uint64_t>(std::max(0.001, options.announce_interval_seconds) * 1e9);
  const Pacer pacer(options.spin_ns);
  // A millisecond's head start lets the announcement be read before the first frame arrives.
  const uint64_t start = net::MonotonicNowNs() + 1'000'000;
  uint64_t next_announce = start + announce_ns;
  uint64_t first_send = 0, last_send = 0;
  size_t f = 0;
  for (uint64_t k = 0; k < total; ++k) {
    const uint64_t deadline = start + static_cast<uint64_t>(std::llround(static_cast<double>(k) * period_exact_ns));
    uint64_t now = 0;
    if (!WaitUntilOrStop(pacer, deadline, stop, now)) {
      report.stopped = true;
      break;
    }
    if (playhead) {
      // The commands that came while waiting, applied just before the send they change.
      for (PlayerCommand command; options.control->Receive(command);) playhead->Apply(command);
      bool wrapped = false;
      f = playhead->Next(&wrapped);
      report.loops += wrapped ? 1 : 0;
    }
    count_failure(outlet.Send(motion, f, k, deadline, deadline - start), report.frames_failed);
    now = net::MonotonicNowNs();
    report.interval_error.Record(now, deadline);
    if (report.frames++ == 0) first_send = now;
    last_send = now;
    if (playhead) {
      options.control->Publish(playhead->Position());
    } else if (++f == frame_count) {
      f = 0;
      if (k + 1 < total) ++report.loops;
    }
    // After the frame, so neither an announcement nor an answer ever delays one.
    report.requests += outlet.Answer();
    if (now >= next_announce) {
      ++report.announcements;
      count_failure(outlet.Repeat(), report.announcements_failed);
      next_announce += announce_ns;
      if (next_announce <= now) next_announce = now + announce_ns;
    }
  }
  report.duration_ns = last_send - first_send;
  report.last_sequence = outlet.sequence();
  return report;
}

}  // namespace animera::tools
