// SPDX-License-Identifier: MIT
//
// Sampling at render time, for engine plugins: the pose a delivery mode asks for at the instant an
// engine renders, computed here from the frames a Subscriber received, with the server's own code
// (timing/delivery.h): `latest`, `clock` (the pose at render time minus D source frames on the source's
// timeline, mapped onto this host's clock from the frames' pose times and receive times; the delivery's
// rate is the engine's, so it is ignored) or `predict`, each optionally smoothed.
//
// Subscribe with the default delivery (latest) and sample here: the frames then come as the source
// sent them. A Sampler belongs to one thread (the game or render thread); several may read one
// Subscriber. Each Sample reads the frames kept since the previous call, the last
// Subscriber::kRecentFrames at most, so call it at least that often per frame the source sends (at 120
// fps, at least every 66 ms); frames it could not read are counted in missed().
//
// Allocation: the timeline is made when the first frame arrives and again when the joint count or the
// retarget generation changes (the server rebuilt the retarget); `out.rotations` is sized on the first
// Sample. Otherwise Sample allocates nothing and takes no lock.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "client/subscriber.h"
#include "timing/delivery.h"

namespace animera::client {

struct SampledFrame {
  std::vector<Quat> rotations;  // local to the parent, in the subscriber's skeleton order
  Vec3 root_position{0.0f};     // local translation of joint `root_joint`
  int32_t root_joint = -1;
  uint32_t retarget_generation = 0;
  uint64_t pose_time_ns = 0;    // the instant of the source's capture clock this pose is
  uint64_t local_time_ns = 0;   // the same instant on this host's CLOCK_MONOTONIC
  timing::SampleKind kind = timing::SampleKind::kFrame;
};

class Sampler {
 public:
  // `subscriber` must outlive the sampler.
  Sampler(const Subscriber& subscriber, timing::Delivery delivery, timing::TimelineOptions options = {});

  // The pose at `now_ns` (this host's CLOCK_MONOTONIC). False before the first frame.
  bool Sample(uint64_t now_ns, SampledFrame& out);

  uint64_t missed() const { return missed_; }
  const timing::Timeline* timeline() const { return timeline_.get(); }

 private:
  const Subscriber* subscriber_;
  timing::Delivery delivery_;
  timing::TimelineOptions options_;
  std::unique_ptr<timing::Timeline> timeline_;
  timing::DeliveryCursor cursor_;
  TargetFrame frame_;  // the frame being read
  uint64_t next_ = 0;  // the next kept frame to read
  uint64_t missed_ = 0;
  uint32_t generation_ = 0;
  int32_t root_joint_ = -1;
};

}  // namespace animera::client
