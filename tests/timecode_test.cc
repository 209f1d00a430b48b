// SPDX-License-Identifier: MIT
//
// SMPTE timecode against an oracle that shares no arithmetic with timing/timecode.cc: it steps a label
// forward one frame at a time over a whole day, skipping the drop-frame labels by the rule as SMPTE 12M
// words it, and its own running count of seconds gives each frame's instant.
#include "timing/timecode.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

namespace animera::timing {
namespace {

struct Label {
  int hours = 0, minutes = 0, seconds = 0, frames = 0;
};

// The next label: frames count to the nominal rate, then seconds, minutes, hours; with drop-frame,
// frames 0 and 1 (0 to 3 at 59.94) are skipped at the start of each minute not divisible by ten.
Label Next(Label l, int nominal, int dropped) {
  if (++l.frames == nominal) {
    l.frames = 0;
    if (++l.seconds == 60) {
      l.seconds = 0;
      if (++l.minutes == 60) {
        l.minutes = 0;
        if (++l.hours == 24) l.hours = 0;
      }
    }
  }
  if (dropped > 0 && l.frames == 0 && l.seconds == 0 && l.minutes % 10 != 0) l.frames = dropped;
  return l;
}

bool Same(const Timecode& t, const Label& l) {
  return t.hours == l.hours && t.minutes == l.minutes && t.seconds == l.seconds && t.frames == l.frames;
}

struct Case {
  const char* name;
  bool drop;
  int nominal;
  int dropped;
  double fps;
};
const Case kCases[] = {
    {"23.976", false, 24, 0, 24000.0 / 1001}, {"24", false, 24, 0, 24}, {"25", false, 25, 0, 25},
    {"29.97", true, 30, 2, 30000.0 / 1001},   {"29.97", false, 30, 0, 30000.0 / 1001}, {"30", false, 30, 0, 30},
    {"50", false, 50, 0, 50},                 {"59.94", true, 60, 4, 60000.0 / 1001},  {"60", false, 60, 0, 60},
};

TEST(Timecode, EveryFrameOfADayAtEachRateMatchesTheOracle) {
  for (const Case& c : kCases) {
    SCOPED_TRACE(std::string(c.name) + (c.drop ? " drop" : ""));
    Result<TimecodeRate> rate = ParseTimecodeRate(c.name, c.drop);
    ASSERT_TRUE(rate) << rate.message();
    ASSERT_EQ(rate->nominal(), static_cast<uint32_t>(c.nominal));
    Label label;
    uint64_t frame = 0;
    double worst_drift_s = 0;
    uint64_t timed = 0;  // frames whose instants were checked
    // Until the labels come round to midnight again.
    do {
      const Timecode t = FromFrameCount(frame, *rate);
      ASSERT_TRUE(Same(t, label)) << "frame " << frame << ": " << FormatTimecode(t) << ", expected " << label.hours << ":"
                                  << label.minutes << ":" << label.seconds << ":" << label.frames;
      ASSERT_TRUE(Valid(t));
      ASSERT_EQ(ToFrameCount(t), frame);
      // The frame begins at frame / fps seconds: FromInstant gives its label from its first nanosecond
      // to its last, for frames that end within the day (at the 1000/1001 rates without drop-frame
      // the clock's day ends before the labels' does).
      const double begins_ns = static_cast<double>(frame) * 1e9 / c.fps;
      const uint64_t first = ToInstant(t);
      ASSERT_GE(static_cast<double>(first), begins_ns - 1e-3);
      ASSERT_LT(static_cast<double>(first), begins_ns + 1);
      const uint64_t last = static_cast<uint64_t>(std::ceil(static_cast<double>(frame + 1) * 1e9 / c.fps)) - 2;
      if (last < kDayNs) {
        ASSERT_EQ(FromInstant(first, *rate), t) << "frame " << frame;
        ASSERT_EQ(FromInstant(last, *rate), t) << "frame " << frame;
        ++timed;
      }
      if (c.drop) {
        const double label_s = label.hours * 3600.0 + label.minutes * 60.0 + label.seconds + static_cast<double>(label.frames) / c.nominal;
        worst_drift_s = std::max(worst_drift_s, std::abs(label_s - begins_ns / 1e9));
      }
      label = Next(label, c.nominal, c.dropped);
      ++frame;
    } while (label.hours != 0 || label.minutes != 0 || label.seconds != 0 || label.frames != 0);
    EXPECT_EQ(frame, rate->labels_per_day());
    // Every frame the clock's day holds was timed (the day holds 86400 * fps frames, the last perhaps in part).
    EXPECT_EQ(timed, std::min<uint64_t>(frame, static_cast<uint64_t>(86400 * c.fps)));
    // A day of labels wraps: the next count is midnight's label again.
    EXPECT_EQ(FromFrameCount(frame, *rate), FromFrameCount(0, *rate));
    if (c.drop) {
      EXPECT_LT(worst_drift_s, 0.15);
    }
  }
}

TEST(Timecode, KnownDropFrameValues) {
  const TimecodeRate df = *ParseTimecodeRate("29.97", true);
  EXPECT_EQ(FormatTimecode(FromFrameCount(1799, df)), "00:00:59;29");
  EXPECT_EQ(FormatTimecode(FromFrameCount(1800, df)), "00:01:00;02");
  EXPECT_EQ(FormatTimecode(FromFrameCount(17982, df)), "00:10:00;00");
  EXPECT_EQ(FormatTimecode(FromFrameCount(17981, df)), "00:09:59;29");
  EXPECT_EQ(df.labels_per_day(), 2'589'408u);
  const TimecodeRate df60 = *ParseTimecodeRate("59.94", true);
  EXPECT_EQ(FormatTimecode(FromFrameCount(3600, df60)), "00:01:00;04");
  EXPECT_EQ(FormatTimecode(FromFrameCount(35964, df60)), "00:10:00;00");
  // An hour of the clock at 29.97: drop-frame labels it 01:00:00;00 (the frame began 3.6 ms before),
  // non-drop 3.6 s behind.
  EXPECT_EQ(FormatTimecode(FromInstant(3600 * uint64_t{1'000'000'000}, df)), "01:00:00;00");
  const TimecodeRate ndf = *ParseTimecodeRate("29.97", false);
  EXPECT_EQ(FormatTimecode(FromInstant(3600 * uint64_t{1'000'000'000}, ndf)), "00:59:56:12");
}

TEST(Timecode, InstantsPastADayAreTheTimeOfDay) {
  const TimecodeRate r25 = *ParseTimecodeRate("25", false);
  const uint64_t noon = 12 * 3600 * uint64_t{1'000'000'000} + 40'000'000;
  EXPECT_EQ(FromInstant(noon + 3 * kDayNs, r25), FromInstant(noon, r25));
  EXPECT_EQ(FormatTimecode(FromInstant(noon, r25)), "12:00:00:01");
}

TEST(Timecode, RatesParseAndFormatBack) {
  for (const Case& c : kCases) {
    Result<TimecodeRate> rate = ParseTimecodeRate(c.name, c.drop);
    ASSERT_TRUE(rate);
    EXPECT_EQ(FormatTimecodeRate(*rate), std::string(c.name) + (c.drop ? " drop" : ""));
  }
  EXPECT_FALSE(ParseTimecodeRate("25", true));
  EXPECT_FALSE(ParseTimecodeRate("23.976", true));
  EXPECT_FALSE(ParseTimecodeRate("30", true));
  EXPECT_FALSE(ParseTimecodeRate("29.976", false));
  EXPECT_NE(ParseTimecodeRate("48", false).message().find("23.976, 24, 25"), std::string::npos);
}

TEST(Timecode, ValidRejectsFieldsOutOfRangeAndDroppedLabels) {
  const TimecodeRate df = *ParseTimecodeRate("29.97", true);
  EXPECT_FALSE(Valid(Timecode{0, 1, 0, 0, df}));
  EXPECT_FALSE(Valid(Timecode{0, 1, 0, 1, df}));
  EXPECT_TRUE(Valid(Timecode{0, 1, 0, 2, df}));
  EXPECT_TRUE(Valid(Timecode{0, 10, 0, 0, df}));
  EXPECT_FALSE(Valid(Timecode{24, 0, 0, 0, df}));
  EXPECT_FALSE(Valid(Timecode{0, 60, 0, 0, df}));
  EXPECT_FALSE(Valid(Timecode{0, 0, 60, 0, df}));
  EXPECT_FALSE(Valid(Timecode{0, 0, 0, 30, df}));
  EXPECT_FALSE(Valid(Timecode{0, 0, 0, 0, TimecodeRate{}}));
}

TEST(Timecode, PacksIntoOneWordAndBack) {
  EXPECT_EQ(PackTimecode(std::nullopt), 0u);
  EXPECT_EQ(UnpackTimecode(0), std::nullopt);
  for (const Case& c : kCases) {
    const Timecode t{23, 59, 58, static_cast<uint8_t>(c.nominal - 1), *ParseTimecodeRate(c.name, c.drop)};
    EXPECT_EQ(UnpackTimecode(PackTimecode(t)), t);
  }
  // The label's bytes are NatNet's order (hours << 24 | minutes << 16 | seconds << 8 | frames).
  EXPECT_EQ(PackTimecode(Timecode{1, 2, 3, 4, {25, 1}}) & 0xffffffff, 0x01020304u);
}

TEST(Timecode, ConformTakesTheSourcesFieldsOrItsInstant) {
  const TimecodeRate r25 = *ParseTimecodeRate("25", false);
  const TimecodeRate r50 = *ParseTimecodeRate("50", false);
  EXPECT_EQ(Conform(SourceTimecode{}, r25), std::nullopt);
  // Fields without a rate count at the configured one.
  EXPECT_EQ(Conform(SourceTimecode::Fields(Timecode{10, 0, 0, 24, {}}), r25), (Timecode{10, 0, 0, 24, r25}));
  EXPECT_EQ(Conform(SourceTimecode::Fields(Timecode{10, 0, 0, 25, {}}), r25), std::nullopt);
  // Fields at another rate: the frame showing at their instant.
  EXPECT_EQ(Conform(SourceTimecode::Fields(Timecode{10, 0, 0, 49, r50}), r25), (Timecode{10, 0, 0, 24, r25}));
  // An instant since midnight: 11:02:03.456 is frame 11 of its second at 25.
  const uint64_t ms = ((11 * 60 + 2) * 60 + 3) * 1000 + 456;
  EXPECT_EQ(Conform(SourceTimecode::Instant(ms * 1'000'000), r25), (Timecode{11, 2, 3, 11, r25}));
}

}  // namespace
}  // namespace animera::timing
