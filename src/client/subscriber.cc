// SPDX-License-Identifier: MIT
#include "client/subscriber.h"

#include "client/subscriber_core.h"

namespace animera::client {

using Clock = std::chrono::steady_clock;

Subscriber::Subscriber(std::unique_ptr<Core> core) : core_(std::move(core)) {}
Subscriber::Subscriber(Subscriber&&) noexcept = default;
Subscriber& Subscriber::operator=(Subscriber&&) noexcept = default;
Subscriber::~Subscriber() = default;

Result<Subscriber> Subscriber::Subscribe(const net::Endpoint& server, SubscriptionRequest request,
                                         const SubscriberOptions& options) {
  const std::string where = "subscription to stream '" + request.stream + "' at " + server.ToString();
  if (!server.valid()) return MakeError(where + ": no server address");
  if (request.stream.empty()) return MakeError(where + ": the stream name is empty");
  Result<net::UdpSocket> socket = net::UdpSocket::Bind(net::Endpoint::Any(server.family(), 0), options.socket);
  if (!socket) return MakeError(where + ": " + socket.message());

  auto core = std::make_unique<Core>();
  core->server = server;
  core->stream = request.stream;
  core->where = where;
  core->socket = std::move(*socket);
  core->key = options.key;
  core->wake_fd = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (core->wake_fd < 0) return MakeError(where + ": eventfd: " + net::ErrnoText(errno));

  SessionOptions session_options;
  session_options.ack_timeout_ns = static_cast<uint64_t>(std::max<int64_t>(1, options.ack_timeout.count())) * 1'000'000;
  session_options.attempts = options.send_attempts;
  session_options.heartbeat_interval_ns = static_cast<uint64_t>(std::max<int64_t>(0, options.heartbeat_interval.count())) * 1'000'000;
  session_options.silence_ns = static_cast<uint64_t>(std::max<int64_t>(1, options.silence.count())) * 1'000'000;
  const uint64_t start = net::MonotonicNowNs();
  Result<SubscriptionSession> session = SubscriptionSession::Create(std::move(request), where, session_options, start);
  if (!session) return session.error();
  core->session.emplace(std::move(*session));
  core->request_id = core->session->request_id();

  // Until Ok: the session resends, answers challenges and heartbeats a pending subscription; frames
  // arriving meanwhile are kept.
  const uint64_t deadline = start + session_options.ack_timeout_ns;
  for (;;) {
    const uint64_t now = net::MonotonicNowNs();
    core->SendDue(now);
    const SubscriptionSession& s = *core->session;
    if (s.state() == SubscriptionSession::State::kActive) break;
    if (s.state() == SubscriptionSession::State::kFailed) return MakeError(s.failure());
    if (now >= deadline && s.state() == SubscriptionSession::State::kPending) {
      return MakeError(where + ": still pending after " + Ms(options.ack_timeout) +
                       " (the stream has not announced its skeleton): " + s.ack()->message);
    }
    pollfd fd{core->socket.fd(), POLLIN, 0};
    ::poll(&fd, 1, Core::PollMsUntil(now, std::min(deadline, s.next_wake_ns())));
    core->Drain();
  }
  core->heartbeat_interval_ms.store(static_cast<int64_t>(core->session->heartbeat_interval_ns() / 1'000'000));

  Core* running = core.get();
  core->thread = std::thread([running] { running->Run(); });
  return Subscriber(std::move(core));
}

Result<Subscriber> Subscriber::Join(const net::Endpoint& group, std::string stream, const SubscriberOptions& options) {
  const std::string where = "stream '" + stream + "' of group " + group.ToString();
  if (!group.is_multicast() || group.port() == 0) return MakeError(where + ": not a multicast group and port");
  if (stream.empty()) return MakeError(where + ": the stream name is empty");
  net::SocketOptions socket_options = options.socket;
  socket_options.reuse_address = true;
  Result<net::UdpSocket> socket = net::UdpSocket::Bind(group, socket_options);
  if (!socket) return MakeError(where + ": " + socket.message());
  if (Status s = socket->JoinGroup(group, options.interface); !s) return MakeError(where + ": " + s.message());

  auto core = std::make_unique<Core>();
  core->server = group;
  core->stream = std::move(stream);
  core->where = where;
  core->socket = std::move(*socket);
  core->key = options.key;
  core->joined = true;
  core->wake_fd = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (core->wake_fd < 0) return MakeError(where + ": eventfd: " + net::ErrnoText(errno));
  const uint64_t deadline = net::MonotonicNowNs() + static_cast<uint64_t>(std::max<int64_t>(1, options.ack_timeout.count())) * 1'000'000;
  while (!core->described_generation) {
    const uint64_t now = net::MonotonicNowNs();
    if (now >= deadline) {
      return MakeError(where + ": no description of the stream within " + Ms(options.ack_timeout) + " (" +
                       std::to_string(core->datagrams.load()) + " datagrams received; is a server sending it to the group?)");
    }
    pollfd fd{core->socket.fd(), POLLIN, 0};
    ::poll(&fd, 1, Core::PollMsUntil(now, deadline));
    core->Drain();
  }
  Core* running = core.get();
  core->thread = std::thread([running] { running->Run(); });
  return Subscriber(std::move(core));
}

namespace {

void CopyOut(const FrameStore::Header& h, const std::string& stream, TargetFrame& out) {
  if (out.stream != stream) out.stream = stream;
  out.sequence = h.sequence;
  out.capture_time_ns = h.capture_time_ns;
  out.source_send_time_ns = h.source_send_time_ns;
  out.server_receive_time_ns = h.server_receive_time_ns;
  out.server_send_time_ns = h.server_send_time_ns;
  out.client_receive_time_ns = h.client_receive_time_ns;
  out.root_position = h.root_position;
  out.root_joint = h.root_joint;
  out.retarget_generation = h.retarget_generation;
  out.source_session = h.source_session;
  out.pose_time_ns = h.pose_time_ns;
  out.timecode = timing::UnpackTimecode(h.timecode);
}

}  // namespace

bool Subscriber::Latest(TargetFrame& out) const {
  FrameStore::Header h;
  if (!core_->store.Read(h, out.rotations)) return false;
  CopyOut(h, core_->stream, out);
  return true;
}

uint64_t Subscriber::kept_frames() const { return core_->kept.load(std::memory_order_acquire); }

bool Subscriber::Recent(uint64_t index, TargetFrame& out) const {
  if (index >= kept_frames()) return false;
  FrameStore::Header h;
  // The slot may hold a newer frame by now (or be mid-write, which Read waits out): it says which it is.
  if (!core_->recent[index % kRecentFrames].Read(h, out.rotations) || h.kept_index != index) return false;
  CopyOut(h, core_->stream, out);
  return true;
}

bool Subscriber::WaitForFrame(uint64_t after_sequence, std::chrono::nanoseconds timeout, TargetFrame& out) const {
  Core& c = *core_;
  const Clock::time_point deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(timeout);
  c.waiters.fetch_add(1, std::memory_order_seq_cst);
  std::atomic_thread_fence(std::memory_order_seq_cst);  // HandleFrame says why
  bool got = false;
  {
    std::unique_lock lock(c.wait_mutex);
    for (;;) {
      if (Latest(out) && out.sequence > after_sequence) {
        got = true;
        break;
      }
      if (c.wait_cv.wait_until(lock, deadline) == std::cv_status::timeout) {
        got = Latest(out) && out.sequence > after_sequence;
        break;
      }
    }
  }
  c.waiters.fetch_sub(1, std::memory_order_seq_cst);
  return got;
}

Result<StatsInfo> Subscriber::RequestStats(std::chrono::milliseconds timeout) {
  Core& c = *core_;
  if (c.joined) return MakeError(c.where + ": joined a group, so there is no server to ask for stats");
  const uint64_t id = c.next_stats_id.fetch_add(1, std::memory_order_relaxed);
  flatbuffers::FlatBufferBuilder builder;
  const Clock::time_point start = Clock::now(), deadline = start + timeout;
  const auto spacing = std::chrono::duration_cast<Clock::duration>(timeout) / kStatsSends;
  Clock::time_point next_send = start;
  int sends = 0;
  uint64_t token_changes = ~uint64_t{0};  // the request is built again with each new token
  std::unique_lock lock(c.stats_mutex);
  for (;;) {
    const auto found = std::find_if(c.stats_replies.begin(), c.stats_replies.end(),
                                    [id](const StatsInfo& s) { return s.request_id == id; });
    if (found != c.stats_replies.end()) {
      StatsInfo info = std::move(*found);
      c.stats_replies.erase(found);
      return info;
    }
    const Clock::time_point now = Clock::now();
    if (now >= deadline) {
      return MakeError("stats request to " + c.server.ToString() + ": no reply within " + Ms(timeout) + " (" +
                       std::to_string(sends) + " attempts)");
    }
    // A new token (a Challenge answered this request, or the session's was renewed): send at once.
    const uint64_t changes = c.stats_token_changes.load(std::memory_order_relaxed);
    const bool new_token = changes != token_changes;
    if (new_token) {
      token_changes = changes;
      native::BuildStatsRequest(builder, id, c.stats_token);
    }
    if ((sends < kStatsSends && now >= next_send) || (new_token && sends > 0)) {
      lock.unlock();
      c.SendControl(native::Bytes(builder));
      lock.lock();
      ++sends;
      next_send = now + spacing;
      continue;
    }
    c.stats_cv.wait_until(lock, sends < kStatsSends ? std::min(deadline, next_send) : deadline);
  }
}

AckInfo Subscriber::ack() const {
  std::optional<AckInfo> ack = core_->LatestAck();
  return ack ? std::move(*ack) : AckInfo{};
}

SubscriberCounters Subscriber::counters() const {
  const Core& c = *core_;
  SubscriberCounters out;
  out.datagrams = c.datagrams.load(std::memory_order_relaxed);
  out.frames = c.frames.load(std::memory_order_relaxed);
  out.acks = c.acks.load(std::memory_order_relaxed);
  out.descriptions = c.descriptions.load(std::memory_order_relaxed);
  out.stats = c.stats.load(std::memory_order_relaxed);
  out.challenges = c.challenges.load(std::memory_order_relaxed);
  out.heartbeats_sent = c.heartbeats_sent.load(std::memory_order_relaxed);
  out.send_failures = c.send_failures.load(std::memory_order_relaxed);
  out.receive_errors = c.receive_errors.load(std::memory_order_relaxed);
  for (size_t i = 0; i < out.drops.size(); ++i) out.drops[i] = c.drops[i].load(std::memory_order_relaxed);
  return out;
}

const net::Endpoint& Subscriber::server() const { return core_->server; }
net::Endpoint Subscriber::local_endpoint() const { return core_->socket.LocalEndpoint(); }
const std::string& Subscriber::stream() const { return core_->stream; }
uint64_t Subscriber::request_id() const { return core_->request_id; }
std::chrono::milliseconds Subscriber::heartbeat_interval() const {
  return std::chrono::milliseconds(core_->heartbeat_interval_ms.load(std::memory_order_relaxed));
}

}  // namespace animera::client
