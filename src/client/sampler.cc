// SPDX-License-Identifier: MIT
#include "client/sampler.h"

namespace animera::client {

Sampler::Sampler(const Subscriber& subscriber, timing::Delivery delivery, timing::TimelineOptions options)
    : subscriber_(&subscriber), delivery_(delivery), options_(options) {
  options_.smooth = delivery.smooth;
  options_.smoothing = delivery.smoothing;
  frame_.rotations.reserve(kMaxJoints);
}

bool Sampler::Sample(uint64_t now_ns, SampledFrame& out) {
  const uint64_t kept = subscriber_->kept_frames();
  if (kept - next_ > Subscriber::kRecentFrames) {
    missed_ += kept - Subscriber::kRecentFrames - next_;
    next_ = kept - Subscriber::kRecentFrames;
  }
  for (; next_ < kept; ++next_) {
    if (!subscriber_->Recent(next_, frame_)) {
      ++missed_;  // overwritten while we read
      continue;
    }
    // A rebuilt retarget (or another joint count) is another sequence of poses: start a new timeline.
    if (timeline_ == nullptr || frame_.retarget_generation != generation_ || frame_.rotations.size() != timeline_->joints()) {
      timeline_ = std::make_unique<timing::Timeline>(frame_.rotations.size(), options_);
      cursor_ = {};
      generation_ = frame_.retarget_generation;
    }
    root_joint_ = frame_.root_joint;
    timeline_->Add(timing::TimedFrame{frame_.source_session, frame_.sequence, static_cast<int64_t>(frame_.pose_time_ns),
                                      static_cast<int64_t>(frame_.client_receive_time_ns), frame_.rotations, frame_.root_position});
  }
  if (timeline_ == nullptr) return false;
  out.rotations.resize(timeline_->joints());
  timing::SampledPose pose{out.rotations};
  if (!timeline_->Sample(delivery_, static_cast<int64_t>(now_ns), cursor_, pose)) return false;
  out.root_position = pose.root;
  out.root_joint = root_joint_;
  out.retarget_generation = generation_;
  out.pose_time_ns = static_cast<uint64_t>(pose.source_time_ns);
  out.local_time_ns = static_cast<uint64_t>(pose.local_time_ns);
  out.kind = pose.kind;
  return true;
}

}  // namespace animera::client
