// The loop's quiet instant from the sim's statuses (components/launcher/tick_phase.h).
#include "components/launcher/tick_phase.h"

#include <gtest/gtest.h>

namespace skinwbc::launcher {
namespace {

constexpr std::int64_t kMs = 1'000'000;

// A 4 ms loop whose states go out 0.8 ms after the tick at the quickest
// (1.5 ms when slow), ticks at 1000 + k·4 ms: statuses of cycles 10, 35, 60...
TickPhase four_ms_loop(std::size_t n) {
  TickPhase p;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint64_t cycle = 10 + 25 * i;
    const std::int64_t late = (i % 3 == 1) ? 15 * kMs / 10 : 8 * kMs / 10;
    p.add(1000 * kMs + static_cast<std::int64_t>(cycle) * 4 * kMs + late, cycle, 0.004);
  }
  return p;
}

TEST(TickPhase, NextQuietInstantIsAfterTheChainInTheComingPeriod) {
  const TickPhase p = four_ms_loop(12);
  ASSERT_EQ(p.samples(), 12u);
  // The chain answers within 1.2 ms of the state: quiet from tick + 2.0 ms.
  const std::int64_t now = 1000 * kMs + 500 * 4 * kMs + 3 * kMs;  // 3 ms into a period
  const auto at = p.next_quiet(now, 12 * kMs / 10, 17 * kMs / 10, kMs / 5);
  ASSERT_TRUE(at.has_value());
  EXPECT_EQ(*at, 1000 * kMs + 501 * 4 * kMs + 2 * kMs) << "the next period's tick + 0.8 + 1.2 ms";
  // Asked 1 ms into a period with a 0.2 ms lead: the same period's.
  const auto same = p.next_quiet(1000 * kMs + 500 * 4 * kMs + kMs, 12 * kMs / 10, 17 * kMs / 10, kMs / 5);
  ASSERT_TRUE(same.has_value());
  EXPECT_EQ(*same, 1000 * kMs + 500 * 4 * kMs + 2 * kMs);
  // Never before now + lead.
  const auto edge = p.next_quiet(1000 * kMs + 500 * 4 * kMs + 19 * kMs / 10, 12 * kMs / 10, 17 * kMs / 10, kMs / 5);
  ASSERT_TRUE(edge.has_value());
  EXPECT_EQ(*edge, 1000 * kMs + 501 * 4 * kMs + 2 * kMs);
}

TEST(TickPhase, NoInstantWithoutRoomOrPhase) {
  EXPECT_FALSE(four_ms_loop(TickPhase::kMinSamples - 1).next_quiet(0, kMs, kMs, 0).has_value()) << "too few statuses";
  const TickPhase p = four_ms_loop(12);
  EXPECT_FALSE(p.next_quiet(0, 25 * kMs / 10, 17 * kMs / 10, 0).has_value()) << "2.5 + 1.7 ms do not fit in 4";
  EXPECT_TRUE(p.next_quiet(0, 2 * kMs, 17 * kMs / 10, 0).has_value());
}

TEST(TickPhase, ANewPeriodForgetsTheOldPhaseAndRepeatsAreIgnored) {
  TickPhase p = four_ms_loop(12);
  p.add(5000 * kMs, 7, 0.001);
  EXPECT_EQ(p.samples(), 1u);
  EXPECT_EQ(p.period_ns(), kMs);
  p.add(5000 * kMs, 7, 0.001);
  EXPECT_EQ(p.samples(), 1u) << "the same status seen twice";
  for (int i = 0; i < 100; ++i) p.add(5000 * kMs + (8 + i) * kMs, 8 + static_cast<std::uint64_t>(i), 0.001);
  EXPECT_EQ(p.samples(), TickPhase::kKept);
}

}  // namespace
}  // namespace skinwbc::launcher
