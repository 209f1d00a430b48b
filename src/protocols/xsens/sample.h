// SPDX-License-Identifier: MIT
//
// One character's pose sample put back together from the datagrams it was split over. MVN splits a
// sample that does not fit one datagram: every part carries the sample's counter, parts are numbered
// 0, 1, 2, ... and the last has bit 7 of its datagram counter set (a whole sample is one datagram,
// 0x80). Parts must come in order, all of one sample, type and segment counts; a sample that breaks off
// (a part lost or reordered, a new sample begun first) is abandoned whole and counted once.
//
// Bounded: the buffer holds at most `capacity` items, preallocated; adding a part allocates nothing.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "protocols/xsens/wire.h"

namespace animera::xsens {

class SampleAssembler {
 public:
  SampleAssembler() = default;
  explicit SampleAssembler(size_t capacity);

  struct Step {
    enum class State { kWaiting, kComplete, kRefused };
    State state = State::kWaiting;
    bool abandoned = false;  // a sample in progress was given up (count it once as incomplete)
    bool overflow = false;   // kRefused: the sample holds more items than the capacity
    // kComplete: the first part's header, and every item of the sample, kPoseItemSize bytes each. Valid
    // until the next Add.
    Header first;
    std::span<const uint8_t> items;
    size_t item_count = 0;
  };

  // Takes the next pose datagram of the character: its header and its payload (items × kPoseItemSize
  // bytes, which the caller has checked). kRefused: this part cannot begin or continue a sample (its
  // sample is then given up: `abandoned` says whether one was in progress). The caller counts a given-up
  // sample once and a refused datagram once.
  Step Add(const Header& header, std::span<const uint8_t> payload);
  // Gives up the sample in progress, if any; true when there was one.
  bool Abandon();
  bool in_progress() const { return in_progress_; }

 private:
  size_t capacity_ = 0;
  std::vector<uint8_t> buffer_;
  bool in_progress_ = false;
  Header first_;
  uint8_t next_part_ = 0;
  size_t items_ = 0;
};

}  // namespace animera::xsens
