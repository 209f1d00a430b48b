// SPDX-License-Identifier: MIT
//
// Delivery modes, and the timeline one stream's frames are sampled on.
//
//   latest               each new frame as it is (the default)
//   clock RATE [delay D] on a local clock at RATE Hz, the pose at (now - D source frames) on the source's
//                        timeline: rotations slerped and the root lerped between the two frames around
//                        it; when that instant is past the newest frame, the motion continued at
//                        `continuation_gain` of its speed for at most `max_extrapolation_frames`, then
//                        held; its instant never goes backwards
//   clock ... align realtime  the clock's ticks on the wall clock's grid (CLOCK_REALTIME multiples of
//                        the period), so servers whose wall clocks agree (PTP, NTP) tick together
//   predict H            the pose H source frames after the newest frame, from each joint's angular
//                        velocity over the last two frames, damped and bounded (TimelineOptions)
//   predict auto [display MS]  the same, H the newest frame's age when sampled (the time since the
//                        earliest arrivals say it reached us, plus the least capture-to-receive delay the
//                        frames measured: TransitFloor) plus the display latency MS the consumer declares:
//                        the pose at the instant it will be seen
//   ... smooth [MIN_CUTOFF [BETA]]  any of the above on frames first passed through the One-Euro filter
//
// The source timeline is the source's capture clock (SourceFrame.capture_time_ns), mapped onto the
// local clock by a ClockMapping (timing/clock_mapping.h). Frames without a capture time (VMC) are placed
// at their receive time. Every sample says which instant of the source timeline it is.
//
// Timeline and DeliveryCursor allocate only in the constructor; Add and Sample allocate nothing, throw
// nothing and take no lock: the same code runs in the server per output and in the client library.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "base/result.h"
#include "math/quat.h"
#include "timing/clock_mapping.h"
#include "timing/one_euro.h"
#include "timing/pose_history.h"
#include "timing/transit_floor.h"

namespace animera::timing {

enum class DeliveryMode : uint8_t { kLatest, kClock, kPredict };

struct Delivery {
  DeliveryMode mode = DeliveryMode::kLatest;
  double rate_hz = 0;         // kClock: the output clock, 1 to 1000 Hz
  double delay_frames = 1;    // kClock: D, in source frames, 0 to 16
  double horizon_frames = 0;  // kPredict: H, in source frames, 0 to 16
  bool horizon_auto = false;  // kPredict: H from the frame's age and display_latency_ms instead
  double display_latency_ms = 0;  // kPredict auto: from send to display at the consumer, 0 to 1000
  bool smooth = false;
  OneEuroOptions smoothing;
  bool align_realtime = false;  // kClock: ticks at wall clock instants that are multiples of the period

  friend bool operator==(const Delivery&, const Delivery&) = default;
};
Delivery ClockDelivery(double rate_hz, double delay_frames);
Delivery PredictDelivery(double horizon_frames);
Delivery PredictAutoDelivery(double display_latency_ms);

// Reads the words of a delivery, as a configuration line or a command-line option spells it:
// "latest", "clock 90", "clock 90 delay 1.5", "predict 1", "predict auto display 20", each optionally followed by "smooth" and up
// to two numbers (min cutoff in Hz, beta). The error says which word is wrong and why.
Result<Delivery> ParseDelivery(std::span<const std::string_view> words);
Result<Delivery> ParseDelivery(std::string_view text);  // the same, split at spaces
// The words ParseDelivery reads back to the same Delivery: "clock 90 delay 1 smooth 1.5 0.5".
std::string FormatDelivery(const Delivery& delivery);

// An aligned clock's next tick on the local clock: the first instant after `now_ns` at which the wall
// clock (local + `wall_minus_local_ns`) is a whole multiple of `period_ns`.
uint64_t NextAlignedTick(uint64_t now_ns, uint64_t period_ns, int64_t wall_minus_local_ns);

struct TimelineOptions {
  size_t capacity = 16;                   // frames kept
  double max_extrapolation_frames = 1;    // kClock: how far past the newest frame the motion is continued
  // kClock: the share of the last two frames' angular (and root) velocity carried past the newest frame.
  // Below 1 because that velocity is a difference of two noisy captures: measured on the real captures
  // in docs/timing.md (`bench timing --continuation G`).
  double continuation_gain = 0.25;
  double prediction_damping_frames = 1;   // kPredict: the velocity's decay time; 0: undamped (benchmarked: docs/timing.md)
  // kPredict: the share of that damped travel carried: below 1 for the reason continuation_gain is
  // (measured in docs/timing.md: 0.4 puts predict auto under latest's p99 behind every latency measured).
  double prediction_gain = 0.4;
  double max_prediction_seconds = 0.25;   // kPredict: H is cut to this
  double max_turn_radians = 0.8;          // continued motion turns no joint further than this (~46 degrees)
  double default_period_seconds = 1.0 / 60;  // the frame period until the source's is known
  ClockMappingOptions clock;
  bool smooth = false;
  OneEuroOptions smoothing;
};

// One frame in, as the network brought it.
struct TimedFrame {
  uint64_t session = 0;
  uint64_t sequence = 0;
  int64_t capture_ns = 0;   // source clock; 0: unknown (the receive time stands in)
  int64_t receive_ns = 0;   // local clock
  std::span<const Quat> rotations;
  Vec3 root{0.0f};
  int64_t transit_ns = -1;  // receive minus capture, where the clocks agree (TransitFloor); -1: not measured
};

enum class SampleKind : uint8_t {
  kFrame,         // a frame as it came (latest, or an instant exactly on a frame)
  kInterpolated,  // between two frames
  kExtrapolated,  // past the newest frame, within the bound
  kHeld,          // past the bound (or before the oldest frame): a frame's pose, or the bound's, held
  kPredicted,     // predict mode
};

struct SampledPose {
  std::span<Quat> rotations;     // the caller's storage, one per joint; written by Sample
  Vec3 root{0.0f};
  int64_t source_time_ns = 0;    // the instant of the source timeline this pose is (source clock)
  int64_t local_time_ns = 0;     // the same instant on the local clock
  uint64_t session = 0;          // the source session of the newest frame
  uint64_t sequence = 0;         // the newest frame used
  SampleKind kind = SampleKind::kFrame;
};

// What one consumer (an output, an engine's sampler) remembers between samples.
struct DeliveryCursor {
  bool started = false;
  int64_t last_instant = 0;  // in Timeline's internal units
};

class Timeline {
 public:
  Timeline(size_t joints, TimelineOptions options);

  // False when the frame is not newer than the newest one on the timeline (it is dropped) or has the
  // wrong joint count. A new session, or a clock-mapping restart, moves the frames already held onto
  // the new session's clock (so the output does not jump).
  bool Add(const TimedFrame& frame);
  // The pose `delivery` asks for at local time `now_ns`; false before the first frame.
  bool Sample(const Delivery& delivery, int64_t now_ns, DeliveryCursor& cursor, SampledPose& out) const;
  // The pose at source instant `source_ns`: interpolated, continued for at most `max_extrapolation_ns`
  // past the newest frame, or held. False before the first frame.
  bool SampleAt(int64_t source_ns, int64_t max_extrapolation_ns, SampledPose& out) const;
  // The newest frame continued `horizon_ns` (damped as the options say). False before the first frame.
  bool Predict(int64_t horizon_ns, SampledPose& out) const;
  // How old the newest frame's pose is at local time `now_ns` (predict auto's horizon, before the display
  // latency): since the mapping's arrival instant, plus the delay all arrivals share. 0 before a frame.
  int64_t AgeAt(int64_t now_ns) const;

  const ClockMapping& clock() const { return clock_; }
  double period_ns() const;
  const PoseHistory& history() const { return history_; }
  size_t joints() const { return history_.joints(); }
  uint64_t restarts() const { return restarts_; }

 private:
  void CopyFrame(const PoseView& pose, SampledPose& out) const;

  TimelineOptions options_;
  ClockMapping clock_;
  FramePeriod period_;
  PoseHistory history_;
  OneEuroFilter filter_;
  TransitFloor transit_;
  std::vector<Quat> scratch_;  // a frame being filtered
  bool has_session_ = false;
  uint64_t session_ = 0, sequence_ = 0;
  // Instants already handed out are kept minus the sum of every shift since, so a cursor stays valid
  // across restarts: instant in the current clock = stored + shift_total_.
  int64_t shift_total_ = 0;
  uint64_t restarts_ = 0;
};

}  // namespace animera::timing
