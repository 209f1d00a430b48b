// SPDX-License-Identifier: MIT
//
// The running server's event-loop thread allocates nothing per frame in steady state: recvmmsg into the
// slab, verification, retargeting for two subscribers, sendmmsg, with heartbeats, token renewals and a
// repeated announcement in between; and with a DDS destination beside them (its publisher's thread, not the
// loop, calls DDS). Counted by a replacement global allocator, per thread.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <optional>
#include <thread>

#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "client/dds_reader.h"
#include "client/sender.h"
#include "client/subscriber.h"
#include "io/skeleton_file.h"
#include "io/formats.h"
#include "net/udp_socket.h"
#include "server/config.h"
#include "server/server.h"
#include "test_support.h"

namespace animera {
namespace {

using namespace std::chrono_literals;

// `key`: with a shared key, every datagram verified in and tagged out as well. `dds`: frames published
// on a DDS topic too.
void ExpectNoAllocationPerFrame(std::optional<SharedKey> key, bool dds = false) {
  server::ServerConfig config = server::DefaultServerConfig();
  std::optional<client::DdsReader> reader;
  if (dds) {
    ::setenv("CYCLONEDDS_URI", "file://" ANIMERA_TEST_SOURCE_DIR "/../bench/cyclonedds_loopback.xml", 1);
    const uint32_t domain = 1 + static_cast<uint32_t>(::getpid()) % 200;
    config = server::ParseServerConfig("destination dds topic allocation stream mocap character humanik domain " + std::to_string(domain) + "\n",
                                       "allocation.conf")
                 .value();
    reader.emplace(client::DdsReader::Open({"allocation", domain}).value());
  }
  config.key = key;
  config.listeners = server::ServerConfig::EphemeralListeners();
  config.stats_interval_ms = 3'600'000;  // the stats snapshot (strings) is not part of the frame path
  config.heartbeat_interval_ms = 50;     // so heartbeats do arrive during the window
  config.token_period_ms = 1000;         // and tokens are renewed during it (each period's first heartbeat)
  server::ServeOptions options;
  options.handle_signals = false;
  options.summary = false;
  Result<std::unique_ptr<server::Server>> s = server::Server::Start(std::move(config), options);
  ASSERT_TRUE(s.ok()) << s.message();
  std::atomic<const uint64_t*> loop_counter{nullptr};
  std::atomic<std::atomic<bool>*> loop_records{nullptr};
  std::thread loop([&] {
    loop_records = test::ThisThreadRecordsStacks();
    loop_counter = test::ThisThreadAllocations();
    (*s)->Run();
  });

  const Skeleton cmu = std::move(LoadCharacter(test::BuiltinCharacter("cmu.bvh"), SkeletonOnly()).value().skeleton);
  client::SenderOptions sender_options;
  sender_options.key = key;
  Result<client::Sender> sender = client::Sender::Open((*s)->Bound("ingress")[0], "mocap", sender_options);
  ASSERT_TRUE(sender.ok());
  ASSERT_TRUE(sender->Announce(cmu).ok());
  std::vector<client::Subscriber> subscribers;
  for (const char* rig : {"humanik", "ipi"}) {
    SubscriptionRequest request;
    request.stream = "mocap";
    request.character = rig;
    client::SubscriberOptions subscriber_options;
    subscriber_options.key = key;
    Result<client::Subscriber> sub = client::Subscriber::Subscribe((*s)->Bound("subscribers")[0], request, subscriber_options);
    ASSERT_TRUE(sub.ok()) << sub.message();
    subscribers.push_back(std::move(*sub));
  }
  std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  client::TargetFrame got;
  got.rotations.reserve(64);
  auto send = [&](int n) {
    for (int i = 0; i < n; ++i) {
      pose[3] = FromGlm(glm::angleAxis(0.001 * i, glm::dvec3(0, 1, 0)));
      ASSERT_TRUE(sender->SendFrame(pose, Vec3(0, 17, 0), net::MonotonicNowNs()).ok());
      if (i % 100 == 0) {
        ASSERT_TRUE(sender->Announce(cmu).ok());  // repeated, as sources do
      }
      ASSERT_TRUE(subscribers[1].WaitForFrame(sender->sequence() - 1, 2s, got));
    }
  };
  send(200);  // warm-up: builders and slabs reach their size
  while (loop_counter.load() == nullptr) std::this_thread::yield();
  test::ClearRecordedStacks();
  loop_records.load()->store(true);  // an allocation in the window says where it came from
  const uint64_t before = *loop_counter.load();
  const uint64_t frames_before = subscribers[0].counters().frames;
  const uint64_t heartbeats_before = subscribers[0].counters().heartbeats_sent;
  const uint64_t challenges_before = subscribers[0].counters().challenges;
  const auto window_start = std::chrono::steady_clock::now();
  send(1000);
  // Heartbeats and ticks, for more than a token period.
  std::this_thread::sleep_until(std::max(std::chrono::steady_clock::now() + 120ms, window_start + 1200ms));
  const uint64_t allocations = *loop_counter.load() - before;  // a word read racily but only ever grows
  loop_records.load()->store(false);
  EXPECT_GT(subscribers[0].counters().frames - frames_before, 900u);
  EXPECT_EQ(subscribers[0].counters().drops[static_cast<size_t>(DropReason::kUnauthenticated)], 0u);
  EXPECT_GT(subscribers[0].counters().heartbeats_sent - heartbeats_before, 0u) << "the window must include heartbeats";
  EXPECT_GT(subscribers[0].counters().challenges - challenges_before, 0u) << "and a token renewal";
  EXPECT_EQ(allocations, 0u) << "heap allocations on the event-loop thread during 1000 frames";
  if (allocations != 0) test::PrintRecordedStacks();
  if (reader) {
    std::vector<client::DdsPose> poses;
    EXPECT_GT(reader->Take(poses, 1'000'000'000), 0u) << "the DDS destination published";
  }
  (*s)->Stop();
  loop.join();
}

TEST(ServerAllocation, EventLoopAllocatesNothingPerFrameInSteadyState) { ExpectNoAllocationPerFrame(std::nullopt); }

TEST(ServerAllocation, NorWithASharedKey) { ExpectNoAllocationPerFrame(SharedKey::Generate()); }

TEST(ServerAllocation, NorWithADdsDestination) { ExpectNoAllocationPerFrame(std::nullopt, /*dds=*/true); }

}  // namespace
}  // namespace animera
