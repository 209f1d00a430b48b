// SPDX-License-Identifier: MIT
//
// One Axis Neuron BVH frame as read from either form (binary_frame.h, text_frame.h), before it is a
// pose: who it is of, its frame number where the form has one, and its floats (channels.h).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "protocols/axis/channels.h"
#include "rig/axis_skeleton.h"

namespace animera::axis {

// The most floats a frame of Axis Neuron's bones carries: displacement and the reference bone.
inline constexpr size_t kMaxValues = 6 + 6 * kAxisBones;
// An avatar name's longest, as the binary header holds it.
inline constexpr size_t kMaxNameBytes = 32;

enum class Form : uint8_t {
  kBinarySdk,  // the 64-byte header of Noitom's SDK (no frame number)
  kBinaryV11,  // the 64-byte header of Axis Neuron 3.8's manual (a frame number at 46)
  kText,       // "<avatar index> <avatar name> <floats> ||"
};

struct Frame {
  Form form = Form::kText;
  uint32_t avatar_index = 0;
  std::string_view name;        // as sent, at most kMaxNameBytes; may be empty
  bool numbered = false;        // the form carries a frame number (kBinaryV11)
  uint32_t frame_index = 0;     // when numbered
  ChannelLayout layout;
  std::span<const float> values;  // ChannelCount(bones, layout) floats, in storage the reader was given
};

// "binary (sdk header)", "binary (v11 header)", "text": for summaries.
std::string_view FormName(Form form);

}  // namespace animera::axis
