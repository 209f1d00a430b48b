// SPDX-License-Identifier: MIT
#include "protocols/natnet/messages.h"

#include <array>
#include <cstring>

namespace animera::natnet {
namespace {

constexpr size_t kConnectPayload = 256 + 4 + 4 + 5 + 4;
constexpr size_t kSenderSize = 256 + 4 + 4;

template <size_t N>
constexpr std::array<uint8_t, kHeaderSize + N> Message(MessageId id) {
  std::array<uint8_t, kHeaderSize + N> m{};
  m[0] = static_cast<uint8_t>(static_cast<uint16_t>(id) & 0xFF);
  m[1] = static_cast<uint8_t>(static_cast<uint16_t>(id) >> 8);
  m[2] = static_cast<uint8_t>(N & 0xFF);
  m[3] = static_cast<uint8_t>(N >> 8);
  return m;
}

constexpr auto kConnect = Message<kConnectPayload>(MessageId::kConnect);
constexpr auto kRequestModelDef = Message<0>(MessageId::kRequestModelDef);
constexpr auto kKeepAlive = Message<0>(MessageId::kKeepAlive);

}  // namespace

bool ParseServerInfo(std::span<const uint8_t> payload, ServerInfo& out) {
  out = ServerInfo{};
  if (payload.size() < kSenderSize) return false;
  std::memcpy(out.app, payload.data(), sizeof out.app);
  out.app[sizeof out.app - 1] = 0;
  std::memcpy(out.app_version, payload.data() + 256, 4);
  out.natnet = Version{payload[260], payload[261]};
  if (payload.size() >= kSenderSize + 15) {
    Reader r(payload.subspan(kSenderSize));
    out.clock_hz = r.Get<uint64_t>();
    out.data_port = r.Get<uint16_t>();
    out.multicast = r.Get<uint8_t>() != 0;
    for (uint8_t& g : out.group) g = r.Get<uint8_t>();
  }
  return true;
}

std::span<const uint8_t> ConnectRequest() { return kConnect; }
std::span<const uint8_t> ModelDefinitionsRequest() { return kRequestModelDef; }
std::span<const uint8_t> KeepAlive() { return kKeepAlive; }

}  // namespace animera::natnet
