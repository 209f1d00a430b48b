// SPDX-License-Identifier: MIT
//
// The engine driven as the server shell drives it (server/server.cc), without sockets or threads, for
// the fuzz targets that feed it datagrams (native_fuzz.cc, vmc_fuzz.cc):
//   - each datagram is a receive batch of its own, copied into a 16-byte aligned buffer that is ours,
//     as a slot of the shell's receive slab is (decoders renormalise rotations in place);
//   - a retarget build the engine queues runs on the calling thread, after the call that queued it has
//     returned, and is then handed back to CompleteBuild, as the shell's build thread does;
//   - what the engine sends through its outbox is checked here, as the shell's transmitter would send it.
// The check is an oracle of its own: the engine must only ever send whole, well-formed datagrams (a
// verified native message or valid OSC) to a real address, whatever it was fed. A datagram that is not
// aborts the run, so the fuzzer reports it as a crash.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include "engine/engine.h"
#include "net/endpoint.h"
#include "protocols/ingress.h"

namespace animera::fuzz {

class EngineDriver final : engine::Transmitter {
 public:
  explicit EngineDriver(engine::EngineConfig config);

  // One datagram from `from`, read by `decoder`, then the builds it queued.
  void Receive(IngressDecoder& decoder, std::span<const uint8_t> bytes, const net::Endpoint& from);
  // Expiry and staleness, `advance_ns` after the last call.
  void Tick(uint64_t advance_ns);
  // Lets time pass without a call (the next control request starts a new rate-limit window after 1 s).
  void Wait(uint64_t ns) { now_ns_ += ns; }

  // Called with each datagram sent, after it is checked (the seed generator keeps them).
  void OnSend(std::function<void(std::span<const uint8_t>)> on_send) { on_send_ = std::move(on_send); }

  engine::Engine& engine() { return engine_; }
  uint64_t datagrams_sent() const { return datagrams_sent_; }
  uint64_t builds_run() const { return builds_run_; }

 private:
  void RunBuilds();
  // engine::Transmitter
  uint64_t Now() override { return now_ns_; }
  void Transmit(std::span<const engine::Outbound> datagrams, std::span<char> sent) override;

  std::vector<std::unique_ptr<engine::RetargetBuild>> queued_;
  uint64_t now_ns_;
  engine::Engine engine_;
  engine::Outbox out_;
  std::function<void(std::span<const uint8_t>)> on_send_;
  uint64_t datagrams_sent_ = 0, builds_run_ = 0;
  volatile uint8_t checksum_ = 0;  // of every byte sent, so that reading them is not optimised away
};

// An exactly sized, 16-byte aligned, writable copy of a datagram, as a slot of the shell's receive slab
// is (decoders renormalise rotations in place), but with nothing after it, so that AddressSanitizer
// catches a read one byte past its end.
class AlignedCopy {
 public:
  explicit AlignedCopy(std::span<const uint8_t> bytes);
  ~AlignedCopy();
  AlignedCopy(const AlignedCopy&) = delete;
  AlignedCopy& operator=(const AlignedCopy&) = delete;
  std::span<uint8_t> bytes() const { return {data_, size_}; }

 private:
  size_t size_;
  uint8_t* data_;
};

// The addresses the driven engines hear from.
inline net::Endpoint SourceAddress() { return net::Endpoint::LoopbackV4(40001); }  // sends frames and skeletons
inline net::Endpoint ClientAddress() { return net::Endpoint::LoopbackV4(40000); }  // subscribes

}  // namespace animera::fuzz
