// SPDX-License-Identifier: MIT
//
// The latest poses, for observers on other threads (the viewer): each stream's source pose and each
// output's target pose, with what they are poses of. The frame path writes a pose into its track (a
// seqlock over atomic words: it never waits, allocates or fails) and readers copy it out at their own
// rate, trying again when a write overlapped. What the tracks belong to (skeletons, coverage, who
// receives each output) changes only on control calls and is published as an immutable scene, swapped
// under a mutex the frame path never takes.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "base/seqlock.h"
#include "engine/contact_track.h"
#include "math/axes.h"
#include "math/quat.h"
#include "protocols/egress.h"
#include "rig/retarget_builder.h"
#include "rig/skeleton.h"
#include "timing/delivery.h"

namespace animera::engine {

// One pose, written by one thread and read by any number (base/seqlock.h).
class PoseTrack {
 public:
  explicit PoseTrack(size_t joints);

  size_t joints() const { return joints_; }
  // The writer (the loop thread). `rotations` holds joints() rotations, local to their parents;
  // `root_position` is the root joint's local translation.
  void Write(std::span<const Quat> rotations, Vec3 root_position) noexcept;
  // Any thread. False when nothing was written yet, or when writes kept overlapping the copy (try at
  // the next tick). `writes` counts every Write so far, so a reader sees whether the pose is new.
  bool Read(std::vector<Quat>& rotations, Vec3& root_position, uint64_t& writes) const;

 private:
  size_t joints_;
  Seqlock lock_;  // the rotations, then the root position
};

// `character`: the name the configuration gives the skeleton (`character hero FILE`, a built-in's
// name), or, for one that came with the stream or the subscription, the skeleton's own name.
struct ObservedStream {
  std::string name;
  std::string character;
  std::shared_ptr<const Skeleton> skeleton;
  std::shared_ptr<const PoseTrack> track;  // the source pose, in the skeleton's joint order
};

struct ObservedOutput {
  uint64_t id = 0;
  std::string stream;
  std::string character;
  std::shared_ptr<const Skeleton> target;
  AxisConvention target_axes;  // the convention its rotations are in (a subscriber may ask for another)
  const OutputFormat* format = nullptr;
  timing::Delivery delivery;
  Coverage coverage;
  int root_joint = -1;  // the target joint whose local translation the track's root position is; -1: none
  uint32_t subscriptions = 0, destinations = 0;
  std::shared_ptr<const PoseTrack> track;  // the target pose, in the target's joint order
  std::shared_ptr<const ContactTrack> contacts;  // with contacts on: its planted feet; else null
};

struct ObservedScene {
  uint64_t version = 0;  // increases with every change
  std::vector<ObservedStream> streams;   // streams with a skeleton, by name
  std::vector<ObservedOutput> outputs;   // ready outputs, by id
};

// Where the engine publishes what it serves for observers. Thread-safe.
class PoseBoard {
 public:
  // `interval_ns`: of a stream's poses arriving closer together than this, the engine writes only the
  // first of each interval (with its outputs' poses), so observers that look at display rate cost the
  // frame path next to nothing however fast a source sends; 0: every pose.
  explicit PoseBoard(uint64_t interval_ns = 0);
  uint64_t interval_ns() const { return interval_ns_; }
  std::shared_ptr<const ObservedScene> Scene() const;
  // The engine, on its control path: `scene.version` is set here.
  void Publish(ObservedScene scene);

 private:
  uint64_t interval_ns_;
  mutable std::mutex mutex_;  // guards scene_ only, held for a pointer copy
  std::shared_ptr<const ObservedScene> scene_;
};

}  // namespace animera::engine
