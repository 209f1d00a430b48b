// SPDX-License-Identifier: MIT
//
// The planted feet of an output with contacts on, for observers (the viewer's contact markers): what
// its contacts pass left after the frame last written to the output's pose track, in a seqlock the frame
// path writes without waiting, allocating or failing (base/seqlock.h), beside the pose board's tracks.
#pragma once

#include <array>
#include <cstdint>

#include "base/seqlock.h"
#include "contacts/contacts_pass.h"
#include "math/quat.h"

namespace animera::engine {

// One foot as the pass left it (contacts::FootState). Positions are target world ones: the target's
// units and axes, the frame its pose track's kinematics gives.
struct ObservedFoot {
  bool heel = false, toe = false;  // the source's ankle, toe, touches the floor this frame
  float weight = 0;                // 0: the kernel's leg; 1: fully planted (the blend between)
  Vec3 heel_lock{0.0f}, toe_lock{0.0f};  // where each point touching was planted
  bool planted() const { return heel || toe; }
};
using ObservedFeet = std::array<ObservedFoot, 2>;  // left, right

class ContactTrack {
 public:
  // The target's ankle and toe joints of each leg (toe -1: none), from the pass's rig.
  struct FootJoints {
    int32_t ankle = -1, toe = -1;
  };
  explicit ContactTrack(const contacts::ContactRig& rig);

  const std::array<FootJoints, 2>& joints() const { return joints_; }
  // The writer (the loop thread), after `pass` ran on the frame written to the pose track.
  void Write(const contacts::ContactsPass& pass) noexcept;
  // Any thread. False when nothing was written yet, or when writes kept overlapping the copy.
  bool Read(ObservedFeet& feet) const;

 private:
  std::array<FootJoints, 2> joints_;
  Seqlock lock_;
};

}  // namespace animera::engine
