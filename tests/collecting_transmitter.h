// SPDX-License-Identifier: MIT
//
// The shell's part for engine tests: the outbox's transmitter, which takes every datagram (or refuses
// those `refuse` says) and shows each to `seen` before the bytes go. Allocation-free itself.
#pragma once

#include <cstdint>
#include <functional>
#include <span>

#include "engine/outbox.h"

namespace animera::test {

struct CollectingTransmitter final : engine::Transmitter {
  uint64_t now = 0;
  std::function<void(const engine::Outbound&)> seen;
  std::function<bool(const engine::Outbound&)> refuse;
  uint64_t datagrams = 0, transmits = 0;

  uint64_t Now() override { return now; }
  void Transmit(std::span<const engine::Outbound> out, std::span<char> sent) override {
    ++transmits;
    for (size_t i = 0; i < out.size(); ++i) {
      if (seen) seen(out[i]);
      sent[i] = refuse && refuse(out[i]) ? 0 : 1;
    }
    datagrams += out.size();
  }
};

}  // namespace animera::test
