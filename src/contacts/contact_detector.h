// SPDX-License-Identifier: MIT
//
// Source contacts, without skeletons: the floor estimated from the feet's lowest points over the last
// seconds, and a contact point's state from its height above that floor and its speed, with hysteresis.
// Fixed-size state, no allocation: the frame path's.
#pragma once

#include <array>
#include <cstdint>

namespace animera::contacts {

// Where a contact point's floor is: a low quantile (the 5th percentile) of the point's height,
// sampled every kEvery frames over the last kWindow samples (about 8 s at 120 Hz). Feet are planted
// most of the time they are low, so this is the point's height when planted: the floor under it plus
// its own height over the floor. One wild frame, a jump or a lifted foot do not move it, and a capture
// whose floor is not at zero finds its own.
class FloorEstimate {
 public:
  static constexpr uint32_t kWindow = 64;
  static constexpr uint32_t kEvery = 16;

  // The quantile taken is 1 / `quantile_divisor` of the window: 20 for the 5th percentile (the floor),
  // 2 for the median (a point's planted height, fed the frames it is in contact).
  explicit FloorEstimate(uint32_t quantile_divisor = 20) : divisor_(quantile_divisor) {}

  // One frame's height of the point.
  void Add(float height);
  float floor() const { return floor_; }
  bool known() const { return count_ > 0; }
  void Reset() { *this = FloorEstimate(divisor_); }

 private:
  std::array<float, kWindow> samples_{};
  std::array<float, kWindow> scratch_{};
  uint32_t divisor_ = 20;
  uint32_t count_ = 0, next_ = 0, frames_ = 0;
  float floor_ = 0;
};

// Thresholds, in the source's units: heights above the floor and speeds per second.
struct ContactThresholds {
  float height_on = 0, height_off = 0;
  float speed_on = 0, speed_off = 0;
};

// The next contact state of a point at `height` above the floor, moving at `speed`: it comes into
// contact below both *_on thresholds and leaves above either *_off one.
inline bool NextContact(bool in_contact, float height, float speed, const ContactThresholds& t) {
  return in_contact ? height < t.height_off && speed < t.speed_off : height < t.height_on && speed < t.speed_on;
}

}  // namespace animera::contacts
