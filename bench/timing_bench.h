// SPDX-License-Identifier: MIT
//
// `animera bench timing`: what each delivery mode (timing/delivery.h) makes of irregular arrivals, on
// real captures, against the truth.
//
// The source streams every second frame of a capture (01_01 and 01_03 at 60 fps, Boxing_Toes at
// 50 fps), stamped with its capture time on a source clock that runs 30 ppm fast and 1000 s apart from
// the local one; the frames in between are the truth between source frames (the true pose at any
// instant: the capture's full-rate frames, slerped). Arrivals:
//   real       the delays this machine shows: `animera play` to `record --listen` on loopback, in the
//              same run (kernel receive stamps), or a recording given with --arrivals
//   heavy      heavy-tailed delays (Pareto, shape 1.5) behind a queue that keeps order, scaled so the
//              arrival interval p95 is 3x nominal
//   loss1, loss5   the real delays with 1 % and 5 % of frames lost at random
//   burst5     the real delays with bursts of 5 lost frames, one burst per 100 frames on average
//   MODEL+10ms, +30ms, +60ms   each of those behind a network path of that latency, with jitter
//              (timing_arrivals.h); the frames' capture-to-receive delays are known, as a source whose
//              clock agrees with ours makes them
// A display clock (60, 90, 144 Hz, its phase unrelated to the source's) samples each mode at every tick:
// latest; clock with D = 0.25, 0.5, 1, 1.5 source frames; predict with H = 0.5, 1 source frame and auto; each with and
// without One-Euro smoothing; and two references that are not modes, the truth where a perfect clock
// D = 0.5 and a perfect predict H = 1 would put the pose ("ideal", jitter 0): the error their lag alone
// costs. Per joint and tick: the angle between the delivered pose and the true pose
// at the display instant, and at (display instant - D); per joint and pair of consecutive ticks the
// step: how much more the delivered pose turned than the true one did; per tick the latency the mode
// adds (display instant minus the true local instant of the pose delivered). Output interval jitter:
// for latest and predict the arrival intervals' deviation from the source period (they send on
// arrival), for the clock modes the deviation of the server's own clock on this machine (a server in
// this process with a `delivery clock RATE` destination, fed by the player: the intervals between the
// send times its frames carry), measured at each display rate in the same run.
// Retargeting turns each joint by a constant sandwich (A q C), which keeps angles between rotations,
// so the errors on the source's joints are the errors on a character's.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "base/result.h"
#include "timing/delivery.h"

namespace animera::bench {

struct TimingBenchOptions {
  std::vector<std::string> captures;  // empty: the three real captures in capture_dir
  std::string capture_dir = "/usr/share/assimp/models/BVH";
  std::string arrivals;               // a recording of SourceFrames (record --listen); empty: make one
  double record_seconds = 10;         // of the recording made for the real arrivals
  double clock_seconds = 5;           // per display rate, for the server clock's accuracy
  double continuation_gain = timing::TimelineOptions{}.continuation_gain;  // the clock modes' (timing/delivery.h)
  double prediction_gain = timing::TimelineOptions{}.prediction_gain;      // the predict modes'
  bool quick = false;                 // one capture, one display rate: a smoke run
  uint32_t seed = 1;
};

// The table, then one JSON object with every figure (the last line).
Result<std::string> RunTimingBench(const TimingBenchOptions& options);

}  // namespace animera::bench
