// SPDX-License-Identifier: MIT
//
// The pose track's seqlock: a reader on another thread never sees half of one pose and half of
// another, however the writes overlap its copies.
#include <atomic>
#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "engine/pose_board.h"

namespace animera::engine {
namespace {

// Pose number k: every component of every rotation, and the root, equal k.
void Fill(std::vector<Quat>& pose, Vec3& root, float k) {
  for (Quat& q : pose) q = Quat{k, k, k, k};
  root = Vec3(k);
}

TEST(PoseTrack, ReadsBackWhatWasWritten) {
  PoseTrack track(3);
  std::vector<Quat> read;
  Vec3 root(0.0f);
  uint64_t writes = 7;
  EXPECT_FALSE(track.Read(read, root, writes));
  std::vector<Quat> pose = {Quat{0, 0, 0, 1}, Quat{1, 0, 0, 0}, Quat{0, 0.6f, 0.8f, 0}};
  track.Write(pose, Vec3(1, 2, 3));
  track.Write(pose, Vec3(4, 5, 6));
  ASSERT_TRUE(track.Read(read, root, writes));
  EXPECT_EQ(read, pose);
  EXPECT_EQ(root, Vec3(4, 5, 6));
  EXPECT_EQ(writes, 2u);
}

TEST(PoseTrack, ConcurrentReaderNeverSeesATornPose) {
  PoseTrack track(64);
  std::atomic<bool> done{false};
  std::atomic<uint64_t> reads_so_far{0};
  // The writer keeps writing until the reader has read 10 000 whole poses while it wrote (or 10 s
  // passed): on a loaded machine a fixed number of writes can end before the reader ever runs.
  std::thread writer([&] {
    std::vector<Quat> pose(64);
    Vec3 root(0.0f);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    for (int k = 1; k < (1 << 24) && reads_so_far.load(std::memory_order_relaxed) < 10'000; ++k) {
      Fill(pose, root, static_cast<float>(k));
      track.Write(pose, root);
      if ((k & 1023) == 0 && std::chrono::steady_clock::now() > deadline) break;
    }
    done = true;
  });
  uint64_t reads = 0, torn = 0, last = 0, backwards = 0;
  std::vector<Quat> read;
  Vec3 root(0.0f);
  while (!done.load()) {
    uint64_t writes = 0;
    if (!track.Read(read, root, writes)) continue;
    reads_so_far.store(++reads, std::memory_order_relaxed);
    const float k = root.x;
    for (const Quat& q : read) torn += q.x != k || q.y != k || q.z != k || q.w != k;
    torn += root.y != k || root.z != k;
    torn += static_cast<uint64_t>(k) != writes;  // the count names the pose read
    backwards += writes < last;
    last = writes;
  }
  writer.join();
  EXPECT_GT(reads, 0u);
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(backwards, 0u);
}

TEST(PoseBoard, EachPublishedSceneHasANewVersion) {
  PoseBoard board;
  EXPECT_EQ(board.Scene()->version, 0u);
  const std::shared_ptr<const ObservedScene> before = board.Scene();
  ObservedScene next;
  next.streams.push_back({"mocap", "mocap", nullptr, nullptr});
  board.Publish(std::move(next));
  EXPECT_EQ(board.Scene()->version, 1u);
  EXPECT_EQ(board.Scene()->streams.size(), 1u);
  EXPECT_EQ(before->streams.size(), 0u) << "a reader's scene never changes under it";
}

}  // namespace
}  // namespace animera::engine
