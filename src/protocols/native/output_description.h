// SPDX-License-Identifier: MIT
//
// An output described in-band (protocol/output_description.fbs): what a receiver of a multicast group,
// which never subscribed and so never got an acknowledgement, needs to read the group's TargetFrames —
// the stream, the character and its joints in rotation order, the root-motion joint and the retarget
// generation the frames carry. The server sends one beside the frames about every 250 ms.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "base/result.h"
#include "protocol/output_description_generated.h"
#include "rig/skeleton.h"

namespace animera::native {

struct OutputDescriptionInfo {
  std::string stream;
  std::string character;
  uint32_t retarget_generation = 0;
  Skeleton target;
  int32_t root_joint = -1;
};

// The finished datagram; empty when it would not fit one (a character of thousands of long names).
std::vector<uint8_t> BuildOutputDescription(std::string_view stream, const Skeleton& target, uint32_t retarget_generation,
                                            int32_t root_joint);
// From a datagram Inspect accepted; errors (a skeleton that does not validate) are prefixed with `where`.
Result<OutputDescriptionInfo> ReadOutputDescription(const fb::OutputDescription& description, const std::string& where);

}  // namespace animera::native
