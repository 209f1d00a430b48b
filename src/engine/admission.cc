// SPDX-License-Identifier: MIT
#include "engine/admission.h"

namespace animera::engine {
namespace {

std::unique_ptr<AddressTokens> MakeTokens(const EngineConfig& config) {
  return std::make_unique<AddressTokens>(uint64_t{config.token_period_ms} * 1'000'000);
}

constexpr uint64_t kBudgetWindowNs = 1'000'000'000;
constexpr uint64_t kBudgetForgetNs = 10'000'000'000;

}  // namespace

Admission::Admission(const EngineConfig& config) : config_(config), tokens_(MakeTokens(config)) {}

Admission::Verdict Admission::Check(std::span<const uint8_t> token, const net::Endpoint& from, uint64_t now_ns) const {
  if (!config_.validate_addresses) return Verdict::kServe;
  switch (tokens_->Check(token, from, now_ns)) {
    case AddressTokens::Verdict::kValid: return Verdict::kServe;
    case AddressTokens::Verdict::kRenew: return Verdict::kServeAndRenew;
    case AddressTokens::Verdict::kInvalid: break;
  }
  return Verdict::kChallenge;
}

bool Admission::AllowRequest(const net::Endpoint& from, uint64_t now_ns) {
  Budget& b = budgets_[from.WithPort(0)];
  if (now_ns - b.window_start_ns >= kBudgetWindowNs) b.window_start_ns = now_ns, b.count = 0;
  return ++b.count <= config_.subscribe_requests_per_second;
}

void Admission::Expire(uint64_t now_ns) {
  for (auto it = budgets_.begin(); it != budgets_.end();) {
    it = now_ns - it->second.window_start_ns > kBudgetForgetNs ? budgets_.erase(it) : std::next(it);
  }
}

std::string Admission::SubscriptionLimit(size_t total, size_t from_host) const {
  if (total < config_.max_subscriptions && from_host < config_.max_subscriptions_per_address) return {};
  return "subscription limit reached (" + std::to_string(config_.max_subscriptions) + " in all, " +
         std::to_string(config_.max_subscriptions_per_address) + " per address)";
}

void Admission::Reconfigure(const EngineConfig& next) {
  if (next.token_period_ms != config_.token_period_ms) tokens_ = MakeTokens(next);
}

}  // namespace animera::engine
