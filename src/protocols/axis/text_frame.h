// SPDX-License-Identifier: MIT
//
// The string form of Axis Neuron's BVH broadcast: ASCII "<avatar index> <avatar name> <float> <float>
// ... ||", fields separated by white space, one frame per "||" terminator (a line break may follow). The
// floats are as in the binary form (channels.h): their count tells the layout. The form carries no
// frame number.
#pragma once

#include <cstddef>
#include <span>
#include <string_view>

#include "protocols/axis/frame.h"
#include "protocols/drop_reason.h"

namespace animera::axis {

inline constexpr std::string_view kTerminator = "||";

// Whether a byte may appear in the string form: printable ASCII, white space, and the bytes of UTF-8
// beyond ASCII (in names).
bool IsTextByte(unsigned char c);

// One frame's text, everything before its terminator, for `bones` bones; the floats are parsed into
// `values` (at least kMaxValues), which `frame.values` then views, and `frame.name` views `text`.
// kAxisText (a missing or malformed index, name or float), kNonFinite (a float beyond float range),
// kJointCountMismatch (a float count that fits no layout), or kNone. Allocation-free.
DropReason ReadTextFrame(std::string_view text, size_t bones, std::span<float> values, Frame& frame);

}  // namespace animera::axis
