// SPDX-License-Identifier: MIT
//
// Admission: which control requests are served, and how much an address may be sent before it has
// proven it receives there. Address validation with tokens (engine/address_tokens.h), a request budget
// per host, the amplification rule for Challenges, and the subscription limits. Pure: no encoders, no
// sockets, no clock of its own.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <unordered_map>

#include "engine/address_tokens.h"
#include "engine/engine_config.h"
#include "net/endpoint.h"

namespace animera::engine {

class Admission {
 public:
  // What may go to an address that has not proven itself, as a multiple of what it sent.
  static constexpr size_t kMaxAmplification = 3;
  enum class Verdict : uint8_t {
    kServe,           // proven
    kServeAndRenew,   // proven, with a token near its end: a Challenge with the next one goes too
    kChallenge,       // unproven: at most a Challenge, if MayChallenge
  };

  // `config` is the engine's, read as it is at each call.
  explicit Admission(const EngineConfig& config);

  // The request's token checked against its address and port (every request is proven with address
  // validation off).
  Verdict Check(std::span<const uint8_t> token, const net::Endpoint& from, uint64_t now_ns) const;
  AddressTokens::Token Issue(const net::Endpoint& to, uint64_t now_ns) const { return tokens_->Issue(to, now_ns); }
  // Whether an answer of `answer_bytes` may go to an unproven address whose request was `request_bytes`.
  static bool MayChallenge(size_t answer_bytes, size_t request_bytes) { return answer_bytes <= kMaxAmplification * request_bytes; }

  // Counts a request against its host's budget (every port of one IP address is one host, so a flood
  // from many ports is one flood) for the current one-second window; false once the host has sent
  // subscribe_requests_per_second in it.
  bool AllowRequest(const net::Endpoint& from, uint64_t now_ns);
  // Forgets the budgets of hosts not heard from for 10 s.
  void Expire(uint64_t now_ns);

  // Why a new subscription is refused given how many there are (`from_host`: from its host), or empty.
  std::string SubscriptionLimit(size_t total, size_t from_host) const;

  // Before `next` replaces the configuration: a new token period is a new key, so tokens issued under
  // the old one are challenged again.
  void Reconfigure(const EngineConfig& next);

 private:
  struct Budget {
    uint64_t window_start_ns = 0;
    uint32_t count = 0;
  };

  const EngineConfig& config_;
  std::unique_ptr<AddressTokens> tokens_;  // a key per server run (and per token period)
  std::unordered_map<net::Endpoint, Budget> budgets_;
};

}  // namespace animera::engine
