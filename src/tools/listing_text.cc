// SPDX-License-Identifier: MIT
#include "tools/listing_text.h"

#include <time.h>

#include <algorithm>
#include <ctime>

namespace animera::tools::listing {
namespace {

std::string BlobText(std::span<const uint8_t> blob) {
  constexpr size_t kShown = 32;
  std::string out = Printf("blob[%zu]:", blob.size());
  for (size_t i = 0; i < std::min(blob.size(), kShown); ++i) out += Printf("%02x", blob[i]);
  return blob.size() > kShown ? out + "..." : out;
}

}  // namespace

// 1 is "immediately"; a time after 1970 is shown in UTC to the microsecond; anything else as its bits.
std::string TimeTagText(osc::TimeTag t) {
  if (t == osc::kImmediately) return "immediately";
  constexpr uint64_t kUnixEpoch = 2'208'988'800;  // 1970-01-01 in NTP seconds (since 1900)
  const uint64_t seconds = t >> 32;
  if (seconds < kUnixEpoch) return Hex(t);
  const time_t unix_seconds = static_cast<time_t>(seconds - kUnixEpoch);
  tm u{};
  gmtime_r(&unix_seconds, &u);
  char text[64];
  std::strftime(text, sizeof text, "%Y-%m-%d %H:%M:%S", &u);
  return Printf("%s.%06u UTC", text, static_cast<unsigned>(((t & 0xffffffffu) * 1'000'000) >> 32));
}

// A message as one line: address, type tags with their ',', then each argument after a space.
std::string MessageText(const osc::Message& m, osc::Arguments a) {
  std::string out = std::string(m.address) + " ," + std::string(m.type_tags);
  while (a.remaining() > 0) {
    out += ' ';
    switch (a.next_tag()) {
      case 'i': { int32_t v = 0; a.NextInt(v); out += std::to_string(v); break; }
      case 'f': { float v = 0; a.NextFloat(v); out += Shortest(v); break; }
      case 's': { std::string_view v; a.NextString(v); out += Quoted(v, kListedString); break; }
      case 'S': { std::string_view v; a.NextSymbol(v); out += Quoted(v, kListedString); break; }
      case 'b': { std::span<const uint8_t> v; a.NextBlob(v); out += BlobText(v); break; }
      case 'h': { int64_t v = 0; a.NextInt64(v); out += std::to_string(v); break; }
      case 't': { osc::TimeTag v = 0; a.NextTimeTag(v); out += Hex(v); break; }
      case 'd': { double v = 0; a.NextDouble(v); out += Shortest(v); break; }
      case 'c': { char v = 0; a.NextChar(v); out += Quoted(std::string_view(&v, 1), kListedChar); break; }
      case 'r': { uint32_t v = 0; a.NextRgba(v); out += Printf("0x%08" PRIx32, v); break; }
      case 'm': { uint32_t v = 0; a.NextMidi(v); out += Printf("0x%08" PRIx32, v); break; }
      case 'T': case 'F': { bool v = false; a.NextBool(v); out += v ? "true" : "false"; break; }
      case 'N': a.NextNil(); out += "nil"; break;
      case 'I': a.NextInfinitum(); out += "infinitum"; break;
      case '[': a.NextArrayBegin(); out += '['; break;
      case ']': a.NextArrayEnd(); out += ']'; break;
      default:  // the reader accepts no other tag; should one appear, it is not read as a value
        if (!a.Skip()) return out;
        out += '?';
        break;
    }
  }
  return out;
}

void VmcTally::Add(const osc::Message& m, osc::Arguments a) {
  const std::string_view address = m.address;
  if (!address.starts_with("/VMC/")) return;
  int32_t i = 0;
  float f = 0;
  if (address == "/VMC/Ext/Bone/Pos") {
    ++bones;
  } else if (address == "/VMC/Ext/Root/Pos") {
    ++roots;
  } else if (address == "/VMC/Ext/Blend/Val") {
    ++blends;
  } else if (address == "/VMC/Ext/Blend/Apply") {
    ++applies;
  } else if (address == "/VMC/Ext/OK" && a.NextInt(i)) {
    ok = i;
  } else if (address == "/VMC/Ext/T" && a.NextFloat(f)) {
    time = f;
  } else {
    ++other;
  }
}

std::string VmcTally::Text() const {
  std::vector<std::string> parts;
  const auto count = [&](uint64_t n, const char* one, const char* many) {
    if (n == 1) parts.emplace_back(one);
    if (n > 1) parts.push_back(Printf("%" PRIu64 " %s", n, many));
  };
  count(roots, "root", "roots");
  count(bones, "1 bone", "bones");
  count(blends, "1 blend shape value", "blend shape values");
  if (ok) parts.push_back(Printf("OK %d", *ok));
  if (time) parts.push_back("T " + Shortest(*time));
  count(other, "1 other VMC message", "other VMC messages");
  count(applies, "Apply", "Applies");
  if (parts.empty()) return "";
  return "VMC: " + Join(parts);
}

std::string TimecodeText(const std::optional<timing::Timecode>& timecode) {
  if (!timecode) return "";
  const std::string label = ", timecode " + timing::FormatTimecode(*timecode);
  return timecode->rate.known() ? label + " at " + timing::FormatTimecodeRate(timecode->rate) : label;
}

}  // namespace animera::tools::listing
