// SPDX-License-Identifier: MIT
#include "server_path.h"

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>

#include "io/formats.h"
#include "protocols/native/messages.h"
#include "protocols/registry/output_formats.h"

namespace animera::bench {
namespace {

using net::MonotonicNowNs;

// Whether a VMC datagram holds /VMC/Ext/Blend/Apply.
bool EndsVmcFrame(std::span<const uint8_t> d) {
  constexpr std::string_view kApply = "/VMC/Ext/Blend/Apply";
  return std::string_view(reinterpret_cast<const char*>(d.data()), d.size()).find(kApply) != std::string_view::npos;
}

// Characters by name, with their files (ViewerOptions::character_files).
using NamedFiles = std::vector<std::pair<std::string, std::string>>;

// The page's characters (LatencyBenchOptions::viewer_characters) into `config`: each file a character
// named by its stem and place (avatar_1, avatar_2, ...) and a destination of the stream, sent to `sink`.
// Returns each name with its file, for the viewer to serve.
Result<NamedFiles> AddPageCharacters(const std::vector<std::string>& files, const net::Endpoint& sink, server::ServerConfig& config) {
  NamedFiles drawn;
  for (size_t i = 0; i < files.size(); ++i) {
    Result<CharacterFile> file = LoadCharacter(files[i], SkeletonOnly());
    if (!file) return MakeError("--viewer-characters: " + file.message());
    if (file->format != "gltf") {
      return MakeError("--viewer-characters: " + files[i] + " is not glTF, GLB or VRM (the page draws only those)");
    }
    const std::string name = std::filesystem::path(files[i]).stem().string() + "_" + std::to_string(i + 1);
    config.characters[name] = std::make_shared<const Skeleton>(std::move(file->skeleton));
    engine::Destination d;
    d.address = sink;
    d.stream = "latency";
    d.character = name;
    config.destinations.push_back(std::move(d));
    drawn.emplace_back(name, files[i]);
  }
  return drawn;
}

}  // namespace

Status ServerPath::Start(const LatencyBenchOptions& options, const Skeleton& source, const Skeleton& target, Extra extra) {
  extra_ = extra;
  const bool with_viewer = extra == Extra::kViewer;
  vmc_ = options.vmc;
  Result<LatencyClient> client = LatencyClient::Open(options.busy_poll);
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
    NamedFiles drawn;
    if (!options.viewer_characters.empty()) {
      // On both servers alike, so that the viewer is still all that differs between them.
      net::SocketOptions quiet;
      quiet.receive_buffer_bytes = 4096;
      Result<net::UdpSocket> sink = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0), quiet);
      if (!sink) return sink.error();
      page_sink_ = std::move(*sink);
      Result<NamedFiles> added = AddPageCharacters(options.viewer_characters, page_sink_->LocalEndpoint(), config);
      if (!added) return added.error();
      drawn = std::move(*added);
    }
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
      viewing.character_files = std::move(drawn);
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
  request.retarget.contacts = extra == Extra::kContacts;
  client::SessionOptions session;
  session.attempts = 20;  // one Subscribe every 100 ms within the default 2 s
  subscription_ = Subscriptions();
  if (Status added = subscription_.Add(client_.socket(), subscribers_, std::move(request), session); !added) return added;
  return subscription_.WaitUntilActive([&] { client_.Send(native::Bytes(announcement), ingress_); },
                                       MonotonicNowNs() + session.ack_timeout_ns);
}

void ServerPath::Stop() {
  subscription_.Unsubscribe();
  page_.reset();
  viewer_.reset();
  if (own_) {
    own_->Stop();
    thread_.join();
    own_.reset();
  }
}

std::span<const uint8_t> ServerPath::frame() const { return native::Bytes(builder_); }

bool ServerPath::RoundTrip(std::span<const Quat> pose, LatencyReport* report) {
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
  while ((n = client_.Receive(buffer_.data(), buffer_.size(), sent + kLatencyTimeoutNs)) >= 0) {
    const uint64_t received = MonotonicNowNs();
    const std::span<const uint8_t> d(buffer_.data(), static_cast<size_t>(n));
    if (!subscription_.empty()) subscription_.OnDatagram(0, d, received);
    if (vmc_) {
      // The frame's last bundle ends with Apply; the others are its bones.
      if (!EndsVmcFrame(d)) continue;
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
    if (extra_ != Extra::kNone) {
      const bool viewer = extra_ == Extra::kViewer;
      PathLatency& path = viewer ? report->with_viewer : report->with_contacts;
      ++path.sent;
      path.round_trip.Record(received - sent);
      if (answer->server_send_time_ns() >= answer->server_receive_time_ns()) {
        (viewer ? report->with_viewer_stage : report->with_contacts_stage)
            .Record(answer->server_send_time_ns() - answer->server_receive_time_ns());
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
    PathLatency& path = extra_ == Extra::kViewer ? report->with_viewer : extra_ == Extra::kContacts ? report->with_contacts : report->server;
    ++path.sent, ++path.lost;
  }
  client_.Drain(buffer_.data(), buffer_.size());
  last_send_ = 0;
  return false;
}

void ServerPath::ReportViewer(LatencyReport& report) const {
  if (!viewer_) return;
  const viewer::ViewerCounters c = viewer_->counters();
  report.viewer_ticks = c.ticks;
  report.viewer_frames_sent = c.frames_sent;
  report.viewer_frames_skipped = c.frames_skipped;
  report.page_bytes = page_->bytes();
}

}  // namespace animera::bench
