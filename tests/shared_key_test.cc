// SPDX-License-Identifier: MIT
//
// The shared key: its tags against an independent BLAKE2b, its files, and a keyed server over loopback,
// where only datagrams tagged with the key are served.
#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <array>
#include <thread>

#include <gtest/gtest.h>

#include "client/sender.h"
#include "client/subscriber.h"
#include "io/formats.h"
#include "loopback.h"
#include "native_client.h"
#include "net/udp_socket.h"
#include "protocols/native/messages.h"
#include "protocols/shared_key/shared_key.h"
#include "test_support.h"

namespace animera {
namespace {

using namespace std::chrono_literals;

std::string Hex(std::span<const uint8_t> bytes) {
  std::string out;
  char digit[3];
  for (uint8_t b : bytes) std::snprintf(digit, sizeof digit, "%02x", b), out += digit;
  return out;
}

// Key bytes 0, 1, ... 31.
SharedKey CountingKey() {
  std::string text = "# a comment first\n\n";
  for (int i = 0; i < 32; ++i) text += Hex(std::vector<uint8_t>{static_cast<uint8_t>(i)});
  return SharedKey::Parse(text + "\n", "counting.key").value();
}

std::vector<uint8_t> Counting(size_t n) {
  std::vector<uint8_t> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = static_cast<uint8_t>(i);
  return v;
}

// Known answers from implementations we did not write: tests/shared_key_reference.py computes them with
// OpenSSL's ChaCha20-Poly1305 and HChaCha20 written from the draft, and a test (shared_key.reference)
// checks that it still gives the values below.
TEST(SharedKey, TagsAreXChaCha20Poly1305OverTheDatagramAsAssociatedData) {
  const SharedKey key = CountingKey();
  std::array<uint8_t, SharedKey::kNonceSize> nonce;
  for (size_t i = 0; i < nonce.size(); ++i) nonce[i] = static_cast<uint8_t>(0x40 + i);
  std::vector<uint8_t> frame(2512);
  for (size_t i = 0; i < frame.size(); ++i) frame[i] = static_cast<uint8_t>(i * 7);
  const struct {
    const char* name;
    std::vector<uint8_t> data;
    const char* mac;
  } vectors[] = {
      {"counting100", Counting(100), "cddb660e71a7060e93cedf80e175d173"},
      {"empty", {}, "61d8489bd58cfbe3ec6d5913671c3779"},
      {"frame2512", frame, "441fd9cab1bb1189d3867dfdc80430ad"},
  };
  for (const auto& v : vectors) {
    const SharedKey::Tag tag = key.TagOf(v.data, nonce);
    EXPECT_EQ(Hex(std::span(tag).first(SharedKey::kNonceSize)), Hex(nonce)) << v.name;
    EXPECT_EQ(Hex(std::span(tag).last(SharedKey::kMacSize)), v.mac) << v.name;
  }
}

TEST(SharedKey, EveryTagHasItsOwnNonce) {
  const SharedKey key = CountingKey();
  const std::vector<uint8_t> bytes = Counting(64);
  const SharedKey::Tag a = key.TagOf(bytes), b = key.TagOf(bytes);
  EXPECT_NE(Hex(std::span(a).first(SharedKey::kNonceSize)), Hex(std::span(b).first(SharedKey::kNonceSize)));
  for (const SharedKey::Tag& t : {a, b}) {
    std::vector<uint8_t> datagram = bytes;
    datagram.insert(datagram.end(), t.begin(), t.end());
    EXPECT_TRUE(key.Verify(std::span<const uint8_t>(datagram)).has_value());
  }
}

TEST(SharedKey, VerifyAcceptsOnlyTheTagOfTheseBytesUnderThisKey) {
  const SharedKey key = CountingKey(), other = SharedKey::Generate();
  std::vector<uint8_t> datagram = Counting(300);
  const SharedKey::Tag tag = key.TagOf(datagram);
  datagram.insert(datagram.end(), tag.begin(), tag.end());
  const std::optional<std::span<uint8_t>> body = key.Verify(std::span<uint8_t>(datagram));
  ASSERT_TRUE(body.has_value());
  EXPECT_EQ(body->data(), datagram.data());
  EXPECT_EQ(body->size(), 300u);
  EXPECT_FALSE(other.Verify(std::span<uint8_t>(datagram)).has_value()) << "another key";
  for (size_t at : {size_t{0}, size_t{150}, size_t{299}, size_t{300}, size_t{323}, size_t{339}}) {
    std::vector<uint8_t> flipped = datagram;
    flipped[at] ^= 1;
    EXPECT_FALSE(key.Verify(std::span<uint8_t>(flipped)).has_value()) << "bit flipped at " << at;
  }
  std::vector<uint8_t> short_one(SharedKey::kTagSize - 1, 0);
  EXPECT_FALSE(key.Verify(std::span<uint8_t>(short_one)).has_value());
  std::vector<uint8_t> cut(datagram.begin(), datagram.end() - 1);
  EXPECT_FALSE(key.Verify(std::span<uint8_t>(cut)).has_value());
}

TEST(SharedKey, BadKeyFilesNameTheFileAndLine) {
  const auto message = [](std::string_view text) { return SharedKey::Parse(text, "studio.key").message(); };
  EXPECT_EQ(message(""), "studio.key: no key (expected 64 hexadecimal digits)");
  EXPECT_EQ(message("# only a comment\n"), "studio.key: no key (expected 64 hexadecimal digits)");
  EXPECT_EQ(message("\nabc\n"), "studio.key:2: expected one key of 64 hexadecimal digits (make one with `animera keygen FILE`)");
  EXPECT_EQ(message(std::string(63, 'a') + "g\n"), "studio.key:1: the key has a character that is not a hexadecimal digit");
  EXPECT_EQ(message(std::string(64, 'a') + "\n" + std::string(64, 'b') + "\n"), "studio.key:2: more than one key in the file");
  EXPECT_NE(SharedKey::Load("/nonexistent/studio.key").message().find("/nonexistent/studio.key: cannot open the key file"),
            std::string::npos);
}

TEST(SharedKey, CreateWritesAnOwnerOnlyFileItCanReadAndNeverOverwrites) {
  const std::filesystem::path path = std::filesystem::temp_directory_path() / ("animera_key_" + std::to_string(::getpid()));
  std::filesystem::remove(path);
  ASSERT_TRUE(SharedKey::Create(path.string()).ok());
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  const Result<SharedKey> loaded = SharedKey::Load(path.string());
  ASSERT_TRUE(loaded.ok()) << loaded.message();
  EXPECT_EQ(SharedKey::Parse(loaded->FileText(), "again").value(), *loaded);
  const Status again = SharedKey::Create(path.string());
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.message().find("File exists"), std::string::npos) << again.message();
  EXPECT_EQ(SharedKey::Load(path.string()).value(), *loaded) << "the first key is kept";
  EXPECT_NE(SharedKey::Generate(), SharedKey::Generate());
  std::filesystem::remove(path);
}

struct KeyedServer {
  SharedKey key = SharedKey::Generate();
  test::RunningServer server{[this] {
    server::ServerConfig config = server::DefaultServerConfig();
    config.key = key;
    return config;
  }()};
};

Skeleton Cmu() { return std::move(LoadCharacter(test::BuiltinCharacter("cmu.bvh"), SkeletonOnly()).value().skeleton); }

uint64_t DropsOf(const StatsInfo& stats, std::string_view reason) {
  for (const auto& [name, count] : stats.drops) {
    if (name == reason) return count;
  }
  return 0;
}

TEST(SharedKey, AKeyedServerServesKeyedClientsAndDropsEverythingElseUnanswered) {
  KeyedServer keyed;
  const Skeleton cmu = Cmu();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);

  // A source without the key, first: its announcement and frames never make a stream.
  Result<client::Sender> stranger = client::Sender::Open(keyed.server.ingress(), "mocap");
  ASSERT_TRUE(stranger.ok());
  ASSERT_TRUE(stranger->Announce(cmu).ok());
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(stranger->SendFrame(pose, Vec3(0), net::MonotonicNowNs()).ok());

  client::SenderOptions sender_options;
  sender_options.key = keyed.key;
  Result<client::Sender> source = client::Sender::Open(keyed.server.ingress(), "mocap", sender_options);
  ASSERT_TRUE(source.ok());
  ASSERT_TRUE(source->Announce(cmu).ok());

  SubscriptionRequest request;
  request.stream = "mocap";
  request.character = "humanik";
  client::SubscriberOptions subscriber_options;
  subscriber_options.key = keyed.key;
  Result<client::Subscriber> subscriber = client::Subscriber::Subscribe(keyed.server.subscribers(), request, subscriber_options);
  ASSERT_TRUE(subscriber.ok()) << subscriber.message();
  client::TargetFrame got;
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(source->SendFrame(pose, Vec3(0), net::MonotonicNowNs()).ok());
    ASSERT_TRUE(subscriber->WaitForFrame(source->sequence() - 1, 2s, got)) << i;
  }
  EXPECT_EQ(got.source_session, source->session());

  // A subscriber without the key gets nothing back, not even a Challenge.
  Result<net::UdpSocket> outsider = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0));
  ASSERT_TRUE(outsider.ok());
  request.request_id = 77;
  flatbuffers::FlatBufferBuilder b;
  native::BuildSubscription(b, request);
  ASSERT_GE(outsider->SendTo(native::Bytes(b), keyed.server.subscribers()), 0);
  // One tagged with another key, and a good one with a byte changed after tagging: no answer either.
  const SharedKey wrong = SharedKey::Generate();
  ASSERT_GE(outsider->SendTo(native::Bytes(b), keyed.server.subscribers(), wrong.TagOf(native::Bytes(b))), 0);
  std::vector<uint8_t> tampered(native::Bytes(b).begin(), native::Bytes(b).end());
  const SharedKey::Tag tag = keyed.key.TagOf(tampered);
  tampered[tampered.size() / 2] ^= 0x40;
  ASSERT_GE(outsider->SendTo(tampered, keyed.server.subscribers(), tag), 0);
  for (int i = 0; i < 10; ++i) {
    ASSERT_TRUE(source->SendFrame(pose, Vec3(0), net::MonotonicNowNs()).ok());
    std::this_thread::sleep_for(5ms);
  }
  std::this_thread::sleep_for(50ms);
  net::ReceiveBatch batch(16, net::ReceiveBatch::kDefaultSlotCapacity);
  EXPECT_LE(outsider->Receive(batch), 0) << "an unkeyed request was answered";

  const Result<StatsInfo> stats = subscriber->RequestStats();
  ASSERT_TRUE(stats.ok()) << stats.message();
  // The stranger's announcement and 10 frames, and the outsider's three requests.
  EXPECT_EQ(DropsOf(*stats, "unauthenticated"), 14u);
  ASSERT_EQ(stats->streams.size(), 1u);
  EXPECT_EQ(stats->streams[0].frames, 30u) << "only the keyed source's frames";
  EXPECT_EQ(subscriber->counters().drops[static_cast<size_t>(DropReason::kUnauthenticated)], 0u);

  // And the subscriber's side: a datagram someone else sends it without the key's tag (the outsider's
  // Subscription, here, or a forged frame) is dropped and counted, never read.
  const uint64_t frames = subscriber->counters().frames;
  ASSERT_GE(outsider->SendTo(native::Bytes(b), subscriber->local_endpoint()), 0);
  for (int i = 0; i < 100 && subscriber->counters().drops[static_cast<size_t>(DropReason::kUnauthenticated)] == 0; ++i) {
    std::this_thread::sleep_for(5ms);
  }
  EXPECT_EQ(subscriber->counters().drops[static_cast<size_t>(DropReason::kUnauthenticated)], 1u);
  EXPECT_EQ(subscriber->counters().frames, frames);
}

// --- Replays under the key ------------------------------------------------------------------------
//
// A peer by hand over a bare socket: every datagram it sends is tagged and handed back whole, so a test
// can send exactly those bytes again (a replay), from the same socket or another host's.
struct RawPeer {
  const SharedKey& key;
  net::UdpSocket socket;
  std::vector<uint8_t> token;  // the server's, once a Challenge came
  std::vector<AckInfo> acks;
  size_t frames = 0;           // verified TargetFrames read so far

  explicit RawPeer(const SharedKey& k, const char* address = "127.0.0.1:0")
      : key(k), socket(std::move(net::UdpSocket::Bind(net::Endpoint::Parse(address).value()).value())) {}
  std::vector<uint8_t> Send(std::vector<uint8_t> message, const net::Endpoint& to) {
    if (!token.empty()) message = test::WithToken(message, token);
    const SharedKey::Tag tag = key.TagOf(message);
    EXPECT_GE(socket.SendTo(message, to, tag), 0);
    message.insert(message.end(), tag.begin(), tag.end());
    return message;
  }
  void Resend(std::span<const uint8_t> datagram, const net::Endpoint& to) { EXPECT_GE(socket.SendTo(datagram, to), 0); }
  // Reads for `duration`: tokens, acknowledgements and frames that verify.
  void Read(std::chrono::milliseconds duration) {
    net::ReceiveBatch batch(64, net::ReceiveBatch::kDefaultSlotCapacity);
    const auto end = std::chrono::steady_clock::now() + duration;
    do {
      const int n = socket.Receive(batch);
      for (int i = 0; i < n; ++i) {
        const std::optional<std::span<const uint8_t>> body = key.Verify(batch[static_cast<size_t>(i)].bytes);
        if (!body) continue;
        if (std::optional<std::vector<uint8_t>> t = test::ChallengeTokenOf(*body)) token = std::move(*t);
        const native::MessageKind kind = native::Inspect(*body).kind;
        if (kind == native::MessageKind::kSubscriptionAck) acks.push_back(native::ReadSubscriptionAck(*fb::GetSubscriptionAck(body->data())));
        if (kind == native::MessageKind::kTargetFrame) ++frames;
      }
      if (n <= 0) std::this_thread::sleep_for(1ms);
    } while (std::chrono::steady_clock::now() < end);
  }
};

server::ServerConfig KeyedConfig(const SharedKey& key) {
  server::ServerConfig config = server::DefaultServerConfig();
  config.key = key;
  return config;
}

std::vector<uint8_t> Request(SubscriptionAction action, uint64_t request_id = 1) {
  SubscriptionRequest r;
  r.action = action;
  r.stream = "mocap";
  r.character = "humanik";
  r.request_id = request_id;
  flatbuffers::FlatBufferBuilder b;
  native::BuildSubscription(b, r);
  const std::span<const uint8_t> bytes = native::Bytes(b);
  return {bytes.begin(), bytes.end()};
}
std::vector<uint8_t> AnnouncementOf(const Skeleton& skeleton) {
  flatbuffers::FlatBufferBuilder b;
  native::BuildSkeletonAnnouncement(b, "mocap", 7, skeleton);
  const std::span<const uint8_t> bytes = native::Bytes(b);
  return {bytes.begin(), bytes.end()};
}
std::vector<uint8_t> FrameOf(uint64_t sequence, std::span<const Quat> pose) {
  flatbuffers::FlatBufferBuilder b;
  native::BuildSourceFrame(b, {"mocap", sequence, 7, 0, 0, Vec3(0)}, pose);
  const std::span<const uint8_t> bytes = native::Bytes(b);
  return {bytes.begin(), bytes.end()};
}

// The client library's subscriber to "mocap" on humanik, with the key.
Result<client::Subscriber> KeyedSubscriber(const SharedKey& key, const net::Endpoint& server) {
  client::SubscriberOptions options;
  options.key = key;
  SubscriptionRequest request;
  request.stream = "mocap";
  request.character = "humanik";
  return client::Subscriber::Subscribe(server, request, options);
}

// Subscribes as a client does: the Challenge, then the request again with its token, until Ok.
void SubscribeByHand(RawPeer& client, const net::Endpoint& server) {
  client.acks.clear();
  client.Send(Request(SubscriptionAction::kSubscribe), server);
  client.Read(50ms);
  ASSERT_FALSE(client.token.empty()) << "no Challenge";
  if (client.acks.empty()) client.Send(Request(SubscriptionAction::kSubscribe), server);
  for (int i = 0; i < 100 && (client.acks.empty() || client.acks.back().status != AckStatus::kOk); ++i) client.Read(10ms);
  ASSERT_FALSE(client.acks.empty());
  ASSERT_EQ(client.acks.back().status, AckStatus::kOk);
}

// Frames from `source`, 5 ms apart; what `client` receives meanwhile is counted.
size_t FramesReceived(RawPeer& source, const net::Endpoint& ingress, RawPeer& client, uint64_t& sequence, std::span<const Quat> pose,
                      int count) {
  const size_t before = client.frames;
  for (int i = 0; i < count; ++i) {
    source.Send(FrameOf(++sequence, pose), ingress);
    client.Read(5ms);
  }
  client.Read(50ms);
  return client.frames - before;
}

TEST(SharedKey, AReplayedUnsubscribeEndsNothing) {
  const SharedKey key = SharedKey::Generate();
  test::RunningServer server(KeyedConfig(key));
  const Skeleton cmu = Cmu();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  RawPeer source(key), client(key);
  source.Send(AnnouncementOf(cmu), server.ingress());
  SubscribeByHand(client, server.subscribers());
  uint64_t sequence = 0;
  ASSERT_GE(FramesReceived(source, server.ingress(), client, sequence, pose, 5), 1u);
  const std::vector<uint8_t> unsubscribe = client.Send(Request(SubscriptionAction::kUnsubscribe), server.subscribers());
  client.Read(50ms);
  ASSERT_EQ(FramesReceived(source, server.ingress(), client, sequence, pose, 5), 0u) << "it unsubscribed";
  SubscribeByHand(client, server.subscribers());
  // The captured Unsubscribe sent again, from the client's own address and port, token and all.
  client.Resend(unsubscribe, server.subscribers());
  client.Read(50ms);
  EXPECT_GE(FramesReceived(source, server.ingress(), client, sequence, pose, 10), 5u) << "the replay ended the subscription";
}

TEST(SharedKey, AReplayedHeartbeatKeepsNoDepartedSubscriptionAlive) {
  const SharedKey key = SharedKey::Generate();
  server::ServerConfig config = KeyedConfig(key);
  config.heartbeat_interval_ms = 100;
  config.subscription_expiry_ms = 400;
  test::RunningServer server(std::move(config));
  const Skeleton cmu = Cmu();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  RawPeer source(key), client(key);
  source.Send(AnnouncementOf(cmu), server.ingress());
  SubscribeByHand(client, server.subscribers());
  const std::vector<uint8_t> heartbeat = client.Send(Request(SubscriptionAction::kHeartbeat), server.subscribers());
  // The client has gone; its last heartbeat is sent again and again in its name, while frames flow.
  uint64_t sequence = 0;
  size_t late = 0;
  for (int i = 0; i < 75; ++i) {
    if (i % 5 == 0) client.Resend(heartbeat, server.subscribers());
    const size_t before = client.frames;
    source.Send(FrameOf(++sequence, pose), server.ingress());
    client.Read(20ms);
    if (i >= 45) late += client.frames - before;  // 900 ms on: over twice the expiry after the last real heartbeat
  }
  EXPECT_EQ(late, 0u) << "frames still went to the departed client's address";
}

TEST(SharedKey, OldFramesReplayedFromAnotherHostTakeNothingOver) {
  const SharedKey key = SharedKey::Generate();
  server::ServerConfig config = KeyedConfig(key);
  config.stream_timeout_ms = 200;
  test::RunningServer server(std::move(config));
  const Skeleton cmu = Cmu();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  RawPeer source(key), attacker(key, "127.0.0.2:0");
  source.Send(AnnouncementOf(cmu), server.ingress());
  Result<client::Subscriber> subscriber = KeyedSubscriber(key, server.subscribers());
  ASSERT_TRUE(subscriber.ok()) << subscriber.message();
  const std::vector<uint8_t> captured = source.Send(FrameOf(1, pose), server.ingress());
  client::TargetFrame got;
  ASSERT_TRUE(subscriber->WaitForFrame(0, 2s, got));
  // 10 000 frames later (the sequence jumps there), the source pauses past the stream's timeout.
  for (uint64_t s = 10'002; s <= 10'011; ++s) source.Send(FrameOf(s, pose), server.ingress()), std::this_thread::sleep_for(2ms);
  ASSERT_TRUE(subscriber->WaitForFrame(10'010, 2s, got));
  std::this_thread::sleep_for(300ms);
  attacker.Resend(captured, server.ingress());
  std::this_thread::sleep_for(50ms);
  source.Send(FrameOf(10'012, pose), server.ingress());
  EXPECT_TRUE(subscriber->WaitForFrame(10'011, 1s, got)) << "the real source was locked out";
  const Result<StatsInfo> stats = subscriber->RequestStats();
  ASSERT_TRUE(stats.ok()) << stats.message();
  EXPECT_EQ(DropsOf(*stats, "replayed"), 1u);
  EXPECT_EQ(DropsOf(*stats, "foreign"), 0u);
}

TEST(SharedKey, AfterARestartCapturedDatagramsMakeNoStream) {
  const SharedKey key = SharedKey::Generate();
  const Skeleton cmu = Cmu();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  RawPeer source(key), attacker(key, "127.0.0.2:0");
  std::vector<std::vector<uint8_t>> captured;
  {
    test::RunningServer first(KeyedConfig(key));
    captured.push_back(source.Send(AnnouncementOf(cmu), first.ingress()));
    for (uint64_t s = 1; s <= 5; ++s) captured.push_back(source.Send(FrameOf(s, pose), first.ingress()));
    std::this_thread::sleep_for(20ms);
  }
  test::RunningServer second(KeyedConfig(key));
  for (const auto& d : captured) attacker.Resend(d, second.ingress());
  std::this_thread::sleep_for(50ms);
  // The real source, running on through the restart: it announces again, and its frames go on.
  source.Send(AnnouncementOf(cmu), second.ingress());
  Result<client::Subscriber> subscriber = KeyedSubscriber(key, second.subscribers());
  ASSERT_TRUE(subscriber.ok()) << subscriber.message();
  client::TargetFrame got;
  bool flowed = false;
  for (uint64_t s = 6; s <= 40 && !flowed; ++s) {
    source.Send(FrameOf(s, pose), second.ingress());
    flowed = subscriber->WaitForFrame(5, 20ms, got);
  }
  EXPECT_TRUE(flowed) << "the real source's frames did not reach its subscriber";
  const Result<StatsInfo> stats = subscriber->RequestStats();
  ASSERT_TRUE(stats.ok()) << stats.message();
  EXPECT_EQ(DropsOf(*stats, "untimely"), captured.size());
  EXPECT_EQ(DropsOf(*stats, "foreign"), 0u);
}

}  // namespace
}  // namespace animera
