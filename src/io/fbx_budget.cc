// SPDX-License-Identifier: MIT
// An FBX's cost to read, measured from its records before assimp reads it (fbx_budget.h).
#include "io/fbx_budget.h"

#include <zlib.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "base/text_reader.h"

namespace animera::fbx {
namespace {

constexpr std::string_view kBinaryMagic{"Kaydara FBX Binary  \0", 21};
constexpr uint64_t kBinaryHeader = 27;  // the magic, 0x1A 0x00, the version
constexpr std::string_view kCurveValues = "KeyValueFloat";
constexpr uint64_t kAsciiElementBytes = 8;

template <class T>
bool ReadAt(std::string_view bytes, uint64_t at, T& out) {
  if (at > bytes.size() || bytes.size() - at < sizeof(T)) return false;
  std::memcpy(&out, bytes.data() + at, sizeof(T));
  return true;
}

// The bytes one element of a binary array property takes decoded; 0 for a type that is no array.
uint64_t ArrayStride(char type) {
  switch (type) {
    case 'f': case 'i': return 4;
    case 'd': case 'l': return 8;
    case 'b': case 'c': return 1;
    default: return 0;
  }
}

// The bytes of a scalar property; 0 for a type that is no scalar.
uint64_t ScalarSize(char type) {
  switch (type) {
    case 'C': return 1;
    case 'Y': return 2;
    case 'I': case 'F': return 4;
    case 'D': case 'L': return 8;
    default: return 0;
  }
}

class Meter {
 public:
  explicit Meter(uint64_t stop_at) : stop_at_(stop_at) {}

  bool Full() const { return cost_.bytes() > stop_at_; }

  void AddArray(std::string_view record, uint64_t offset, uint64_t bytes) {
    cost_.array_bytes = Saturated(cost_.array_bytes + std::min(bytes, kHuge));
    if (bytes > cost_.largest_array || cost_.largest_name.empty()) {
      cost_.largest_array = bytes;
      cost_.largest_name = std::string(record);
      cost_.largest_offset = offset;
    }
  }

  // A curve's keys: one each, and one more for every 180 degrees between two (non-finite values make
  // none: assimp reads them as no turn).
  template <class T>
  void AddCurve(const T* values, size_t count) {
    double keys = static_cast<double>(count);
    for (size_t k = 1; k < count; ++k) {
      const double step = std::abs(static_cast<double>(values[k]) - static_cast<double>(values[k - 1]));
      if (std::isfinite(step)) keys += std::floor(step / 180.0);
    }
    AddKeys(keys);
  }
  void AddKeys(double keys) {
    cost_.keys = Saturated(cost_.keys + (keys >= static_cast<double>(kHuge) ? kHuge : static_cast<uint64_t>(keys)));
  }

  FbxCost Take() { return std::move(cost_); }

 private:
  // Sums stay far from overflowing: no count is taken above 2^50, and a sum that passes it stays there.
  static constexpr uint64_t kHuge = uint64_t{1} << 50;
  static uint64_t Saturated(uint64_t v) { return std::min(v, kHuge); }

  uint64_t stop_at_;
  FbxCost cost_;
};

// One binary array property at `at` (its type byte), of the record `name`; returns the offset after it,
// or 0 when it does not fit the file.
uint64_t MeasureBinaryArray(std::string_view bytes, uint64_t at, std::string_view name, uint64_t record, Meter& meter) {
  const char type = bytes[at];
  uint32_t count = 0, encoding = 0, stored = 0;
  if (!ReadAt(bytes, at + 1, count) || !ReadAt(bytes, at + 5, encoding) || !ReadAt(bytes, at + 9, stored)) return 0;
  const uint64_t data = at + 13;
  if (data + stored > bytes.size()) return 0;
  const uint64_t stride = ArrayStride(type);
  const uint64_t decoded = uint64_t{count} * stride;
  meter.AddArray(name, record, decoded);
  if (name == kCurveValues && (type == 'f' || type == 'd') && !meter.Full()) {
    // Within the limit, so decoding it costs no more than assimp will.
    std::vector<unsigned char> values(decoded);
    bool read = false;
    if (encoding == 0 && stored == decoded) {
      std::memcpy(values.data(), bytes.data() + data, decoded);
      read = true;
    } else if (encoding == 1) {
      uLongf length = static_cast<uLongf>(decoded);
      read = uncompress(values.data(), &length, reinterpret_cast<const Bytef*>(bytes.data() + data), stored) == Z_OK &&
             length == decoded;
    }
    if (!read) {
      meter.AddKeys(static_cast<double>(count));
    } else if (type == 'f') {
      std::vector<float> v(count);
      std::memcpy(v.data(), values.data(), decoded);
      meter.AddCurve(v.data(), v.size());
    } else {
      std::vector<double> v(count);
      std::memcpy(v.data(), values.data(), decoded);
      meter.AddCurve(v.data(), v.size());
    }
  }
  return data + stored;
}

// The records, in file order, without recursion: a record's children follow its properties, up to its end
// offset (a record of zeros closes the list).
void MeasureBinary(std::string_view bytes, Meter& meter) {
  uint32_t version = 0;
  if (!ReadAt(bytes, 23, version)) return;
  const bool wide = version >= 7500;
  const uint64_t header = wide ? 25 : 13;
  std::vector<uint64_t> enclosing;  // the end offsets of the records whose children are being read
  uint64_t at = kBinaryHeader;
  while (!meter.Full() && at + header <= bytes.size()) {
    while (!enclosing.empty() && at >= enclosing.back()) enclosing.pop_back();
    uint64_t end = 0, properties = 0, length = 0;
    if (wide) {
      ReadAt(bytes, at, end), ReadAt(bytes, at + 8, properties), ReadAt(bytes, at + 16, length);
    } else {
      uint32_t e = 0, p = 0, l = 0;
      ReadAt(bytes, at, e), ReadAt(bytes, at + 4, p), ReadAt(bytes, at + 8, l);
      end = e, properties = p, length = l;
    }
    const auto name_length = static_cast<uint8_t>(bytes[at + header - 1]);
    if (end == 0) {  // the record of zeros that closes a list; at the top level, the last record
      if (enclosing.empty()) return;
      at += header;
      continue;
    }
    const uint64_t record = at;
    at += header;
    if (end > bytes.size() || end <= at || at + name_length > end) return;
    const std::string_view name = bytes.substr(at, name_length);
    at += name_length;
    const uint64_t children = at + length;
    if (children > end) return;
    for (uint64_t p = 0; p < properties && at < children; ++p) {
      const char type = bytes[at];
      if (const uint64_t size = ScalarSize(type)) {
        at += 1 + size;
      } else if (type == 'S' || type == 'R') {
        uint32_t size32 = 0;
        if (!ReadAt(bytes, at + 1, size32)) return;
        at += 5 + uint64_t{size32};
      } else if (ArrayStride(type) != 0) {
        at = MeasureBinaryArray(bytes, at, name, record, meter);
        if (at == 0) return;
      } else {
        return;  // a type FBX has not: assimp refuses the file
      }
    }
    at = children;
    if (children < end) enclosing.push_back(end);
  }
}

bool IsNameByte(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '|';
}

// The values of an ASCII array that starts at `at` (after its `*N`): `{ a: 1,2,3 }`.
void MeasureAsciiCurve(std::string_view text, size_t at, Meter& meter) {
  const size_t first = text.find('{', at);
  const size_t last_brace = first == std::string_view::npos ? first : text.find('}', first);
  if (last_brace == std::string_view::npos) return;
  std::string_view body = text.substr(first + 1, last_brace - first - 1);
  const size_t colon = body.find(':');
  if (colon == std::string_view::npos) return;
  body.remove_prefix(colon + 1);
  std::vector<double> values;
  const char* p = body.data();
  const char* const last = body.data() + body.size();
  while (p < last) {
    while (p < last && (*p == ',' || *p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')) ++p;
    double v = 0;
    const auto [next, error] = std::from_chars(p, last, v);
    if (error != std::errc() && error != std::errc::result_out_of_range) break;
    values.push_back(error == std::errc() ? v : HUGE_VAL);
    p = next;
  }
  meter.AddCurve(values.data(), values.size());
}

// Every `*N` after a key (`Vertices: *8 {`), outside comments and strings.
void MeasureAscii(std::string_view text, Meter& meter) {
  std::string_view key;
  uint64_t key_at = 0;
  for (size_t i = 0; i < text.size() && !meter.Full(); ++i) {
    const char c = text[i];
    if (c == ';') {
      i = text.find('\n', i);
      if (i == std::string_view::npos) return;
    } else if (c == '"') {
      i = text.find('"', i + 1);
      if (i == std::string_view::npos) return;
    } else if (c == ':') {
      size_t start = i;
      while (start > 0 && IsNameByte(text[start - 1])) --start;
      key = text.substr(start, i - start);
      key_at = start;
    } else if (c == '*' && i + 1 < text.size() && text[i + 1] >= '0' && text[i + 1] <= '9') {
      uint64_t count = 0;
      size_t j = i + 1;
      for (; j < text.size() && text[j] >= '0' && text[j] <= '9'; ++j) {
        count = std::min(count * 10 + static_cast<uint64_t>(text[j] - '0'), uint64_t{1} << 50);
      }
      meter.AddArray(key, key_at, count * kAsciiElementBytes);
      if (key == kCurveValues && !meter.Full()) MeasureAsciiCurve(text, j, meter);
      i = j - 1;
    }
  }
}

std::string MiB(uint64_t bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f MiB", static_cast<double>(bytes) / (1 << 20));
  return text;
}

}  // namespace

FbxCost MeasureFbx(std::string_view bytes, uint64_t stop_at) {
  Meter meter(stop_at);
  if (bytes.substr(0, kBinaryMagic.size()) == kBinaryMagic) {
    MeasureBinary(bytes, meter);
  } else {
    MeasureAscii(bytes, meter);
  }
  return meter.Take();
}

Status CheckFbxCost(std::string_view bytes, const LoadLimits& limits, const std::string& where) {
  const FbxCost cost = MeasureFbx(bytes, limits.bytes);
  if (cost.bytes() <= limits.bytes) return Ok{};
  std::string largest;
  if (cost.largest_array > 0) {
    largest = " (the largest, " + QuotedName(cost.largest_name) + " at byte " + std::to_string(cost.largest_offset) +
              ", " + MiB(cost.largest_array) + ")";
  }
  return MakeError(where + ": reading it would take more than the load limit of " + MiB(limits.bytes) +
                   ": its arrays decode to at least " + MiB(cost.array_bytes) + largest + " and its takes make at least " +
                   std::to_string(cost.keys) + " keys (" + std::to_string(kBytesPerKey) +
                   " bytes each); ANIMERA_MAX_LOAD_MB raises the limit (docs/formats.md)");
}

}  // namespace animera::fbx
