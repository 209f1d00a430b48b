// SPDX-License-Identifier: MIT
//
// The native protocol as an egress adapter: TargetFrames (protocol/target_frame.fbs). Each slot holds a
// finished TargetFrame built once, when the output is built, and then rewritten in place each frame:
// the layout never changes (same stream, same joint count, every field present), so a frame costs the
// kernel writing rotations straight into the datagram and a handful of scalar stores.
#pragma once

#include <memory>

#include "protocols/egress.h"

namespace animera::native {

std::unique_ptr<EgressEncoder> MakeFrameEncoder(const EncoderSetup& setup);

}  // namespace animera::native
