// SPDX-License-Identifier: MIT
//
// The DDS output as an egress adapter: each slot holds one pose record (pose_record.h), its stream name
// written once when the output is built; the kernel writes rotations straight into it and a frame costs
// a handful of scalar stores. The shell hands the record to each destination's publisher (publisher.h),
// whose thread turns it into a Pose sample.
#pragma once

#include <memory>

#include "base/result.h"
#include "protocols/egress.h"

namespace animera::dds {

// Fails for a character of more than kMaxJoints joints or a stream name over kMaxStreamBytes.
Result<std::unique_ptr<EgressEncoder>> MakeEncoder(const EncoderSetup& setup);

}  // namespace animera::dds
