// SPDX-License-Identifier: MIT
#include "server/server.h"

#include <pthread.h>
#include <sched.h>
#include <sys/prctl.h>
#include <sys/timerfd.h>
#include <unistd.h>
#include <uv.h>

#include <algorithm>
#include <cerrno>
#include <cinttypes>
#include <csignal>
#include <cstring>
#include <mutex>

#include "engine/engine.h"
#include "net/udp_socket.h"
#include "protocols/native/decoder.h"
#include "protocols/vmc/decoder.h"
#include "server/fast_path_waker.h"
#include "timing/wake_margin.h"

namespace animera::server {

using engine::Engine;
using engine::RetargetBuild;

struct Server::Loop {
  struct Socket {
    net::UdpSocket socket;
    net::Endpoint local;
    std::unique_ptr<IngressDecoder> decoder;  // the protocol spoken on this socket
    uv_poll_t poll{};
    bool ingress = false;  // sources send frames here (native ingress, VMC); else a subscriber socket
    bool native = true;    // speaks the native protocol, whose datagrams a shared key tags
    uint8_t index = 0;     // among sockets of its kind
    size_t wake_target = 0;  // ingress: its index among the waker's targets
    Loop* loop = nullptr;
  };

  ServeOptions options;
  uv_loop_t uv{};
  std::unique_ptr<engine::PoseBoard> board;  // declared before the engine, which writes to it
  std::unique_ptr<Engine> engine;
  std::vector<std::unique_ptr<Socket>> sockets;  // ingress first, then subscriber sockets
  std::vector<Socket*> subscriber_sockets;
  std::vector<net::Endpoint> ingress_endpoints, subscriber_endpoints, vmc_endpoints;
  net::ReceiveBatch batch;
  std::vector<Datagram> inbound;
  std::vector<const vmc::Decoder*> vmc_decoders;  // for the summary: what each VMC sender said
  uint32_t stats_interval_ms = 1000;
  // Sockets frames leave from: the subscriber sockets, then the IPv4 and IPv6 destination sockets (null
  // where the machine has no IPv6), each with its send batch.
  std::vector<net::UdpSocket*> senders;
  net::UdpSocket destination_v4, destination_v6;
  std::vector<net::SendBatch> send_batches;
  std::vector<std::vector<size_t>> send_index;  // per sender: outgoing index of each entry
  std::vector<char> sent;  // per outgoing datagram: did the kernel take it
  std::optional<SharedKey> key;      // set: native datagrams are tagged out and verified in
  std::vector<SharedKey::Tag> tags;  // per outgoing datagram, when tagged
  uv_timer_t tick{}, stop_timer{};
  // Clock deliveries (timing/delivery.h): a timerfd armed a little before the engine's next deadline
  // (timing/wake_margin.h: how early follows how late the wakes have been), then a spin to it serving
  // the sockets, so ticks leave on time without a core spinning between them.
  int clock_fd = -1;
  uv_poll_t clock_poll{};
  uint64_t clock_deadline_ns = 0;  // what clock_fd is armed for; 0: disarmed
  uint64_t clock_wake_ns = 0;      // when it is armed to fire
  timing::WakeMargin clock_margin;
  uv_work_t pool_start{};  // a no-op that starts libuv's worker pool (RealtimeScope)
  uv_signal_t sigint{}, sigterm{}, sighup{};
  uv_async_t stop_async{};
  uint64_t last_stats_ns = 0;
  StatsInfo previous;
  mutable std::mutex latest_mutex;  // guards `latest` only; the frame path never takes it
  StatsInfo latest;
  bool reloading = false;
  bool display_dirty = false;
  // On a terminal the stats line is rewritten in place; anywhere else each one is a line of its own.
  bool display_in_place = false;

  explicit Loop(size_t batch_size) : batch(batch_size) {}

  bool stopping = false;
  // Blocking mode's fast path (see RunBlocking): the ingress socket frames have been arriving on.
  Socket* streak_socket = nullptr;
  uint64_t streak_frames = 0;
  bool other_ingress_active = false;  // a frame arrived on another ingress socket while on the fast path
  std::atomic<uint64_t> fast_path_entries{0}, fast_path_wakes{0};
  std::unique_ptr<FastPathWaker> waker;  // blocking mode: wakes the fast path for control traffic
  bool woken = false;                    // the last batch held a wake datagram

  void Send();
  void ArmClock();
  void RunClock();
  bool OnReadable(Socket& s);
  void HandleBatch(Socket& s, int n);
  void RunBlocking();
  void RequestStop() {
    stopping = true;
    uv_stop(&uv);
  }
  void RunBusy();
  void OnTick();
  void Reload();
  void Log(const std::string& message) {
    if (display_dirty) std::fputc('\n', options.log), display_dirty = false;
    std::fprintf(options.log, "animera serve: %s\n", message.c_str());
    std::fflush(options.log);
  }
};

namespace {

uint64_t Now() { return net::MonotonicNowNs(); }

struct BuildRequest {
  uv_work_t work{};
  Server::Loop* loop = nullptr;
  std::unique_ptr<RetargetBuild> build;
};

struct ReloadRequest {
  uv_work_t work{};
  Server::Loop* loop = nullptr;
  std::string path;
  std::function<Status(ServerConfig&)> adjust;
  Result<ServerConfig> result = MakeError("not loaded");
};

// Closes every handle, or every one but the signal handles: those stay until the very end, so a second
// Ctrl-C while retarget builds finish is still caught rather than killing the process.
void CloseAll(uv_loop_t* uv, bool keep_signals = false) {
  uv_walk(
      uv, [](uv_handle_t* h, void* keep) {
        if (!uv_is_closing(h) && !(keep != nullptr && h->type == UV_SIGNAL)) uv_close(h, nullptr);
      },
      keep_signals ? uv : nullptr);
}

}  // namespace

void Server::Loop::ArmClock() {
  const uint64_t deadline = engine->NextClockDeadline();
  if (deadline == clock_deadline_ns || clock_fd < 0) return;
  clock_deadline_ns = deadline;
  itimerspec when{};
  if (deadline != 0) {
    const uint64_t margin = clock_margin.margin();
    const uint64_t wake = deadline > margin ? deadline - margin : 1;
    when.it_value.tv_sec = static_cast<time_t>(wake / 1'000'000'000);
    when.it_value.tv_nsec = static_cast<long>(wake % 1'000'000'000);
    clock_wake_ns = std::max(wake, Now());  // armed late, it fires at once: not a late wake
  }
  timerfd_settime(clock_fd, TFD_TIMER_ABSTIME, &when, nullptr);  // a time past fires at once; zero disarms
}

void Server::Loop::RunClock() {
  uint64_t expirations = 0;
  while (read(clock_fd, &expirations, sizeof expirations) > 0) {
  }
  uint64_t now = Now();
  // Armed for a later deadline since it fired (busy mode runs the clock from its spin): not yet.
  if (clock_deadline_ns == 0 || now + clock_margin.margin() < clock_deadline_ns) return;
  if (!options.busy_poll) clock_margin.Woke(clock_wake_ns, now);  // busy mode sees the timer once a ms
  // The rest of the margin is spent reading the sockets, so frames do not wait behind the spin.
  while (now < clock_deadline_ns) {
    if (!options.busy_poll) {
      for (auto& s : sockets) OnReadable(*s);
    }
    now = Now();
    // What was read may have ended the output due (its stream gone) and re-armed for a later one.
    if (clock_deadline_ns == 0 || now + clock_margin.margin() < clock_deadline_ns) return;
  }
  clock_deadline_ns = 0;  // re-armed by Send
  engine->OnClock(now);
  Send();
}

void Server::Loop::Send() {
  const std::span<const engine::Outbound> out = engine->outgoing();
  if (out.empty()) {
    ArmClock();
    return;
  }
  for (auto& b : send_batches) b.Clear();
  for (auto& i : send_index) i.clear();
  sent.assign(out.size(), 0);
  engine->StampSendTime(Now());
  if (key) {
    // After the send time is stamped, so the tag covers the bytes that leave. An output's frame goes to
    // each of its addresses in a row: its tag is computed once.
    tags.resize(out.size());
    for (size_t i = 0; i < out.size(); ++i) {
      if (!out[i].native) continue;
      const bool same = i > 0 && out[i - 1].native && out[i - 1].bytes.data() == out[i].bytes.data() &&
                        out[i - 1].bytes.size() == out[i].bytes.size();
      tags[i] = same ? tags[i - 1] : key->TagOf(out[i].bytes);
    }
  }
  const auto flush = [&](size_t socket) {
    net::SendBatch& out_batch = send_batches[socket];
    senders[socket]->Send(out_batch);
    // Credited datagram by datagram: one refused in the middle does not stop the ones after it.
    for (size_t k = 0; k < out_batch.size(); ++k) sent[send_index[socket][k]] = out_batch.sent(k) ? 1 : 0;
    send_batches[socket].Clear();
    send_index[socket].clear();
  };
  const size_t destinations = subscriber_sockets.size();  // the first destination socket
  for (size_t i = 0; i < out.size(); ++i) {
    // Replies and subscribers' frames leave from the socket the subscriber spoke to (IPv4 clients of an
    // IPv6 socket are fine); destinations from the wildcard socket of their family, which reaches any
    // interface whatever the subscriber sockets are bound to.
    size_t socket = out[i].socket < destinations ? out[i].socket : 0;
    if (out[i].socket == engine::kDestinationSocket) socket = destinations + (out[i].to->is_v6() ? 1 : 0);
    if (senders[socket] == nullptr) continue;  // no IPv6 on this machine: counted as not sent
    const std::span<const uint8_t> tag = key && out[i].native ? std::span<const uint8_t>(tags[i]) : std::span<const uint8_t>();
    if (!send_batches[socket].Add(out[i].bytes, *out[i].to, tag)) {
      flush(socket);  // batch full: send what we have and start again
      send_batches[socket].Add(out[i].bytes, *out[i].to, tag);
    }
    send_index[socket].push_back(i);
  }
  for (size_t socket = 0; socket < send_batches.size(); ++socket) {
    if (send_batches[socket].size() != 0) flush(socket);
  }
  engine->FinishSend(std::span<const char>(sent));
  ArmClock();
}

void Server::Loop::HandleBatch(Socket& s, int n) {
  inbound.clear();
  for (size_t i = 0; i < static_cast<size_t>(n); ++i) {
    const net::ReceivedDatagram& d = batch[i];
    if (s.ingress && waker && waker->IsWake(d.sender)) {
      woken = true;  // not a datagram of anyone's: control traffic is waiting
      fast_path_wakes.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    // The batch's slots are our own memory: frames may be renormalised in place.
    std::span<uint8_t> bytes(const_cast<uint8_t*>(d.bytes.data()), d.bytes.size());
    if (key && s.native && !d.truncated) {  // a truncated one lost its tag: the decoder drops it as oversize
      const std::optional<std::span<uint8_t>> body = key->Verify(bytes);
      if (!body) {
        engine->CountRejected(DropReason::kUnauthenticated);
        continue;
      }
      bytes = *body;
    }
    inbound.push_back({bytes, d.sender, d.receive_time_ns, d.truncated, s.index});
  }
  if (s.ingress) {
    if (&s == streak_socket) {
      streak_frames += static_cast<uint64_t>(n);
    } else {
      if (streak_socket != nullptr) other_ingress_active = true;
      streak_socket = &s;
      streak_frames = static_cast<uint64_t>(n);
    }
  }
  if (inbound.empty()) return;
  // Control requests are timed by their arrival, read right after the receive call returned.
  engine->OnDatagrams(inbound, *s.decoder, inbound.back().receive_ns);
  Send();
}

bool Server::Loop::OnReadable(Socket& s) {
  // Drain the socket: a batch that comes back full may have more behind it; one that comes back short
  // has emptied the queue, so there is no extra empty read before sleeping again.
  bool received = false;
  for (;;) {
    const int n = s.socket.Receive(batch);
    if (n <= 0) break;
    received = true;
    HandleBatch(s, n);
    if (static_cast<size_t>(n) < batch.capacity()) break;
  }
  return received;
}

void Server::Loop::RunBlocking() {
  // The event loop waits in epoll for anything, then reads the socket: two system calls to get a frame
  // where a plain receive needs one. So while every frame arrives on one ingress socket, the loop
  // waits in that socket's recvmmsg instead (MSG_WAITFORONE: one call waits and receives) with a
  // 1 ms receive timeout, and runs libuv without waiting about once a millisecond for everything else
  // (the other sockets, timers, signals, finished retarget builds, Stop). The kernel rounds that timeout
  // up to its tick, so control traffic would wait up to a frame interval: the waker
  // (fast_path_waker.h) ends the wait as soon as a subscriber socket has something. A frame on another
  // ingress socket, or 100 ms without frames, returns to epoll.
  constexpr uint64_t kSlice = 1'000'000;
  constexpr uint64_t kStreak = 32;        // frames on one socket before the fast path is taken
  constexpr int kIdleSlices = 100;
  Socket* fast = nullptr;
  int idle = 0;
  uint64_t last_loop = 0;
  auto leave = [&] {
    // Back to non-blocking for the event loop's reads; should that fail the socket stays blocking with
    // a 1 ms timeout, which bounds any read to that.
    if (Status s = fast->socket.SetBlocking(false); !s) Log(s.message());
    if (waker) waker->Disarm();
    fast = nullptr;
  };
  while (!stopping) {
    if (fast == nullptr) {
      uv_run(&uv, UV_RUN_ONCE);
      // A clock delivery needs the loop to wake at its deadlines, which a wait in recvmmsg would not.
      if (streak_socket != nullptr && streak_frames >= kStreak && !other_ingress_active && !stopping && clock_deadline_ns == 0) {
        if (streak_socket->socket.SetReceiveTimeout(kSlice) && streak_socket->socket.SetBlocking(true)) {
          fast = streak_socket;
          if (waker) waker->Arm(fast->wake_target);
          fast_path_entries.fetch_add(1, std::memory_order_relaxed);
          idle = 0;
          last_loop = Now();
        }
      }
      other_ingress_active = false;
      continue;
    }
    const int n = fast->socket.ReceiveWaiting(batch);
    if (n > 0) {
      HandleBatch(*fast, n);
      idle = 0;
    } else {
      ++idle;
    }
    const uint64_t now = Now();
    if (n <= 0 || woken || now - last_loop >= kSlice) {
      uv_run(&uv, UV_RUN_NOWAIT);
      last_loop = now;
      if (waker && woken) waker->Arm(fast->wake_target);  // the subscriber sockets were read: watch again
      woken = false;
    }
    if (idle >= kIdleSlices || other_ingress_active || stopping || clock_deadline_ns != 0) {
      leave();
      streak_frames = 0;
      other_ingress_active = false;
    }
  }
  if (fast != nullptr) leave();
}

void Server::Loop::RunBusy() {
  // The latency mode: no epoll on the frame path. The ingress sockets are read in a spin; the
  // subscriber sockets, whose traffic is control, every 50 us, so a frame is not kept waiting behind
  // their empty reads; libuv runs without waiting about once a millisecond for timers, signals,
  // finished retarget builds and Stop().
  for (auto& s : sockets) uv_poll_stop(&s->poll);
  uint64_t next_loop = 0, next_control = 0;
  while (!stopping) {
    for (auto& s : sockets) {
      if (s->ingress) OnReadable(*s);
    }
    const uint64_t now = Now();
    if (clock_deadline_ns != 0 && now >= clock_deadline_ns) RunClock();
    if (now >= next_control) {
      for (Socket* s : subscriber_sockets) OnReadable(*s);
      next_control = now + 50'000;
    }
    if (now >= next_loop) {
      uv_run(&uv, UV_RUN_NOWAIT);
      next_loop = now + 1'000'000;
    }
  }
}

void Server::Loop::OnTick() {
  const uint64_t now = Now();
  engine->Tick(now);
  Send();
  if (now - last_stats_ns >= uint64_t{stats_interval_ms} * 1'000'000) {
    StatsInfo snapshot = engine->Snapshot(now);
    if (options.display) {
      const double seconds = static_cast<double>(now - last_stats_ns) * 1e-9;
      const std::string line = FormatStatsLine(snapshot, previous, seconds);
      if (display_in_place) {
        std::fprintf(options.log, "\r%s\033[K", line.c_str());
        display_dirty = true;
      } else {
        std::fprintf(options.log, "%s\n", line.c_str());  // a log file or a pipe: one line per interval
      }
      std::fflush(options.log);
    }
    last_stats_ns = now;
    previous = snapshot;
    std::lock_guard lock(latest_mutex);
    latest = std::move(snapshot);
  }
}

void Server::Loop::Reload() {
  if (options.config_path.empty()) {
    Log("SIGHUP: running on the embedded defaults, nothing to reload");
    return;
  }
  if (reloading || stopping) return;
  reloading = true;
  auto* r = new ReloadRequest;
  r->loop = this;
  r->path = options.config_path;
  r->adjust = options.adjust;
  r->work.data = r;
  uv_queue_work(
      &uv, &r->work, [](uv_work_t* w) {
        auto* req = static_cast<ReloadRequest*>(w->data);
        req->result = LoadServerConfig(req->path);
        if (req->result && req->adjust) {
          if (Status s = req->adjust(*req->result); !s) req->result = s.error();
        }
      },
      [](uv_work_t* w, int) {
        std::unique_ptr<ReloadRequest> req(static_cast<ReloadRequest*>(w->data));
        Loop& loop = *req->loop;
        loop.reloading = false;
        if (!req->result) {
          loop.Log("reload failed, keeping the running configuration: " + req->result.message());
          return;
        }
        loop.stats_interval_ms = req->result->stats_interval_ms;
        loop.key = req->result->key;
        req->result->datagram_trailer = loop.key ? SharedKey::kTagSize : 0;
        loop.engine->Reconfigure(std::move(*req->result), Now());
        loop.Send();
        loop.Log("reloaded " + req->path + " (listening addresses change only on restart)");
      });
}

Result<std::unique_ptr<Server>> Server::Start(ServerConfig config, ServeOptions options) {
  auto loop = std::make_unique<Loop>(config.receive_batch);
  Loop* l = loop.get();
  l->options = options;
  l->display_in_place = options.log != nullptr && isatty(fileno(options.log));
  if (const int e = uv_loop_init(&l->uv); e != 0) return MakeError(std::string("event loop: ") + uv_strerror(e));

  l->stats_interval_ms = config.stats_interval_ms;
  // Each socket gets the decoder of the protocol spoken there.
  using MakeDecoder = std::function<std::unique_ptr<IngressDecoder>(size_t)>;
  auto bind_all = [&](const std::vector<std::string>& addresses, bool ingress, std::vector<net::Endpoint>& endpoints,
                      const MakeDecoder& make_decoder) -> Status {
    uint8_t index = 0;
    for (size_t i = 0; i < addresses.size(); ++i) {
      const std::string& text = addresses[i];
      Result<net::Endpoint> address = net::Endpoint::Parse(text);
      if (!address) return MakeError(config.source + ": " + address.message());
      net::SocketOptions socket_options;
      socket_options.receive_buffer_bytes = 4 << 20;
      socket_options.send_buffer_bytes = 4 << 20;
      socket_options.kernel_timestamps = false;  // the receive time is read after recvmmsg; the kernel's is unused
      Result<net::UdpSocket> socket = net::UdpSocket::Bind(*address, socket_options);
      if (!socket) {
        const bool optional_v6 = address->is_v6() && text.rfind("[::1]", 0) == 0 && addresses.size() > 1;
        if (optional_v6) {
          std::fprintf(options.log, "animera serve: warning: %s (continuing without IPv6)\n", socket.message().c_str());
          continue;
        }
        return socket.error();
      }
      auto s = std::make_unique<Loop::Socket>();
      s->socket = std::move(*socket);
      s->local = s->socket.LocalEndpoint();
      s->decoder = make_decoder(i);
      s->ingress = ingress;
      s->index = index++;
      s->loop = l;
      endpoints.push_back(s->local);
      if (!ingress) l->subscriber_sockets.push_back(s.get());
      l->sockets.push_back(std::move(s));
    }
    return Ok{};
  };
  const auto native_decoder = [](native::Port port) {
    return [port](size_t) -> std::unique_ptr<IngressDecoder> { return std::make_unique<native::Decoder>(port); };
  };
  std::vector<std::string> vmc_addresses;
  for (const VmcListener& v : config.vmc) vmc_addresses.push_back(v.address);
  const auto vmc_decoder = [&](size_t i) -> std::unique_ptr<IngressDecoder> {
    auto decoder = std::make_unique<vmc::Decoder>(vmc::DecoderOptions{config.vmc[i].stream, config.vmc[i].skeleton});
    l->vmc_decoders.push_back(decoder.get());
    return decoder;
  };
  if (Status s = bind_all(config.ingress, true, l->ingress_endpoints, native_decoder(native::Port::kIngress)); !s) return s.error();
  if (Status s = bind_all(config.subscribers, false, l->subscriber_endpoints, native_decoder(native::Port::kSubscribers)); !s) {
    return s.error();
  }
  const size_t first_vmc = l->sockets.size();
  if (Status s = bind_all(vmc_addresses, true, l->vmc_endpoints, vmc_decoder); !s) return s.error();
  for (size_t i = first_vmc; i < l->sockets.size(); ++i) l->sockets[i]->native = false;
  l->key = config.key;
  config.datagram_trailer = config.key ? SharedKey::kTagSize : 0;  // the engine's answers leave room for the tag
  // Beyond loopback, anyone on the network can send: say so when nothing limits who. A shared key limits
  // who for the native ports; VMC is never tagged.
  const auto warn_if_open = [&](const std::vector<net::Endpoint>& endpoints, const std::vector<net::AddressRange>& allowed,
                                const char* kind, const char* setting, bool keyed) {
    for (const net::Endpoint& e : endpoints) {
      if (e.is_loopback() || !allowed.empty() || keyed) continue;
      std::fprintf(options.log,
                   "animera serve: warning: %s %s is reachable beyond this machine and any host may send to it; "
                   "limit who with `allow %s`%s (docs/server.md, Security)\n",
                   kind, e.ToString().c_str(), setting, std::string_view(kind) == "vmc" ? "" : " or a shared `key`");
    }
  };
  const bool keyed = config.key.has_value();
  warn_if_open(l->ingress_endpoints, config.allow_sources, "ingress", "sources", keyed);
  warn_if_open(l->vmc_endpoints, config.allow_sources, "vmc", "sources", false);
  warn_if_open(l->subscriber_endpoints, config.allow_subscribers, "subscribers", "subscribers", keyed);
  for (Loop::Socket* s : l->subscriber_sockets) l->senders.push_back(&s->socket);
  net::SocketOptions send_only;
  send_only.send_buffer_bytes = 4 << 20;
  send_only.receive_buffer_bytes = 4096;  // nothing is read from it
  send_only.kernel_timestamps = false;
  Result<net::UdpSocket> v4 = net::UdpSocket::Bind(net::Endpoint::AnyV4(0), send_only);
  if (!v4) return MakeError("destination socket: " + v4.message());
  l->destination_v4 = std::move(*v4);
  l->senders.push_back(&l->destination_v4);
  Result<net::UdpSocket> v6 = net::UdpSocket::Bind(net::Endpoint::AnyV6(0), send_only);
  if (v6) l->destination_v6 = std::move(*v6);
  l->senders.push_back(v6 ? &l->destination_v6 : nullptr);
  for (size_t i = 0; i < l->senders.size(); ++i) {
    l->send_batches.emplace_back(256);
    l->send_index.emplace_back().reserve(256);
  }
  l->inbound.reserve(config.receive_batch);
  l->sent.reserve(8 * (size_t{config.max_subscriptions} + 64));
  l->tags.reserve(l->sent.capacity());

  auto queue = [l](std::unique_ptr<RetargetBuild> build) {
    auto* r = new BuildRequest;
    r->loop = l;
    r->build = std::move(build);
    r->work.data = r;
    uv_queue_work(
        &l->uv, &r->work, [](uv_work_t* w) { static_cast<BuildRequest*>(w->data)->build->Run(); },
        [](uv_work_t* w, int status) {
          std::unique_ptr<BuildRequest> req(static_cast<BuildRequest*>(w->data));
          if (status == UV_ECANCELED) return;
          req->loop->engine->CompleteBuild(std::move(req->build));
          req->loop->Send();
        });
  };
  if (options.pose_board) l->board = std::make_unique<engine::PoseBoard>(options.pose_board_interval_ns);
  l->engine = std::make_unique<Engine>(std::move(static_cast<engine::EngineConfig&>(config)), queue, Now(), l->board.get());
  l->engine->SetFlush([l] { l->Send(); });
  l->last_stats_ns = Now();  // the first stats snapshot comes one interval in

  for (auto& s : l->sockets) {
    uv_poll_init(&l->uv, &s->poll, s->socket.fd());
    s->poll.data = s.get();
    uv_poll_start(&s->poll, UV_READABLE, [](uv_poll_t* p, int status, int) {
      auto* socket = static_cast<Loop::Socket*>(p->data);
      if (status < 0) return;  // a poll error on a UDP socket (e.g. a queued ICMP error) clears on the next read
      socket->loop->OnReadable(*socket);
    });
  }
  l->clock_fd = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
  if (l->clock_fd < 0) return MakeError(std::string("clock timer: ") + std::strerror(errno));
  uv_poll_init(&l->uv, &l->clock_poll, l->clock_fd);
  l->clock_poll.data = l;
  uv_poll_start(&l->clock_poll, UV_READABLE, [](uv_poll_t* p, int status, int) {
    if (status >= 0) static_cast<Loop*>(p->data)->RunClock();
  });
  l->ArmClock();  // destinations with a clock may already be waiting for their build
  uv_timer_init(&l->uv, &l->tick);
  l->tick.data = l;
  uv_timer_start(&l->tick, [](uv_timer_t* t) { static_cast<Loop*>(t->data)->OnTick(); }, 50, 50);
  uv_async_init(&l->uv, &l->stop_async, [](uv_async_t* a) { static_cast<Loop*>(a->data)->RequestStop(); });
  l->stop_async.data = l;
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
  loop_->stopping = true;
  // The signal handles go on catching, unreferenced: they do not keep the loop running.
  for (uv_signal_t* s : {&loop_->sigint, &loop_->sigterm, &loop_->sighup}) uv_unref(reinterpret_cast<uv_handle_t*>(s));
  CloseAll(&loop_->uv, /*keep_signals=*/true);
  // Let close callbacks and retarget builds still running finish before the loop goes.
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
  if (loop_->clock_fd >= 0) close(loop_->clock_fd);
}

namespace {

// The loop thread at real-time priority for one Run, restored after. Threads inherit their creator's
// policy, so libuv's worker pool (the retarget builds) is started before the thread is raised.
class RealtimeScope {
 public:
  RealtimeScope(Server::Loop& l, int priority) {
    if (priority <= 0) return;
    uv_queue_work(&l.uv, &l.pool_start, [](uv_work_t*) {}, nullptr);  // starts the pool at the old policy
    if (pthread_getschedparam(pthread_self(), &policy_, &param_) != 0) return;
    sched_param raised{};
    raised.sched_priority = priority;
    if (const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &raised); e != 0) {
      l.Log("real-time priority " + std::to_string(priority) + " refused (" + std::strerror(e) +
            "; it needs CAP_SYS_NICE or an RLIMIT_RTPRIO of at least that): the loop runs at its usual priority");
      return;
    }
    raised_ = true;
  }
  ~RealtimeScope() {
    if (raised_) pthread_setschedparam(pthread_self(), policy_, &param_);
  }
  RealtimeScope(const RealtimeScope&) = delete;
  RealtimeScope& operator=(const RealtimeScope&) = delete;

 private:
  bool raised_ = false;
  int policy_ = SCHED_OTHER;
  sched_param param_{};
};

}  // namespace

int Server::Run() {
  Loop& l = *loop_;
  // Timers on this thread (the clock's, epoll's) expire within a microsecond of when they are set for,
  // not the default 50 us later.
  prctl(PR_SET_TIMERSLACK, 1000UL);
  if (l.options.busy_poll) {
    l.RunBusy();
  } else {
    std::vector<int> watched;
    for (const Loop::Socket* s : l.subscriber_sockets) watched.push_back(s->socket.fd());
    std::vector<net::Endpoint> targets;
    for (auto& s : l.sockets) {
      if (!s->ingress) continue;
      s->wake_target = targets.size();
      targets.push_back(s->local);
    }
    // Without a waker (no descriptors left), the receive timeout still bounds a control request's wait.
    if (Result<std::unique_ptr<FastPathWaker>> w = FastPathWaker::Start(watched, targets); w) {
      l.waker = std::move(*w);
    } else {
      l.Log(w.message());
    }
    const RealtimeScope realtime(l, l.options.realtime_priority);  // after the waker's thread is started
    l.RunBlocking();
    l.waker.reset();
  }
  const StatsInfo final_stats = l.engine->Snapshot(Now());
  {
    std::lock_guard lock(l.latest_mutex);
    l.latest = final_stats;
  }
  if (l.display_dirty) std::fputc('\n', l.options.log);
  if (l.options.summary) {
    std::printf("%s", FormatSummary(final_stats).c_str());
    // VMC carries no capture time; what the senders said of their own clock (/VMC/Ext/T) is kept for this.
    for (const vmc::Decoder* d : l.vmc_decoders) {
      for (const vmc::Decoder::SenderInfo& sender : d->Senders()) {
        std::printf("vmc sender %s: stream %s, %" PRIu64 " frames, last /VMC/Ext/T %.3f s%s\n", sender.address.ToString().c_str(),
                    sender.stream.c_str(), sender.frames, static_cast<double>(sender.time), sender.applies ? "" : ", never sent Apply");
      }
    }
  }
  return 0;
}

void Server::Stop() { uv_async_send(&loop_->stop_async); }

uint64_t Server::fast_path_entries() const { return loop_->fast_path_entries.load(std::memory_order_relaxed); }
uint64_t Server::fast_path_wakes() const { return loop_->fast_path_wakes.load(std::memory_order_relaxed); }

const std::vector<net::Endpoint>& Server::ingress() const { return loop_->ingress_endpoints; }
const std::vector<net::Endpoint>& Server::subscribers() const { return loop_->subscriber_endpoints; }
const std::vector<net::Endpoint>& Server::vmc() const { return loop_->vmc_endpoints; }

const engine::PoseBoard* Server::poses() const { return loop_->board.get(); }

StatsInfo Server::LatestStats() const {
  std::lock_guard lock(loop_->latest_mutex);
  return loop_->latest;
}

namespace {

std::string Micros(uint64_t ns) {
  char s[32];
  if (ns < 10'000) std::snprintf(s, sizeof s, "%.1fus", static_cast<double>(ns) / 1e3);
  else if (ns < 10'000'000) std::snprintf(s, sizeof s, "%.0fus", static_cast<double>(ns) / 1e3);
  else std::snprintf(s, sizeof s, "%.0fms", static_cast<double>(ns) / 1e6);
  return s;
}

const StageLatencyInfo* Stage(const StatsInfo& s, std::string_view name) {
  for (const auto& l : s.latency) {
    if (l.stage == name) return &l;
  }
  return nullptr;
}

}  // namespace

std::string FormatStatsLine(const StatsInfo& now, const StatsInfo& before, double seconds) {
  char line[512];
  const double in = static_cast<double>(now.frames_in - before.frames_in) / seconds;
  const double out = static_cast<double>(now.frames_out - before.frames_out) / seconds;
  std::string latency;
  for (const char* name : {"server", "network_in"}) {
    if (const auto* l = Stage(now, name); l && l->count) latency += std::string(" | ") + name + " p50 " + Micros(l->p50_ns) + " p99 " + Micros(l->p99_ns);
  }
  std::string drops;
  for (const auto& [reason, count] : now.drops) drops += " " + reason + ":" + std::to_string(count);
  size_t stale = 0;
  for (const auto& s : now.streams) stale += s.stale;
  std::snprintf(line, sizeof line, "in %.0f/s out %.0f/s | streams %zu (%zu stale) subs %u%s | drops%s", in, out,
                now.streams.size(), stale, now.subscribers, latency.c_str(), drops.empty() ? " 0" : drops.c_str());
  return line;
}

std::string FormatSummary(const StatsInfo& s) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "summary: %.1f s, %" PRIu64 " datagrams in, %" PRIu64 " frames in, %" PRIu64
                " frames out, %u subscribers at exit\n",
                static_cast<double>(s.uptime_ns) * 1e-9, s.datagrams_in, s.frames_in, s.frames_out, s.subscribers);
  out += line;
  out += "latency (ns)        count       p50       p90       p99       max\n";
  for (const auto& l : s.latency) {
    std::snprintf(line, sizeof line, "  %-14s %8" PRIu64 " %9" PRIu64 " %9" PRIu64 " %9" PRIu64 " %9" PRIu64 "\n", l.stage.c_str(),
                  l.count, l.p50_ns, l.p90_ns, l.p99_ns, l.max_ns);
    out += line;
  }
  if (s.drops.empty()) {
    out += "drops: none\n";
  } else {
    out += "drops:\n";
    for (const auto& [reason, count] : s.drops) {
      std::string description(DropReasonDescription(std::string_view(reason)));
      if (description.empty()) description = reason;
      std::snprintf(line, sizeof line, "  %-15s %10" PRIu64 "  %s\n", reason.c_str(), count, description.c_str());
      out += line;
    }
  }
  for (const auto& st : s.streams) {
    std::snprintf(line, sizeof line, "stream %s: %" PRIu64 " frames, %" PRIu64 " missing, %" PRIu64 " restarts, %u subscribers%s\n",
                  st.name.c_str(), st.frames, st.gaps, st.restarts, st.subscribers, st.stale ? ", stale" : "");
    out += line;
  }
  return out;
}

}  // namespace animera::server
