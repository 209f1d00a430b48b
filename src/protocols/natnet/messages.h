// SPDX-License-Identifier: MIT
//
// The small NatNet messages: NAT_SERVERINFO read, and the requests a client sends built once.
//
// NAT_SERVERINFO [python_natnet ServerInfoMessage.py and its serverinfo_packet_v3.bin; NatNet SDK
// sSender_Server]: char[256] application name, u8[4] application version, u8[4] NatNet version (major,
// minor, build, revision), and from 3.0 (279 bytes) u64 clock frequency (ticks per second), u16 data
// port, u8 multicast, u8[4] multicast group.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>

#include "protocols/natnet/wire.h"

namespace animera::natnet {

struct ServerInfo {
  char app[256] = {};       // 0-terminated within the array (a name that fills it is cut by one byte)
  uint8_t app_version[4] = {};
  Version natnet;
  uint64_t clock_hz = 0;    // 0: the message is older than 3.0
  uint16_t data_port = 0;
  bool multicast = false;
  uint8_t group[4] = {};

  std::string_view app_name() const { return app; }
  friend bool operator==(const ServerInfo&, const ServerInfo&) = default;
};

// False for a payload shorter than the 264 bytes every version sends.
bool ParseServerInfo(std::span<const uint8_t> payload, ServerInfo& out);

// Whole messages (header and payload), built once, for the decoder's requests to Motive.
// NAT_CONNECT as NatNet SDK 4.3's PacketClient sends it: a zeroed sSender (256-byte name, two versions),
// sConnectionOptions {subscribedDataOnly false, BitstreamVersion 0.0.0.0, which asks for Motive's
// current version} and 4 bytes more: 273 bytes of payload.
std::span<const uint8_t> ConnectRequest();
std::span<const uint8_t> ModelDefinitionsRequest();  // NAT_REQUEST_MODELDEF: no payload
std::span<const uint8_t> KeepAlive();                // NAT_KEEPALIVE: no payload

}  // namespace animera::natnet
