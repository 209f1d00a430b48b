// SPDX-License-Identifier: MIT
#include "protocols/natnet/model_definitions.h"

namespace animera::natnet {
namespace {

enum DatasetType : int32_t {
  kMarkerSet = 0,
  kRigidBody = 1,
  kSkeleton = 2,
  kForcePlate = 3,
  kDevice = 4,
  kCamera = 5,
  kAsset = 6,
};

// At most as many items as the bytes left could hold at `size` bytes each: a count that lies fails
// the reader before any loop runs long.
uint32_t CountOf(Reader& r, size_t size) {
  const size_t most = r.remaining() / size;
  return r.Count(most > INT32_MAX ? INT32_MAX : static_cast<uint32_t>(most));
}

void SkipStrings(Reader& r, uint32_t count) {
  for (uint32_t i = 0; i < count && r.ok(); ++i) r.String();
}

BoneDescription ReadRigidBody(Reader& r, const Layout& layout) {
  BoneDescription b;
  if (layout.bone_names()) b.name = std::string(r.String());
  b.id = r.I32();
  b.parent = r.I32();
  b.offset = r.Position();
  if (layout.rest_rotations()) b.rest = r.Rotation();
  if (layout.description_markers()) {
    const uint32_t markers = CountOf(r, 16);  // a position and a label each
    r.Skip(markers, 12);
    r.Skip(markers, 4);
    if (layout.marker_names()) SkipStrings(r, markers);
  }
  return b;
}

ActorDescription ReadSkeleton(Reader& r, const Layout& layout) {
  ActorDescription a;
  a.kind = ActorDescription::Kind::kSkeleton;
  a.name = std::string(r.String());
  a.id = r.I32();
  const uint32_t bones = CountOf(r, 20);  // the smallest bone: an id, a parent and an offset
  for (uint32_t i = 0; i < bones && r.ok(); ++i) a.bones.push_back(ReadRigidBody(r, layout));
  return a;
}

// Datasets we do not use, read only to find the next one (before 4.1, which gives their sizes).
void SkipDataset(Reader& r, int32_t type, const Layout& layout) {
  switch (type) {
    case kMarkerSet:
      r.String();
      SkipStrings(r, CountOf(r, 1));
      return;
    case kForcePlate:
      if (!layout.description_markers()) return r.Fail();  // 3.0+ only
      r.I32();
      r.String();  // serial number
      // Width, length, origin, the 12 x 12 calibration matrix, 4 corners, plate type, channel data type.
      r.Skip(2 + 3 + 144 + 12 + 2, 4);
      SkipStrings(r, CountOf(r, 1));
      return;
    case kDevice:
      if (!layout.description_markers()) return r.Fail();
      r.I32();
      r.String();  // name
      r.String();  // serial number
      r.Skip(2, 4);  // device type, channel data type
      SkipStrings(r, CountOf(r, 1));
      return;
    case kCamera:
      r.String();
      r.Skip(7, 4);  // position, orientation
      return;
    default:
      return r.Fail();  // an asset before 4.1, or a type we cannot skip without its size
  }
}

}  // namespace

uint64_t Fingerprint(std::span<const uint8_t> bytes) {
  uint64_t h = 1469598103934665603ull;
  for (uint8_t b : bytes) h = (h ^ b) * 1099511628211ull;
  return h == 0 ? 1 : h;
}

DropReason ParseModelDefinitions(std::span<const uint8_t> payload, const Layout& layout, ModelDefinitions& out) {
  out.actors.clear();
  Reader r(payload);
  const uint32_t datasets = CountOf(r, 4);
  for (uint32_t i = 0; i < datasets && r.ok(); ++i) {
    const int32_t type = r.I32();
    const size_t start = r.offset();
    // From 4.1 each description says its size: read apart, so a kind we skip costs nothing and the
    // ones we read must end exactly there.
    std::span<const uint8_t> own;
    if (layout.description_sizes()) {
      own = r.Bytes(CountOf(r, 1));
      if (!r.ok()) break;
      if (type != kRigidBody && type != kSkeleton) continue;
    }
    Reader d = layout.description_sizes() ? Reader(own) : r;
    ActorDescription actor;
    if (type == kSkeleton) {
      actor = ReadSkeleton(d, layout);
    } else if (type == kRigidBody) {
      actor.kind = ActorDescription::Kind::kRigidBody;
      actor.bones.push_back(ReadRigidBody(d, layout));
      actor.name = actor.bones[0].name;
      actor.id = actor.bones[0].id;
    } else {
      SkipDataset(d, type, layout);
    }
    if (!d.ok() || (layout.description_sizes() && !d.at_end())) return DropReason::kNatNetLayout;
    if (!layout.description_sizes()) {
      r.Skip(d.offset() - r.offset(), 1);  // `d` read on from where `r` stands
    }
    if (type == kSkeleton || type == kRigidBody) {
      actor.fingerprint = Fingerprint(payload.subspan(start, r.offset() - start));
      out.actors.push_back(std::move(actor));
    }
  }
  if (!r.at_end()) return DropReason::kNatNetLayout;
  return DropReason::kNone;
}

}  // namespace animera::natnet
