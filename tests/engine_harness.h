// SPDX-License-Identifier: MIT
//
// The server engine without sockets, for the engine tests (engine_*_test.cc): a harness whose builds run
// on demand and whose transmitter collects what the engine sends, and the datagrams the tests feed it.
#pragma once

#include <cmath>
#include <cstring>
#include <deque>
#include <map>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "io/bvh.h"
#include "io/skeleton_file.h"
#include "io/formats.h"
#include "kernel/retarget_job.h"
#include "contacts/contact_clip.h"
#include "engine/engine.h"
#include "protocols/native/decoder.h"
#include "protocols/native/messages.h"
#include "protocols/registry/output_formats.h"
#include "server/config.h"
#include "native_client.h"
#include "random_rig.h"
#include "test_support.h"


namespace animera::engine::harness {

using server::DefaultServerConfig;
using server::ServerConfig;


constexpr uint64_t kMs = 1'000'000;

// An engine with rig builds queued and run on demand, and helpers to feed it; what the engine sends is
// collected in `sent` (the harness is the outbox's transmitter, as the shell's send path is).
struct Harness final : Transmitter {
  std::deque<std::unique_ptr<RetargetBuild>> builds;
  native::Decoder ingress{native::Port::kIngress};
  native::Decoder control{native::Port::kSubscribers, &DefaultOutputFormat()};
  Engine engine;
  Outbox out;
  uint64_t now = 1'000 * kMs;
  std::vector<std::vector<uint8_t>> sent;  // everything the engine sent, in order
  std::vector<net::Endpoint> sent_to;      // and where
  std::map<std::string, std::vector<uint8_t>> tokens;  // what the server gave each client address
  size_t challenges_answered = 0;
  size_t transmits = 0;  // calls of the transmitter
  net::Endpoint client = net::Endpoint::LoopbackV4(40000);
  net::Endpoint source = net::Endpoint::LoopbackV4(40001);
  int64_t wall_minus_local = 0;  // what the shell would read: CLOCK_REALTIME minus CLOCK_MONOTONIC

  explicit Harness(ServerConfig config = DefaultServerConfig(), PoseBoard* board = nullptr, size_t outbox = 0)
      : engine(WithFormats(config), [this](std::unique_ptr<RetargetBuild> b) { builds.push_back(std::move(b)); }, now, board),
        out(*this, outbox != 0 ? outbox : OutboxCapacity(engine.config())) {}

  static ServerConfig WithFormats(ServerConfig& config) {
    for (Destination& d : config.destinations) {
      if (d.format == nullptr) d.format = &DefaultOutputFormat();
    }
    return std::move(config);
  }
  uint64_t Now() override { return now; }
  void Transmit(std::span<const Outbound> datagrams, std::span<char> taken) override {
    ++transmits;
    sent_to.resize(std::min(sent_to.size(), sent.size()));  // a test cleared `sent`
    for (size_t i = 0; i < datagrams.size(); ++i) {
      sent.emplace_back(datagrams[i].bytes.begin(), datagrams[i].bytes.end());
      sent_to.push_back(*datagrams[i].to);
      taken[i] = 1;
    }
  }
  void RunBuilds() {
    while (!builds.empty()) {
      std::unique_ptr<RetargetBuild> b = std::move(builds.front());
      builds.pop_front();
      b->Run();
      engine.CompleteBuild(std::move(b), out);
    }
  }
  void Tick() { engine.Tick(now, out); }
  void OnClock(uint64_t at) { engine.OnClock(at, out, wall_minus_local); }
  void Reconfigure(ServerConfig config) { engine.Reconfigure(WithFormats(config), now, out); }
  StatsInfo Snapshot() const { return engine.Snapshot(now, out.counts()); }
  void Ingress(std::vector<std::vector<uint8_t>> datagrams) { IngressFrom(std::move(datagrams), source); }
  // `keyed`: as the shell hands over datagrams whose shared-key tag verified.
  void IngressFrom(std::vector<std::vector<uint8_t>> datagrams, const net::Endpoint& from, bool keyed = false) {
    std::vector<Datagram> batch;
    for (auto& d : datagrams) batch.push_back({std::span<uint8_t>(d), from, now, false, 0, keyed});
    engine.OnDatagrams(batch, ingress, now, out, wall_minus_local);
  }
  // As a client does: with the token the server gave this address, and, when the server challenges
  // it instead of answering, once more with the new token (the Challenge is then taken out of `sent`).
  void Control(const std::vector<uint8_t>& datagram, const net::Endpoint& from) {
    for (int round = 0; round < 2; ++round) {
      auto token = tokens.find(from.ToString());
      const size_t before = sent.size(), unproven = drops(DropReason::kUnproven);
      RawControl(token == tokens.end() ? datagram : test::WithToken(datagram, token->second), from);
      for (size_t i = before; i < sent.size();) {
        if (std::optional<std::vector<uint8_t>> t = test::ChallengeTokenOf(sent[i]); t && sent_to[i] == from) {
          tokens[from.ToString()] = std::move(*t);
          sent.erase(sent.begin() + static_cast<ptrdiff_t>(i));
          sent_to.erase(sent_to.begin() + static_cast<ptrdiff_t>(i));
        } else {
          ++i;
        }
      }
      if (drops(DropReason::kUnproven) == unproven) return;  // served (perhaps with a renewed token)
      ++challenges_answered;
    }
  }
  // Exactly these bytes, as an attacker or an old client sends them.
  void RawControl(std::vector<uint8_t> datagram, const net::Endpoint& from) {
    Datagram in{std::span<uint8_t>(datagram), from, now, false, 0};
    engine.OnDatagrams(std::span<Datagram>(&in, 1), control, now, out);
  }
  size_t drops(DropReason r) const {
    return engine.stats().drops[static_cast<size_t>(r)] + (r == DropReason::kSendFailed ? out.counts().frames_failed : 0);
  }
};

inline std::vector<uint8_t> Bytes(const flatbuffers::FlatBufferBuilder& b) { return {b.GetBufferPointer(), b.GetBufferPointer() + b.GetSize()}; }

inline std::vector<uint8_t> Announcement(const std::string& stream, const Skeleton& skeleton, uint64_t session = 7) {
  flatbuffers::FlatBufferBuilder b;
  native::BuildSkeletonAnnouncement(b, stream, session, skeleton);
  return Bytes(b);
}

inline std::vector<uint8_t> Frame(const std::string& stream, uint64_t sequence, std::span<const Quat> rotations,
                           Vec3 root = Vec3(1, 2, 3), uint64_t session = 7) {
  flatbuffers::FlatBufferBuilder b;
  native::BuildSourceFrame(b, {stream, sequence, session, 10, 20, root}, rotations);
  return Bytes(b);
}

inline std::vector<uint8_t> Subscribe(const std::string& stream, const std::string& character, uint64_t request_id = 1,
                               SubscriptionAction action = SubscriptionAction::kSubscribe, bool align = true,
                               timing::Delivery delivery = {}) {
  SubscriptionRequest r;
  r.action = action;
  r.stream = stream;
  r.character = character;
  r.request_id = request_id;
  r.retarget.align_rest_pose = align;
  r.delivery = delivery;
  flatbuffers::FlatBufferBuilder b;
  native::BuildSubscription(b, r);
  return Bytes(b);
}

inline Skeleton Cmu() { return std::move(LoadCharacter(test::BuiltinCharacter("cmu.bvh"), SkeletonOnly()).value().skeleton); }

// The start most tests share: the source announces `source` as stream "mocap", the client subscribes to
// it as HumanIK (answering the server's challenge), and the retarget is built.
inline void SubscribeHumanik(Harness& h, const Skeleton& source) {
  h.Ingress({Announcement("mocap", source)});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
}

inline std::vector<const fb::TargetFrame*> Frames(const Harness& h) {
  std::vector<const fb::TargetFrame*> out;
  for (const auto& d : h.sent) {
    if (native::Inspect(d).kind == native::MessageKind::kTargetFrame) out.push_back(fb::GetTargetFrame(d.data()));
  }
  return out;
}
inline std::vector<AckInfo> Acks(const Harness& h) {
  std::vector<AckInfo> out;
  for (const auto& d : h.sent) {
    if (native::Inspect(d).kind == native::MessageKind::kSubscriptionAck) out.push_back(native::ReadSubscriptionAck(*fb::GetSubscriptionAck(d.data())));
  }
  return out;
}

// With contacts on, the output carries state from frame to frame: live equals the offline retarget
// (what `animera retarget --contacts on` writes) frame for frame, when the frames carry the capture
// times the player stamps (tools::Play: the clip's frame f at start + round(f * frame_time)).
struct ContactsCase {
  BvhFile capture = LoadBvh(test::Capture("01_01.bvh")).value();
  Skeleton humanik = std::move(LoadCharacter(test::BuiltinCharacter("humanik.skel"), SkeletonOnly()).value().skeleton);

  std::vector<uint8_t> Subscription(timing::Delivery delivery = {}) const {
    SubscriptionRequest r;
    r.stream = "mocap";
    r.character = "humanik";
    r.retarget.contacts = true;
    r.delivery = delivery;
    flatbuffers::FlatBufferBuilder b;
    native::BuildSubscription(b, r);
    return Bytes(b);
  }
  // Clip frame `f` as a played frame with this sequence, session and start time.
  std::vector<uint8_t> Played(size_t f, uint64_t sequence, uint64_t session, uint64_t start_ns, size_t first) const {
    const uint64_t at = start_ns + static_cast<uint64_t>(contacts::FrameTimeNs(f - first, capture.motion.frame_time));
    flatbuffers::FlatBufferBuilder b;
    native::BuildSourceFrame(b, {"mocap", sequence, session, at, at, capture.motion.root_positions[f]}, capture.motion.Frame(f));
    return Bytes(b);
  }
  // The offline retarget with contacts of clip frames [first, last).
  Motion Offline(size_t first, size_t last) const {
    Motion part = capture.motion;
    part.rotations.assign(capture.motion.rotations.begin() + static_cast<ptrdiff_t>(first * part.joint_count),
                          capture.motion.rotations.begin() + static_cast<ptrdiff_t>(last * part.joint_count));
    part.root_positions.assign(capture.motion.root_positions.begin() + static_cast<ptrdiff_t>(first),
                               capture.motion.root_positions.begin() + static_cast<ptrdiff_t>(last));
    RetargetOptions on;
    on.contacts = true;
    contacts::ContactRetarget built = contacts::BuildContactRetarget(capture.skeleton, humanik, AutoJointMap(capture.skeleton, humanik), on).value();
    return contacts::RetargetClipWithContacts(built.retarget, built.contacts.get(), part);
  }
};

}  // namespace animera::engine::harness
