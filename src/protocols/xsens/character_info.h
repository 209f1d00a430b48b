// SPDX-License-Identifier: MIT
//
// The datagrams that describe a character rather than pose it: meta data (type 12), the T-pose
// (type 13, "scale information") and the time code (type 25). Each is read in place: names are views
// of the datagram, so reading allocates nothing.
//
// Meta data: an i32 length and UTF-8 text, `tag:value` lines ending in '\n' (`name:`, `xmid:`,
// `color:`; more may come, in any order, and a datagram may carry only some).
//
// T-pose: an i32 segment count S and S × (name, origin x y z in global space), then an i32 point count
// P and P × (u16 segment id, u16 point id, name, u32 flags, x y z relative to the segment's origin), in
// MVN's axes, with every segment at identity. MVN sends the segments first (P = 0), then the points over
// a few datagrams (S = 0). Segments are named as XsensSegments() names them; other names (props) are
// not ours and are skipped. The tips are the points XsensSegment::tip names.
//
// Time code: "HH:MM:SS.mmm", 12 bytes, with or without an i32 length before it (the specification
// has none; Xsens' own parser reads one).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "math/quat.h"
#include "protocols/drop_reason.h"
#include "protocols/xsens/pose.h"

namespace animera::xsens {

// What a character's T-pose datagrams have said, by segment index (XsensSegments()).
struct TPose {
  bool taken = false;  // a segment list with the body's segments arrived
  std::array<Vec3, kMaxCharacterJoints> origin{};
  std::array<bool, kMaxCharacterJoints> has_origin{};
  std::array<std::optional<Vec3>, kMaxCharacterJoints> tip{};

  friend bool operator==(const TPose&, const TPose&) = default;
};

// Reads a T-pose datagram's payload into `tpose`. A segment list whose origins differ from those held
// replaces them and forgets the tips (a new calibration: its own points follow); the same list again
// keeps them; a list naming no body segment (an object's) is skipped. Points give tips. On any error `tpose`
// is left as it was. kNone, kXsensTruncated, kNonFinite, or kBadSkeleton (a segment twice, or a list
// missing some of the body's 23).
DropReason ReadTPose(std::span<const uint8_t> payload, TPose& tpose);

// The `name:` of a meta data payload: kNone (`name` empty when the datagram has none) or kXsensTruncated.
// The name is the line's value without surrounding blanks.
DropReason ReadMetaName(std::span<const uint8_t> payload, std::string_view& name);

// A time code payload: kNone, kXsensTruncated or kXsensTimeCode.
DropReason ReadTimeCode(std::span<const uint8_t> payload, std::array<char, 12>& code);
// A time code ReadTimeCode took, in milliseconds: HH * 3600000 + MM * 60000 + SS * 1000 + mmm.
uint64_t TimeCodeMilliseconds(const std::array<char, 12>& code);

}  // namespace animera::xsens
