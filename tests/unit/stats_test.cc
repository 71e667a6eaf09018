#include "components/runtime/stats.h"

#include <gtest/gtest.h>

#include "tests/support/alloc_counter.h"

using skinwbc::runtime::DurationHistogram;

TEST(DurationHistogram, PercentilesOfKnownDistribution) {
  DurationHistogram h(1000);
  for (int us = 0; us < 100; ++us) h.record_ns(us * 1000 + 500);  // 0.5 .. 99.5 us
  EXPECT_EQ(h.count(), 100u);
  EXPECT_NEAR(h.mean_us(), 50.0, 1e-9);
  EXPECT_DOUBLE_EQ(h.percentile_us(0.5), 50.0);   // 50th sample lies in [49, 50)
  EXPECT_DOUBLE_EQ(h.percentile_us(0.99), 99.0);
  EXPECT_DOUBLE_EQ(h.max_us(), 99.5);
  EXPECT_DOUBLE_EQ(h.percentile_us(1.0), 99.5);   // capped at the exact max
}

TEST(DurationHistogram, OverflowReportsExactMax) {
  DurationHistogram h(10);
  h.record_ns(1000);
  h.record_ns(5'000'000);
  EXPECT_DOUBLE_EQ(h.percentile_us(0.99), 5000.0);
  h.reset();
  EXPECT_EQ(h.count(), 0u);
  EXPECT_DOUBLE_EQ(h.percentile_us(0.5), 0.0);
}

TEST(DurationHistogram, RecordingDoesNotAllocate) {
  DurationHistogram h;
  skinwbc::test::AllocationGuard guard;
  for (int i = 0; i < 10000; ++i) h.record_ns(i * 37);
  EXPECT_EQ(guard.count(), 0u);
}
