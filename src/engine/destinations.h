// SPDX-License-Identifier: MIT
//
// Destinations and reconfiguration: the configuration's static outputs (frames to addresses that never
// subscribed), put on their streams as the streams appear, and a new configuration taken in so that what
// did not change keeps running (no rebuild, no new subscription).
#pragma once

#include <cstdint>
#include <vector>

#include "engine/engine_config.h"
#include "engine/outbox.h"
#include "engine/outputs.h"
#include "engine/streams.h"
#include "engine/subscriptions.h"

namespace animera::engine {

// What destination `index` of `config` asks its stream's output for.
OutputSpec DestinationSpec(const EngineConfig& config, size_t index);

// Puts destination `index` on `stream` (a subscription of its own, unless it is there already).
void AddDestination(const EngineConfig& config, size_t index, Stream& stream, Subscriptions& subscriptions, uint64_t now_ns);

// Receivers of a multicast group never subscribe, so no acknowledgement tells them what the frames are:
// a ready output with a group among its recipients sends each group its format's description
// (EgressEncoder::Description) when it is built and every kDescriptionPeriodNs after, so a receiver that
// joins late can read its frames within that period (and the engine's tick).
inline constexpr uint64_t kDescriptionPeriodNs = 250'000'000;
void DescribeToGroups(Output& output, uint64_t now_ns, Outbox& out);

// Before `next` replaces `running`: characters equal to running ones take the running definition (so
// their outputs are not rebuilt), destinations equal to running ones keep their subscriptions (moved to
// their index in `next`), and the running destinations `next` lacks are removed. Returns, for each of
// `next`'s destinations, whether it is already running.
std::vector<bool> CarryOver(const EngineConfig& running, EngineConfig& next, Subscriptions& subscriptions);

// After `previous` was replaced: outputs to a character that changed take its new definition, and every
// output is rebuilt when the slot count changed; returns the outputs to rebuild.
std::vector<Output*> OutputsToRebuild(const EngineConfig& previous, const EngineConfig& now, OutputTable& outputs);

}  // namespace animera::engine
