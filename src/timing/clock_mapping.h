// SPDX-License-Identifier: MIT
//
// A source's capture clock mapped onto the local clock (the server's, or a client's), from nothing but
// the pairs (capture time, local receive time) its frames bring.
//
// The estimator. Every frame gives a sample d = receive - capture: the clocks' offset plus that frame's
// delay (send, network, queues), and delay is never negative. So the offset plus the least delay is the
// lower envelope of the samples: the estimate `offset` drops to any sample below it at once, and between
// such samples rises by `follow_ppm` of the local time elapsed, so it follows a source clock that runs
// slower than ours (the samples then rise) as long as the drift stays under follow_ppm, and one that runs
// faster (the samples fall) at whatever rate. A sample more than `restart_ns` away from the estimate
// either way (a source that restarted on another clock, a clock stepped) starts the estimate again from
// that sample, as does Restart() (a new session). Mapped times are then local = capture + offset: the
// local instant the source's pose reached us with the least delay seen, which is what a delivery delay
// is added to.
//
// Pure arithmetic on integers: no allocation, no clock read, no lock.
#pragma once

#include <cstdint>

namespace animera::timing {

struct ClockMappingOptions {
  double follow_ppm = 200;              // how fast the estimate rises: above any crystal's drift
  int64_t restart_ns = 1'000'000'000;   // a sample this far from the estimate restarts it
};

class ClockMapping {
 public:
  explicit ClockMapping(ClockMappingOptions options = {}) : options_(options) {}

  // One frame's capture time (source clock) and receive time (local clock), in nanoseconds. Returns true
  // when the estimate started again from this sample (the first one, or a jump beyond restart_ns).
  bool Observe(int64_t capture_ns, int64_t receive_ns);
  // The next sample starts the estimate again.
  void Restart() { valid_ = false; }

  bool valid() const { return valid_; }
  // local = capture + offset (valid() only).
  int64_t offset_ns() const { return offset_; }
  int64_t ToLocal(int64_t capture_ns) const { return capture_ns + offset_; }
  int64_t ToSource(int64_t local_ns) const { return local_ns - offset_; }

 private:
  ClockMappingOptions options_;
  bool valid_ = false;
  int64_t offset_ = 0;
  int64_t last_receive_ = 0;
  double creep_ = 0;  // the part of a nanosecond of rise not yet added
};

// The source's frame period, from its capture times: a running average of (capture step / sequence step)
// over consecutive frames of a session, so lost frames do not count as a slower source. Steps of more
// than 8 sequence numbers, or periods outside 0.1 ms to 1 s, are ignored.
class FramePeriod {
 public:
  void Observe(uint64_t sequence, int64_t capture_ns);
  void Restart() { has_last_ = false; }
  bool valid() const { return period_ns_ > 0; }
  double period_ns() const { return period_ns_; }

 private:
  bool has_last_ = false;
  uint64_t last_sequence_ = 0;
  int64_t last_capture_ = 0;
  double period_ns_ = 0;
};

}  // namespace animera::timing
