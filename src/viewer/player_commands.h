// SPDX-License-Identifier: MIT
//
// The page's side of the channel to `view`'s player (base/player_control.h), as JSON: the commands a
// page sends, one WebSocket text message each, read strictly, and the `player` field of the frame
// message that says where the player is.
//
//   {"command":"play"}   {"command":"pause"}
//   {"command":"seek","frame":N}            N a whole number >= 0
//   {"command":"step","by":1}               by 1 or -1
//   {"command":"speed","speed":X}           X from 1/16 to 16
//   {"command":"loop","first":A,"last":B}   whole numbers, 0 <= A <= B
//
// Anything else (not an object, another command, a key missing, one more key, a wrong type or value,
// more than kMaxCommandBytes) is refused with the reason.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "base/player_control.h"
#include "base/result.h"

namespace animera::viewer {

inline constexpr size_t kMaxCommandBytes = 256;

Result<PlayerCommand> ParsePlayerCommand(std::string_view text);

// What became of a message from a page.
enum class CommandOutcome {
  kTaken,    // a command, handed to the player
  kRefused,  // not a command (or not one whole text message): dropped
  kIgnored,  // no player to drive (or not this page's to drive), or its ring full: dropped
};
// `player`: the one this page may drive, or null. Never waits.
CommandOutcome HandToPlayer(PlayerControl* player, bool one_text_message, std::string_view text);

// {"frame":N,"frames":F,"playing":true,"speed":1,"loop":[A,B]}; null while nothing was played.
std::string PlayerJson(const PlayerPosition& position);

}  // namespace animera::viewer
