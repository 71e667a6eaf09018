// Real-time mode on the wall clock: the loop runs, missed cycles are
// counted, and when the optimizer dies the watchdog damps the arm exactly
// watchdog_timeout of sim time after the last valid command — whatever the
// machine's load does to the wall clock.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cmath>
#include <memory>

#include "components/runtime/inbox.h"
#include "tests/integration/harness.h"

using namespace skinwbc;
using Ms = std::chrono::milliseconds;

namespace {

constexpr double kDt = 0.001;
constexpr double kWatchdog = 0.05;

TEST(RealTime, WatchdogDampsWatchdogTimeoutAfterTheLastCommand) {
  test::TempDir dir;
  std::string xml = test::arm_graph_xml(
      0.0, "<param name=\"watchdog_timeout\" value=\"0.05\"/>", "<param name=\"sync\" value=\"latest\"/>");
  const auto pos = xml.find("value=\"lockstep\"");
  ASSERT_NE(pos, std::string::npos);
  xml.replace(pos, std::string("value=\"lockstep\"").size(), "value=\"realtime\"");
  test::GraphFixture fx(dir.write("rt.xml", xml), 37);
  // States through an Inbox: Fast DDS's receive thread queues each one as
  // it arrives, so this test's own loop falling behind loses none of them.
  auto states = std::make_unique<runtime::Inbox<msg::JointState, 8192>>(
      fx.participant(), "joint_state", runtime::qos::kControl);
  fx.runner().wait_active(std::chrono::seconds(60));

  // Running on the wall clock: sim time advances no faster than the wall
  // (ticks skipped under load do not advance it, so it may lag). The sim may
  // have started before the whole graph was active, and its status is up
  // to a status period (0.1 s) old: hence 0.8 s of wall for 1 s of sim time.
  fx.runner().poll();
  const double sim_t0 = fx.runner().status("sim")->sim_time();
  const auto t0 = std::chrono::steady_clock::now();
  std::string why;
  ASSERT_TRUE(fx.runner().wait_until(
      [sim_t0](const launcher::StatusMap& st) {
        auto it = st.find("sim");
        return it != st.end() && it->second.sim_time() > sim_t0 + 1.0;
      },
      std::chrono::seconds(30), &why))
      << why;
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GT(wall, 0.8) << "1 s of sim time in real-time mode cannot take less than ~1 s";
  fx.runner().poll();
  const std::uint64_t missed_before = fx.runner().status("sim")->missed_cycles();
  ASSERT_GT(states->matched(), 0);

  fx.runner().processes().signal("wbo", SIGKILL);

  // Follow the states from the first (the inbox holds them all) until the
  // arm has been damped for kSettled of sim time: the optimizer is dead, so
  // that is the final damping. (A stall of this loaded machine may have
  // tripped the watchdog earlier too; the next command ended that episode.)
  // Each state carries the cycle of the command applied over its step; the
  // watchdog counts from the step at which the last command took effect,
  // which under load can be many cycles after the state that command
  // answered. The control QoS keeps the last 64 samples, so a stall of this
  // process can lose states; where one is lost the moment is known to lie
  // between the states seen either side of the gap.
  constexpr double kSettled = 0.2;
  msg::JointState st{};
  std::int64_t arrival = 0;
  std::uint64_t in_force = msg::kNoCommand;
  double prev_time = -1.0;  // sim time of the previous state seen
  double applied_lo = -1.0, applied_hi = -1.0;  // the last command took effect
  double onset_lo = -1.0, onset_hi = -1.0;      // the last damping began
  double since_lo = 0.0, since_hi = 0.0;
  std::uint64_t gaps = 0, episodes = 0;
  bool damped = false, settled = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!settled && std::chrono::steady_clock::now() < deadline) {
    states->wait_until(runtime::monotonic_ns() + 20'000'000);
    while (!settled && states->take(st, arrival)) {
      if (st.sim_time() <= prev_time) continue;  // the sim re-sends cycle 0 until it starts
      // The earliest the step ending at this state can have started to be
      // the one seen: right after the previous state seen.
      const double earliest = prev_time < 0.0 ? 0.0 : prev_time + kDt;
      if (st.sim_time() > earliest + 0.5 * kDt) ++gaps;
      prev_time = st.sim_time();
      if ((st.flags() & 1u) != 0) {
        EXPECT_EQ(st.command_cycle(), msg::kNoCommand) << "a damped step applies no command";
        if (!damped) {
          damped = true;
          ++episodes;
          onset_lo = earliest;
          onset_hi = st.sim_time();
          ASSERT_GE(applied_hi, 0.0) << "damped before any command took effect";
          // The last command took effect over a step ending in
          // [applied_lo, applied_hi]; this damping began over one ending in
          // [onset_lo, onset_hi].
          since_lo = onset_lo - applied_hi;
          since_hi = onset_hi - applied_lo;
        }
        settled = st.sim_time() - onset_hi >= kSettled;
      } else {
        damped = false;
        if (st.command_cycle() != in_force) {
          in_force = st.command_cycle();
          applied_lo = earliest;
          applied_hi = st.sim_time();
        }
      }
    }
  }
  ASSERT_TRUE(settled) << "the sim never stayed damped after the optimizer died";
  ASSERT_EQ(states->dropped(), 0u) << "the state inbox overflowed";
  // The watchdog damps the first step that starts with more than
  // watchdog_timeout of sim time since the last command took effect:
  // kWatchdog after it, or one step more where the sum of the steps rounds
  // below it. With no state lost around those two moments both intervals
  // are a single step and the check is exact.
  std::printf("final damping began %.4f..%.4f s of sim time after the last command took effect "
              "(it answered cycle %llu, took effect at %.3f..%.3f s); %llu damping episodes, "
              "%llu gaps in the states\n",
              since_lo, since_hi, static_cast<unsigned long long>(in_force), applied_lo, applied_hi,
              static_cast<unsigned long long>(episodes), static_cast<unsigned long long>(gaps));
  EXPECT_GE(since_hi, kWatchdog - 0.5 * kDt);
  EXPECT_LE(since_lo, kWatchdog + 1.5 * kDt);

  // Every tick without a command is a counted missed cycle.
  ASSERT_TRUE(fx.runner().wait_until(
      [&](const launcher::StatusMap& s) {
        auto it = s.find("sim");
        return it != s.end() && it->second.missed_cycles() >=
                                    missed_before + static_cast<std::uint64_t>(kWatchdog / kDt);
      },
      std::chrono::seconds(10), &why))
      << why;
  EXPECT_TRUE(fx.runner().unexpected_exits().empty());
}

}  // namespace
