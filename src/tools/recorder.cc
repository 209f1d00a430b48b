// SPDX-License-Identifier: MIT
#include "tools/recorder.h"

#include <poll.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <vector>

#include <flatbuffers/flatbuffers.h>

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
  uint64_t request_id = 0;
  std::vector<uint8_t> subscribe_bytes, heartbeat_bytes, unsubscribe_bytes;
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
    Result<native::SubscriptionDatagrams> datagrams = native::BuildSubscriptionDatagrams(options.subscription, where);
    if (!datagrams) return datagrams.error();
    s->request_id = datagrams->request_id;
    s->subscribe_bytes = std::move(datagrams->subscribe);
    s->heartbeat_bytes = std::move(datagrams->heartbeat);
    s->unsubscribe_bytes = std::move(datagrams->unsubscribe);
    Result<net::UdpSocket> socket = net::UdpSocket::Bind(net::Endpoint::Any(options.server.family(), 0), options.socket);
    if (!socket) return MakeError(where + ": " + socket.message());
    // Connected: only the server's datagrams are delivered, and an ICMP refusal shows as an error.
    if (Status c = socket->Connect(options.server); !c) return MakeError(where + ": " + c.message());
    s->socket = std::move(*socket);
    if (options.description.empty()) {
      options.description = "subscribe " + options.server.ToString() + " stream " + options.subscription.stream;
    }
  } else {
    Result<net::UdpSocket> socket = net::UdpSocket::Bind(*options.listen, options.socket);
    if (!socket) return MakeError("record: " + socket.message());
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

  // Subscription state: waiting for the first answer to a Subscribe, then held (Pending or Ok) with
  // heartbeats.
  enum class Phase { kListening, kWaiting, kHeld } phase = s.subscribe ? Phase::kWaiting : Phase::kListening;
  const uint64_t start = net::MonotonicNowNs();
  const uint64_t end = o.duration_seconds > 0 ? start + static_cast<uint64_t>(o.duration_seconds * 1e9) : kNever;
  const uint64_t ack_timeout_ns = static_cast<uint64_t>(std::max<int64_t>(1, o.ack_timeout.count())) * 1'000'000;
  const int attempts = std::max(1, o.subscribe_attempts);
  const uint64_t spacing = ack_timeout_ns / static_cast<uint64_t>(attempts);
  uint64_t wait_deadline = start + ack_timeout_ns, next_subscribe = start, heartbeat_ns = 1'000'000'000;
  uint64_t next_heartbeat = kNever;
  int sent_attempts = 0;
  bool resubscribing = false;  // after the server forgot us: resend until answered, however long

  const auto send = [&](const std::vector<uint8_t>& bytes, uint64_t& counter) {
    if (s.socket.Send(bytes) < 0) {
      ++r.send_failures;
    } else {
      ++counter;
    }
  };
  const auto on_ack = [&](std::span<const uint8_t> bytes, uint64_t now) {
    if (native::Inspect(bytes).drop != DropReason::kNone) return;
    const AckInfo ack = native::ReadSubscriptionAck(*flatbuffers::GetRoot<fb::SubscriptionAck>(bytes.data()));
    if (ack.request_id != s.request_id) return;
    if (ack.status == AckStatus::kError) {
      if (phase == Phase::kWaiting) {
        r.failure = where + ": refused by the server: " + ack.message;
        return;
      }
      // The server no longer knows us (it restarted): subscribe again.
      phase = Phase::kWaiting;
      resubscribing = true;
      sent_attempts = 0;
      next_subscribe = now;
      wait_deadline = now + ack_timeout_ns;
      next_heartbeat = kNever;
      return;
    }
    if (ack.heartbeat_interval_ms > 0) heartbeat_ns = uint64_t{ack.heartbeat_interval_ms} * 1'000'000;
    if (phase == Phase::kWaiting) next_heartbeat = now + heartbeat_ns;
    phase = Phase::kHeld;  // the server holds a subscription, to end with an Unsubscribe
    resubscribing = false;
  };

  uint64_t last_arrival = 0;
  while (r.failure.empty()) {
    uint64_t now = net::MonotonicNowNs();
    if (stop != nullptr && stop->load(std::memory_order_relaxed)) {
      r.stopped = true;
      break;
    }
    if (now >= end) break;
    if (phase == Phase::kWaiting) {
      if (!resubscribing && now >= wait_deadline) {
        r.failure = where + ": no answer within " + std::to_string(o.ack_timeout.count()) + " ms (" +
                    std::to_string(sent_attempts) + " attempts); is the server running, and is this its subscriber port?";
        break;
      }
      if ((resubscribing || sent_attempts < attempts) && now >= next_subscribe) {
        send(s.subscribe_bytes, r.subscribes);
        ++sent_attempts;
        next_subscribe += spacing;
      }
    } else if (phase == Phase::kHeld && now >= next_heartbeat) {
      send(s.heartbeat_bytes, r.heartbeats);
      next_heartbeat += heartbeat_ns;
      if (next_heartbeat <= now) next_heartbeat = now + heartbeat_ns;  // after a stall, no burst
    }
    if (Status f = writer.FlushIfDue(now); !f) {
      r.failure = f.message();
      break;
    }

    uint64_t wake = std::min({end, now + kMaxWaitNs, writer.next_flush_ns()});
    if (phase == Phase::kWaiting) {
      if (!resubscribing) wake = std::min(wake, wait_deadline);
      if (resubscribing || sent_attempts < attempts) wake = std::min(wake, next_subscribe);
    }
    if (phase == Phase::kHeld) wake = std::min(wake, next_heartbeat);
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
        // Each datagram's own kernel arrival stamp, kept in order: replay reproduces these intervals.
        last_arrival = std::max(last_arrival, net::ArrivalMonotonicNs(d, realtime_offset));
        if (Status a = writer.Append(d.bytes, last_arrival); !a) {
          r.failure = a.message();
          break;
        }
        if (osc::LooksLikeOsc(d.bytes)) {
          CountOsc(d.bytes, r);
        } else if (HasIdentifier(d.bytes, fb::TargetFrameIdentifier()) || HasIdentifier(d.bytes, fb::SourceFrameIdentifier())) {
          ++r.frames;
        } else if (HasIdentifier(d.bytes, fb::SubscriptionAckIdentifier())) {
          ++r.acks;
          if (s.subscribe) on_ack(d.bytes, d.receive_time_ns);
        }
      }
      if (!r.failure.empty() || static_cast<size_t>(n) < s.batch.capacity()) break;
    }
  }

  if (phase == Phase::kHeld) {
    uint64_t unsubscribes = 0;
    send(s.unsubscribe_bytes, unsubscribes);
  }
  const Status closed = writer.Close();
  if (!closed && r.failure.empty()) r.failure = closed.message();
  r.records = writer.records_written();
  r.bytes = writer.bytes();
  r.duration_ns = net::MonotonicNowNs() - start;
  return r;
}

}  // namespace animera::tools
