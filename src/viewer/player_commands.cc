// SPDX-License-Identifier: MIT
#include "viewer/player_commands.h"

#include <cmath>
#include <cstdint>
#include <initializer_list>

#include <nlohmann/json.hpp>

namespace animera::viewer {
namespace {

using nlohmann::json;

// The object has exactly these keys besides "command".
bool HasOnly(const json& object, std::initializer_list<const char*> keys) {
  if (object.size() != keys.size() + 1) return false;
  for (const char* key : keys) {
    if (!object.contains(key)) return false;
  }
  return true;
}

// A JSON integer >= 0 (not 3.0: a page that sends fractions of frames has a bug worth seeing).
bool WholeNumber(const json& value, int64_t& out) {
  if (!value.is_number_unsigned() && !(value.is_number_integer() && value.get<int64_t>() >= 0)) return false;
  const uint64_t n = value.get<uint64_t>();
  if (n > static_cast<uint64_t>(INT64_MAX)) return false;
  out = static_cast<int64_t>(n);
  return true;
}

}  // namespace

Result<PlayerCommand> ParsePlayerCommand(std::string_view text) {
  if (text.size() > kMaxCommandBytes) return MakeError("a command of " + std::to_string(text.size()) + " bytes, more than " + std::to_string(kMaxCommandBytes));
  const json message = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (message.is_discarded()) return MakeError("a command that is not JSON");
  if (!message.is_object() || !message.contains("command") || !message["command"].is_string()) {
    return MakeError("a command that is not an object with a \"command\" string");
  }
  const std::string name = message["command"].get<std::string>();
  PlayerCommand c;
  if (name == "play" || name == "pause") {
    if (!HasOnly(message, {})) return MakeError("\"" + name + "\" takes no other key");
    c.kind = name == "play" ? PlayerCommand::Kind::kPlay : PlayerCommand::Kind::kPause;
  } else if (name == "seek") {
    c.kind = PlayerCommand::Kind::kSeek;
    if (!HasOnly(message, {"frame"}) || !WholeNumber(message["frame"], c.frame)) return MakeError("\"seek\" takes \"frame\", a whole number >= 0");
  } else if (name == "step") {
    c.kind = PlayerCommand::Kind::kStep;
    const bool one = HasOnly(message, {"by"}) && message["by"].is_number_integer() && (message["by"] == 1 || message["by"] == -1);
    if (!one) return MakeError("\"step\" takes \"by\", 1 or -1");
    c.frame = message["by"].get<int64_t>();
  } else if (name == "speed") {
    c.kind = PlayerCommand::Kind::kSpeed;
    const bool number = HasOnly(message, {"speed"}) && message["speed"].is_number();
    c.speed = number ? message["speed"].get<double>() : 0;
    if (!(c.speed >= 1.0 / 16 && c.speed <= 16)) return MakeError("\"speed\" takes \"speed\", a number from 1/16 to 16");
  } else if (name == "loop") {
    c.kind = PlayerCommand::Kind::kLoop;
    const bool range = HasOnly(message, {"first", "last"}) && WholeNumber(message["first"], c.frame) && WholeNumber(message["last"], c.last);
    if (!range || c.frame > c.last) return MakeError("\"loop\" takes \"first\" and \"last\", whole numbers, first <= last");
  } else {
    return MakeError("an unknown command (play, pause, seek, step, speed, loop)");
  }
  return c;
}

CommandOutcome HandToPlayer(PlayerControl* player, bool one_text_message, std::string_view text) {
  if (player == nullptr) return CommandOutcome::kIgnored;
  const Result<PlayerCommand> command = one_text_message ? ParsePlayerCommand(text) : MakeError("not one text message");
  if (!command) return CommandOutcome::kRefused;
  return player->Send(*command) ? CommandOutcome::kTaken : CommandOutcome::kIgnored;
}

std::string PlayerJson(const PlayerPosition& p) {
  if (p.frames == 0) return "null";
  return json{{"frame", p.frame}, {"frames", p.frames}, {"playing", p.playing != 0}, {"speed", p.speed}, {"loop", {p.loop_first, p.loop_last}}}.dump();
}

}  // namespace animera::viewer
