// The stall probe sees a CPU held from under it. A thread at the probe's own
// priority (SCHED_FIFO 99, same CPU) spinning for 5 ms keeps the probe off
// that CPU exactly as a descheduled vCPU does: the probe must report a
// stall covering that interval.
#include "tests/support/stall_probe.h"

#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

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
  const std::int64_t before_probe = now_ns();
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
  // It woke before the hold and after it. Not how often: every 250 us
  // over the 5 ms after the hold would be about 20, but the hypervisor
  // can take most of that time (7 wake-ups in all in a clean-clone CI run
  // on a loaded machine, 2026-12-21), and a count of wake-ups is a timed
  // assertion.
  EXPECT_GE(probe.wakeups(), 2u);
  EXPECT_GE(probe.max_late_ns(), 4'500'000);
  EXPECT_EQ(StallProbe::first_overlapping(probe.stalls(), end + 2'000'000'000LL, end + 3'000'000'000LL), nullptr);
  // That stall is in the share of the probe's time spent in stalls, and
  // the probe's time is within the test's.
  const double held = static_cast<double>(s->end_ns - s->begin_ns);
  const double share = probe.stall_share(0);
  EXPECT_GE(share, held / static_cast<double>(now_ns() - before_probe)) << probe.summary();
  EXPECT_LE(share, 1.0);
  EXPECT_EQ(probe.stall_share(1), -1.0) << "cpu1 was not probed";
  // The hypervisor's steal is a share too (0 on bare metal).
  EXPECT_GE(probe.steal_share(0), 0.0) << "/proc/stat has no cpu0 line";
  EXPECT_LE(probe.steal_share(0), 1.0);
  EXPECT_EQ(probe.steal_share(1), -1.0);
}

TEST(StallProbe, SharesAreUnknownBeforeStop) {
  StallProbe probe({0});
  EXPECT_EQ(probe.stall_share(0), -1.0);
  EXPECT_EQ(probe.steal_share(0), -1.0);
  probe.stop();
  EXPECT_GE(probe.stall_share(0), 0.0);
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

// A state out late was delayed by a stall on the sim's CPU that overlaps
// the time it was late (at most a period back); a stall on the other CPU,
// one over before that time, or a state less than the threshold late, was
// not the cause.
TEST(StallProbe, FindsTheStallThatDelayedAState) {
  const std::vector<StallProbe::Stall> stalls = {{1, 10'000'000, 12'000'000}, {0, 20'000'000, 21'500'000}};
  // Out at 22.0 ms, 1.2 ms late: from 20.8 ms, inside the sim CPU's stall.
  EXPECT_EQ(StallProbe::delaying(stalls, 0, 22'000'000, 1'200'000, 4'000'000), &stalls[1]);
  // 0.4 ms late: from 21.6 ms, after that stall ended.
  EXPECT_EQ(StallProbe::delaying(stalls, 0, 22'000'000, 400'000, 4'000'000), nullptr);
  // Late by less than the threshold: no stall delayed it, whatever overlaps.
  EXPECT_EQ(StallProbe::delaying(stalls, 0, 21'400'000, 200'000, 4'000'000), nullptr);
  // The stall on CPU 1 covers the time, but the sim runs on CPU 0.
  EXPECT_EQ(StallProbe::delaying(stalls, 0, 12'500'000, 1'000'000, 4'000'000), nullptr);
  EXPECT_EQ(StallProbe::delaying(stalls, 1, 12'500'000, 1'000'000, 4'000'000), &stalls[0]);
  // 9 ms late (a skipped tick moved the grid): looked for a period back only.
  EXPECT_EQ(StallProbe::delaying(stalls, 0, 26'000'000, 9'000'000, 4'000'000), nullptr);
  EXPECT_EQ(StallProbe::delaying(stalls, 0, 25'000'000, 9'000'000, 4'000'000), &stalls[1]);
}

// The probe records when a watched thread of another process ran: a child
// that sleeps 30 ms, then spins for 20 ms of CPU time, is seen running in
// intervals covering the spin, with about that CPU time; nothing is seen
// long after.
TEST(StallProbe, RecordsTheRunsOfAWatchedProcess) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    timespec nap{0, 30'000'000};
    nanosleep(&nap, nullptr);
    std::int64_t t[2];
    t[0] = now_ns();
    timespec cpu{};
    do {  // 20 ms of CPU time, however busy the machine
      clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu);
    } while (cpu.tv_sec == 0 && cpu.tv_nsec < 20'000'000);
    t[1] = now_ns();
    const ssize_t n = write(fds[1], t, sizeof t);
    _exit(n == static_cast<ssize_t>(sizeof t) ? 0 : 1);
  }
  close(fds[1]);
  StallProbe probe({0}, 1000us, 300us, {{"child", static_cast<int>(child)}});
  ASSERT_EQ(probe.watched().size(), 1u);
  std::int64_t t[2] = {0, 0};
  ASSERT_EQ(read(fds[0], t, sizeof t), static_cast<ssize_t>(sizeof t));
  close(fds[0]);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  probe.stop();
  ASSERT_EQ(WEXITSTATUS(status), 0);
  std::int64_t ran = 0;
  for (const StallProbe::Run& r : probe.runs()) {
    EXPECT_EQ(r.thread, 0u);
    EXPECT_LE(r.begin_ns, r.end_ns);
    if (r.end_ns >= t[0] && r.begin_ns <= t[1]) ran += r.ran_ns;
  }
  const StallProbe::Run* r = StallProbe::first_overlapping(probe.runs(), t[0], t[1]);
  ASSERT_NE(r, nullptr) << probe.summary();
  EXPECT_GE(ran, 15'000'000) << probe.summary();
  EXPECT_EQ(StallProbe::first_overlapping(probe.runs(), t[1] + 1'000'000'000LL, t[1] + 2'000'000'000LL), nullptr);
  EXPECT_NE(probe.summary().find("child ran"), std::string::npos) << probe.summary();
}

// A thread that cannot be read (here: no such process) is dropped, not an
// error; the probe still finds stalls.
TEST(StallProbe, DropsAWatchedThreadThatIsGone) {
  const pid_t gone = fork();
  ASSERT_GE(gone, 0);
  if (gone == 0) _exit(0);
  int status = 0;
  ASSERT_EQ(waitpid(gone, &status, 0), gone);
  StallProbe probe({0}, 1000us, 300us, {{"gone", static_cast<int>(gone)}});
  EXPECT_TRUE(probe.watched().empty());
  probe.stop();
  EXPECT_TRUE(probe.runs().empty());
}

// A watched thread's run counts from one period before the state before:
// the tick whose step it slows.
TEST(StallProbe, FindsAWatchedRunFromTheTickOfTheStateBefore) {
  const std::vector<StallProbe::Run> runs = {{0, 1'000, 1'500, 400}};
  EXPECT_EQ(StallProbe::run_in_step(runs, 2'400, 3'000, 1'000), &runs[0]);  // from 1 400
  EXPECT_EQ(StallProbe::run_in_step(runs, 2'600, 3'000, 1'000), nullptr);   // from 1 600
  EXPECT_EQ(StallProbe::run_in_step(runs, -1, 4'400, 1'000), &runs[0]);     // from 4 400 - 3 000
  EXPECT_EQ(StallProbe::run_in_step(runs, -1, 4'600, 1'000), nullptr);
}

// The platform's memory-management threads are kernel threads by those
// names; every kernel has a kswapd.
TEST(StallProbe, PlatformThreadsAreTheKernelMemoryThreads) {
  const auto threads = StallProbe::platform_threads();
  bool kswapd = false;
  for (const StallProbe::Watched& w : threads) {
    kswapd = kswapd || w.name.rfind("kswapd", 0) == 0;
    EXPECT_TRUE(w.name.rfind("kdamond", 0) == 0 || w.name.rfind("kswapd", 0) == 0 ||
                w.name.rfind("kcompactd", 0) == 0)
        << w.name;
    EXPECT_GT(w.pid, 2);
  }
  EXPECT_TRUE(kswapd) << threads.size() << " memory threads found, no kswapd";
}

}  // namespace
