// SPDX-License-Identifier: MIT
//
// An IngressSink that keeps what a decoder reports (poses copied, skeletons read, drops counted), for
// the decoders' unit tests. Kept in deques, so a reference to one stays good while more come.
#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "protocols/ingress.h"

namespace animera::test {

struct RecordingSink final : IngressSink {
  struct Pose {
    std::string stream;
    uint64_t session, sequence;
    std::vector<Quat> rotations;
    Vec3 root;
    uint64_t capture_time_ns = 0;
    timing::SourceTimecode timecode;
  };
  struct Announcement {
    std::string stream;
    uint64_t session, fingerprint;
    Skeleton skeleton;
  };
  std::deque<Pose> poses;
  std::deque<Skeleton> skeletons;
  std::deque<Announcement> announcements;
  DropCounts drops{};

  void OnPose(SourcePose& p, const Datagram&) override {
    poses.push_back({std::string(p.stream), p.session, p.sequence, {p.rotations.begin(), p.rotations.end()}, p.root_position,
                     p.capture_time_ns, p.timecode});
  }
  void OnSkeleton(const SkeletonAnnouncement& a, const Datagram&) override {
    skeletons.push_back(a.Read("test").value());
    announcements.push_back({std::string(a.stream), a.session, a.fingerprint, skeletons.back()});
  }
  void OnControl(const ControlRequest&, const Datagram&) override { ADD_FAILURE() << "a source protocol has no control requests"; }
  void OnDrop(DropReason r) override { ++drops[static_cast<size_t>(r)]; }
  uint64_t dropped(DropReason r) const { return drops[static_cast<size_t>(r)]; }
  uint64_t total_drops() const {
    uint64_t n = 0;
    for (uint64_t d : drops) n += d;
    return n;
  }
};

}  // namespace animera::test
