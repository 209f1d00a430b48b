// SPDX-License-Identifier: MIT
#include "fuzz/engine_driver.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>

#include "protocols/native/messages.h"
#include "protocols/osc/osc.h"

namespace animera::fuzz {
namespace {

constexpr uint64_t kStartNs = 1'000'000'000'000ull;
constexpr uint64_t kStepNs = 1'000'000;  // between calls: a millisecond

[[noreturn]] void Fail(const char* what, size_t index, size_t size) {
  std::fprintf(stderr, "engine_driver: datagram %zu of a send (%zu bytes): %s\n", index, size, what);
  std::abort();
}

}  // namespace

AlignedCopy::AlignedCopy(std::span<const uint8_t> bytes)
    : size_(bytes.size()), data_(static_cast<uint8_t*>(::operator new[](size_ ? size_ : 1, std::align_val_t{16}))) {
  if (size_) std::memcpy(data_, bytes.data(), size_);
}
AlignedCopy::~AlignedCopy() { ::operator delete[](data_, std::align_val_t{16}); }

EngineDriver::EngineDriver(engine::EngineConfig config)
    : now_ns_(kStartNs),
      engine_(std::move(config), [this](std::unique_ptr<engine::RetargetBuild> b) { queued_.push_back(std::move(b)); },
              kStartNs),
      out_(*this, engine::OutboxCapacity(engine_.config())) {
  RunBuilds();  // a configuration's destinations may already have queued builds
}

void EngineDriver::Receive(IngressDecoder& decoder, std::span<const uint8_t> bytes, const net::Endpoint& from) {
  now_ns_ += kStepNs;
  AlignedCopy copy(bytes);
  Datagram d{copy.bytes(), from, now_ns_, false, 0};
  engine_.OnDatagrams(std::span<Datagram>(&d, 1), decoder, now_ns_, out_);
  RunBuilds();
}

void EngineDriver::Tick(uint64_t advance_ns) {
  now_ns_ += advance_ns;
  engine_.Tick(now_ns_, out_);
  RunBuilds();
}

void EngineDriver::RunBuilds() {
  // A completed build may queue another (a failed output's subscribers are removed): drain until none.
  while (!queued_.empty()) {
    std::vector<std::unique_ptr<engine::RetargetBuild>> builds = std::move(queued_);
    queued_.clear();
    for (std::unique_ptr<engine::RetargetBuild>& b : builds) {
      b->Run();
      ++builds_run_;
      engine_.CompleteBuild(std::move(b), out_);
    }
  }
}

void EngineDriver::Transmit(std::span<const engine::Outbound> out, std::span<char> sent) {
  for (size_t i = 0; i < out.size(); ++i) {
    const engine::Outbound& o = out[i];
    if (o.bytes.empty() || o.bytes.size() > kMaxDatagram) Fail("empty or larger than a UDP datagram", i, o.bytes.size());
    if (o.to == nullptr || !o.to->valid()) Fail("no address to send to", i, o.bytes.size());
    // Every byte is read, as the socket would, so AddressSanitizer sees a datagram that points at freed
    // or foreign memory (the verifiers below skip the bytes of strings and vectors).
    uint8_t sum = 0;
    for (uint8_t b : o.bytes) sum = static_cast<uint8_t>(sum + b);
    checksum_ = static_cast<uint8_t>(checksum_ ^ sum);
    const bool osc = osc::LooksLikeOsc(o.bytes);
    if (osc ? !osc::Validate(o.bytes).ok() : native::Inspect(o.bytes).drop != DropReason::kNone) {
      Fail(osc ? "not valid OSC" : "not a verified native message", i, o.bytes.size());
    }
    ++datagrams_sent_;
    if (on_send_) on_send_(o.bytes);
    sent[i] = 1;
  }
}

}  // namespace animera::fuzz
