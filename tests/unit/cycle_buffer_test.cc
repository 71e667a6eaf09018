#include "components/runtime/cycle_buffer.h"

#include <gtest/gtest.h>

#include <vector>

#include "tests/support/alloc_counter.h"

using skinwbc::runtime::CycleBuffer;
using skinwbc::runtime::JoinDeadline;
using skinwbc::runtime::PendingSample;

namespace {

struct Sample {
  std::uint64_t c = 0;
  double value = 0;
  std::uint64_t cycle() const { return c; }
};

TEST(CycleBuffer, FindsExactCycleAndNewestUpTo) {
  CycleBuffer<Sample, 4> b;
  EXPECT_TRUE(b.empty());
  EXPECT_EQ(b.find(0), nullptr);
  b.store({10, 1.0});
  b.store({11, 2.0});
  b.store({13, 4.0});  // a preview two cycles ahead, 12 missing
  ASSERT_NE(b.find(11), nullptr);
  EXPECT_EQ(b.find(11)->value, 2.0);
  EXPECT_EQ(b.find(12), nullptr);
  ASSERT_NE(b.latest_up_to(12), nullptr);
  EXPECT_EQ(b.latest_up_to(12)->c, 11u);
  EXPECT_EQ(b.latest_up_to(9), nullptr);
}

TEST(CycleBuffer, NewCycleReplacesTheOneInItsSlot) {
  CycleBuffer<Sample, 4> b;
  b.store({1, 1.0});
  b.store({5, 5.0});  // same slot as 1
  EXPECT_EQ(b.find(1), nullptr);
  ASSERT_NE(b.find(5), nullptr);
  EXPECT_EQ(b.find(5)->value, 5.0);
  b.store({5, 6.0});  // a re-sent cycle overwrites itself
  EXPECT_EQ(b.find(5)->value, 6.0);
}

TEST(CycleBuffer, StoreAndFindDoNotAllocate) {
  CycleBuffer<Sample> b;
  skinwbc::test::AllocationGuard guard;
  for (std::uint64_t k = 0; k < 1000; ++k) {
    b.store({k, 0.0});
    ASSERT_NE(b.find(k), nullptr);
  }
  EXPECT_EQ(guard.count(), 0u);
}

TEST(CycleBuffer, MatchIsExactInLockStepAndNewestUpToOtherwise) {
  CycleBuffer<Sample, 4> b;
  b.store({3, 3.0});
  EXPECT_EQ(b.match(4, true), nullptr);
  ASSERT_NE(b.match(4, false), nullptr);
  EXPECT_EQ(b.match(4, false)->c, 3u);
  ASSERT_NE(b.match(3, true), nullptr);
}

TEST(JoinDeadline, EndsAtAFractionOfThePeriodAfterTheQuickestPublicationAndTellsTheWaitHowLong) {
  JoinDeadline d(0.5);  // half of a 4 ms period: 2 ms after the quickest publication
  EXPECT_FALSE(d.open(0));
  EXPECT_EQ(d.timeout_us(0, 100'000), 100'000);  // nothing started: the idle wait
  // State 10 published at 40.4 ms (grid 0.4 ms), seen at 40.7 ms: open
  // until 42.4 ms.
  d.start(10, 40'400'000, 0.004, 40'700'000);
  EXPECT_TRUE(d.open(40'700'000));
  EXPECT_EQ(d.timeout_us(40'700'000, 100'000), 1'700);
  d.start(10, 40'400'000, 0.004, 42'000'000);  // the same cycle again: the deadline stands
  EXPECT_TRUE(d.open(42'399'999));
  EXPECT_FALSE(d.open(42'400'000));
  EXPECT_EQ(d.timeout_us(42'400'000, 100'000), 100'000);
  EXPECT_EQ(d.timeout_us(42'399'999, 100'000), 1);  // never a zero wait while open
  d.stop();
  EXPECT_FALSE(d.open(40'700'000));
  EXPECT_FALSE(d.started());
  // State 11 published 1 ms late (45.4 ms against 44.4): the deadline is
  // the cycle's, 46.4 ms, not 2 ms after its stamp.
  d.start(11, 45'400'000, 0.004, 45'500'000);
  EXPECT_EQ(d.timeout_us(45'500'000, 100'000), 900);
  d.stop();
  // Seen past the whole deadline (the consumer woke late): no wait at all.
  d.start(12, 48'400'000, 0.004, 50'500'000);
  EXPECT_FALSE(d.open(50'500'000));
}

// The wait left when state `k` is published `late_ns` after the grid of a
// 4 ms sim (0.4 ms past each tick when quick) and seen 0.1 ms after that.
std::int64_t wait_at(JoinDeadline& d, std::uint64_t k, std::int64_t late_ns, std::int64_t shift_ns = 0) {
  const std::int64_t stamp = 400'000 + static_cast<std::int64_t>(k) * 4'000'000 + late_ns + shift_ns;
  d.start(k, stamp, 0.004, stamp + 100'000);
  const std::int64_t t = d.timeout_us(stamp + 100'000, 0);
  d.stop();
  return t;
}

TEST(JoinDeadline, StaysOnTheSimsGridWhenItSkipsTicks) {
  JoinDeadline d(0.5);
  for (std::uint64_t k = 1; k < 50; ++k) ASSERT_EQ(wait_at(d, k, 0), 1'900);
  // The sim overran and skipped a tick: from cycle 50 on its states come
  // a whole period later. Their phase is the same: the whole wait at once.
  for (std::uint64_t k = 50; k < 400; ++k) ASSERT_EQ(wait_at(d, k, 0, 4'000'000), 1'900) << k;
  // Three ticks more, and a quarter of a period's shift (a new grid):
  // early at first, then the new grid once the old has left the window.
  EXPECT_EQ(wait_at(d, 400, 0, 17'000'000), 900);
  for (std::uint64_t k = 401; k < 400 + JoinDeadline::kWindow; ++k) wait_at(d, k, 0, 17'000'000);
  EXPECT_EQ(wait_at(d, 400 + JoinDeadline::kWindow, 0, 17'000'000), 1'900);
}

TEST(JoinDeadline, AStretchOfLateStatesShorterThanTheWindowKeepsTheCyclesDeadline) {
  JoinDeadline d(0.5);
  for (std::uint64_t k = 1; k < 300; ++k) ASSERT_EQ(wait_at(d, k, 0), 1'900);
  // 200 states in a row 0.7 ms late: each waits until its cycle's
  // deadline, 1.2 ms after it is seen, not 1.9 ms.
  for (std::uint64_t k = 300; k < 500; ++k) ASSERT_EQ(wait_at(d, k, 700'000), 1'200) << k;
  EXPECT_EQ(wait_at(d, 500, 0), 1'900);
  // A sim that stays slower is followed once its quick states have left
  // the window.
  std::uint64_t k = 501;
  for (; k < 501 + JoinDeadline::kWindow; ++k) wait_at(d, k, 700'000);
  EXPECT_EQ(wait_at(d, k, 700'000), 1'900);
}

TEST(JoinDeadline, AFewStatesMoreThanThreeQuartersOfAPeriodLateDoNotMoveTheGrid) {
  JoinDeadline d(0.5);
  for (std::uint64_t k = 1; k < 300; ++k) ASSERT_EQ(wait_at(d, k, 0), 1'900);
  // Seven states 3.5 ms late read as 0.5 ms early: each waits from its
  // own stamp, and the states after them keep the grid's deadline.
  for (std::uint64_t k = 300; k < 600; ++k) {
    if (k % 40 == 0) {
      EXPECT_EQ(wait_at(d, k, 3'500'000), 1'900);
    } else {
      ASSERT_EQ(wait_at(d, k, 0), 1'900) << k;
    }
  }
}

TEST(JoinDeadline, AStampOffThisClockAnchorsAtSight) {
  JoinDeadline d(0.25);  // 1 ms of a 4 ms period
  // A stamp after the moment of sight (another host's clock, ahead).
  d.start(3, 9'000'000'000, 0.004, 2'000'000'000);
  EXPECT_TRUE(d.open(2'000'999'999));
  EXPECT_FALSE(d.open(2'001'000'000));
  // A stamp seconds before sight (behind): from sight too.
  d.start(4, 0, 0.004, 20'000'000'000);
  EXPECT_TRUE(d.open(20'000'999'999));
  EXPECT_FALSE(d.open(20'001'000'000));
}

TEST(JoinDeadline, NoFractionOrNoPeriodWaitsForNothing) {
  JoinDeadline none(0.0);  // no wait: newest-wins at once
  none.start(1, 0, 0.004, 0);
  EXPECT_FALSE(none.open(0));
  JoinDeadline first(0.5);  // cycle 0 carries no period
  first.start(0, 0, skinwbc::runtime::period_of_state(0, 0.0), 0);
  EXPECT_FALSE(first.open(0));
  EXPECT_DOUBLE_EQ(skinwbc::runtime::period_of_state(250, 1.0), 0.004);
}

// A stand-in for runtime::Reader: take() pops queued samples.
struct FakeReader {
  std::vector<Sample> queue;
  bool take(Sample& out) {
    if (queue.empty()) return false;
    out = queue.front();
    queue.erase(queue.begin());
    return true;
  }
};

TEST(PendingSample, KeepsNewestAndCountsUnservedOnesAsMissed) {
  PendingSample<Sample> p;
  FakeReader r;
  EXPECT_EQ(p.drain(r), 0u);
  EXPECT_FALSE(p.pending());
  r.queue = {{1, 0}, {2, 0}, {2, 0}, {3, 0}};  // 1 and 2 overtaken; 2 re-sent once
  EXPECT_EQ(p.drain(r), 2u);
  ASSERT_TRUE(p.pending());
  EXPECT_EQ(p.get().c, 3u);
  p.clear();
  EXPECT_FALSE(p.pending());
  r.queue = {{4, 0}};
  EXPECT_EQ(p.drain(r), 0u);  // the served 3 is not missed
  EXPECT_EQ(p.get().c, 4u);
}

// The lock-step sim re-sends a state whose answer is slow; the answer can
// cross the re-send, so the served cycle's copy arrives with the next one.
TEST(PendingSample, AReSentServedCycleOvertakenByTheNextIsNotMissed) {
  PendingSample<Sample> p;
  FakeReader r;
  r.queue = {{7, 0}};
  EXPECT_EQ(p.drain(r), 0u);
  p.clear();                     // 7 served
  r.queue = {{7, 0}, {8, 0}};    // 7's re-send, then 8
  EXPECT_EQ(p.drain(r), 0u);
  EXPECT_EQ(p.get().c, 8u);
  r.queue = {{9, 0}};            // 8 never served: that one is missed
  EXPECT_EQ(p.drain(r), 1u);
  p.clear();
  r.queue = {{9, 0}};            // a lone re-send of the served 9 is pending again
  EXPECT_EQ(p.drain(r), 0u);
  EXPECT_TRUE(p.pending());
  EXPECT_EQ(p.get().c, 9u);
}

}  // namespace
