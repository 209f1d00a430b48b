// SPDX-License-Identifier: MIT
//
// SMPTE timecode (SMPTE 12M): the label hours:minutes:seconds:frames of a frame at a rate, the frame
// count since midnight it stands for, and the instant (nanoseconds since midnight of a time base) at
// which that frame begins. Pure: no clock reads.
//
// Counting. A timecode second has nominal() frames (24, 25, 30, 50 or 60). At the 1000/1001 rates
// (23.976, 29.97, 59.94) a frame lasts 1001/1000 of its nominal length, so a non-drop label falls behind
// the clock by 3.6 s an hour; drop-frame (29.97 and 59.94 only) skips the labels of frames 0 and 1 (0 to
// 3 at 59.94) at the start of every minute except every tenth, and the label keeps to the clock within
// 0.15 s all day. Drop-frame labels are written with ';' before the frames.
//
// Instants. Frame n begins at n * denominator / numerator seconds; the frame shown at an instant is the
// last one begun (the count rounded down). Instants past a day are taken modulo 24 h, and counts
// modulo a day of labels (at 29.97 drop-frame the clock's day is 2.6 frames longer than the labels', so
// its last frames are labelled from 00:00:00;00 again).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "base/result.h"

namespace animera::timing {

inline constexpr uint64_t kDayNs = 86'400'000'000'000;

// Frames per second as numerator / denominator (30000 / 1001 is 29.97) and whether labels are dropped.
struct TimecodeRate {
  uint32_t numerator = 0;  // 0: no rate (a source's timecode whose rate it does not say)
  uint32_t denominator = 1;
  bool drop_frame = false;

  bool known() const { return numerator != 0; }
  uint32_t nominal() const { return (numerator + denominator - 1) / denominator; }  // frames per timecode second
  uint32_t dropped_per_minute() const { return drop_frame ? nominal() / 15 : 0; }      // 2 at 29.97, 4 at 59.94
  uint32_t labels_per_day() const;
  friend bool operator==(const TimecodeRate&, const TimecodeRate&) = default;
};

// `timecode RATE [drop]`: RATE one of 23.976, 24, 25, 29.97, 30, 50, 59.94, 60; drop only at 29.97 and
// 59.94.
Result<TimecodeRate> ParseTimecodeRate(std::string_view rate, bool drop);
// The words ParseTimecodeRate reads back: "29.97 drop", "25".
std::string FormatTimecodeRate(TimecodeRate rate);

struct Timecode {
  uint8_t hours = 0, minutes = 0, seconds = 0, frames = 0;
  TimecodeRate rate;
  friend bool operator==(const Timecode&, const Timecode&) = default;
};

// Fields in range for the rate, and not a label drop-frame skips.
bool Valid(const Timecode& timecode);
// The label of the n-th frame since midnight (n modulo a day of labels).
Timecode FromFrameCount(uint64_t frames, TimecodeRate rate);
// The frame count of a valid label.
uint64_t ToFrameCount(const Timecode& timecode);
// The frame showing at an instant, ns since midnight (taken modulo a day).
Timecode FromInstant(uint64_t ns_since_midnight, TimecodeRate rate);
// The first whole nanosecond of a valid label's frame, since midnight: FromInstant gives it back.
uint64_t ToInstant(const Timecode& timecode);
// "01:00:00;02" (drop-frame) or "01:00:00:02".
std::string FormatTimecode(const Timecode& timecode);

// A timecode in one 64-bit word, for stores that keep words: hours << 24 | minutes << 16 | seconds << 8
// | frames, the rate's numerator in bits 32 to 47, its denominator in 48 to 62, drop-frame in 63. 0: none.
uint64_t PackTimecode(const std::optional<Timecode>& timecode);
std::optional<Timecode> UnpackTimecode(uint64_t word);

// A source's own timecode as its protocol carries it: SMPTE fields with the rate they count at, or
// without one (NatNet says none), or an instant since midnight (Xsens MVN's HH:MM:SS.mmm).
struct SourceTimecode {
  enum class Kind : uint8_t { kNone, kFields, kInstant };
  Kind kind = Kind::kNone;
  Timecode fields;              // kFields; rate unknown: the fields count at the rate they are read at
  uint64_t instant_ns = 0;      // kInstant

  static SourceTimecode Fields(Timecode t) { return {Kind::kFields, t, 0}; }
  static SourceTimecode Instant(uint64_t ns_since_midnight) { return {Kind::kInstant, {}, ns_since_midnight}; }
};

// The source's timecode at `rate`: its own fields when they count at that rate (or say no rate and are
// valid at it), the frame showing at their instant when they count at another, the frame showing at
// its instant; none for kNone or fields that are not a valid label.
std::optional<Timecode> Conform(const SourceTimecode& source, TimecodeRate rate);

}  // namespace animera::timing
