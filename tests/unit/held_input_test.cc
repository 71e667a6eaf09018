// HeldInput: a consumer waits for an input while its producers live, and
// once they are dead serves with the last sample it served whole.
#include <gtest/gtest.h>

#include "components/runtime/peer_health.h"
#include "tests/support/alloc_counter.h"

namespace {

struct Sample {
  std::uint64_t cycle = 0;
};

using Held = skinwbc::runtime::HeldInput<Sample>;

TEST(HeldInput, ServesThisCyclesSampleWhileItComes) {
  Held h;
  const Sample s{7};
  EXPECT_EQ(h.pick(&s, true), &s);
  EXPECT_FALSE(h.held());
  EXPECT_EQ(h.pick(&s, false), &s) << "this cycle's sample wins over a held one, producer dead or not";
  EXPECT_FALSE(h.held());
}

TEST(HeldInput, WaitsWhileTheProducerLivesOrNothingWasKept) {
  Held h;
  EXPECT_EQ(h.pick(nullptr, true), nullptr);
  EXPECT_EQ(h.pick(nullptr, false), nullptr) << "nothing kept yet: nothing to hold";
  EXPECT_FALSE(h.held());
  h.keep(Sample{3});
  EXPECT_EQ(h.pick(nullptr, true), nullptr) << "a live producer is waited for, not held over";
  EXPECT_FALSE(h.held());
}

TEST(HeldInput, HoldsTheLastKeptSampleOnceTheProducerIsDeadWithoutAllocating) {
  Held h;
  h.keep(Sample{3});
  h.keep(Sample{4});
  skinwbc::test::AllocationGuard guard;
  const Sample* s = h.pick(nullptr, false);
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->cycle, 4u);
  EXPECT_TRUE(h.held());
  const Sample fresh{9};
  EXPECT_EQ(h.pick(&fresh, true), &fresh);
  EXPECT_FALSE(h.held()) << "held() speaks of the last pick only";
  EXPECT_EQ(guard.count(), 0u);
}

}  // namespace
