// SPDX-License-Identifier: MIT
//
// The replay guard without sockets or clocks: nonces made by hand, times invented.
#include <array>
#include <cstdint>

#include <gtest/gtest.h>

#include "protocols/shared_key/replay_guard.h"

namespace animera {
namespace {

using Verdict = ReplayGuard::Verdict;

std::array<uint8_t, SharedKey::kNonceSize> NonceOf(uint64_t time_ns, uint64_t sender, uint64_t counter) {
  std::array<uint8_t, SharedKey::kNonceSize> nonce{};
  for (size_t i = 0; i < 8; ++i) {
    nonce[i] = static_cast<uint8_t>(time_ns >> (8 * i));
    nonce[8 + i] = static_cast<uint8_t>(sender >> (8 * i));
    nonce[16 + i] = static_cast<uint8_t>(counter >> (8 * i));
  }
  return nonce;
}

TEST(ReplayGuard, ReadsTheNoncesThreeParts) {
  const SharedKey::Nonce n = SharedKey::ReadNonce(NonceOf(0x0102030405060708, 42, 1u << 20));
  EXPECT_EQ(n.time_ns, 0x0102030405060708u);
  EXPECT_EQ(n.sender, 42u);
  EXPECT_EQ(n.counter, 1u << 20);
}

TEST(ReplayGuard, TakesEachNonceOnceWithinItsSendersWindow) {
  ReplayGuard guard(1000, 500);
  const auto admit = [&](uint64_t sender, uint64_t counter) { return guard.Admit(NonceOf(1000, sender, counter), 1000); };
  EXPECT_EQ(admit(1, 5), Verdict::kFresh);
  EXPECT_EQ(admit(1, 5), Verdict::kReplayed);
  EXPECT_EQ(admit(2, 5), Verdict::kFresh) << "another sender's counter";
  EXPECT_EQ(admit(1, 4), Verdict::kFresh) << "reordered, not seen before";
  EXPECT_EQ(admit(1, 4), Verdict::kReplayed);
  EXPECT_EQ(admit(1, 7), Verdict::kFresh);
  EXPECT_EQ(admit(1, 6), Verdict::kFresh) << "skipped over, then arrived";
  EXPECT_EQ(admit(1, 6), Verdict::kReplayed);
  EXPECT_EQ(admit(1, 7 + ReplayGuard::kWindow), Verdict::kFresh);
  EXPECT_EQ(admit(1, 7), Verdict::kReplayed) << "a window behind the newest";
  EXPECT_EQ(admit(1, 8), Verdict::kFresh) << "within the window, unseen";
  EXPECT_EQ(admit(1, 8), Verdict::kReplayed);
  EXPECT_EQ(admit(1, 7 + ReplayGuard::kWindow), Verdict::kReplayed);
  EXPECT_EQ(guard.senders(), 2u);
}

TEST(ReplayGuard, RefusesWhatWasSentBeforeItStartedOrFarFromItsClock) {
  ReplayGuard guard(10'000, 1'000);
  EXPECT_EQ(guard.Admit(NonceOf(9'999, 1, 1), 10'000), Verdict::kUntimely) << "sent before the guard started";
  EXPECT_EQ(guard.Admit(NonceOf(10'000, 1, 2), 10'000), Verdict::kFresh);
  EXPECT_EQ(guard.Admit(NonceOf(10'999, 1, 3), 12'000), Verdict::kUntimely) << "too old";
  EXPECT_EQ(guard.Admit(NonceOf(11'000, 1, 4), 12'000), Verdict::kFresh);
  EXPECT_EQ(guard.Admit(NonceOf(13'001, 1, 5), 12'000), Verdict::kUntimely) << "too far ahead";
  EXPECT_EQ(guard.Admit(NonceOf(13'000, 1, 6), 12'000), Verdict::kFresh);
  EXPECT_EQ(guard.Admit(NonceOf(11'000, 1, 4), 12'000), Verdict::kReplayed) << "timely, and seen";
}

TEST(ReplayGuard, ForgetsASenderOnlyOnceEveryDatagramOfItIsUntimely) {
  ReplayGuard guard(0, 1'000);
  ASSERT_EQ(guard.Admit(NonceOf(400, 1, 1), 500), Verdict::kFresh);
  ASSERT_EQ(guard.Admit(NonceOf(500, 1, 2), 500), Verdict::kFresh);
  guard.Expire(1'500);
  EXPECT_EQ(guard.senders(), 1u) << "its newest datagram is still timely";
  EXPECT_EQ(guard.Admit(NonceOf(500, 1, 2), 1'500), Verdict::kReplayed);
  guard.Expire(1'501);
  EXPECT_EQ(guard.senders(), 0u);
  EXPECT_EQ(guard.Admit(NonceOf(500, 1, 2), 1'501), Verdict::kUntimely) << "forgotten, and still refused";
}

TEST(ReplayGuard, RemembersAtMostItsCapacityOfSenders) {
  ReplayGuard guard(0, 1'000);
  for (uint64_t s = 0; s < ReplayGuard::kCapacity; ++s) ASSERT_EQ(guard.Admit(NonceOf(100, s, 0), 100), Verdict::kFresh);
  EXPECT_EQ(guard.Admit(NonceOf(200, ReplayGuard::kCapacity, 0), 200), Verdict::kUntimely) << "no room for a new sender";
  EXPECT_EQ(guard.Admit(NonceOf(200, 0, 1), 200), Verdict::kFresh) << "known senders go on";
  guard.Expire(1'101);
  EXPECT_EQ(guard.senders(), 1u);
  EXPECT_EQ(guard.Admit(NonceOf(1'101, ReplayGuard::kCapacity, 0), 1'101), Verdict::kFresh);
}

TEST(ReplayGuard, TagsCarryTheirSendTimeTheirSenderAndACounter) {
  const SharedKey key = SharedKey::Generate();
  const std::array<uint8_t, 4> bytes{1, 2, 3, 4};
  const uint64_t before = SharedKey::WallClockNs();
  const SharedKey::Tag a = key.TagOf(bytes), b = key.TagOf(bytes);
  const uint64_t after = SharedKey::WallClockNs();
  const SharedKey::Nonce na = SharedKey::ReadNonce(std::span(a).first<SharedKey::kNonceSize>());
  const SharedKey::Nonce nb = SharedKey::ReadNonce(std::span(b).first<SharedKey::kNonceSize>());
  EXPECT_GE(na.time_ns, before);
  EXPECT_LE(nb.time_ns, after);
  EXPECT_EQ(na.sender, nb.sender);
  EXPECT_EQ(nb.counter, na.counter + 1);
  ReplayGuard guard(before, 1'000'000'000);
  EXPECT_EQ(guard.Admit(std::span(a).first<SharedKey::kNonceSize>(), after), Verdict::kFresh);
  EXPECT_EQ(guard.Admit(std::span(b).first<SharedKey::kNonceSize>(), after), Verdict::kFresh);
  EXPECT_EQ(guard.Admit(std::span(a).first<SharedKey::kNonceSize>(), after), Verdict::kReplayed);
}

}  // namespace
}  // namespace animera
