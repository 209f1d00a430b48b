// SPDX-License-Identifier: MIT
//
// For the OSC codec's tests (osc_*_test.cc): datagrams built by hand, apart from the writer, and messages
// rendered as one line in the format tests/osc/liblo_peer.py prints.
#pragma once

#include <cstdint>
#include <cstdio>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

#include "protocols/osc/osc.h"

namespace animera::osc::harness {

using namespace std::string_literals;

// ---- Hand-built datagrams: an oracle that shares no code with the writer

inline std::string Be32(uint32_t v) {
  return {static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8), static_cast<char>(v)};
}
inline std::string Be64(uint64_t v) { return Be32(static_cast<uint32_t>(v >> 32)) + Be32(static_cast<uint32_t>(v)); }
inline std::string Str(const std::string& s) { return s + std::string(4 - s.size() % 4, '\0'); }
inline std::string Msg(const std::string& address, const std::string& tags, const std::string& arguments = "") {
  return Str(address) + Str("," + tags) + arguments;
}
inline std::string Bundle(TimeTag time_tag, const std::vector<std::string>& elements) {
  std::string out = "#bundle\0"s + Be64(time_tag);
  for (const std::string& e : elements) out += Be32(static_cast<uint32_t>(e.size())) + e;
  return out;
}
inline std::span<const uint8_t> Bytes(const std::string& s) { return {reinterpret_cast<const uint8_t*>(s.data()), s.size()}; }
inline std::string Text(std::span<const uint8_t> bytes) { return {reinterpret_cast<const char*>(bytes.data()), bytes.size()}; }

constexpr TimeTag Seconds(uint32_t whole, uint32_t fraction = 0) { return TimeTag{whole} << 32 | fraction; }

// ---- Messages rendered as one line, in the format liblo_peer.py prints

inline std::string Format(const char* format, double v) {
  char text[64];
  std::snprintf(text, sizeof text, format, v);
  return text;
}

inline std::string Quote(std::string_view s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

inline std::string Render(const Message& m, Arguments a) {
  std::string out = "{\"time\":" + std::to_string(m.time_tag) + ",\"address\":" + Quote(m.address) +
                    ",\"types\":" + Quote(m.type_tags) + ",\"args\":[";
  auto add = [&](const std::string& item) {
    if (out.back() != '[') out += ',';
    out += item;
  };
  while (a.remaining() > 0) {
    int32_t i = 0;
    float f = 0;
    std::string_view s;
    std::span<const uint8_t> blob;
    int64_t h = 0;
    uint64_t t = 0;
    double d = 0;
    char c = 0;
    uint32_t u = 0;
    bool b = false;
    if (a.NextInt(i)) add(std::to_string(i));
    else if (a.NextFloat(f)) add(Format("%.9g", f));
    else if (a.NextString(s) || a.NextSymbol(s)) add(Quote(s));
    else if (a.NextInt64(h)) add(std::to_string(h));
    else if (a.NextTimeTag(t)) add(std::to_string(t));
    else if (a.NextDouble(d)) add(Format("%.17g", d));
    else if (a.NextChar(c)) add(Quote(std::string(1, c)));
    else if (a.NextRgba(u)) add(std::to_string(u));
    else if (a.NextBool(b)) add(b ? "true" : "false");
    else if (a.NextNil()) add("null");
    else if (a.NextInfinitum()) add("\"inf\"");
    else if (a.NextArrayBegin()) add("[");
    else if (a.NextArrayEnd()) out += ']';
    else if (a.NextMidi(u)) {
      add("[" + std::to_string(u >> 24) + "," + std::to_string(u >> 16 & 0xff) + "," + std::to_string(u >> 8 & 0xff) +
          "," + std::to_string(u & 0xff) + "]");
    } else if (a.NextBlob(blob)) {
      add("[");
      for (const uint8_t byte : blob) add(std::to_string(byte));
      out += ']';
    } else {
      ADD_FAILURE() << "no accessor read tag '" << a.next_tag() << "'";
      a.Skip();
    }
  }
  return out + "]}";
}

struct Decoded {
  ReadStatus status;
  std::vector<std::string> lines;  // one per delivered message
};

inline Decoded Decode(std::span<const uint8_t> datagram) {
  Decoded out;
  out.status = Read(datagram, [&](const Message& m, Arguments a) { out.lines.push_back(Render(m, a)); });
  return out;
}

inline std::string Line(TimeTag time, const std::string& address, const std::string& types, const std::string& args) {
  return "{\"time\":" + std::to_string(time) + ",\"address\":\"" + address + "\",\"types\":\"" + types +
         "\",\"args\":[" + args + "]}";
}

}  // namespace animera::osc::harness
