// SPDX-License-Identifier: MIT
//
// Admission on its own, with invented times: address tokens checked against address and port and their
// period, the per-host request budget and its window, the amplification rule for Challenges, and the
// subscription limits.
#include <gtest/gtest.h>

#include "engine/admission.h"

namespace animera::engine {
namespace {

constexpr uint64_t kSecond = 1'000'000'000;

net::Endpoint Host(const char* text) { return net::Endpoint::Parse(text).value(); }

TEST(Admission, ATokenProvesItsAddressAndPortForOneToTwoPeriods) {
  EngineConfig config;
  config.token_period_ms = 10'000;
  Admission admission(config);
  const net::Endpoint client = Host("10.0.0.5:4000");
  const uint64_t issued_at = 100 * kSecond;
  const AddressTokens::Token token = admission.Issue(client, issued_at);
  EXPECT_EQ(admission.Check({}, client, issued_at), Admission::Verdict::kChallenge) << "no token";
  EXPECT_EQ(admission.Check(token, client, issued_at + kSecond), Admission::Verdict::kServe);
  EXPECT_EQ(admission.Check(token, Host("10.0.0.5:4001"), issued_at), Admission::Verdict::kChallenge) << "another port";
  EXPECT_EQ(admission.Check(token, Host("10.0.0.6:4000"), issued_at), Admission::Verdict::kChallenge) << "another host";
  EXPECT_EQ(admission.Check(token, client, issued_at + 10 * kSecond), Admission::Verdict::kServeAndRenew) << "its second period";
  EXPECT_EQ(admission.Check(token, client, issued_at + 20 * kSecond), Admission::Verdict::kChallenge) << "expired";
}

TEST(Admission, WithValidationOffEveryRequestIsServed) {
  EngineConfig config;
  config.validate_addresses = false;
  Admission admission(config);
  EXPECT_EQ(admission.Check({}, Host("10.0.0.5:4000"), kSecond), Admission::Verdict::kServe);
}

TEST(Admission, ANewTokenPeriodIsANewKey) {
  EngineConfig config;
  Admission admission(config);
  const net::Endpoint client = Host("10.0.0.5:4000");
  const AddressTokens::Token token = admission.Issue(client, kSecond);
  EngineConfig same = config;
  admission.Reconfigure(same);
  EXPECT_EQ(admission.Check(token, client, kSecond), Admission::Verdict::kServe) << "an unchanged period keeps the key";
  EngineConfig changed = config;
  changed.token_period_ms = 60'000;
  admission.Reconfigure(changed);
  EXPECT_EQ(admission.Check(token, client, kSecond), Admission::Verdict::kChallenge);
}

TEST(Admission, TheRequestBudgetIsPerHostPerSecond) {
  EngineConfig config;
  config.subscribe_requests_per_second = 3;
  Admission admission(config);
  const uint64_t t = 50 * kSecond;
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(admission.AllowRequest(Host("10.0.0.5:4000"), t));
  EXPECT_FALSE(admission.AllowRequest(Host("10.0.0.5:4001"), t)) << "every port of a host draws on one budget";
  EXPECT_TRUE(admission.AllowRequest(Host("10.0.0.6:4000"), t)) << "another host has its own";
  EXPECT_FALSE(admission.AllowRequest(Host("10.0.0.5:4000"), t + kSecond - 1));
  EXPECT_TRUE(admission.AllowRequest(Host("10.0.0.5:4000"), t + kSecond)) << "a new window";
  // Forgotten after 10 s of silence: the budget starts again (and holds no memory for the host).
  for (int i = 0; i < 2; ++i) EXPECT_TRUE(admission.AllowRequest(Host("10.0.0.5:4000"), t + kSecond));
  EXPECT_FALSE(admission.AllowRequest(Host("10.0.0.5:4000"), t + kSecond));
  admission.Expire(t + 12 * kSecond);
  EXPECT_TRUE(admission.AllowRequest(Host("10.0.0.5:4000"), t + 12 * kSecond));
}

TEST(Admission, AChallengeToAnUnprovenAddressIsAtMostThreeTimesItsRequest) {
  EXPECT_TRUE(Admission::MayChallenge(90, 30));
  EXPECT_FALSE(Admission::MayChallenge(91, 30));
  EXPECT_FALSE(Admission::MayChallenge(1, 0)) << "an empty request earns nothing";
}

TEST(Admission, SubscriptionLimitsInAllAndPerHost) {
  EngineConfig config;
  config.max_subscriptions = 10;
  config.max_subscriptions_per_address = 2;
  Admission admission(config);
  EXPECT_EQ(admission.SubscriptionLimit(9, 1), "");
  EXPECT_NE(admission.SubscriptionLimit(10, 0).find("10 in all"), std::string::npos);
  EXPECT_NE(admission.SubscriptionLimit(3, 2).find("2 per address"), std::string::npos);
}

}  // namespace
}  // namespace animera::engine
