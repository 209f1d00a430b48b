// SPDX-License-Identifier: MIT
#include "server/server.h"

#include <sys/prctl.h>
#include <time.h>
#include <uv.h>

#include <algorithm>
#include <array>
#include <csignal>
#include <optional>

#include "engine/engine.h"
#include "protocols/registry/output_formats.h"
#include "protocols/shared_key/replay_guard.h"
#include "server/background.h"
#include "server/delivery_clock.h"
#include "server/realtime.h"
#include "server/run_modes.h"
#include "server/send_path.h"
#include "server/sockets.h"
#include "server/worker_pool.h"

namespace animera::server {
namespace {

uint64_t Now() { return net::MonotonicNowNs(); }

// Closes every handle, or every one but the signal handles: those stay until the very end, so a second
// Ctrl-C while retarget builds finish is still caught rather than killing the process.
void CloseAll(uv_loop_t* uv, bool keep_signals = false) {
  uv_walk(
      uv, [](uv_handle_t* h, void* keep) {
        if (!uv_is_closing(h) && !(keep != nullptr && h->type == UV_SIGNAL)) uv_close(h, nullptr);
      },
      keep_signals ? uv : nullptr);
}

// CLOCK_REALTIME minus CLOCK_MONOTONIC now, read at every tick so aligned clocks follow the wall
// clock's steps and slews (two vDSO reads, no system call).
int64_t WallMinusMonotonicNs() {
  timespec wall{}, mono{};
  clock_gettime(CLOCK_REALTIME, &wall);
  clock_gettime(CLOCK_MONOTONIC, &mono);
  return (static_cast<int64_t>(wall.tv_sec) - static_cast<int64_t>(mono.tv_sec)) * 1'000'000'000 + (wall.tv_nsec - mono.tv_nsec);
}

}  // namespace

struct Server::Loop final : LoopDriver {
  struct Poll {
    uv_poll_t handle{};
    ListeningSocket* socket = nullptr;
    Loop* loop = nullptr;
  };

  ServeOptions options;
  uv_loop_t uv{};
  std::optional<SharedKey> key;  // set: keyed listeners' datagrams are verified in, keyed datagrams tagged out
  // With a key: each verified datagram taken once, and only when sent since this server started.
  const uint64_t started_wall_ns = SharedKey::WallClockNs();
  std::optional<ReplayGuard> guard;
  std::vector<std::unique_ptr<ListeningSocket>> sockets;
  std::vector<std::unique_ptr<Poll>> polls;
  std::unique_ptr<SendPath> send;
  std::unique_ptr<engine::Outbox> outbox;
  std::unique_ptr<engine::PoseBoard> board;  // declared before the engine, which writes to it
  std::unique_ptr<engine::Engine> engine;
  std::unique_ptr<BuildQueue> builds;
  std::unique_ptr<Reloader> reloader;
  // After the two that post to it, so it is joined (its work ended) before they go.
  std::unique_ptr<WorkerPool> workers;
  std::unique_ptr<LoopWake> stop_wake;  // Stop() from another thread
  std::optional<DeliveryClock> clock;
  uv_poll_t clock_poll{};
  StatsReport report;
  BlockingMode blocking;
  net::ReceiveBatch received;
  std::vector<Datagram> inbound;
  std::array<OutgoingDatagram, kMaxOutgoing> outgoing;  // a decoder's requests (IngressDecoder::Outgoing)
  net::SendBatch requests{kMaxOutgoing};
  uv_timer_t tick{}, stop_timer{};
  uv_signal_t sigint{}, sigterm{}, sighup{};
  bool stopping_ = false;

  Loop(const ServeOptions& o, const ServerConfig& config)
      : options(o), report(o.log, o.display, config.stats_interval_ms, Now()), received(config.receive_batch) {}

  // After every engine call: the clock follows the engine's next deadline.
  void Rearm() { clock->Arm(engine->NextClockDeadline()); }
  void HandleBatch(ListeningSocket& s, int n);
  void SendRequests(ListeningSocket& s, uint64_t now);
  void RequestStop() {
    stopping_ = true;
    uv_stop(&uv);
  }
  void OnTick();
  void Reload();
  void Reloaded(Result<ServerConfig>& config);
  void Install(ServerConfig& config);

  // LoopDriver
  bool stopping() const override { return stopping_; }
  void RunEvents(bool wait) override { uv_run(&uv, wait ? UV_RUN_ONCE : UV_RUN_NOWAIT); }
  void Drain(ListeningSocket& s) override;
  void Handle(ListeningSocket& s, int n) override { HandleBatch(s, n); }
  net::ReceiveBatch& batch() override { return received; }
  uint64_t clock_deadline() const override { return clock->deadline(); }
  void RunClock() override;
  void Log(const std::string& message) override { report.Log(message); }
};

void Server::Loop::RunClock() {
  // The blocking loop spends the rest of the margin serving its sockets; the busy loop sees the
  // deadline in its own spin.
  const auto serve = [this] {
    for (auto& s : sockets) Drain(*s);
  };
  const uint64_t tick_ns = options.busy_poll ? clock->Due(false, nullptr) : clock->Due(true, serve);
  if (tick_ns == 0) return;
  engine->OnClock(tick_ns, *outbox, WallMinusMonotonicNs());
  Rearm();
}

void Server::Loop::HandleBatch(ListeningSocket& s, int n) {
  inbound.clear();
  const uint64_t wall_ns = key ? SharedKey::WallClockNs() : 0;
  for (size_t i = 0; i < static_cast<size_t>(n); ++i) {
    const net::ReceivedDatagram& d = received[i];
    if (!s.subscribers && blocking.IsWake(d.sender)) continue;  // not a datagram of anyone's
    // The batch's slots are our own memory: frames may be renormalised in place.
    std::span<uint8_t> bytes(const_cast<uint8_t*>(d.bytes.data()), d.bytes.size());
    bool authenticated = false;
    if (key && s.kind->keyed && !d.truncated) {  // a truncated one lost its tag: the decoder drops it as oversize
      const std::optional<std::span<uint8_t>> body = key->Verify(bytes);
      if (!body) {
        engine->CountRejected(DropReason::kUnauthenticated);
        continue;
      }
      const std::span<const uint8_t, SharedKey::kNonceSize> nonce(bytes.data() + body->size(), SharedKey::kNonceSize);
      if (const ReplayGuard::Verdict v = guard->Admit(nonce, wall_ns); v != ReplayGuard::Verdict::kFresh) {
        engine->CountRejected(v == ReplayGuard::Verdict::kReplayed ? DropReason::kReplayed : DropReason::kUntimely);
        continue;
      }
      bytes = *body;
      authenticated = true;
    }
    inbound.push_back({bytes, d.sender, d.receive_time_ns, d.truncated, s.index, authenticated});
  }
  if (!s.subscribers) blocking.Saw(s, static_cast<size_t>(n));
  if (inbound.empty()) return;
  // Control requests are timed by their arrival, read right after the receive call returned.
  engine->OnDatagrams(inbound, *s.decoder, inbound.back().receive_ns, *outbox, WallMinusMonotonicNs());
  Rearm();
  SendRequests(s, inbound.back().receive_ns);
}

void Server::Loop::SendRequests(ListeningSocket& s, uint64_t now) {
  const size_t n = std::min(s.decoder->Outgoing(now, outgoing), outgoing.size());
  if (n == 0) return;
  requests.Clear();
  for (size_t i = 0; i < n; ++i) requests.Add(outgoing[i].bytes, outgoing[i].to);
  s.socket.Send(requests);  // never waits; one refused is the decoder's to send again
}

void Server::Loop::Drain(ListeningSocket& s) {
  // A batch that comes back full may have more behind it; one that comes back short has emptied the
  // queue, so there is no extra empty read before sleeping again.
  for (;;) {
    const int n = s.socket.Receive(received);
    if (n <= 0) break;
    HandleBatch(s, n);
    if (static_cast<size_t>(n) < received.capacity()) break;
  }
}

void Server::Loop::OnTick() {
  const uint64_t now = Now();
  engine->Tick(now, *outbox);
  if (guard) guard->Expire(SharedKey::WallClockNs());
  Rearm();
  for (auto& s : sockets) SendRequests(*s, now);
  report.Tick(now, [&] { return engine->Snapshot(now, outbox->counts()); });
}

void Server::Loop::Reload() {
  if (!reloader) return Log("SIGHUP: running on the embedded defaults, nothing to reload");
  if (!stopping_) reloader->Start();
}

void Server::Loop::Install(ServerConfig& config) {
  for (engine::Destination& d : config.destinations) {
    if (d.format == nullptr) d.format = &DefaultOutputFormat();
  }
  key = config.key;
  const uint64_t freshness_ns = uint64_t{config.key_freshness_ms} * 1'000'000;
  if (key && !guard) guard.emplace(started_wall_ns, freshness_ns);
  if (guard) guard->set_freshness(freshness_ns);
  config.datagram_trailer = key ? SharedKey::kTagSize : 0;  // the engine's answers leave room for the tag
  report.set_interval(config.stats_interval_ms);
}

void Server::Loop::Reloaded(Result<ServerConfig>& config) {
  if (!config) return Log("reload failed, keeping the running configuration: " + config.message());
  Install(*config);
  for (const std::string& line : send->Aim(config->destinations, config->groups, config->sinks)) Log(line);
  engine->Reconfigure(std::move(*config), Now(), *outbox);
  Rearm();
  Log("reloaded " + options.config_path + " (listening addresses change only on restart)");
}

Result<std::unique_ptr<Server>> Server::Start(ServerConfig config, ServeOptions options) {
  auto loop = std::make_unique<Loop>(options, config);
  Loop* l = loop.get();
  if (const int e = uv_loop_init(&l->uv); e != 0) return MakeError(std::string("event loop: ") + uv_strerror(e));

  Result<std::vector<std::unique_ptr<ListeningSocket>>> sockets = BindListeners(config, options.log);
  if (!sockets) return sockets.error();
  l->sockets = std::move(*sockets);
  WarnIfOpen(l->sockets, config, options.log);
  l->Install(config);
  std::vector<net::UdpSocket*> subscriber_sockets;
  for (const auto& s : l->sockets) {
    if (s->subscribers) subscriber_sockets.push_back(&s->socket);
  }
  const size_t capacity = engine::OutboxCapacity(config);
  Result<std::unique_ptr<SendPath>> send = SendPath::Open(std::move(subscriber_sockets), l->key, capacity);
  if (!send) return send.error();
  l->send = std::move(*send);
  for (const std::string& line : l->send->Aim(config.destinations, config.groups, config.sinks)) l->Log(line);
  l->outbox = std::make_unique<engine::Outbox>(*l->send, capacity);
  l->inbound.reserve(config.receive_batch);
  Result<DeliveryClock> clock = DeliveryClock::Create();
  if (!clock) return clock.error();
  l->clock.emplace(std::move(*clock));

  Result<std::unique_ptr<WorkerPool>> workers = WorkerPool::Start(&l->uv, ServerWorkerThreads());
  if (!workers) return workers.error();
  l->workers = std::move(*workers);
  l->builds = std::make_unique<BuildQueue>(*l->workers, [l](std::unique_ptr<engine::RetargetBuild> build) {
    l->engine->CompleteBuild(std::move(build), *l->outbox);
    l->Rearm();
  });
  if (!options.config_path.empty()) {
    l->reloader = std::make_unique<Reloader>(*l->workers, options.config_path, options.adjust,
                                             [l](Result<ServerConfig>& reloaded) { l->Reloaded(reloaded); });
  }
  if (options.pose_board) l->board = std::make_unique<engine::PoseBoard>(options.pose_board_interval_ns);
  l->engine = std::make_unique<engine::Engine>(
      std::move(static_cast<engine::EngineConfig&>(config)), [l](std::unique_ptr<engine::RetargetBuild> b) { l->builds->Push(std::move(b)); },
      Now(), l->board.get());

  for (auto& s : l->sockets) {
    auto& watch = l->polls.emplace_back(std::make_unique<Loop::Poll>());
    watch->socket = s.get();
    watch->loop = l;
    uv_poll_init(&l->uv, &watch->handle, s->socket.fd());
    watch->handle.data = watch.get();
    uv_poll_start(&watch->handle, UV_READABLE, [](uv_poll_t* p, int status, int) {
      auto* poll = static_cast<Loop::Poll*>(p->data);
      if (status < 0) return;  // a poll error on a UDP socket (e.g. a queued ICMP error) clears on the next read
      poll->loop->Drain(*poll->socket);
    });
  }
  uv_poll_init(&l->uv, &l->clock_poll, l->clock->fd());
  l->clock_poll.data = l;
  uv_poll_start(&l->clock_poll, UV_READABLE, [](uv_poll_t* p, int status, int) {
    if (status >= 0) static_cast<Loop*>(p->data)->RunClock();
  });
  l->Rearm();  // destinations with a clock may already be waiting for their build
  uv_timer_init(&l->uv, &l->tick);
  l->tick.data = l;
  uv_timer_start(&l->tick, [](uv_timer_t* t) { static_cast<Loop*>(t->data)->OnTick(); }, 50, 50);
  Result<std::unique_ptr<LoopWake>> stop_wake = LoopWake::Start(&l->uv, [l] { l->RequestStop(); });
  if (!stop_wake) return stop_wake.error();
  l->stop_wake = std::move(*stop_wake);
  if (options.duration_seconds > 0) {
    uv_timer_init(&l->uv, &l->stop_timer);
    l->stop_timer.data = l;
    uv_timer_start(&l->stop_timer, [](uv_timer_t* t) { static_cast<Loop*>(t->data)->RequestStop(); },
                   static_cast<uint64_t>(options.duration_seconds * 1000), 0);
  }
  if (options.handle_signals) {
    uv_signal_init(&l->uv, &l->sigint);
    uv_signal_init(&l->uv, &l->sigterm);
    uv_signal_init(&l->uv, &l->sighup);
    l->sighup.data = l->sigint.data = l->sigterm.data = l;
    uv_signal_start(&l->sigint, [](uv_signal_t* s, int) { static_cast<Loop*>(s->data)->RequestStop(); }, SIGINT);
    uv_signal_start(&l->sigterm, [](uv_signal_t* s, int) { static_cast<Loop*>(s->data)->RequestStop(); }, SIGTERM);
    uv_signal_start(&l->sighup, [](uv_signal_t* s, int) { static_cast<Loop*>(s->data)->Reload(); }, SIGHUP);
  }
  return std::unique_ptr<Server>(new Server(std::move(loop)));
}

Server::Server(std::unique_ptr<Loop> loop) : loop_(std::move(loop)) {}

Server::~Server() {
  loop_->stopping_ = true;
  // The signal handles go on catching, unreferenced: they do not keep the loop running.
  for (uv_signal_t* s : {&loop_->sigint, &loop_->sigterm, &loop_->sighup}) uv_unref(reinterpret_cast<uv_handle_t*>(s));
  CloseAll(&loop_->uv, /*keep_signals=*/true);
  // Let the close callbacks run before the loop goes (the workers are joined with the loop's state).
  uv_run(&loop_->uv, UV_RUN_DEFAULT);
  CloseAll(&loop_->uv);
  // Closing the last signal handle put back the default action, which would kill the process on a late
  // second Ctrl-C between here and its exit, after the summary: the process is ending, so ignore them.
  if (loop_->options.handle_signals) {
    std::signal(SIGINT, SIG_IGN);
    std::signal(SIGTERM, SIG_IGN);
  }
  uv_run(&loop_->uv, UV_RUN_DEFAULT);
  uv_loop_close(&loop_->uv);
}

int Server::Run() {
  Loop& l = *loop_;
  // Timers on this thread (the clock's, epoll's) expire within a microsecond of when they are set for,
  // not the default 50 us later.
  prctl(PR_SET_TIMERSLACK, 1000UL);
  if (l.options.busy_poll) {
    for (auto& poll : l.polls) uv_poll_stop(&poll->handle);
    RunBusy(l, l.sockets);
  } else {
    if (Status s = l.blocking.Start(l.sockets); !s) l.Log(s.message());
    const RealtimeScope realtime({l.options.realtime_priority, l.options.realtime_by_default},
                                 [&](const std::string& m) { l.Log(m); });
    l.blocking.Run(l);
    l.blocking.Stop();
  }
  const StatsInfo final_stats = l.engine->Snapshot(Now(), l.outbox->counts());
  l.report.Keep(final_stats);
  l.report.EndDisplay();
  if (l.options.summary) {
    std::printf("%s", FormatSummary(final_stats).c_str());
    for (const auto& s : l.sockets) std::printf("%s", s->decoder->Summary().c_str());
    for (const std::string& line : l.send->SinkSummaries()) std::printf("%s\n", line.c_str());
  }
  return 0;
}

void Server::Stop() { loop_->stop_wake->Notify(); }

uint64_t Server::fast_path_entries() const { return loop_->blocking.entries(); }
uint64_t Server::fast_path_wakes() const { return loop_->blocking.wakes(); }

std::vector<net::Endpoint> Server::Bound(std::string_view kind) const {
  std::vector<net::Endpoint> bound;
  for (const auto& s : loop_->sockets) {
    if (s->kind->name == kind) bound.push_back(s->local);
  }
  return bound;
}

std::vector<std::pair<std::string, net::Endpoint>> Server::Listening() const {
  std::vector<std::pair<std::string, net::Endpoint>> listening;
  for (const auto& s : loop_->sockets) listening.emplace_back(std::string(s->kind->name), s->local);
  return listening;
}

const engine::PoseBoard* Server::poses() const { return loop_->board.get(); }

StatsInfo Server::LatestStats() const { return loop_->report.Latest(); }

}  // namespace animera::server
