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

TEST(JoinDeadline, RunsFromTheCyclesFirstSightAndTellsTheWaitHowLong) {
  JoinDeadline d(500'000);  // 500 us
  EXPECT_FALSE(d.open(0));
  EXPECT_EQ(d.timeout_us(0, 100'000), 100'000);  // nothing started: the idle wait
  d.start(7, 1'000'000);
  EXPECT_TRUE(d.open(1'000'000));
  EXPECT_EQ(d.timeout_us(1'200'000, 100'000), 300);
  d.start(7, 1'400'000);  // the same cycle seen again: the budget does not restart
  EXPECT_TRUE(d.open(1'499'999));
  EXPECT_FALSE(d.open(1'500'000));
  EXPECT_EQ(d.timeout_us(1'500'000, 100'000), 100'000);
  EXPECT_EQ(d.timeout_us(1'499'999, 100'000), 1);  // never a zero wait while open
  d.start(8, 1'600'000);  // the next cycle: a new budget
  EXPECT_TRUE(d.open(2'000'000));
  d.stop();
  EXPECT_FALSE(d.open(2'000'000));
  EXPECT_FALSE(d.started());
  JoinDeadline none(0);  // no wait: newest-wins at once
  none.start(1, 0);
  EXPECT_FALSE(none.open(0));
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
