// SPDX-License-Identifier: MIT
#include "protocols/xsens/wire.h"

#include <algorithm>

namespace animera::xsens {
namespace {

int HexDigit(uint8_t c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

}  // namespace

DropReason ReadHeader(std::span<const uint8_t> datagram, Header& h, std::span<const uint8_t>& payload) {
  // Four bytes tell an MVN datagram from anything else, so a short one that starts right is one cut short.
  const size_t known = std::min<size_t>(datagram.size(), 4);
  if (known == 0 || std::memcmp(datagram.data(), "MXTP", known) != 0) return DropReason::kXsensNotXsens;
  if (datagram.size() < 6) return DropReason::kXsensTruncated;
  const int high = HexDigit(datagram[4]), low = HexDigit(datagram[5]);
  if (high < 0 || low < 0) return DropReason::kXsensNotXsens;
  if (datagram.size() < kHeaderSize) return DropReason::kXsensTruncated;
  Reader r(datagram.subspan(6, kHeaderSize - 6));
  h.type = static_cast<uint8_t>(high * 16 + low);
  h.sample = r.U32();
  const uint16_t counter_and_items = r.U16();
  h.part = static_cast<uint8_t>((counter_and_items >> 8) & 0x7F);
  h.last = (counter_and_items & 0x8000) != 0;
  h.items = static_cast<uint8_t>(counter_and_items & 0xFF);
  h.time_ms = r.U32();
  h.character = r.U8();
  h.body = r.U8();
  h.props = r.U8();
  h.fingers = r.U8();
  r.U16();  // reserved
  const uint16_t payload_size = r.U16();
  payload = datagram.subspan(kHeaderSize);
  // Senders before revision N of the specification leave the size 0.
  if (payload_size != 0 && payload_size != payload.size()) return DropReason::kXsensTruncated;
  return DropReason::kNone;
}

}  // namespace animera::xsens
