// How a real-time node schedules its threads (components/runtime/node.h):
// SCHED_RR at its rt_priority from activation, every thread of the process
// (the DDS ones too) but those serving newcomers (its discovery receiver
// and flow controller), at dds_background_priority below the loops;
// kBackgroundPriority while its output is not the
// loop's (a swap's shadow, a retired incumbent), without allocating; normal
// scheduling again at shutdown. Checked on a real node, by reading each
// thread's policy and priority back from the kernel.
#include <gtest/gtest.h>
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "components/launcher/process_group.h"
#include "components/runtime/cpu_latency.h"
#include "components/runtime/node.h"
#include "components/runtime/thread_roles.h"
#include "tests/support/malloc_counter.h"

namespace skinwbc::runtime {
namespace {

/// "" if every thread of this process runs `policy`, those in
/// [dds, dds + n_dds) at `dds_priority` and the others at `priority`; else
/// the first that does not.
std::string threads_at(int policy, int priority, const pid_t* dds, std::size_t n_dds, int dds_priority) {
  const std::vector<pid_t> threads = current_threads();
  if (threads.size() < 2) return "only " + std::to_string(threads.size()) + " thread(s) seen";
  for (pid_t tid : threads) {
    const bool is_dds = std::find(dds, dds + n_dds, tid) != dds + n_dds;
    const int want = is_dds ? dds_priority : priority;
    sched_param sp{};
    const int pol = sched_getscheduler(tid);
    const int prio = pol >= 0 && sched_getparam(tid, &sp) == 0 ? sp.sched_priority : -1;
    if (pol != policy || prio != want) {
      return std::string(is_dds ? "DDS background thread " : "thread ") + std::to_string(tid) + " runs policy " +
             std::to_string(pol) + " priority " + std::to_string(prio) + ", expected " + std::to_string(policy) +
             " / " + std::to_string(want) + " (of " + std::to_string(threads.size()) + " threads)";
    }
  }
  return "";
}

/// "" if every thread runs `policy` at `priority`, else the first that does not.
std::string all_at(int policy, int priority) { return threads_at(policy, priority, nullptr, 0, priority); }

/// "" if the node's DDS background threads run `policy` at `dds_priority`
/// and every other thread at `priority`, else the first that does not.
std::string split_at(const Node& node, int policy, int priority, int dds_priority) {
  return threads_at(policy, priority, node.dds_background_threads(), node.dds_background_thread_count(),
                    dds_priority);
}

class NodeSchedule : public ::testing::Test {
 protected:
  void SetUp() override {
    // Real-time scheduling needs CAP_SYS_NICE (root, as the tests run).
    sched_param sp{};
    sp.sched_priority = 1;
    if (sched_setscheduler(0, SCHED_RR, &sp) != 0) GTEST_SKIP() << "SCHED_RR refused: needs CAP_SYS_NICE";
    sp.sched_priority = 0;
    sched_setscheduler(0, SCHED_OTHER, &sp);
    char tmpl[] = "/tmp/skinwbc_node_schedule_XXXXXX";
    const char* made = mkdtemp(tmpl);
    ASSERT_NE(made, nullptr) << "mkdtemp " << tmpl << ": " << std::strerror(errno);
    dir_ = made;
    graph_ = dir_ + "/g.xml";
    std::ofstream(graph_) << "<graph name=\"g\" domain=\"164\">\n"
                             "  <component name=\"c\" executable=\"skinwbc_balance\">\n"
                             "    <param name=\"rt_priority\" value=\"7\"/>\n"
                             "  </component>\n"
                             "</graph>\n";
  }
  void TearDown() override {
    if (!dir_.empty()) {
      std::remove(graph_.c_str());
      rmdir(dir_.c_str());
    }
    // The node rescheduled every thread of this process, the test's main
    // thread too: it goes back to normal scheduling whatever the test did.
    sched_param sp{};
    sched_setscheduler(0, SCHED_OTHER, &sp);
    launcher::clean_stale_shm();
  }
  /// A real node ("c", rt_priority 7) of the graph written in SetUp.
  std::unique_ptr<Node> make_node() {
    NodeOptions o;
    o.graph_path = graph_;
    o.name = "c";
    return std::make_unique<Node>(o, stop_, guard_);
  }
  std::string dir_, graph_;
  std::atomic<bool> stop_{false};
  dds::GuardCondition guard_;
};

TEST_F(NodeSchedule, EveryThreadTakesTheLoopPriorityAtActivationAndBackgroundWithoutAllocating) {
  const auto owned = make_node();
  Node& node = *owned;
  // A reader, as every component has: its listening ports tell the
  // user-data receiver from the discovery receiver (thread_roles.h).
  const auto status = node.reader<msg::ComponentStatus>("status", qos::kStatus);
  // Before activation: start-up runs at normal priority (node.h).
  EXPECT_EQ(all_at(SCHED_OTHER, 0), "");

  node.set_state(LifecycleState::kActive);
  // The shipped profile's UDP: one metatraffic unicast receiver, and the
  // flow controller's thread.
  EXPECT_EQ(node.dds_background_thread_count(), 2u) << "DDS background threads found at activation";
  EXPECT_EQ(split_at(node, SCHED_RR, 7, 2), "") << "at activation: dds_background_priority 2 by default";

  std::size_t mallocs = 0;
  {
    const std::size_t before = test::thread_mallocs();
    node.set_background(true);
    mallocs += test::thread_mallocs() - before;
  }
  EXPECT_TRUE(node.background());
  EXPECT_EQ(all_at(SCHED_RR, Node::kBackgroundPriority), "") << "in the background";
  {
    const std::size_t before = test::thread_mallocs();
    node.set_background(true);   // unchanged: nothing to do
    node.set_background(false);  // the loop's priority again
    mallocs += test::thread_mallocs() - before;
  }
  EXPECT_EQ(split_at(node, SCHED_RR, 7, 2), "") << "back in the foreground";
  EXPECT_EQ(mallocs, 0u) << "a change of role allocated";

  node.set_state(LifecycleState::kShutdown);
  EXPECT_EQ(all_at(SCHED_OTHER, 0), "") << "at shutdown";
}

TEST_F(NodeSchedule, AnActiveRealTimeNodeHoldsTheCpuLatencyRequestUntilShutdown) {
  // components/runtime/cpu_latency.h: 0 us by default, while active only.
  const std::int64_t before = cpu_latency_limit_us();
  if (before < 0) GTEST_SKIP() << "/dev/cpu_dma_latency cannot be read here";
  if (before == 0) GTEST_SKIP() << "another process holds the CPU-latency limit at 0 us: the node's would not show";
  const auto owned = make_node();
  Node& node = *owned;
  EXPECT_EQ(cpu_latency_limit_us(), before) << "before activation";
  node.set_state(LifecycleState::kActive);
  EXPECT_EQ(cpu_latency_limit_us(), 0) << "active";
  node.set_background(true);
  EXPECT_EQ(cpu_latency_limit_us(), 0) << "in the background";
  node.set_state(LifecycleState::kShutdown);
  EXPECT_EQ(cpu_latency_limit_us(), before) << "at shutdown";
}

TEST_F(NodeSchedule, ABackgroundNodeActivatesAtTheBackgroundPriority) {
  // A swap's replacement is in shadow from its start (SlotOutput's
  // constructor): its activation must never take the loop's priority.
  const auto owned = make_node();
  Node& node = *owned;
  node.set_background(true);
  EXPECT_EQ(all_at(SCHED_OTHER, 0), "") << "before activation nothing changes";
  node.set_state(LifecycleState::kActive);
  EXPECT_EQ(all_at(SCHED_RR, Node::kBackgroundPriority), "") << "at activation in the background";
  node.set_background(false);
  EXPECT_EQ(split_at(node, SCHED_RR, 7, 2), "") << "at the decide cycle";
  node.set_state(LifecycleState::kShutdown);
}

TEST_F(NodeSchedule, DdsBackgroundPriorityZeroKeepsEveryDdsThreadWithTheLoop) {
  std::ofstream(graph_) << "<graph name=\"g\" domain=\"164\">\n"
                           "  <component name=\"c\" executable=\"skinwbc_balance\">\n"
                           "    <param name=\"rt_priority\" value=\"7\"/>\n"
                           "    <param name=\"dds_background_priority\" value=\"0\"/>\n"
                           "  </component>\n"
                           "</graph>\n";
  const auto owned = make_node();
  Node& node = *owned;
  const auto status = node.reader<msg::ComponentStatus>("status", qos::kStatus);
  node.set_state(LifecycleState::kActive);
  EXPECT_EQ(node.dds_background_thread_count(), 0u);
  EXPECT_EQ(all_at(SCHED_RR, 7), "") << "every thread at the loop's priority, as before dds_background_priority";
  node.set_state(LifecycleState::kShutdown);
  EXPECT_EQ(all_at(SCHED_OTHER, 0), "") << "at shutdown";
}

}  // namespace
}  // namespace skinwbc::runtime
