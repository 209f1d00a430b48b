// SPDX-License-Identifier: MIT
#include "timing/timecode.h"

#include <cstdio>

namespace animera::timing {
namespace {

constexpr uint64_t kSecondNs = 1'000'000'000;

struct NamedRate {
  std::string_view name;
  TimecodeRate rate;
};
constexpr NamedRate kRates[] = {
    {"23.976", {24000, 1001}}, {"24", {24, 1}}, {"25", {25, 1}}, {"29.97", {30000, 1001}},
    {"30", {30, 1}},           {"50", {50, 1}}, {"59.94", {60000, 1001}}, {"60", {60, 1}},
};

// Labels counted as if none were dropped (the frame count a non-drop label would have).
uint64_t NonDropCount(uint64_t hours, uint64_t minutes, uint64_t seconds, uint64_t frames, uint64_t nominal) {
  return ((hours * 60 + minutes) * 60 + seconds) * nominal + frames;
}

}  // namespace

uint32_t TimecodeRate::labels_per_day() const {
  const uint32_t minutes = 24 * 60;
  return minutes * 60 * nominal() - (minutes - minutes / 10) * dropped_per_minute();
}

Result<TimecodeRate> ParseTimecodeRate(std::string_view name, bool drop) {
  for (const NamedRate& r : kRates) {
    if (r.name != name) continue;
    TimecodeRate rate = r.rate;
    if (drop && !(rate.denominator == 1001 && rate.nominal() % 30 == 0)) {
      return MakeError("drop-frame is counted at 29.97 and 59.94 only, not " + std::string(name));
    }
    rate.drop_frame = drop;
    return rate;
  }
  return MakeError("unknown rate '" + std::string(name) + "' (23.976, 24, 25, 29.97, 30, 50, 59.94, 60)");
}

std::string FormatTimecodeRate(TimecodeRate rate) {
  for (const NamedRate& r : kRates) {
    if (r.rate.numerator == rate.numerator && r.rate.denominator == rate.denominator) {
      return std::string(r.name) + (rate.drop_frame ? " drop" : "");
    }
  }
  return std::to_string(rate.numerator) + "/" + std::to_string(rate.denominator) + (rate.drop_frame ? " drop" : "");
}

bool Valid(const Timecode& t) {
  const uint32_t nominal = t.rate.nominal();
  if (!t.rate.known() || t.hours >= 24 || t.minutes >= 60 || t.seconds >= 60 || t.frames >= nominal) return false;
  const bool skipped = t.seconds == 0 && t.minutes % 10 != 0 && t.frames < t.rate.dropped_per_minute();
  return !skipped;
}

Timecode FromFrameCount(uint64_t frames, TimecodeRate rate) {
  uint64_t n = frames % rate.labels_per_day();
  if (const uint64_t drop = rate.dropped_per_minute(); drop != 0) {
    // Each ten minutes hold 9 dropping minutes: put back the labels skipped before frame n.
    const uint64_t per_minute = 60 * rate.nominal() - drop;
    const uint64_t per_ten = 10 * 60 * rate.nominal() - 9 * drop;
    const uint64_t tens = n / per_ten, into = n % per_ten;
    n += 9 * drop * tens + (into < drop ? 0 : drop * ((into - drop) / per_minute));
  }
  const uint64_t nominal = rate.nominal();
  Timecode t;
  t.rate = rate;
  t.frames = static_cast<uint8_t>(n % nominal);
  t.seconds = static_cast<uint8_t>(n / nominal % 60);
  t.minutes = static_cast<uint8_t>(n / nominal / 60 % 60);
  t.hours = static_cast<uint8_t>(n / nominal / 3600);
  return t;
}

uint64_t ToFrameCount(const Timecode& t) {
  const uint64_t minutes = uint64_t{t.hours} * 60 + t.minutes;
  return NonDropCount(t.hours, t.minutes, t.seconds, t.frames, t.rate.nominal()) - t.rate.dropped_per_minute() * (minutes - minutes / 10);
}

Timecode FromInstant(uint64_t ns, TimecodeRate rate) {
  // Within a day the product stays below 2^63: 8.64e13 ns times at most 60000.
  const uint64_t frames = ns % kDayNs * rate.numerator / (uint64_t{rate.denominator} * kSecondNs);
  return FromFrameCount(frames, rate);
}

uint64_t ToInstant(const Timecode& t) {
  // Rounded up, so the frame count of the instant, rounded down, is the label's again.
  const uint64_t scaled = ToFrameCount(t) * t.rate.denominator * kSecondNs;
  return (scaled + t.rate.numerator - 1) / t.rate.numerator;
}

std::string FormatTimecode(const Timecode& t) {
  char text[16];
  std::snprintf(text, sizeof text, "%02u:%02u:%02u%c%02u", unsigned{t.hours}, unsigned{t.minutes}, unsigned{t.seconds},
                t.rate.drop_frame ? ';' : ':', unsigned{t.frames});
  return text;
}

uint64_t PackTimecode(const std::optional<Timecode>& t) {
  if (!t || !t->rate.known()) return 0;
  return uint64_t{t->hours} << 24 | uint64_t{t->minutes} << 16 | uint64_t{t->seconds} << 8 | t->frames |
         uint64_t{t->rate.numerator & 0xffff} << 32 | uint64_t{t->rate.denominator & 0x7fff} << 48 |
         uint64_t{t->rate.drop_frame} << 63;
}

std::optional<Timecode> UnpackTimecode(uint64_t word) {
  Timecode t;
  t.rate.numerator = static_cast<uint32_t>(word >> 32 & 0xffff);
  if (t.rate.numerator == 0) return std::nullopt;
  t.rate.denominator = static_cast<uint32_t>(word >> 48 & 0x7fff);
  t.rate.drop_frame = (word >> 63) != 0;
  t.hours = static_cast<uint8_t>(word >> 24);
  t.minutes = static_cast<uint8_t>(word >> 16);
  t.seconds = static_cast<uint8_t>(word >> 8);
  t.frames = static_cast<uint8_t>(word);
  return t;
}

std::optional<Timecode> Conform(const SourceTimecode& source, TimecodeRate rate) {
  switch (source.kind) {
    case SourceTimecode::Kind::kNone:
      return std::nullopt;
    case SourceTimecode::Kind::kInstant:
      return FromInstant(source.instant_ns, rate);
    case SourceTimecode::Kind::kFields: {
      Timecode t = source.fields;
      if (!t.rate.known()) t.rate = rate;
      if (!Valid(t)) return std::nullopt;
      return t.rate == rate ? t : FromInstant(ToInstant(t), rate);
    }
  }
  return std::nullopt;
}

}  // namespace animera::timing
