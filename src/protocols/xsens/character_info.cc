// SPDX-License-Identifier: MIT
#include "protocols/xsens/character_info.h"

#include <cmath>

#include "rig/xsens_skeleton.h"

namespace animera::xsens {
namespace {

int SegmentIndex(std::string_view name) {
  const std::span<const XsensSegment> segments = XsensSegments();
  for (size_t i = 0; i < segments.size(); ++i) {
    if (segments[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

bool Finite(const Vec3& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); }

std::string_view Trimmed(std::string_view s) {
  const auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  while (!s.empty() && blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && blank(s.back())) s.remove_suffix(1);
  return s;
}

}  // namespace

DropReason ReadTPose(std::span<const uint8_t> payload, TPose& tpose) {
  Reader r(payload);
  TPose next = tpose;
  const int32_t segments = r.I32();
  if (!r.ok() || segments < 0) return DropReason::kXsensTruncated;
  std::array<Vec3, kMaxCharacterJoints> origin{};
  std::array<bool, kMaxCharacterJoints> has_origin{};
  size_t body = 0;
  for (int32_t i = 0; i < segments; ++i) {
    const std::string_view name = r.String();
    const Vec3 p = r.Position();
    if (!r.ok()) return DropReason::kXsensTruncated;
    const int index = SegmentIndex(name);
    if (index < 0) continue;
    const size_t s = static_cast<size_t>(index);
    if (has_origin[s]) return DropReason::kBadSkeleton;
    if (!Finite(p)) return DropReason::kNonFinite;
    origin[s] = p;
    has_origin[s] = true;
    if (s < kXsensBodySegments) ++body;
  }
  if (body > 0) {
    if (body < kXsensBodySegments) return DropReason::kBadSkeleton;
    if (!next.taken || origin != next.origin || has_origin != next.has_origin) {
      next.taken = true;
      next.origin = origin;
      next.has_origin = has_origin;
      next.tip = {};
    }
  }
  // The point count follows the segments; a datagram that ends with them has none.
  const int32_t points = r.remaining() == 0 ? 0 : r.I32();
  if (!r.ok() || points < 0) return DropReason::kXsensTruncated;
  const std::span<const XsensSegment> table = XsensSegments();
  for (int32_t i = 0; i < points; ++i) {
    const uint16_t segment = r.U16();
    r.U16();  // the point's id within its segment
    const std::string_view name = r.String();
    r.U32();  // flags
    const Vec3 p = r.Position();
    if (!r.ok()) return DropReason::kXsensTruncated;
    if (segment < 1 || segment > kXsensBodySegments || table[segment - 1u].tip.empty() || table[segment - 1u].tip != name) continue;
    if (!Finite(p)) return DropReason::kNonFinite;
    next.tip[segment - 1u] = p;
  }
  if (r.remaining() != 0) return DropReason::kXsensTruncated;
  tpose = next;
  return DropReason::kNone;
}

DropReason ReadMetaName(std::span<const uint8_t> payload, std::string_view& name) {
  Reader r(payload);
  std::string_view text = r.String();
  if (!r.ok() || r.remaining() != 0) return DropReason::kXsensTruncated;
  name = {};
  while (!text.empty()) {
    const size_t end = text.find('\n');
    const std::string_view line = text.substr(0, end);
    text.remove_prefix(end == std::string_view::npos ? text.size() : end + 1);
    const size_t colon = line.find(':');
    if (colon == std::string_view::npos || Trimmed(line.substr(0, colon)) != "name") continue;
    name = Trimmed(line.substr(colon + 1));
    return DropReason::kNone;
  }
  return DropReason::kNone;
}

DropReason ReadTimeCode(std::span<const uint8_t> payload, std::array<char, 12>& code) {
  Reader r(payload);
  std::string_view text;
  if (payload.size() == code.size()) {
    text = r.Bytes(code.size());
  } else {
    text = r.String();
    if (!r.ok() || r.remaining() != 0 || text.size() != code.size()) return DropReason::kXsensTruncated;
  }
  for (size_t i = 0; i < text.size(); ++i) {
    const char want = i == 2 || i == 5 ? ':' : i == 8 ? '.' : '0';
    const bool ok = want == '0' ? text[i] >= '0' && text[i] <= '9' : text[i] == want;
    if (!ok) return DropReason::kXsensTimeCode;
  }
  std::copy(text.begin(), text.end(), code.begin());
  return DropReason::kNone;
}

uint64_t TimeCodeMilliseconds(const std::array<char, 12>& code) {
  const auto digits = [&](size_t at, size_t count) {
    uint64_t v = 0;
    for (size_t i = at; i < at + count; ++i) v = v * 10 + static_cast<uint64_t>(code[i] - '0');
    return v;
  };
  return ((digits(0, 2) * 60 + digits(3, 2)) * 60 + digits(6, 2)) * 1000 + digits(9, 3);
}

}  // namespace animera::xsens
