// SPDX-License-Identifier: MIT
#include "client/subscriber.h"

#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <climits>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <string_view>
#include <thread>
#include <utility>

#include "base/seqlock.h"
#include "client/session.h"
#include "protocols/sequence.h"

namespace animera::client {
namespace {

using Clock = std::chrono::steady_clock;

// Frames are at most 16 KiB (kMaxJoints rotations); the slots are sized for any datagram so a large
// ack or stats reply is never cut.
constexpr size_t kReceiveSlots = 8;
constexpr int kStatsSends = 3;
constexpr size_t kStatsRepliesKept = 8;

std::string Ms(std::chrono::milliseconds d) { return std::to_string(d.count()) + " ms"; }

void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#else
  std::this_thread::yield();
#endif
}

// The newest frame, published by one writer under a sequence lock (base/seqlock.h): a reader whose
// copy overlapped a write copies again. Storage is sized once for kMaxJoints rotations.
class FrameStore {
 public:
  struct Header {
    uint64_t sequence = 0, capture_time_ns = 0, source_send_time_ns = 0, server_receive_time_ns = 0,
             server_send_time_ns = 0, client_receive_time_ns = 0;
    Vec3 root_position{0.0f};
    int32_t root_joint = -1;
    uint32_t retarget_generation = 0;
    uint32_t count = 0;  // rotations
    uint64_t source_session = 0;
    uint64_t pose_time_ns = 0;
    uint64_t kept_index = 0;  // the how-manyth frame kept, from 0
  };

  FrameStore() : lock_(kHeaderWords + Seqlock::WordsFor(kMaxJoints * sizeof(Quat))) {}

  // `rotations`: count * 16 bytes (x, y, z, w floats), any alignment.
  void Write(const Header& h, const uint8_t* rotations) {
    const uint64_t packed[kHeaderWords] = {
        h.sequence,
        h.capture_time_ns,
        h.source_send_time_ns,
        h.server_receive_time_ns,
        h.server_send_time_ns,
        h.client_receive_time_ns,
        Bits(h.root_position.x) | static_cast<uint64_t>(Bits(h.root_position.y)) << 32,
        Bits(h.root_position.z) | static_cast<uint64_t>(static_cast<uint32_t>(h.root_joint)) << 32,
        h.retarget_generation | static_cast<uint64_t>(h.count) << 32,
        h.source_session,
        h.pose_time_ns,
        h.kept_index,
    };
    lock_.BeginWrite();
    lock_.Store(0, std::as_bytes(std::span(packed)));
    lock_.Store(kHeaderWords, {reinterpret_cast<const std::byte*>(rotations), size_t{h.count} * sizeof(Quat)});
    lock_.EndWrite();
  }

  // False before the first Write. `rotations` is resized to the frame's count.
  bool Read(Header& h, std::vector<Quat>& rotations) const {
    for (;;) {
      uint64_t v = 0;
      if (!lock_.BeginRead(v)) {
        CpuRelax();
        continue;
      }
      if (v == 0) return false;
      uint64_t packed[kHeaderWords];
      lock_.Load(0, std::as_writable_bytes(std::span(packed)));
      // Checked before resizing, so a torn count never sizes the vector.
      if (!lock_.EndRead(v)) continue;
      const uint32_t count = static_cast<uint32_t>(packed[8] >> 32);
      rotations.resize(count);
      lock_.Load(kHeaderWords, std::as_writable_bytes(std::span(rotations)));
      if (!lock_.EndRead(v)) continue;
      h.sequence = packed[0];
      h.capture_time_ns = packed[1];
      h.source_send_time_ns = packed[2];
      h.server_receive_time_ns = packed[3];
      h.server_send_time_ns = packed[4];
      h.client_receive_time_ns = packed[5];
      h.root_position = Vec3(Float(packed[6]), Float(packed[6] >> 32), Float(packed[7]));
      h.root_joint = static_cast<int32_t>(static_cast<uint32_t>(packed[7] >> 32));
      h.retarget_generation = static_cast<uint32_t>(packed[8]);
      h.count = count;
      h.source_session = packed[9];
      h.pose_time_ns = packed[10];
      h.kept_index = packed[11];
      return true;
    }
  }

 private:
  static constexpr size_t kHeaderWords = 12;
  static uint32_t Bits(float f) { return std::bit_cast<uint32_t>(f); }
  static float Float(uint64_t low) { return std::bit_cast<float>(static_cast<uint32_t>(low)); }

  Seqlock lock_;
};

}  // namespace

struct Subscriber::Core {
  net::Endpoint server;
  std::string stream;
  std::string where;  // "subscription to stream 'x' at host:port", for messages
  uint64_t request_id = 0;
  net::UdpSocket socket;
  std::optional<SharedKey> key;
  net::ReceiveBatch batch{kReceiveSlots, net::ReceiveBatch::kDefaultSlotCapacity};
  int wake_fd = -1;  // an eventfd: the destructor's wake-up for the receive thread
  // Touched only by whoever receives: Subscribe's caller, then the receive thread (and the destructor
  // after it stopped).
  std::optional<SubscriptionSession> session;
  std::atomic<int64_t> heartbeat_interval_ms{1000};
  std::thread thread;
  std::atomic<bool> stop{false};

  FrameStore store;
  // The last kRecentFrames frames kept, frame k in recent[k % kRecentFrames], for Samplers; `kept`
  // counts them and is stored after the frame is.
  std::array<FrameStore, Subscriber::kRecentFrames> recent;
  std::atomic<uint64_t> kept{0};
  // Ordering state, touched only by whoever receives: Subscribe's caller, then the receive thread.
  bool have_frame = false;
  uint32_t generation = 0;
  uint64_t last_pose_time = 0;  // of the newest kept frame
  SequenceTracker order;  // within the current retarget generation

  std::atomic<int> waiters{0};
  std::mutex wait_mutex;
  std::condition_variable wait_cv;

  mutable std::mutex ack_mutex;
  std::optional<AckInfo> latest_ack;

  std::mutex stats_mutex;
  std::condition_variable stats_cv;
  std::vector<StatsInfo> stats_replies;
  std::vector<uint8_t> stats_token;  // the session's token, for stats requests from other threads
  std::atomic<uint64_t> stats_token_changes{0};
  std::atomic<uint64_t> next_stats_id{1};

  std::atomic<uint64_t> datagrams{0}, frames{0}, acks{0}, stats{0}, heartbeats_sent{0}, send_failures{0},
      receive_errors{0};
  std::array<std::atomic<uint64_t>, static_cast<size_t>(DropReason::kCount)> drops{};

  ~Core() {
    Stop();
    if (wake_fd >= 0) ::close(wake_fd);
  }

  void Drop(DropReason reason) { drops[static_cast<size_t>(reason)].fetch_add(1, std::memory_order_relaxed); }

  bool SendControl(std::span<const uint8_t> bytes) {
    SharedKey::Tag tag;
    std::span<const uint8_t> trailer;
    if (key) tag = key->TagOf(bytes), trailer = tag;
    if (socket.SendTo(bytes, server, trailer) < 0) {
      send_failures.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    return true;
  }

  std::optional<AckInfo> LatestAck() const {
    std::lock_guard lock(ack_mutex);
    return latest_ack;
  }

  // Receives until the socket is empty.
  void Drain() {
    for (;;) {
      const int n = socket.Receive(batch);
      if (n < 0) receive_errors.fetch_add(1, std::memory_order_relaxed);
      if (n <= 0) return;
      for (const net::ReceivedDatagram& d : batch.datagrams()) Handle(d);
      if (static_cast<size_t>(n) < batch.capacity()) return;
    }
  }

  void Handle(const net::ReceivedDatagram& d) {
    datagrams.fetch_add(1, std::memory_order_relaxed);
    if (d.truncated) return Drop(DropReason::kTooLarge);
    std::span<const uint8_t> bytes = d.bytes;
    if (key) {
      const std::optional<std::span<const uint8_t>> body = key->Verify(bytes);
      if (!body) return Drop(DropReason::kUnauthenticated);
      bytes = *body;
    }
    const native::Inspection inspection = native::Inspect(bytes);
    if (inspection.drop != DropReason::kNone) return Drop(inspection.drop);
    switch (inspection.kind) {
      case native::MessageKind::kTargetFrame:
        session->OnHeard(d.receive_time_ns);
        return HandleFrame(*flatbuffers::GetRoot<fb::TargetFrame>(bytes.data()), d.receive_time_ns);
      case native::MessageKind::kSubscriptionAck:
        return HandleAck(*flatbuffers::GetRoot<fb::SubscriptionAck>(bytes.data()), d.receive_time_ns);
      case native::MessageKind::kStats:
        session->OnHeard(d.receive_time_ns);
        return HandleStats(*flatbuffers::GetRoot<fb::Stats>(bytes.data()));
      case native::MessageKind::kChallenge:
        return HandleChallenge(*flatbuffers::GetRoot<fb::Challenge>(bytes.data()), d.receive_time_ns);
      default:
        return Drop(DropReason::kWrongPort);
    }
  }

  void HandleFrame(const fb::TargetFrame& frame, uint64_t receive_ns) {
    if (frame.stream() != nullptr && frame.stream()->string_view() != stream) return Drop(DropReason::kUnknownStream);
    const auto* rotations = frame.rotations();
    const size_t count = rotations != nullptr ? rotations->size() : 0;
    if (count > kMaxJoints) return Drop(DropReason::kJointCountMismatch);
    const uint64_t sequence = frame.sequence();
    const uint32_t retarget_generation = frame.retarget_generation();
    const uint64_t source_session = frame.source_session();
    if (have_frame && retarget_generation < generation) return Drop(DropReason::kStale);
    if (!have_frame || retarget_generation > generation) order.Reset();
    // An older server sends no pose time: the capture time stands in.
    const uint64_t pose_time = frame.pose_time_ns() != 0 ? frame.pose_time_ns() : frame.capture_time_ns();
    const SequenceVerdict verdict = order.Observe(source_session, sequence);
    // A clock delivery sends several poses from one newest source frame: the same sequence, a later pose.
    const bool later_pose = verdict.kind == SequenceVerdict::Kind::kDuplicate && pose_time > last_pose_time;
    if (verdict.kind == SequenceVerdict::Kind::kDuplicate && !later_pose) return Drop(DropReason::kDuplicate);
    if (verdict.kind == SequenceVerdict::Kind::kStale) return Drop(DropReason::kStale);
    FrameStore::Header h;
    h.sequence = sequence;
    h.capture_time_ns = frame.capture_time_ns();
    h.source_send_time_ns = frame.source_send_time_ns();
    h.server_receive_time_ns = frame.server_receive_time_ns();
    h.server_send_time_ns = frame.server_send_time_ns();
    h.client_receive_time_ns = receive_ns;
    h.root_position = native::ToVec3(frame.root_position());
    h.root_joint = frame.root_joint();
    h.retarget_generation = retarget_generation;
    h.count = static_cast<uint32_t>(count);
    h.source_session = source_session;
    h.pose_time_ns = pose_time;
    h.kept_index = kept.load(std::memory_order_relaxed);
    store.Write(h, rotations != nullptr ? rotations->Data() : nullptr);
    recent[h.kept_index % Subscriber::kRecentFrames].Write(h, rotations != nullptr ? rotations->Data() : nullptr);
    kept.store(h.kept_index + 1, std::memory_order_release);
    last_pose_time = pose_time;
    have_frame = true;
    generation = retarget_generation;
    frames.fetch_add(1, std::memory_order_relaxed);
    // Only a waiting WaitForFrame costs the writer a lock. The seq_cst fences here and in WaitForFrame
    // (after its increment, before its first Latest) make sure that of the frame just stored and the
    // waiter's increment, at least one side sees the other's.
    std::atomic_thread_fence(std::memory_order_seq_cst);
    if (waiters.load(std::memory_order_seq_cst) > 0) {
      { std::lock_guard lock(wait_mutex); }
      wait_cv.notify_all();
    }
  }


  void HandleAck(const fb::SubscriptionAck& message, uint64_t receive_ns) {
    AckInfo ack = native::ReadSubscriptionAck(message);
    if (!session->OnAck(ack, receive_ns)) return Drop(DropReason::kUnknownSubscription);
    acks.fetch_add(1, std::memory_order_relaxed);
    if (ack.heartbeat_interval_ms > 0) heartbeat_interval_ms.store(static_cast<int64_t>(session->heartbeat_interval_ns() / 1'000'000));
    std::lock_guard lock(ack_mutex);
    latest_ack = std::move(ack);
  }

  void HandleChallenge(const fb::Challenge& message, uint64_t receive_ns) {
    const std::span<const uint8_t> token = native::ChallengeToken(message);
    if (!session->OnChallenge(message.request_id(), token, receive_ns)) {
      // A stats request's: the token is this socket's all the same.
      if (message.request_id() == 0 || message.request_id() >= next_stats_id.load(std::memory_order_relaxed)) {
        return Drop(DropReason::kUnknownSubscription);
      }
      session->AdoptToken(token);
    }
    {
      std::lock_guard lock(stats_mutex);
      stats_token.assign(session->token().begin(), session->token().end());
      stats_token_changes.fetch_add(1, std::memory_order_relaxed);
    }
    stats_cv.notify_all();
  }

  // Sends whatever the session has due now.
  void SendDue(uint64_t now_ns) {
    for (;;) {
      const SubscriptionSession::Outgoing out = session->Next(now_ns);
      if (out.bytes.empty()) return;
      if (SendControl(out.bytes) && out.kind == SubscriptionSession::Kind::kHeartbeat) {
        heartbeats_sent.fetch_add(1, std::memory_order_relaxed);
      }
    }
  }

  static int PollMsUntil(uint64_t now_ns, uint64_t until_ns) {
    if (until_ns <= now_ns) return 0;
    return static_cast<int>(std::min<uint64_t>((until_ns - now_ns + 999'999) / 1'000'000, INT_MAX));
  }

  void HandleStats(const fb::Stats& message) {
    StatsInfo info = native::ReadStats(message);
    stats.fetch_add(1, std::memory_order_relaxed);
    {
      std::lock_guard lock(stats_mutex);
      stats_replies.push_back(std::move(info));
      // Replies nobody waits for any more (a request that timed out) must not pile up.
      if (stats_replies.size() > kStatsRepliesKept) stats_replies.erase(stats_replies.begin());
    }
    stats_cv.notify_all();
  }

  // Heartbeats, and subscribing again whenever the server forgets us (session.h).
  void Run() {
    while (!stop.load(std::memory_order_acquire)) {
      const uint64_t now = net::MonotonicNowNs();
      SendDue(now);
      pollfd fds[2] = {{socket.fd(), POLLIN, 0}, {wake_fd, POLLIN, 0}};
      ::poll(fds, 2, PollMsUntil(now, session->next_wake_ns()));
      if (fds[1].revents != 0) break;
      if (fds[0].revents != 0) Drain();
    }
  }

  void Stop() {
    if (thread.joinable()) {
      stop.store(true, std::memory_order_release);
      const uint64_t one = 1;
      if (::write(wake_fd, &one, sizeof one) < 0) {
        // The eventfd cannot be full after one write; the stop flag is still seen within a heartbeat.
      }
      thread.join();
    }
    if (session) {
      if (const std::span<const uint8_t> bye = session->Unsubscribe(); !bye.empty()) SendControl(bye);
    }
  }
};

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
  out.stats = c.stats.load(std::memory_order_relaxed);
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
