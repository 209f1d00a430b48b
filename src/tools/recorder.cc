// SPDX-License-Identifier: MIT
#include "tools/recorder.h"

#include <poll.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <vector>

#include <flatbuffers/flatbuffers.h>

#include "client/session.h"
#include "protocols/osc/osc.h"

namespace animera::tools {
namespace {

constexpr uint64_t kMaxWaitNs = 100'000'000;
static_assert(kMaxPayload == kMaxDatagram, "a recording holds any datagram the protocol allows");

bool HasIdentifier(std::span<const uint8_t> d, const char* identifier) {
  return d.size() >= 8 && std::memcmp(d.data() + 4, identifier, 4) == 0;
}

// Counts a valid OSC datagram and the VMC frames it ends; osc::Read validates it first and allocates
// nothing.
void CountOsc(std::span<const uint8_t> d, RecordReport& r) {
  uint64_t applies = 0;
  const osc::ReadStatus status = osc::Read(d, [&](const osc::Message& m, osc::Arguments) {
    if (m.address == "/VMC/Ext/Blend/Apply") ++applies;
  });
  if (!status.ok()) return;
  ++r.osc;
  r.vmc_frames += applies;
}

std::string SizeText(uint64_t n) {
  char text[32];
  if (n < 10'000) {
    std::snprintf(text, sizeof text, "%llu bytes", static_cast<unsigned long long>(n));
  } else if (n < 10'000'000) {
    std::snprintf(text, sizeof text, "%.1f KB", static_cast<double>(n) / 1e3);
  } else {
    std::snprintf(text, sizeof text, "%.1f MB", static_cast<double>(n) / 1e6);
  }
  return text;
}

}  // namespace

std::string RecordReport::Format() const {
  char text[512];
  std::snprintf(text, sizeof text, "recorded %llu records (%s) in %.3f s: ", static_cast<unsigned long long>(records),
                SizeText(bytes).c_str(), static_cast<double>(duration_ns) / 1e9);
  std::string out = text;
  const bool native = osc == 0 || frames > 0 || acks > 0;
  if (native) {
    std::snprintf(text, sizeof text, "%llu frames, %llu acks", static_cast<unsigned long long>(frames),
                  static_cast<unsigned long long>(acks));
    out += text;
  }
  if (osc > 0) {
    std::snprintf(text, sizeof text, "%s%llu OSC datagrams, %llu VMC frames (Blend/Apply)", native ? ", " : "",
                  static_cast<unsigned long long>(osc), static_cast<unsigned long long>(vmc_frames));
    out += text;
  }
  if (subscribes > 0) {
    std::snprintf(text, sizeof text, "; %llu subscribes, %llu heartbeats sent", static_cast<unsigned long long>(subscribes),
                  static_cast<unsigned long long>(heartbeats));
    out += text;
  }
  if (too_large > 0) out += "; " + std::to_string(too_large) + " datagrams too large to record";
  if (unauthenticated > 0) out += "; " + std::to_string(unauthenticated) + " datagrams without a good tag of the key, not recorded";
  if (receive_errors > 0) out += "; " + std::to_string(receive_errors) + " receive errors";
  if (send_failures > 0) out += "; " + std::to_string(send_failures) + " sends refused";
  return out;
}

struct Recorder::State {
  RecordOptions options;
  std::optional<RecordingWriter> writer;
  net::UdpSocket socket;
  net::ReceiveBatch batch{1};
  bool subscribe = false;
  bool ran = false;
};

Recorder::Recorder(std::unique_ptr<State> state) : state_(std::move(state)) {}
Recorder::Recorder(Recorder&&) noexcept = default;
Recorder& Recorder::operator=(Recorder&&) noexcept = default;
Recorder::~Recorder() = default;

net::Endpoint Recorder::local_endpoint() const { return state_->socket.LocalEndpoint(); }

Result<Recorder> Recorder::Open(RecordOptions options) {
  auto s = std::make_unique<State>();
  s->subscribe = !options.listen.has_value();
  if (s->subscribe) {
    const std::string where = "subscription to stream '" + options.subscription.stream + "' at " + options.server.ToString();
    if (!options.server.valid()) return MakeError("record: no address to listen on or subscribe to");
    if (options.subscription.stream.empty()) return MakeError(where + ": the stream name is empty");
    // Checked now (a request too large for a datagram); Run starts the session itself.
    Result<client::SubscriptionSession> session = client::SubscriptionSession::Create(options.subscription, where, {}, 0);
    if (!session) return session.error();
    Result<net::UdpSocket> socket = net::UdpSocket::Bind(net::Endpoint::Any(options.server.family(), 0), options.socket);
    if (!socket) return MakeError(where + ": " + socket.message());
    // Connected: only the server's datagrams are delivered, and an ICMP refusal shows as an error.
    if (Status c = socket->Connect(options.server); !c) return MakeError(where + ": " + c.message());
    s->socket = std::move(*socket);
    if (options.description.empty()) {
      options.description = "subscribe " + options.server.ToString() + " stream " + options.subscription.stream;
    }
  } else {
    // A group is joined on a socket bound to it, which other receivers on this host may share.
    const bool group = options.listen->is_multicast();
    net::SocketOptions socket_options = options.socket;
    socket_options.reuse_address = socket_options.reuse_address || group;
    Result<net::UdpSocket> socket = net::UdpSocket::Bind(*options.listen, socket_options);
    if (!socket) return MakeError("record: " + socket.message());
    if (group) {
      if (Status joined = socket->JoinGroup(*options.listen, options.interface); !joined) return MakeError("record: " + joined.message());
    } else if (!options.interface.empty()) {
      return MakeError("record: --interface is for a multicast group, not " + options.listen->ToString());
    }
    s->socket = std::move(*socket);
    if (options.description.empty()) options.description = "listen " + s->socket.LocalEndpoint().ToString();
  }
  s->batch = net::ReceiveBatch(std::max<size_t>(1, options.receive_batch), net::ReceiveBatch::kDefaultSlotCapacity);
  Result<RecordingWriter> writer = RecordingWriter::Create(options.path, options.description, options.writer);
  if (!writer) return writer.error();
  s->writer.emplace(std::move(*writer));
  s->options = std::move(options);
  return Recorder(std::move(s));
}

RecordReport Recorder::Run(const std::atomic<bool>* stop) {
  State& s = *state_;
  RecordReport r;
  if (s.ran) {
    r.failure = "record: Run was already called";
    return r;
  }
  s.ran = true;
  const RecordOptions& o = s.options;
  RecordingWriter& writer = *s.writer;
  const std::string where = "subscription to stream '" + o.subscription.stream + "' at " + o.server.ToString();
  constexpr uint64_t kNever = UINT64_MAX;

  const uint64_t start = net::MonotonicNowNs();
  const uint64_t end = o.duration_seconds > 0 ? start + static_cast<uint64_t>(o.duration_seconds * 1e9) : kNever;
  // Subscribe mode: the session (client/session.h) says what to send when.
  std::optional<client::SubscriptionSession> session;
  if (s.subscribe) {
    client::SessionOptions so;
    so.ack_timeout_ns = static_cast<uint64_t>(std::max<int64_t>(1, o.ack_timeout.count())) * 1'000'000;
    so.attempts = o.subscribe_attempts;
    Result<client::SubscriptionSession> made = client::SubscriptionSession::Create(o.subscription, where, so, start);
    if (!made) {
      r.failure = made.message();
      return r;
    }
    session.emplace(std::move(*made));
  }
  const auto send = [&](std::span<const uint8_t> bytes) {
    SharedKey::Tag tag;
    std::span<const uint8_t> trailer;
    if (o.key) tag = o.key->TagOf(bytes), trailer = tag;
    return s.socket.Send(bytes, trailer);
  };
  const auto send_due = [&](uint64_t now) {
    for (;;) {
      const client::SubscriptionSession::Outgoing out = session->Next(now);
      if (out.bytes.empty()) return;
      if (send(out.bytes) < 0) {
        ++r.send_failures;
      } else {
        ++(out.kind == client::SubscriptionSession::Kind::kSubscribe ? r.subscribes : r.heartbeats);
      }
    }
  };

  // Says when the session enters an acknowledged state, once per subscription.
  bool acknowledged = false;
  const auto tell_acknowledged = [&] {
    using SessionState = client::SubscriptionSession::State;
    const SessionState state = session->state();
    const bool now_acknowledged = state == SessionState::kPending || state == SessionState::kActive;
    if (now_acknowledged && !acknowledged && o.progress != nullptr) {
      std::fprintf(o.progress, "record: subscribed (%s)\n", state == SessionState::kActive ? "live" : "pending: the stream has not started");
      std::fflush(o.progress);
    }
    acknowledged = now_acknowledged;
  };

  uint64_t last_arrival = 0;
  while (r.failure.empty()) {
    uint64_t now = net::MonotonicNowNs();
    if (stop != nullptr && stop->load(std::memory_order_relaxed)) {
      r.stopped = true;
      break;
    }
    if (now >= end) break;
    if (session) {
      send_due(now);
      if (session->state() == client::SubscriptionSession::State::kFailed) {
        r.failure = session->failure();
        break;
      }
    }
    if (Status f = writer.FlushIfDue(now); !f) {
      r.failure = f.message();
      break;
    }

    uint64_t wake = std::min({end, now + kMaxWaitNs, writer.next_flush_ns()});
    if (session) wake = std::min(wake, session->next_wake_ns());
    pollfd fd{s.socket.fd(), POLLIN, 0};
    const int timeout_ms = wake > now ? static_cast<int>((wake - now + 999'999) / 1'000'000) : 0;
    ::poll(&fd, 1, timeout_ms);  // EINTR (a signal) only brings the stop check forward

    for (;;) {
      const int n = s.socket.Receive(s.batch);
      if (n < 0) {
        // A refusal (the server is down) is reported once per ICMP message; the next call goes on.
        ++r.receive_errors;
        break;
      }
      if (n == 0) break;
      const int64_t realtime_offset = net::RealtimeMinusMonotonicNs();
      for (const net::ReceivedDatagram& d : s.batch.datagrams()) {
        ++r.datagrams;
        if (d.truncated || d.bytes.size() > kMaxPayload) {
          ++r.too_large;
          continue;
        }
        std::span<const uint8_t> bytes = d.bytes;
        if (o.key) {
          const std::optional<std::span<const uint8_t>> body = o.key->Verify(bytes);
          if (!body) {
            ++r.unauthenticated;
            continue;
          }
          bytes = *body;
        }
        // Each datagram's own kernel arrival stamp, kept in order: replay reproduces these intervals.
        last_arrival = std::max(last_arrival, net::ArrivalMonotonicNs(d, realtime_offset));
        if (Status a = writer.Append(bytes, last_arrival); !a) {
          r.failure = a.message();
          break;
        }
        if (osc::LooksLikeOsc(bytes)) {
          CountOsc(bytes, r);
        } else if (HasIdentifier(bytes, fb::TargetFrameIdentifier()) || HasIdentifier(bytes, fb::SourceFrameIdentifier())) {
          ++r.frames;
        } else if (HasIdentifier(bytes, fb::SubscriptionAckIdentifier())) {
          ++r.acks;
        }
        if (session) session->OnDatagram(bytes, d.receive_time_ns);
      }
      if (!r.failure.empty() || static_cast<size_t>(n) < s.batch.capacity()) break;
    }
    if (session) tell_acknowledged();
  }

  if (session) {
    if (const std::span<const uint8_t> bye = session->Unsubscribe(); !bye.empty() && send(bye) < 0) ++r.send_failures;
  }
  const Status closed = writer.Close();
  if (!closed && r.failure.empty()) r.failure = closed.message();
  r.records = writer.records_written();
  r.bytes = writer.bytes();
  r.duration_ns = net::MonotonicNowNs() - start;
  return r;
}

}  // namespace animera::tools
