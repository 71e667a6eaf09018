// The stall probe sees a CPU held from under it. A thread at the probe's own
// priority (SCHED_FIFO 99, same CPU) spinning for 5 ms keeps the probe off
// that CPU exactly as a descheduled vCPU does: the probe must report a
// stall covering that interval.
#include "tests/support/stall_probe.h"

#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <chrono>
#include <thread>
#include <vector>

namespace {

using skinwbc::test::StallProbe;
using namespace std::chrono_literals;

std::int64_t now_ns() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

TEST(StallProbe, ReportsACpuHeldFromItAsAStallCoveringThatTime) {
  StallProbe probe({0}, 250us, 1000us);
  std::int64_t begin = 0, end = 0;
  std::thread hog([&] {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(0, &set);
    ASSERT_EQ(pthread_setaffinity_np(pthread_self(), sizeof set, &set), 0);
    sched_param sp{};
    sp.sched_priority = 99;
    ASSERT_EQ(pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp), 0);
    begin = now_ns();
    while (now_ns() - begin < 5'000'000) {
    }
    end = now_ns();
  });
  hog.join();
  std::this_thread::sleep_for(5ms);
  probe.stop();
  ASSERT_GT(end, begin);
  const StallProbe::Stall* s = StallProbe::first_overlapping(probe.stalls(), begin, end);
  ASSERT_NE(s, nullptr) << probe.summary();
  EXPECT_EQ(s->cpu, 0);
  // The probe could not run from its missed deadline to the spin's end.
  EXPECT_LE(s->begin_ns, begin + 250'000);
  EXPECT_GE(s->end_ns, end);
  EXPECT_GE(s->end_ns - s->begin_ns, 4'500'000) << probe.summary();
  EXPECT_GT(probe.wakeups(), 10u);
  EXPECT_GE(probe.max_late_ns(), 4'500'000);
  EXPECT_EQ(StallProbe::first_overlapping(probe.stalls(), end + 2'000'000'000LL, end + 3'000'000'000LL), nullptr);
}

TEST(StallProbe, RejectsANonsensePeriod) {
  EXPECT_THROW(StallProbe({0}, 0us, 100us), std::invalid_argument);
  EXPECT_THROW(StallProbe({}, 100us, 100us), std::invalid_argument);
}

// A step runs from the state before it to its own; without the state
// before, from two periods back. A stall touching neither misses it.
TEST(StallProbe, FindsTheStallInAStepFromTheStateBeforeOrTwoPeriodsBack) {
  const std::vector<StallProbe::Stall> stalls = {{1, 1'000, 2'000}, {0, 9'000, 9'500}};
  EXPECT_EQ(StallProbe::in_step(stalls, 500, 1'200, 1'000), &stalls[0]);   // begins inside the stall
  EXPECT_EQ(StallProbe::in_step(stalls, 2'100, 3'000, 1'000), nullptr);    // after it
  EXPECT_EQ(StallProbe::in_step(stalls, -1, 3'900, 1'000), &stalls[0]);    // from 1 900: the stall's tail
  EXPECT_EQ(StallProbe::in_step(stalls, -1, 4'100, 1'000), nullptr);       // from 2 100
  EXPECT_EQ(StallProbe::in_step(stalls, 8'000, 9'100, 1'000), &stalls[1]);
}

}  // namespace
