// SPDX-License-Identifier: MIT
#include "engine/contact_track.h"

#include <type_traits>

namespace animera::engine {
namespace {

static_assert(std::is_trivially_copyable_v<ObservedFeet>);
constexpr size_t kWords = Seqlock::WordsFor(sizeof(ObservedFeet));

}  // namespace

ContactTrack::ContactTrack(const contacts::ContactRig& rig) : lock_(kWords) {
  for (size_t side = 0; side < 2; ++side) {
    const contacts::LegRig& leg = rig.legs[side];
    joints_[side].ankle = static_cast<int32_t>(leg.target_path[leg.foot]);
    // The pass plants a toe only where both characters have one.
    if (leg.toe >= 0 && leg.source_toe >= 0) joints_[side].toe = static_cast<int32_t>(leg.target_path[static_cast<size_t>(leg.toe)]);
  }
}

void ContactTrack::Write(const contacts::ContactsPass& pass) noexcept {
  ObservedFeet feet;
  for (int side = 0; side < 2; ++side) {
    const contacts::FootState& f = pass.foot(side);
    feet[static_cast<size_t>(side)] = {f.ankle_locked, f.toe_locked, f.weight, f.ankle_lock, f.toe_lock};
  }
  lock_.BeginWrite();
  lock_.Store(0, std::as_bytes(std::span(&feet, 1)));
  lock_.EndWrite();
}

bool ContactTrack::Read(ObservedFeet& feet) const {
  for (int attempt = 0; attempt < 8; ++attempt) {
    uint64_t sequence = 0;
    if (!lock_.BeginRead(sequence)) continue;
    if (sequence == 0) return false;
    lock_.Load(0, std::as_writable_bytes(std::span(&feet, 1)));
    if (lock_.EndRead(sequence)) return true;
  }
  return false;
}

}  // namespace animera::engine
