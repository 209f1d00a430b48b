// SPDX-License-Identifier: MIT
#include "source_path.h"

#include <chrono>
#include <utility>

#include <flatbuffers/flatbuffers.h>

#include "io/formats.h"
#include "protocols/native/messages.h"
#include "vmc_performer.h"

namespace animera::bench {
namespace {

using net::MonotonicNowNs;

constexpr uint32_t kLearningStatsMs = 50;  // the loop's tick: a snapshot at every one
constexpr uint32_t kMeasuredStatsMs = 3'600'000;
constexpr uint64_t kLearnTimeoutNs = 2'000'000'000;

}  // namespace

std::vector<LatencySource> LatencySources() {
  std::vector<LatencySource> all;
  for (const emulators::EmulatorKind& k : emulators::EmulatorKinds()) all.push_back({k.name, k.character, k.make});
  // VMC is our second protocol rather than a mocap system's, so it has no emulator row.
  all.push_back({"vmc", "unity", &MakeVmcPerformer});
  return all;
}

Result<LatencySource> FindLatencySource(std::string_view name) {
  std::string names;
  for (const LatencySource& s : LatencySources()) {
    if (s.name == name) return s;
    names += (names.empty() ? "" : ", ") + std::string(s.name);
  }
  return MakeError("unknown source '" + std::string(name) + "' (" + names + ")");
}

Status SourcePath::Start(const LatencySource& source, std::string_view target, SourceLatency& report) {
  const std::string where = "--source " + std::string(source.name);
  Result<LatencyClient> client = LatencyClient::Open();
  if (!client) return client.error();
  client_ = std::move(*client);
  Result<CharacterFile> character = LoadCharacter(std::string(source.character), SkeletonOnly());
  if (!character) return MakeError(where + ": " + character.message());
  Result<CharacterFile> onto = LoadCharacter(std::string(target), SkeletonOnly());
  if (!onto) return MakeError(where + ": " + onto.message());
  character_ = std::move(character->skeleton);
  if (character_.size() == 0) return MakeError(where + ": the character '" + std::string(source.character) + "' has no joints");
  Result<std::unique_ptr<emulators::Emulator>> emulator = source.make(character_, emulators::Actor{});
  if (!emulator) return MakeError(where + ": " + emulator.message());
  emulator_ = std::move(*emulator);
  rest_.clear();
  for (size_t j = 0; j < character_.size(); ++j) rest_.push_back(character_[j].rest_rotation);
  pose_ = rest_;
  start_ns_ = MonotonicNowNs();

  if (Status s = StartServer(source.name, kLearningStatsMs); !s) return MakeError(where + ": " + s.message());
  Result<std::string> stream = LearnStream();
  StopServer();
  if (!stream) return MakeError(where + ": " + stream.message());
  if (Status s = StartServer(source.name, kMeasuredStatsMs); !s) return MakeError(where + ": " + s.message());

  SubscriptionRequest request;
  request.stream = *stream;
  request.target = onto->skeleton;
  client::SessionOptions session;
  session.attempts = 20;  // one Subscribe every 100 ms within the default 2 s
  subscription_ = Subscriptions();
  if (Status added = subscription_.Add(client_.socket(), subscribers_, std::move(request), session); !added) return added;
  // What the system sends first, and a frame: some protocols (VMC) announce a stream with its frames.
  const auto announce = [this] {
    datagrams_.Clear();
    emulator_->Describe(datagrams_);
    SendAll();
    EncodeNext();
    SendAll();
  };
  if (Status active = subscription_.WaitUntilActive(announce, MonotonicNowNs() + session.ack_timeout_ns); !active) {
    return MakeError(where + ": " + active.message());
  }

  // The decoder's numbering: the first answer after a send gives the offset, and a round trip matched
  // by it checks it (an answer to an earlier frame, sent while the subscription was being made, fails
  // the check and the next attempt starts again).
  client_.Drain(buffer_.data(), buffer_.size());
  for (int attempt = 0; attempt < 40; ++attempt) {
    const uint64_t index = index_;
    EncodeNext();
    SendAll();
    const Answer first = AwaitTargetFrame(nullptr, MonotonicNowNs() + kLatencyTimeoutNs);
    if (first.bytes < 0) continue;
    offset_ = fb::GetTargetFrame(buffer_.data())->sequence() - index;
    if (!RoundTrip(nullptr)) continue;
    report.system = std::string(source.name);
    report.character = std::string(source.character);
    report.stream = *stream;
    report.target = std::string(target);
    report.joints = character_.size();
    report.target_joints = onto->skeleton.size();
    report.datagrams = datagrams_.size();
    report.request_bytes = 0;
    for (size_t i = 0; i < datagrams_.size(); ++i) report.request_bytes += datagrams_[i].size();
    report.reply_bytes = reply_bytes_;
    return Ok{};
  }
  return MakeError(where + ": no TargetFrames of stream '" + *stream + "' from the server at " + subscribers_.ToString());
}

void SourcePath::Stop() {
  subscription_.Unsubscribe();
  StopServer();
}

bool SourcePath::RoundTrip(SourceLatency* report) {
  const uint64_t sequence = index_ + offset_;
  EncodeNext();  // before the clock is read, as the native path builds its frame first
  const uint64_t sent = MonotonicNowNs();
  SendAll();
  const Answer answer = AwaitTargetFrame(&sequence, sent + kLatencyTimeoutNs);
  if (answer.bytes < 0) {
    if (report != nullptr) ++report->path.sent, ++report->path.lost;
    client_.Drain(buffer_.data(), buffer_.size());
    return false;
  }
  subscription_.SendDue(answer.received_ns);  // heartbeats, after the round trip rather than within it
  if (report == nullptr) return true;
  const fb::TargetFrame* frame = fb::GetTargetFrame(buffer_.data());
  const uint64_t in = frame->server_receive_time_ns(), out = frame->server_send_time_ns();
  ++report->path.sent;
  report->path.round_trip.Record(answer.received_ns - sent);
  if (in >= sent) report->network_in.Record(in - sent);
  if (out >= in) report->server_stage.Record(out - in);
  if (answer.received_ns >= out) report->network_out.Record(answer.received_ns - out);
  return true;
}

Status SourcePath::StartServer(std::string_view listener, uint32_t stats_interval_ms) {
  server::ServerConfig config = server::DefaultServerConfig();
  config.listeners = server::ServerConfig::EphemeralListeners();
  if (Status s = config.Listen(listener, {"127.0.0.1:0"}); !s) return s;
  config.stats_interval_ms = stats_interval_ms;
  server::ServeOptions serve;
  serve.handle_signals = false;
  serve.summary = false;
  Result<std::unique_ptr<server::Server>> started = server::Server::Start(std::move(config), serve);
  if (!started) return started.error();
  own_ = std::move(*started);
  listener_ = own_->Bound(listener).at(0);
  subscribers_ = own_->Bound("subscribers").at(0);
  thread_ = std::thread([this] { own_->Run(); });
  return Ok{};
}

void SourcePath::StopServer() {
  if (!own_) return;
  own_->Stop();
  thread_.join();
  own_.reset();
}

void SourcePath::EncodeNext() {
  // The benchmark's motion: one joint more turned each frame, from the character's rest pose.
  const uint64_t k = index_++;
  const size_t j = k % pose_.size();
  pose_[j] = rest_[j] * FromGlm(glm::angleAxis(0.001 * static_cast<double>(k), glm::dvec3(0, 1, 0)));
  datagrams_.Clear();
  emulator_->Encode({pose_, character_[0].offset, k, MonotonicNowNs() - start_ns_}, datagrams_);
}

void SourcePath::SendAll() {
  for (size_t i = 0; i < datagrams_.size(); ++i) client_.Send(datagrams_[i], listener_);
}

Result<std::string> SourcePath::LearnStream() {
  const uint64_t deadline = MonotonicNowNs() + kLearnTimeoutNs;
  while (MonotonicNowNs() < deadline) {
    datagrams_.Clear();
    emulator_->Describe(datagrams_);
    SendAll();
    EncodeNext();
    SendAll();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    // The server has no other sender: its one stream is the emulator's.
    for (const StreamInfo& s : own_->LatestStats().streams) return s.name;
  }
  return MakeError("the server listed no stream from the emulator within 2 s");
}

SourcePath::Answer SourcePath::AwaitTargetFrame(const uint64_t* sequence, uint64_t deadline_ns) {
  ssize_t n;
  while ((n = client_.Receive(buffer_.data(), buffer_.size(), deadline_ns)) >= 0) {
    const uint64_t received = MonotonicNowNs();
    const std::span<const uint8_t> d(buffer_.data(), static_cast<size_t>(n));
    subscription_.OnDatagram(0, d, received);
    if (native::Inspect(d).kind != native::MessageKind::kTargetFrame) continue;
    if (sequence != nullptr && fb::GetTargetFrame(d.data())->sequence() != *sequence) continue;
    reply_bytes_ = d.size();
    return {n, received};
  }
  return {-1, 0};
}

}  // namespace animera::bench
