// SPDX-License-Identifier: MIT
//
// NAT_MODELDEF read: the skeletons and rigid bodies Motive describes, with every other kind of dataset
// (marker sets, force plates, devices, cameras, assets) skipped. Control traffic: reading allocates.
//
// Layout [NatNet SDK 4.3 PacketClient.cpp UnpackDescription; python_natnet ModelDefinitionsMessage.py]:
// an i32 dataset count; per dataset an i32 type (0 marker set, 1 rigid body, 2 skeleton, 3 force plate,
// 4 device, 5 camera, 6 asset), from NatNet 4.1 an i32 byte size of the description, then the
// description. A skeleton is a 0-terminated name, an i32 id, an i32 bone count and per bone a rigid-body
// description: a 0-terminated name (2.0+), i32 id, i32 parent id, 3 x f32 offset from the parent, from 4.2
// 4 x f32 rest rotation relative to the parent (x, y, z, w), from 3.0 an i32 marker count, 3 x f32 per
// marker, an i32 required active label per marker, and from 4.0 a 0-terminated name per marker.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "protocols/drop_reason.h"
#include "protocols/natnet/wire.h"

namespace animera::natnet {

struct BoneDescription {
  std::string name;
  int32_t id = 0;
  int32_t parent = -1;  // a bone of the same skeleton, or anything else for the root
  Vec3 offset{0.0f};    // from the parent, metres
  Quat rest = kIdentityQuat;  // 4.2+: the rest rotation relative to the parent; identity before
};

// A skeleton, or a rigid body (one bone: itself).
struct ActorDescription {
  enum class Kind : uint8_t { kSkeleton, kRigidBody };
  Kind kind = Kind::kSkeleton;
  std::string name;
  int32_t id = 0;
  std::vector<BoneDescription> bones;
  uint64_t fingerprint = 0;  // of the description's bytes: equal descriptions, equal fingerprints
};

struct ModelDefinitions {
  std::vector<ActorDescription> actors;  // in the message's order
};

// kNone, or kNatNetLayout for a payload that does not parse with `layout` to its last byte (another
// version's layout, a dataset that cannot be skipped before 4.1, or counts larger than the payload).
DropReason ParseModelDefinitions(std::span<const uint8_t> payload, const Layout& layout, ModelDefinitions& out);

// FNV-1a, never 0.
uint64_t Fingerprint(std::span<const uint8_t> bytes);

}  // namespace animera::natnet
