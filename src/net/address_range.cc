// SPDX-License-Identifier: MIT
#include "net/address_range.h"

#include <arpa/inet.h>

#include <charconv>
#include <cstring>

namespace animera::net {

Result<AddressRange> AddressRange::Parse(std::string_view text) {
  auto fail = [&](const std::string& why) {
    return MakeError("address range '" + std::string(text) + "': " + why + " (e.g. 10.0.0.0/8, 192.168.1.20, fd00::/8)");
  };
  std::string_view host = text, prefix_text;
  if (const size_t slash = text.find('/'); slash != std::string_view::npos) {
    host = text.substr(0, slash);
    prefix_text = text.substr(slash + 1);
    if (prefix_text.empty()) return fail("the prefix length after '/' is empty");
  }
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  AddressRange r;
  const std::string h(host);
  if (inet_pton(AF_INET, h.c_str(), r.bytes_.data()) == 1) {
    r.size_ = 4;
  } else if (inet_pton(AF_INET6, h.c_str(), r.bytes_.data()) == 1) {
    r.size_ = 16;
    // ::ffff:a.b.c.d is an IPv4 address, as Contains sees peers.
    static constexpr uint8_t kMapped[12] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xff, 0xff};
    if (std::memcmp(r.bytes_.data(), kMapped, 12) == 0) {
      unsigned mapped_prefix = 128;
      if (!prefix_text.empty()) {
        const auto [end, ec] = std::from_chars(prefix_text.data(), prefix_text.data() + prefix_text.size(), mapped_prefix);
        if (ec != std::errc() || end != prefix_text.data() + prefix_text.size() || mapped_prefix < 96 || mapped_prefix > 128) {
          return fail("an IPv4-mapped range needs a prefix from 96 to 128");
        }
      }
      std::memmove(r.bytes_.data(), r.bytes_.data() + 12, 4);
      std::memset(r.bytes_.data() + 4, 0, 12);
      r.size_ = 4;
      r.prefix_ = static_cast<uint8_t>(mapped_prefix - 96);
      return r;
    }
  } else {
    return fail("'" + h + "' is not a numeric IPv4 or IPv6 address");
  }
  unsigned prefix = r.size_ * 8u;
  if (!prefix_text.empty()) {
    const auto [end, ec] = std::from_chars(prefix_text.data(), prefix_text.data() + prefix_text.size(), prefix);
    if (ec != std::errc() || end != prefix_text.data() + prefix_text.size()) return fail("the prefix length is not a number");
    if (prefix > r.size_ * 8u) return fail("the prefix length is more than " + std::to_string(r.size_ * 8) + " bits");
  }
  r.prefix_ = static_cast<uint8_t>(prefix);
  for (unsigned bit = prefix; bit < r.size_ * 8u; ++bit) {
    if (r.bytes_[bit / 8] & (0x80u >> (bit % 8))) return fail("the address has bits set past the prefix");
  }
  return r;
}

bool AddressRange::Contains(const Endpoint& address) const {
  const std::span<const uint8_t> host = address.host_bytes();
  if (host.size() != size_) return false;
  const unsigned whole = prefix_ / 8u, rest = prefix_ % 8u;
  if (std::memcmp(host.data(), bytes_.data(), whole) != 0) return false;
  if (rest == 0) return true;
  const uint8_t mask = static_cast<uint8_t>(0xFFu << (8 - rest));
  return (host[whole] & mask) == bytes_[whole];
}

std::string AddressRange::ToString() const {
  char text[INET6_ADDRSTRLEN] = {};
  inet_ntop(size_ == 4 ? AF_INET : AF_INET6, bytes_.data(), text, sizeof text);
  return std::string(text) + "/" + std::to_string(prefix_);
}

bool Allowed(std::span<const AddressRange> ranges, const Endpoint& address) {
  if (ranges.empty()) return true;
  for (const AddressRange& r : ranges) {
    if (r.Contains(address)) return true;
  }
  return false;
}

}  // namespace animera::net
