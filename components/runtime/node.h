#pragma once
/// @file
/// The lifecycle every skinwbc process goes through, in one place.
///
///     skinwbc_<kind> --graph deploy/arm_pd.xml --name <component> [--domain N] [--instance K]
///
/// run_component() parses the command line, loads the component's parameters
/// from the graph file, creates the DDS participant from the shipped profile,
/// turns SIGINT/SIGTERM into a clean stop, and publishes the component's
/// ComponentStatus (lifecycle state, per-cycle compute time, latency, missed,
/// late and rejected counts) on the "status" topic. The component body gets a
/// Node and goes configure -> (peers matched) -> active -> returns; a
/// ConfigError exits with code 2, any other failure with code 1, both after a
/// message on stderr that says what went wrong.
///
/// Parameters every component understands (read before the body's own):
///   status_period   s   period of the status sample            (0.1)
///   match_timeout   s   how long to wait for peers to match    (30)
///   rt_priority     -   SCHED_RR priority of the whole process, DDS
///                       threads included (those serving newcomers at
///                       dds_background_priority), with memory locked; 0 = normal
///                       scheduling. Taken when the node turns active and
///                       given up when it shuts down: start-up (loading a
///                       model, discovery) and teardown run at normal
///                       priority, so a component started or stopped
///                       beside a running loop (a swap's replacement, a
///                       restart, a retired incumbent) takes no CPU from
///                       it. While the node's output is not the loop's
///                       (a swap's replacement in shadow, a retired
///                       incumbent) it runs at kBackgroundPriority (1)
///                       instead (set_background). Refused by the OS: a
///                       warning, not an error (the loop still runs, with
///                       more jitter).                                 (0)
///   cpu_latency_us  us  with rt_priority: the CPU wake-up latency the node
///                       accepts while it is active, a PM QoS request
///                       (components/runtime/cpu_latency.h); 0 keeps
///                       idle CPUs polling instead of halting. -1 makes
///                       no request. Refused by the OS: a warning.   (0)
///   dds_background_priority - with rt_priority: the SCHED_RR priority of
///                       the Fast DDS threads that serve newcomers and
///                       repairs, not the loop (its discovery receiver and
///                       its flow controller's thread, thread_roles.h):
///                       below every loop, so that a newcomer's discovery
///                       and the history owed to its readers wait for the
///                       loops instead of delaying them. 0 runs them at
///                       rt_priority with the rest. At most rt_priority. (2)
///   cpus            -   CPUs the process (DDS threads included) may run on,
///                       e.g. "1" or "0,1"                          ("any")

#include <sys/types.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "components/runtime/async_writer.h"
#include "components/runtime/cpu_latency.h"
#include "components/runtime/dds.h"
#include "components/runtime/params.h"
#include "components/runtime/stats.h"

namespace skinwbc::runtime {

/// Topics every component may use without declaring them: the runtime's
/// and the launcher's own (status, graph events and commands, swap orders).
bool is_infrastructure_topic(const std::string& topic);

/// Whether a reader or writer of `topic` asking for qos::kControl gets
/// qos::kControlExclusive: the topic is an output of a component with a
/// slot (its alternatives take over by ownership strength), and not one
/// marked shared="true".
bool is_exclusive_topic(const GraphSpec& graph, const std::string& topic);

/// The wiring policy of graph `graph` (see Participant::set_wiring). With
/// `self`, the one of that component: a reader or writer of a topic its
/// spec does not declare as <input>/<output> with that type is refused
/// with a ConfigError naming the component's file:line and what to add,
/// and its writers on a slot's topics get its strength. Without `self`:
/// QoS only, nothing refused (the launcher's and tests' participants).
WiringPolicy wiring_for(const GraphSpec& graph, const ComponentSpec* self, int instance = 0);

struct NodeOptions {
  std::string graph_path;
  std::string name;
  int domain = -1;  // < 0: the graph's domain
  std::string profile_path;
  int instance = 0;  // restarts before this one: added to a slot writer's strength
};

class Node {
 public:
  Node(const NodeOptions& options, std::atomic<bool>& stop, dds::GuardCondition& guard);
  ~Node();
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;

  const std::string& name() const { return name_; }
  const GraphSpec& graph() const { return graph_; }
  /// This component's entry in the graph: its ports, slot, strength, host.
  const ComponentSpec& spec() const { return *spec_; }
  ParamSet& params() { return *params_; }
  Participant& participant() { return *participant_; }

  /// False once SIGINT/SIGTERM arrived (or request_stop() was called).
  bool ok() const { return !stop_.load(std::memory_order_relaxed); }
  void request_stop();
  dds::GuardCondition& shutdown_guard() { return guard_; }

  /// Readers and writers (and every Inbox / AsyncWriter made on
  /// participant()) go through the graph's wiring: ConfigError unless the
  /// component declares the topic with MsgTraits<T>::kName; qos::kControl
  /// becomes qos::kControlExclusive on a slot's topics, and this
  /// component's writers there get its strength.
  template <typename T>
  std::unique_ptr<Writer<T>> writer(const std::string& topic, const char* qos_profile) {
    return std::make_unique<Writer<T>>(*participant_, topic, qos_profile);
  }
  template <typename T>
  std::unique_ptr<Reader<T>> reader(const std::string& topic, const char* qos_profile) {
    return std::make_unique<Reader<T>>(*participant_, topic, qos_profile);
  }

  /// Declare a peer this component cannot run without: `matched()` must
  /// reach `count`. wait_for_peers() blocks until all are met.
  template <typename Endpoint>
  void require(Endpoint& e, int count, const std::string& role) {
    requirements_.push_back(
        {[&e] { return e.matched(); }, count, role + " '" + e.topic_name() + "'"});
  }
  /// Wait for every require()d match, publishing status meanwhile. Throws
  /// DdsError naming what is missing after match_timeout; false on stop.
  bool wait_for_peers();

  void set_state(LifecycleState s);
  LifecycleState state() const { return state_; }

  /// A real-time node whose output is not the loop's (a swap's replacement
  /// in shadow, a retired incumbent, an aborted replacement; swap.h) runs
  /// every thread at kBackgroundPriority instead of its rt_priority: above
  /// every process at normal priority, below every loop. Its computing then
  /// takes no CPU the live chain wants. Before activation it only chooses
  /// the priority activation takes. O(1) when unchanged; a change is a
  /// sched_setscheduler per thread, and allocates nothing.
  void set_background(bool background);
  bool background() const { return background_; }
  static constexpr int kBackgroundPriority = 1;
  /// The threads run at dds_background_priority while the node is active
  /// and not in the background, found at activation (thread_roles.h).
  const pid_t* dds_background_threads() const { return dds_background_tids_.data(); }
  std::size_t dds_background_thread_count() const { return n_dds_background_; }
  /// Set the status flags; a change is stamped (flags_changed_ns) so an
  /// observer can tell when it happened however late it hears of it.
  void set_flags(unsigned flags);
  unsigned flags() const { return flags_; }

  /// Record one served cycle: its index and sim time, the compute time, and
  /// (if >= 0) the input-to-output latency. O(1), no allocation.
  void cycle_done(std::uint64_t cycle, double sim_time, std::int64_t compute_ns,
                  std::int64_t latency_ns = -1);
  /// Record an input-to-output latency measured outside cycle_done().
  void record_latency(std::int64_t ns) { latency_.record_ns(ns); }
  void count_missed(std::uint64_t n = 1) { missed_ += n; }
  /// Live-swap progress, carried in this component's status (swap.h).
  struct SwapStats {
    unsigned role = 0;  // runtime::SwapRole
    std::uint64_t shadow_cycles = 0;
    std::uint64_t takeover_cycle = 0;
    double diff_max = 0.0;
    double diff_rms = 0.0;
  };
  void set_swap_stats(const SwapStats& s) { swap_ = s; }
  void count_rejected(std::uint64_t n = 1) { rejected_ += n; }
  void count_late(std::uint64_t n = 1) { late_ += n; }
  std::uint64_t missed() const { return missed_; }
  std::uint64_t rejected() const { return rejected_; }
  std::uint64_t late() const { return late_; }
  const DurationHistogram& compute_histogram() const { return compute_; }
  const DurationHistogram& latency_histogram() const { return latency_; }

  /// Publish status if status_period has passed since the last one. Cheap;
  /// call it from loops, including idle ones.
  void tick();
  void publish_status();
  /// Wait (bounded) until every status reader has the latest sample: used
  /// on the way out so the launcher sees the final state.
  void flush_status() { status_writer_->flush(std::chrono::milliseconds(300)); }

 private:
  /// Every thread to `policy` at `priority`, those of
  /// dds_background_threads() at `dds_priority`.
  bool schedule_all_threads(int policy, int priority, int dds_priority);
  void find_dds_background_threads();
  /// Their priority beside a loop at `prio`.
  int dds_background_priority_beside(int prio) const {
    return dds_background_priority_ > 0 ? std::min(dds_background_priority_, prio) : prio;
  }

  struct Requirement {
    std::function<int()> matched;
    int count;
    std::string what;
  };

  std::atomic<bool>& stop_;
  dds::GuardCondition& guard_;
  GraphSpec graph_;
  std::string name_;
  const ComponentSpec* spec_ = nullptr;
  std::unique_ptr<ParamSet> params_;
  std::unique_ptr<Participant> participant_;
  // Async: publishing status must never stall a loop (see async_writer.h).
  std::unique_ptr<AsyncWriter<msg::ComponentStatus, 4>> status_writer_;
  std::vector<Requirement> requirements_;

  double status_period_s_ = 0.1;
  double match_timeout_s_ = 30.0;
  std::int64_t next_status_ns_ = 0;
  LifecycleState state_ = LifecycleState::kConfiguring;
  int rt_priority_ = 0;
  bool realtime_ = false;  // SCHED_RR: from activation until it shuts down
  int cpu_latency_us_ = 0;   // -1: no request
  CpuLatencyRequest cpu_latency_;  // held while realtime_
  bool background_ = false;  // set_background()
  int dds_background_priority_ = 2;  // 0: rt_priority
  static constexpr std::size_t kMaxThreads = 256;
  std::array<pid_t, kMaxThreads> dds_background_tids_{};
  std::size_t n_dds_background_ = 0;
  int task_fd_ = -1;         // /proc/self/task, opened at the first use
  alignas(8) std::array<char, 4096> task_buf_{};  // its entries (getdents64, struct dirent64)
  std::set<std::string> own_shm_;  // its participant's shared-memory files (memory_lock.h)
  unsigned flags_ = 0;
  std::uint64_t cycle_ = 0;
  double sim_time_ = 0.0;
  std::uint64_t cycles_ = 0;
  std::uint64_t missed_ = 0;
  std::uint64_t rejected_ = 0;
  std::uint64_t late_ = 0;
  DurationHistogram compute_;
  DurationHistogram latency_;
  SwapStats swap_;
  msg::ComponentStatus status_{};
};

/// A consumer's degraded bookkeeping (docs/SUPERVISION.md): how many
/// cycles it served without one of its inputs, in how many episodes, and
/// the node's kDegraded flag, whose change is published the cycle it
/// happens rather than a status period later. O(1), no allocation.
class DegradedServing {
 public:
  explicit DegradedServing(Node& node) : node_(node) {}
  /// This cycle was served degraded (true) or whole (false).
  void note(bool degraded) {
    if (degraded) ++cycles_;
    if (degraded == now_) return;
    now_ = degraded;
    if (now_) ++episodes_;
    node_.set_flags(now_ ? node_.flags() | status_flags::kDegraded : node_.flags() & ~status_flags::kDegraded);
    node_.publish_status();
  }
  std::uint64_t cycles() const { return cycles_; }
  std::uint64_t episodes() const { return episodes_; }

 private:
  Node& node_;
  bool now_ = false;
  std::uint64_t cycles_ = 0, episodes_ = 0;
};

/// Entry point of every component executable: returns the process exit code.
int run_component(int argc, char** argv, const std::string& kind,
                  const std::function<void(Node&)>& body);

}  // namespace skinwbc::runtime
