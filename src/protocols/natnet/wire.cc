// SPDX-License-Identifier: MIT
#include "protocols/natnet/wire.h"

namespace animera::natnet {
namespace {

// One or two decimal digits: 0 to 99.
std::optional<uint8_t> Number(std::string_view text) {
  if (text.empty() || text.size() > 2) return std::nullopt;
  unsigned value = 0;
  for (char c : text) {
    if (c < '0' || c > '9') return std::nullopt;
    value = value * 10 + static_cast<unsigned>(c - '0');
  }
  return static_cast<uint8_t>(value);
}

}  // namespace

std::optional<Version> ParseVersion(std::string_view text) {
  const size_t dot = text.find('.');
  if (dot == std::string_view::npos) return std::nullopt;
  const std::optional<uint8_t> major = Number(text.substr(0, dot)), minor = Number(text.substr(dot + 1));
  if (!major || !minor) return std::nullopt;
  return Version{*major, *minor};
}

}  // namespace animera::natnet
