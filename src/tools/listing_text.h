// SPDX-License-Identifier: MIT
// The text of `animera dump`'s listing: small formatting helpers, and OSC packets as lines (each
// bundle and message, with what the VMC messages in them amount to).
#ifndef ANIMERA_TOOLS_LISTING_TEXT_H_
#define ANIMERA_TOOLS_LISTING_TEXT_H_

#include <charconv>
#include <cinttypes>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "base/text_reader.h"
#include "protocols/osc/osc.h"
#include "timing/timecode.h"

namespace animera::tools::listing {

inline std::string Printf(const char* format, auto... values) {
  char text[512];
  std::snprintf(text, sizeof text, format, values...);
  return text;
}

inline std::string Join(const std::vector<std::string>& names) {
  if (names.empty()) return "-";
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

inline std::string Hex(uint64_t v) { return Printf("0x%016" PRIx64, v); }

// The fewest digits that read back to the same value (std::to_chars), so "0.95" and not "0.949999988".
template <class T>
std::string Shortest(T value) {
  char text[64];
  const auto [end, error] = std::to_chars(text, text + sizeof text, value);
  return error == std::errc() ? std::string(text, end) : "?";
}

// Strings in the listing: whole, in double quotes, escaped (UTF-8 as it is: VRM bone names need not be
// ASCII); a char argument in single quotes.
constexpr QuoteStyle kListedString{.quote = '"', .most = std::string_view::npos, .trim = false, .escape = true};
constexpr QuoteStyle kListedChar{.quote = '\'', .most = std::string_view::npos, .trim = false, .escape = true};

// 1 is "immediately"; a time after 1970 is shown in UTC to the microsecond; anything else as its bits.
std::string TimeTagText(osc::TimeTag t);

// A frame's timecode for its listing line: ", timecode 01:00:00;02 at 29.97 drop" (no " at" for a
// source's that says no rate); "" for none.
std::string TimecodeText(const std::optional<timing::Timecode>& timecode);

// A message as one line: address, type tags with their ',', then each argument after a space.
std::string MessageText(const osc::Message& m, osc::Arguments a);

// What the VMC messages of one datagram amount to: "VMC: root, 18 bones" or "VMC: 14 bones, OK 1,
// T 0.35, Apply".
struct VmcTally {
  uint64_t roots = 0, bones = 0, blends = 0, applies = 0, other = 0;
  std::optional<int32_t> ok;
  std::optional<float> time;

  void Add(const osc::Message& m, osc::Arguments a);
  std::string Text() const;
};

struct OscLine {
  size_t depth;  // 0: the datagram itself (on the record's line); each bundle adds 1
  std::string text;
};

inline uint32_t BigEndian32(const uint8_t* p) {
  return uint32_t{p[0]} << 24 | uint32_t{p[1]} << 16 | uint32_t{p[2]} << 8 | uint32_t{p[3]};
}

// Walks a packet osc::Validate accepted, so every element size in it is trusted: appends a line per
// bundle and message to `lines`, calls on_message(message, arguments) for each message in order, and
// returns how many messages the packet holds. Each message is read by osc::Read on its own bytes.
template <class F>
size_t WalkOsc(std::span<const uint8_t> packet, size_t depth, std::vector<OscLine>& lines, F& on_message) {
  if (packet[0] == '/') {
    osc::Read(packet, [&](const osc::Message& m, osc::Arguments a) {
      lines.push_back({depth, MessageText(m, a)});
      on_message(m, a);
    });
    return 1;
  }
  const size_t at = lines.size();
  lines.push_back({depth, ""});
  size_t messages = 0;
  for (size_t i = osc::kBundleHeaderSize; i < packet.size();) {
    const size_t size = BigEndian32(packet.data() + i);
    messages += WalkOsc(packet.subspan(i + osc::kElementPrefixSize, size), depth + 1, lines, on_message);
    i += osc::kElementPrefixSize + size;
  }
  const osc::TimeTag time_tag = uint64_t{BigEndian32(packet.data() + 8)} << 32 | BigEndian32(packet.data() + 12);
  lines[at].text = Printf("OSC bundle (time tag %s): %zu message%s", TimeTagText(time_tag).c_str(), messages,
                          messages == 1 ? "" : "s");
  return messages;
}

}  // namespace animera::tools::listing

#endif  // ANIMERA_TOOLS_LISTING_TEXT_H_
