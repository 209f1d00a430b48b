// SPDX-License-Identifier: MIT
#include "protocols/sequence.h"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace animera::native {
namespace {

using Kind = SequenceVerdict::Kind;

constexpr uint64_t kSession = 0x5eed;

// Observes and checks one verdict; returns the verdict for further checks.
SequenceVerdict Expect(SequenceTracker& t, uint64_t session, uint64_t sequence, Kind kind, uint64_t gap = 0,
                       bool restart = false) {
  const SequenceVerdict v = t.Observe(session, sequence);
  EXPECT_EQ(v.kind, kind) << "session " << session << " sequence " << sequence;
  EXPECT_EQ(v.gap, gap) << "session " << session << " sequence " << sequence;
  EXPECT_EQ(v.restart, restart) << "session " << session << " sequence " << sequence;
  return v;
}

TEST(SequenceTracker, FirstFrameIsAcceptedWithoutGap) {
  SequenceTracker t;
  EXPECT_FALSE(t.started());
  Expect(t, kSession, 500, Kind::kAccept);
  EXPECT_TRUE(t.started());
  EXPECT_EQ(t.session(), kSession);
  EXPECT_EQ(t.last_sequence(), 500u);
  EXPECT_EQ(t.accepted(), 1u);
  EXPECT_EQ(t.gaps(), 0u);
  EXPECT_EQ(t.restarts(), 0u);
}

TEST(SequenceTracker, SequenceZeroIsOrdinary) {
  SequenceTracker t;
  Expect(t, kSession, 0, Kind::kAccept);
  Expect(t, kSession, 0, Kind::kDuplicate);
  Expect(t, kSession, 1, Kind::kAccept);
  Expect(t, kSession, 0, Kind::kStale);
  Expect(t, 0, 7, Kind::kAccept, 0, true);  // session 0 is an ordinary session too
}

TEST(SequenceTracker, ConsecutiveFramesHaveNoGap) {
  SequenceTracker t;
  for (uint64_t s = 1; s <= 100; ++s) Expect(t, kSession, s, Kind::kAccept);
  EXPECT_EQ(t.accepted(), 100u);
  EXPECT_EQ(t.gaps(), 0u);
  EXPECT_EQ(t.last_sequence(), 100u);
}

TEST(SequenceTracker, SkippedFramesAreAGap) {
  SequenceTracker t;
  Expect(t, kSession, 10, Kind::kAccept);
  Expect(t, kSession, 11, Kind::kAccept);
  Expect(t, kSession, 15, Kind::kAccept, 3);
  Expect(t, kSession, 1015, Kind::kAccept, 999);
  EXPECT_EQ(t.gaps(), 1002u);
  EXPECT_EQ(t.accepted(), 4u);
}

TEST(SequenceTracker, SameSequenceIsDuplicate) {
  SequenceTracker t;
  Expect(t, kSession, 3, Kind::kAccept);
  Expect(t, kSession, 3, Kind::kDuplicate);
  Expect(t, kSession, 3, Kind::kDuplicate);
  EXPECT_EQ(t.duplicates(), 2u);
  EXPECT_EQ(t.accepted(), 1u);
  EXPECT_EQ(t.last_sequence(), 3u);
}

TEST(SequenceTracker, OlderSequenceIsStale) {
  SequenceTracker t;
  Expect(t, kSession, 1, Kind::kAccept);
  Expect(t, kSession, 4, Kind::kAccept, 2);
  Expect(t, kSession, 2, Kind::kStale);
  Expect(t, kSession, 3, Kind::kStale);
  Expect(t, kSession, 1, Kind::kStale);  // a duplicate of an older frame is stale, not a duplicate
  EXPECT_EQ(t.stale(), 3u);
  EXPECT_EQ(t.duplicates(), 0u);
  EXPECT_EQ(t.last_sequence(), 4u);  // stale frames do not move the stream back
  Expect(t, kSession, 5, Kind::kAccept);
}

TEST(SequenceTracker, NewSessionIsRestart) {
  SequenceTracker t;
  Expect(t, kSession, 100, Kind::kAccept);
  Expect(t, kSession + 1, 1, Kind::kAccept, 0, true);
  EXPECT_EQ(t.session(), kSession + 1);
  EXPECT_EQ(t.last_sequence(), 1u);
  Expect(t, kSession + 1, 2, Kind::kAccept);
  // A restart never reports a gap, even when the new run starts far ahead.
  Expect(t, kSession + 2, 90000, Kind::kAccept, 0, true);
  EXPECT_EQ(t.restarts(), 2u);
  EXPECT_EQ(t.gaps(), 0u);
}

TEST(SequenceTracker, OldSessionFramesAfterRestartAreStale) {
  SequenceTracker t;
  for (uint64_t s = 1; s <= 10; ++s) Expect(t, kSession, s, Kind::kAccept);
  Expect(t, kSession + 1, 1, Kind::kAccept, 0, true);
  Expect(t, kSession, 11, Kind::kStale);  // sent before the restart, overtaken by it
  Expect(t, kSession, 12, Kind::kStale);
  Expect(t, kSession + 1, 2, Kind::kAccept);
  EXPECT_EQ(t.session(), kSession + 1);
  EXPECT_EQ(t.restarts(), 1u);
  EXPECT_EQ(t.stale(), 2u);
}

TEST(SequenceTracker, RemembersOnlyTheLastRetiredSessions) {
  SequenceTracker t;
  Expect(t, 1, 1, Kind::kAccept);
  for (uint64_t session = 2; session <= 1 + SequenceTracker::kRetiredSessions; ++session) {
    Expect(t, session, 1, Kind::kAccept, 0, true);
  }
  // Sessions 1..kRetiredSessions are retired; the newest kRetiredSessions of them are remembered.
  for (uint64_t session = 1; session <= SequenceTracker::kRetiredSessions; ++session) {
    Expect(t, session, 2, Kind::kStale);
  }
  Expect(t, 2 + SequenceTracker::kRetiredSessions, 1, Kind::kAccept, 0, true);  // retires one more
  Expect(t, 1, 3, Kind::kAccept, 0, true);  // forgotten: session 1 reads as a new run again
}

TEST(SequenceTracker, LargeBackwardJumpInSessionIsRestart) {
  SequenceTracker t;
  Expect(t, kSession, 20000, Kind::kAccept);
  Expect(t, kSession, 9999, Kind::kAccept, 0, true);  // 10001 behind: beyond the window
  EXPECT_EQ(t.last_sequence(), 9999u);
  Expect(t, kSession, 10000, Kind::kAccept);
  EXPECT_EQ(t.restarts(), 1u);
  EXPECT_EQ(t.gaps(), 0u);
}

TEST(SequenceTracker, BackwardJumpAtTheWindowIsStale) {
  SequenceTracker t(100);
  EXPECT_EQ(t.reset_window(), 100u);
  Expect(t, kSession, 1000, Kind::kAccept);
  Expect(t, kSession, 900, Kind::kStale);             // exactly the window behind
  Expect(t, kSession, 899, Kind::kAccept, 0, true);   // one more
}

TEST(SequenceTracker, ZeroWindowTakesAnyBackwardStepAsRestart) {
  SequenceTracker t(0);
  Expect(t, kSession, 5, Kind::kAccept);
  Expect(t, kSession, 4, Kind::kAccept, 0, true);
  Expect(t, kSession, 4, Kind::kDuplicate);
}

TEST(SequenceTracker, ExtremeSequencesDoNotOverflow) {
  constexpr uint64_t kMax = std::numeric_limits<uint64_t>::max();
  SequenceTracker t;
  Expect(t, kSession, 0, Kind::kAccept);
  Expect(t, kSession, kMax, Kind::kAccept, kMax - 1);
  Expect(t, kSession, kMax, Kind::kDuplicate);
  Expect(t, kSession, kMax - 1, Kind::kStale);
  // A wrap to zero is far behind, so it reads as a restart, not a gap of 2^64 - 1.
  Expect(t, kSession, 0, Kind::kAccept, 0, true);
  EXPECT_EQ(t.gaps(), kMax - 1);
}

TEST(SequenceTracker, ResetForgetsStreamAndTotals) {
  SequenceTracker t(50);
  Expect(t, kSession, 1, Kind::kAccept);
  Expect(t, kSession, 5, Kind::kAccept, 3);
  Expect(t, kSession, 5, Kind::kDuplicate);
  Expect(t, kSession + 1, 1, Kind::kAccept, 0, true);
  t.Reset();
  EXPECT_FALSE(t.started());
  EXPECT_EQ(t.reset_window(), 50u);
  EXPECT_EQ(t.accepted() + t.duplicates() + t.stale() + t.gaps() + t.restarts(), 0u);
  EXPECT_EQ(t.last_sequence(), 0u);
  // The first frame after a reset is a first frame, and the retired session is forgotten.
  Expect(t, kSession, 2, Kind::kAccept);
}

// --- A lossy, reordering, duplicating channel --------------------------------------------------------

struct ChannelModel {
  double drop = 0, duplicate = 0, reorder = 0;
  uint64_t max_delay = 1;  // in frame slots, for a reordered frame
};

struct Channel {
  std::vector<uint64_t> arrivals;  // sequences in arrival order
  uint64_t dropped = 0, duplicated = 0, delayed = 0;
};

// Sends 1..n through the channel: each frame is dropped, or delivered (possibly twice, the copy right
// after it) at its slot, or later by up to max_delay slots.
Channel Transmit(uint64_t n, const ChannelModel& model, uint32_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::uniform_int_distribution<uint64_t> delay(1, model.max_delay);
  struct Delivery {
    uint64_t slot, order, sequence;
  };
  std::vector<Delivery> deliveries;
  Channel c;
  uint64_t order = 0;
  for (uint64_t s = 1; s <= n; ++s) {
    if (u(rng) < model.drop) {
      ++c.dropped;
      continue;
    }
    uint64_t slot = s;
    if (u(rng) < model.reorder) slot += delay(rng), ++c.delayed;
    deliveries.push_back({slot, order++, s});
    if (u(rng) < model.duplicate) deliveries.push_back({slot, order++, s}), ++c.duplicated;
  }
  std::sort(deliveries.begin(), deliveries.end(),
            [](const Delivery& a, const Delivery& b) { return a.slot != b.slot ? a.slot < b.slot : a.order < b.order; });
  for (const Delivery& d : deliveries) c.arrivals.push_back(d.sequence);
  return c;
}

struct Totals {
  uint64_t accepted = 0, duplicates = 0, stale = 0, gaps = 0;
};

// The rules restated from scratch for one session: each arrival against the largest sequence of all
// arrivals before it (a quadratic scan, deliberately not the tracker's running state).
Totals Reference(const std::vector<uint64_t>& arrivals) {
  Totals t;
  for (size_t i = 0; i < arrivals.size(); ++i) {
    if (i == 0) {
      ++t.accepted;
      continue;
    }
    const uint64_t newest = *std::max_element(arrivals.begin(), arrivals.begin() + static_cast<std::ptrdiff_t>(i));
    if (arrivals[i] > newest) ++t.accepted, t.gaps += arrivals[i] - newest - 1;
    else if (arrivals[i] == newest) ++t.duplicates;
    else ++t.stale;
  }
  return t;
}

Totals Track(const std::vector<uint64_t>& arrivals, SequenceTracker& tracker) {
  for (uint64_t s : arrivals) tracker.Observe(kSession, s);
  return {tracker.accepted(), tracker.duplicates(), tracker.stale(), tracker.gaps()};
}

TEST(SequenceTracker, LossOnlyChannelCountsEveryDroppedFrameAsGap) {
  for (uint32_t seed = 1; seed <= 20; ++seed) {
    const Channel c = Transmit(3000, {.drop = 0.1}, seed);
    ASSERT_FALSE(c.arrivals.empty());
    SequenceTracker t;
    const Totals got = Track(c.arrivals, t);
    // Frames dropped before the first or after the last arrival are invisible to the receiver.
    const uint64_t invisible = (c.arrivals.front() - 1) + (3000 - c.arrivals.back());
    EXPECT_EQ(got.accepted, c.arrivals.size()) << "seed " << seed;
    EXPECT_EQ(got.gaps, c.dropped - invisible) << "seed " << seed;
    EXPECT_EQ(got.duplicates + got.stale, 0u) << "seed " << seed;
  }
}

TEST(SequenceTracker, DuplicatingChannelCountsEachCopy) {
  for (uint32_t seed = 1; seed <= 20; ++seed) {
    const Channel c = Transmit(3000, {.duplicate = 0.2}, seed);
    SequenceTracker t;
    const Totals got = Track(c.arrivals, t);
    EXPECT_EQ(got.accepted, 3000u) << "seed " << seed;
    EXPECT_EQ(got.duplicates, c.duplicated) << "seed " << seed;
    EXPECT_EQ(got.stale + got.gaps, 0u) << "seed " << seed;
  }
}

TEST(SequenceTracker, ReorderingChannelCountsLateFramesAsGapThenStale) {
  for (uint32_t seed = 1; seed <= 20; ++seed) {
    const Channel c = Transmit(3000, {.reorder = 0.1, .max_delay = 8}, seed);
    SequenceTracker t;
    const Totals got = Track(c.arrivals, t);
    ASSERT_GT(c.delayed, 0u);
    // Every frame arrives once: each is either the newest when it arrives or stale. A stale frame was
    // skipped over first (a gap), except those older than the very first arrival.
    EXPECT_EQ(got.accepted + got.stale, 3000u) << "seed " << seed;
    EXPECT_EQ(got.gaps, got.stale - (c.arrivals.front() - 1)) << "seed " << seed;
    EXPECT_LE(got.stale, c.delayed) << "seed " << seed;  // only a delayed frame can be late
    EXPECT_EQ(got.duplicates, 0u) << "seed " << seed;
    EXPECT_EQ(t.last_sequence(), *std::max_element(c.arrivals.begin(), c.arrivals.end()));
  }
}

TEST(SequenceTracker, RandomLossyChannelMatchesReference) {
  for (uint32_t seed = 1; seed <= 60; ++seed) {
    std::mt19937 pick(seed);
    const ChannelModel model{.drop = std::uniform_real_distribution<double>(0.0, 0.3)(pick),
                             .duplicate = std::uniform_real_distribution<double>(0.0, 0.3)(pick),
                             .reorder = std::uniform_real_distribution<double>(0.0, 0.3)(pick),
                             .max_delay = std::uniform_int_distribution<uint64_t>(1, 40)(pick)};
    const Channel c = Transmit(1500, model, seed);
    if (c.arrivals.empty()) continue;
    SequenceTracker t;
    const Totals got = Track(c.arrivals, t);
    const Totals want = Reference(c.arrivals);
    EXPECT_EQ(got.accepted, want.accepted) << "seed " << seed;
    EXPECT_EQ(got.duplicates, want.duplicates) << "seed " << seed;
    EXPECT_EQ(got.stale, want.stale) << "seed " << seed;
    EXPECT_EQ(got.gaps, want.gaps) << "seed " << seed;
    EXPECT_EQ(t.restarts(), 0u) << "seed " << seed;
    EXPECT_EQ(got.accepted + got.duplicates + got.stale, c.arrivals.size()) << "seed " << seed;
    // The accepted frames span the first arrival to the newest; whatever of that span was not
    // accepted was counted missing.
    const uint64_t newest = *std::max_element(c.arrivals.begin(), c.arrivals.end());
    EXPECT_EQ(got.gaps, newest - c.arrivals.front() + 1 - got.accepted) << "seed " << seed;
    EXPECT_LE(got.duplicates, c.duplicated) << "seed " << seed;
  }
}

TEST(SequenceTracker, RestartWithNewSessionMidStream) {
  for (uint32_t seed = 1; seed <= 10; ++seed) {
    const ChannelModel model{.drop = 0.05, .duplicate = 0.05, .reorder = 0.05, .max_delay = 4};
    const Channel first = Transmit(500, model, seed), second = Transmit(300, model, seed + 1000);
    SequenceTracker t;
    const Totals a = Track(first.arrivals, t);
    EXPECT_EQ(t.restarts(), 0u);
    const uint64_t before_stale = t.stale();
    // The new run's first frame arrives ahead of the old run's last few frames.
    const SequenceVerdict v = t.Observe(kSession + 1, second.arrivals.front());
    EXPECT_EQ(v.kind, Kind::kAccept);
    EXPECT_TRUE(v.restart);
    EXPECT_EQ(v.gap, 0u);
    for (uint64_t s = 501; s <= 503; ++s) EXPECT_EQ(t.Observe(kSession, s).kind, Kind::kStale);
    for (size_t i = 1; i < second.arrivals.size(); ++i) t.Observe(kSession + 1, second.arrivals[i]);
    const Totals b = Reference(second.arrivals);
    EXPECT_EQ(t.restarts(), 1u) << "seed " << seed;
    EXPECT_EQ(t.accepted(), a.accepted + b.accepted) << "seed " << seed;
    EXPECT_EQ(t.duplicates(), a.duplicates + b.duplicates) << "seed " << seed;
    EXPECT_EQ(t.stale(), before_stale + 3 + b.stale) << "seed " << seed;
    EXPECT_EQ(t.gaps(), a.gaps + b.gaps) << "seed " << seed;
    EXPECT_EQ(t.session(), kSession + 1);
  }
}

TEST(SequenceTracker, RestartWithSequenceResetInSameSession) {
  SequenceTracker t(1000);
  for (uint64_t s = 1; s <= 5000; ++s) t.Observe(kSession, s);
  ASSERT_EQ(t.accepted(), 5000u);
  // The sender started again at 1 without choosing a new session.
  Expect(t, kSession, 1, Kind::kAccept, 0, true);
  Expect(t, kSession, 2, Kind::kAccept);
  Expect(t, kSession, 4, Kind::kAccept, 1);
  Expect(t, kSession, 4999, Kind::kAccept, 4994);  // a late frame of the old run reads as ahead
  EXPECT_EQ(t.restarts(), 1u);
  EXPECT_EQ(t.accepted(), 5004u);

  // A short run restarted in the same session falls within the window: its frames are stale until
  // they pass the old sequence. This is why senders choose a new session per run.
  SequenceTracker short_run(1000);
  for (uint64_t s = 1; s <= 50; ++s) short_run.Observe(kSession, s);
  for (uint64_t s = 1; s <= 50; ++s) EXPECT_EQ(short_run.Observe(kSession, s).kind, s == 50 ? Kind::kDuplicate : Kind::kStale);
  Expect(short_run, kSession, 51, Kind::kAccept);
}

}  // namespace
}  // namespace animera::native
