// SPDX-License-Identifier: MIT
#include "protocols/natnet/frame.h"

namespace animera::natnet {
namespace {

uint32_t CountOf(Reader& r, size_t size) {
  const size_t most = r.remaining() / size;
  return r.Count(most > INT32_MAX ? INT32_MAX : static_cast<uint32_t>(most));
}

// The smallest record a version writes: a count past what the bytes could hold fails at once.
size_t SmallestBody(const Layout& layout) {
  return 32 + (layout.rigid_body_markers() ? 4 : 0) + (layout.mean_error() ? 4 : 0) + (layout.tracking_params() ? 2 : 0);
}

void SkipBody(Reader& r, const Layout& layout) {
  r.Skip(8, 4);  // id, position, rotation
  if (layout.rigid_body_markers()) {
    const uint32_t markers = CountOf(r, 12);
    r.Skip(markers, layout.mean_error() ? 20 : 12);  // positions, and from 2.0 ids and sizes
  }
  if (layout.mean_error()) r.Skip(1, 4);
  if (layout.tracking_params()) r.Skip(1, 2);
}

// A section's items: read in `read`, which must end where the section's byte count (4.1+) says.
template <typename ReadItems>
void Section(Reader& r, const Layout& layout, size_t smallest_item, ReadItems&& read) {
  const uint32_t count = CountOf(r, smallest_item);
  if (!layout.section_sizes()) return read(r, count);
  Reader items(r.Bytes(CountOf(r, 1)));
  read(items, count);
  if (!items.at_end()) r.Fail();
}

void SkipChannels(Reader& r, uint32_t count) {
  for (uint32_t i = 0; i < count && r.ok(); ++i) {
    r.I32();  // id
    const uint32_t channels = CountOf(r, 4);
    for (uint32_t c = 0; c < channels && r.ok(); ++c) r.Skip(CountOf(r, 4), 4);
  }
}

}  // namespace

BodyRecord ReadBody(Reader& r, const Layout& layout) {
  BodyRecord b;
  b.id = r.I32();
  b.position = r.Position();
  b.rotation = r.Rotation();
  if (layout.rigid_body_markers()) {
    const uint32_t markers = CountOf(r, 12);
    r.Skip(markers, layout.mean_error() ? 20 : 12);
  }
  if (layout.mean_error()) r.F32();
  if (layout.tracking_params()) b.tracked = (r.Get<int16_t>() & 0x01) != 0;
  return b;
}

DropReason ParseFrame(std::span<const uint8_t> payload, const Layout& layout, FrameView& out) {
  out = FrameView{};
  Reader r(payload);
  out.number = r.I32();
  Section(r, layout, 5, [](Reader& s, uint32_t count) {  // marker sets: a name and a count at least
    for (uint32_t i = 0; i < count && s.ok(); ++i) {
      s.String();
      s.Skip(CountOf(s, 12), 12);
    }
  });
  Section(r, layout, 12, [](Reader& s, uint32_t count) { s.Skip(count, 12); });  // legacy markers
  const size_t body = SmallestBody(layout);
  Section(r, layout, body, [&](Reader& s, uint32_t count) {
    const size_t start = s.offset();
    for (uint32_t i = 0; i < count && s.ok(); ++i) SkipBody(s, layout);
    out.rigid_bodies = count;
    if (s.ok()) out.rigid_body_bytes = s.Since(start);
  });
  if (layout.skeletons()) {
    Section(r, layout, 8, [&](Reader& s, uint32_t count) {
      const size_t start = s.offset();
      for (uint32_t i = 0; i < count && s.ok(); ++i) {
        s.I32();  // id
        const uint32_t bones = CountOf(s, body);
        for (uint32_t b = 0; b < bones && s.ok(); ++b) SkipBody(s, layout);
      }
      out.skeletons = count;
      if (s.ok()) out.skeleton_bytes = s.Since(start);
    });
  }
  if (layout.assets()) {  // trained markersets: rigid bodies and markers of their own, not used
    Section(r, layout, 8, [&](Reader& s, uint32_t count) {
      for (uint32_t i = 0; i < count && s.ok(); ++i) {
        s.I32();  // id
        const uint32_t bodies = CountOf(s, 38);
        s.Skip(bodies, 38);
        s.Skip(CountOf(s, 26), 26);  // markers: id, position, size, params, residual
      }
    });
  }
  if (layout.labeled_markers()) {
    const size_t marker = 20 + (layout.tracking_params() ? 2 : 0) + (layout.camera_timestamps() ? 4 : 0);
    Section(r, layout, marker, [&](Reader& s, uint32_t count) { s.Skip(count, marker); });
  }
  if (layout.force_plates()) Section(r, layout, 8, SkipChannels);
  if (layout.devices()) Section(r, layout, 8, SkipChannels);
  if (!r.ok()) return DropReason::kNatNetLayout;

  // The suffix. From 3.0 the precision time stamps are told by the bytes left: 46 without, 54 with.
  if (layout.software_latency()) r.Skip(1, 4);
  out.timecode = r.Get<uint32_t>();
  out.timecode_subframe = r.Get<uint32_t>();
  if (layout.double_timestamp()) {
    out.timestamp = r.Get<double>();
  } else {
    out.timestamp = r.F32();
  }
  if (layout.camera_timestamps()) {
    r.Skip(3, 8);
    if (r.remaining() == 8 + 6) r.Skip(2, 4);
  }
  out.params = r.Get<uint16_t>();
  r.I32();  // end of data
  if (!r.at_end()) return DropReason::kNatNetLayout;
  return DropReason::kNone;
}

timing::SourceTimecode SmpteTimecode(uint32_t timecode) {
  if (timecode == 0) return {};
  const auto byte = [timecode](int shift) { return static_cast<uint8_t>(timecode >> shift & 0xff); };
  return timing::SourceTimecode::Fields({byte(24), byte(16), byte(8), byte(0), {}});
}

}  // namespace animera::natnet
