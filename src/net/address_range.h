// SPDX-License-Identifier: MIT
//
// A range of host addresses in CIDR form, for allowlists: who may send frames, who may subscribe.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "base/result.h"
#include "net/endpoint.h"

namespace animera::net {

class AddressRange {
 public:
  // "10.1.0.0/16", "192.168.1.20" (that address alone), "fd00::/8", "::1" or "[::1]". Numeric only: an
  // allowlist is no place for names that resolve differently tomorrow. Bits past the prefix must be zero.
  static Result<AddressRange> Parse(std::string_view text);

  // The port is ignored; an IPv4-mapped IPv6 address (from a dual-stack socket) is its IPv4 address.
  bool Contains(const Endpoint& address) const;
  std::string ToString() const;

  friend bool operator==(const AddressRange&, const AddressRange&) = default;

 private:
  uint8_t size_ = 0;  // 4 or 16 bytes
  uint8_t prefix_ = 0;
  std::array<uint8_t, 16> bytes_{};
};

// True when `ranges` is empty (no allowlist) or one of them holds `address`.
bool Allowed(std::span<const AddressRange> ranges, const Endpoint& address);

}  // namespace animera::net
