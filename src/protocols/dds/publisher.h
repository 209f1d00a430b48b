// SPDX-License-Identifier: MIT
//
// A `destination dds` line's sink: the frame loop hands it pose records (pose_record.h), copied into a
// lock-free single-producer ring (base/spsc_ring.h), and the publisher's own thread writes each as a
// Pose sample on the destination's topic. dds_write is never called on the frame loop: it serialises and
// sends under Cyclone's writer locks (and a reliable writer waits for room), so the loop's side is a copy
// and at most one futex wake; a full ring refuses the frame, which the engine counts as not sent.
#pragma once

#include <memory>

#include "base/result.h"
#include "protocols/egress.h"

namespace animera::dds {

// Records the ring holds: at 120 frames a second, half a second of the DDS thread falling behind.
inline constexpr size_t kRingRecords = 64;

Result<std::unique_ptr<FrameSink>> OpenPublisher(const SinkSetup& setup);

}  // namespace animera::dds
