#include "components/runtime/node.h"

#include <CLI/CLI.hpp>
#include <dirent.h>
#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <set>
#include <thread>

#include "components/runtime/clock.h"
#include "components/runtime/memory_lock.h"
#include "components/runtime/thread_roles.h"

namespace skinwbc::runtime {

const char* to_string(LifecycleState s) {
  switch (s) {
    case LifecycleState::kConfiguring: return "configuring";
    case LifecycleState::kActive: return "active";
    case LifecycleState::kFinished: return "finished";
    case LifecycleState::kShutdown: return "shutdown";
    case LifecycleState::kError: return "error";
  }
  return "unknown";
}

bool is_infrastructure_topic(const std::string& topic) {
  return topic == "status" || topic == "graph_events" || topic == "graph_command" ||
         topic == "swap";
}

bool is_exclusive_topic(const GraphSpec& graph, const std::string& topic) {
  for (const auto& c : graph.components) {
    if (c.slot.empty()) continue;
    for (const auto& o : c.outputs) {
      if (o.topic == topic && !o.shared) return true;
    }
  }
  return false;
}

WiringPolicy wiring_for(const GraphSpec& graph, const ComponentSpec* self, int instance) {
  // Computed once: the endpoints are made at start-up, the lists are short.
  std::set<std::string> exclusive;
  for (const auto& c : graph.components) {
    for (const auto& o : c.outputs) {
      if (is_exclusive_topic(graph, o.topic)) exclusive.insert(o.topic);
    }
  }
  std::string file = graph.file;
  std::optional<ComponentSpec> spec;
  if (self != nullptr) spec = *self;
  return [exclusive, file, spec, instance](const std::string& topic, const char* type, PortDirection dir,
                                 const char* profile) -> EndpointChoice {
    EndpointChoice choice{profile, -1};
    if (is_infrastructure_topic(topic)) return choice;
    const bool write = dir == PortDirection::kWrite;
    if (spec) {
      const auto& ports = write ? spec->outputs : spec->inputs;
      const char* element = write ? "output" : "input";
      const auto it = std::find_if(ports.begin(), ports.end(),
                                   [&](const PortSpec& p) { return p.topic == topic; });
      const std::string add = std::string("<") + element + " topic=\"" + topic + "\" type=\"" +
                              type + "\"/>";
      // A slot's shadow reads the incumbent's output to compare with its own.
      const bool own_output =
          !write && !spec->slot.empty() &&
          std::any_of(spec->outputs.begin(), spec->outputs.end(),
                      [&](const PortSpec& p) { return p.topic == topic && p.type == type; });
      if (it == ports.end() && !own_output) {
        throw ConfigError(file + ":" + std::to_string(spec->line) + ": component '" +
                          spec->name + "' " + (write ? "writes" : "reads") + " topic '" + topic +
                          "' (" + type + ") but its graph entry declares no such <" + element +
                          ">: add " + add + " to it");
      }
      if (it != ports.end() && it->type != type) {
        throw ConfigError(file + ":" + std::to_string(it->line) + ": component '" + spec->name +
                          "': <" + element + " topic='" + topic + "'> declares type '" +
                          it->type + "', but the component " + (write ? "writes" : "reads") +
                          " '" + type + "': make it " + add);
      }
    }
    if (std::strcmp(profile, qos::kControl) == 0 && exclusive.count(topic) != 0) {
      choice.profile = qos::kControlExclusive;
      // A restarted instance is stronger than the one it replaces: Fast DDS
      // 2.9.1 can keep a dead writer of equal strength as the owner.
      if (write && spec && !spec->slot.empty()) choice.strength = spec->strength + instance;
    }
    return choice;
  };
}

void use_graph_qos(const GraphSpec& graph) { set_process_wiring(wiring_for(graph, nullptr)); }

Node::Node(const NodeOptions& options, std::atomic<bool>& stop, dds::GuardCondition& guard)
    : stop_(stop), guard_(guard), graph_(load_graph(options.graph_path)), name_(options.name) {
  spec_ = &graph_.component(name_);
  params_ = std::make_unique<ParamSet>(graph_.file, *spec_);
  status_period_s_ = params_->get_double("status_period", 0.1, 0.001, 10.0);
  match_timeout_s_ = params_->get_double("match_timeout", 30.0, 0.1, 3600.0);
  const int rt_priority = static_cast<int>(params_->get_int("rt_priority", 0, 0, 98));
  cpu_latency_us_ = static_cast<int>(params_->get_int("cpu_latency_us", 0, -1, 1000000));
  dds_background_priority_ = static_cast<int>(params_->get_int("dds_background_priority", 2, 0, 98));
  const std::string cpus = params_->get_string("cpus", "any");
  if (cpus != "any") {
    // Before the participant exists, so every DDS thread inherits it.
    const auto list = parse_cpu_list(cpus);
    if (!list) params_->reject("cpus", "CPU numbers like \"1\" or \"0,1\", or \"any\"");
    cpu_set_t set;
    CPU_ZERO(&set);
    for (int cpu : *list) CPU_SET(cpu, &set);
    if (pthread_setaffinity_np(pthread_self(), sizeof(set), &set) != 0) {
      std::fprintf(stderr, "skinwbc '%s': warning: CPU affinity '%s' refused; running unpinned\n",
                   name_.c_str(), cpus.c_str());
    }
  }
  rt_priority_ = rt_priority;
  if (rt_priority > 0) {
    // Real-time scheduling and the memory's population wait for activation
    // (set_state); from now on every page is locked as it is first touched
    // (components/runtime/memory_lock.h).
    if (!lock_pages_on_fault()) {
      std::fprintf(stderr, "skinwbc '%s': warning: mlockall refused (%s)\n", name_.c_str(),
                   std::strerror(errno));
    }
  }
  const int domain = options.domain >= 0 ? options.domain : graph_.domain;
  participant_ = std::make_unique<Participant>(
      name_, domain, options.profile_path.empty() ? default_profile_path() : options.profile_path);
  participant_->set_wiring(wiring_for(graph_, spec_, options.instance));
  // Its own segment and ports, mapped by now; the loop's to populate.
  if (rt_priority_ > 0) own_shm_ = shared_memory_files(own_mappings());
  status_writer_ =
      std::make_unique<AsyncWriter<msg::ComponentStatus, 4>>(*participant_, "status", qos::kStatus);
  const auto n = std::min(name_.size(), status_.name().size() - 1);
  std::memcpy(status_.name().data(), name_.data(), n);
  status_.pid(static_cast<int32_t>(getpid()));
  publish_status();
}

Node::~Node() {
  if (task_fd_ >= 0) close(task_fd_);
}

void Node::request_stop() {
  stop_.store(true);
  guard_.set_trigger_value(true);
}

bool Node::wait_for_peers() {
  const auto deadline =
      monotonic_ns() + static_cast<std::int64_t>(match_timeout_s_ * 1e9);
  dds::WaitSet ws;
  ws.attach_condition(guard_);
  for (;;) {
    std::string missing;
    for (const auto& r : requirements_) {
      const int m = r.matched();
      if (m < r.count) {
        missing += (missing.empty() ? "" : ", ") + r.what + " (matched " + std::to_string(m) +
                   " of " + std::to_string(r.count) + ")";
      }
    }
    if (missing.empty()) return true;
    if (!ok()) return false;
    if (monotonic_ns() > deadline) {
      throw DdsError("component '" + name_ + "': peers missing after " +
                     std::to_string(match_timeout_s_) + " s: " + missing);
    }
    tick();
    // Discovery has no condition spanning several entities; re-check every
    // 2 ms (or at once on shutdown).
    dds::ConditionSeq active;
    ws.wait(active, eprosima::fastrtps::Duration_t(0, 2'000'000));
  }
}

void Node::set_flags(unsigned flags) {
  if (flags != flags_) status_.flags_changed_ns(monotonic_ns());
  flags_ = flags;
}

/// Every thread of this process (the DDS threads too) to `policy`, those
/// found at activation to serve newcomers at `dds_priority`; false
/// if the OS refused any (errno says why). Reads /proc/self/task with
/// getdents64 through a descriptor opened once, into a fixed buffer:
/// called from a running loop (a swap's change of role) it allocates
/// nothing, where opendir/readdir would.
bool Node::schedule_all_threads(int policy, int priority, int dds_priority) {
  if (task_fd_ < 0) task_fd_ = open("/proc/self/task", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  std::array<pid_t, kMaxThreads> tids;
  const long listed = list_threads(task_fd_, task_buf_.data(), task_buf_.size(), tids.data(), tids.size());
  if (listed < 0) return false;
  // More threads than room: the first kMaxThreads are scheduled, and the
  // call reports the rest as a failure.
  const long n = std::min<long>(listed, static_cast<long>(tids.size()));
  bool ok = listed <= n;
  int first_errno = ok ? 0 : EOVERFLOW;
  const auto dds_end = dds_background_tids_.begin() + n_dds_background_;
  for (long i = 0; i < n; ++i) {
    sched_param sp{};
    sp.sched_priority = std::find(dds_background_tids_.begin(), dds_end, tids[i]) != dds_end ? dds_priority : priority;
    if (sched_setscheduler(tids[i], policy, &sp) != 0 && ok) {
      ok = false;
      first_errno = errno;
    }
  }
  if (!ok) errno = first_errno;
  return ok;
}

/// At activation, still at normal priority: which of the threads Fast DDS
/// started with the participant serve newcomers and repairs, not the loop
/// (thread_roles.h): its discovery receiver, and its flow controller's
/// thread (the one asleep in a futex wait without a timeout). A thread
/// busy at the moment of looking reads as "running"; those are looked at
/// again, a few times, 1 ms apart.
void Node::find_dds_background_threads() {
  n_dds_background_ = 0;
  const auto& ports = participant_->user_data_ports();
  const auto& tids = participant_->created_threads();
  std::array<bool, kMaxThreads> known{};
  const std::size_t n = std::min(tids.size(), known.size());
  for (int attempt = 0; attempt < 10; ++attempt) {
    bool unknown = false;
    for (std::size_t i = 0; i < n; ++i) {
      if (known[i]) continue;
      const ThreadRole r = thread_role(tids[i], ports.data(), ports.size());
      if (r == ThreadRole::kUnknown) {
        unknown = true;
        continue;
      }
      known[i] = true;
      if (r == ThreadRole::kDiscoveryReceiver || r == ThreadRole::kUntimedWait) {
        dds_background_tids_[n_dds_background_++] = tids[i];
      }
    }
    if (!unknown) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

void Node::set_background(bool background) {
  if (background == background_) return;
  background_ = background;
  if (realtime_) {
    const int prio = background_ ? kBackgroundPriority : rt_priority_;
    schedule_all_threads(SCHED_RR, prio, dds_background_priority_beside(prio));
  }
}

void Node::set_state(LifecycleState s) {
  state_ = s;
  if (rt_priority_ > 0 && s == LifecycleState::kActive && !realtime_) {
    // Every thread, the DDS ones included, from the first cycle on. Threads
    // started later by any of them inherit it.
    //
    // Round-robin, not FIFO: all of a node's threads share one priority
    // and, pinned, one CPU, and a Fast DDS 2.9.1 thread can spin there
    // (its profile: mutex lock, try_lock, unlock and a writer lookup, over
    // and over) on what a starved sibling must do. Under SCHED_FIFO
    // nothing preempts the spinner, and the CPU stalls for good: about one
    // graph-up in a hundred hung there while discovery ran, every lower
    // priority on that CPU starved (docs/PERFORMANCE.md, "A livelock under
    // SCHED_FIFO"). SCHED_RR lets the siblings run after the spinner's time
    // slice; against the other nodes' threads it is the same as FIFO.
    realtime_ = true;
    const Populated p = populate_for_loop(own_mappings(), own_shm_);
    if (p.failed > 0) {
      std::fprintf(stderr, "skinwbc '%s': warning: %zu of %zu mappings could not be locked (first %s: %s); the loop "
                   "may take page faults\n", name_.c_str(), p.failed, p.failed + p.mappings, p.first_failed.c_str(),
                   std::strerror(p.first_errno));
    }
    // What Fast DDS does for a newcomer (its discovery, the history a
    // reliable writer owes a new reader) and for repairs, below every loop
    // (thread_roles.h): it then runs in the loops' idle time instead of
    // delaying them. Those threads are the lowest real-time ones: one of
    // them that spins on a lock (the livelock below) spins only in the
    // loops' idle time.
    if (dds_background_priority_ > 0) find_dds_background_threads();
    const int prio = background_ ? kBackgroundPriority : rt_priority_;
    if (!schedule_all_threads(SCHED_RR, prio, dds_background_priority_beside(prio))) {
      std::fprintf(stderr, "skinwbc '%s': warning: SCHED_RR %d refused (%s); running with normal scheduling\n",
                   name_.c_str(), prio, std::strerror(errno));
    }
    if (cpu_latency_us_ >= 0) {
      // Idle CPUs that halt wake late, in a VM by hundreds of microseconds
      // now and then (cpu_latency.h); held until the node shuts down.
      cpu_latency_ = CpuLatencyRequest(cpu_latency_us_);
      if (!cpu_latency_.held()) {
        std::fprintf(stderr, "skinwbc '%s': warning: CPU latency request of %d us refused (%s); idle CPUs may wake "
                     "late\n", name_.c_str(), cpu_latency_us_, std::strerror(cpu_latency_.error()));
      }
    }
  } else if (realtime_ && (s == LifecycleState::kShutdown || s == LifecycleState::kError)) {
    // Shutting down (a retired incumbent, a stopped graph) at normal
    // priority: tearing DDS down takes no CPU from a loop still running.
    realtime_ = false;
    schedule_all_threads(SCHED_OTHER, 0, 0);
    cpu_latency_.release();
  }
  publish_status();
}

void Node::cycle_done(std::uint64_t cycle, double sim_time, std::int64_t compute_ns,
                      std::int64_t latency_ns) {
  cycle_ = cycle;
  sim_time_ = sim_time;
  ++cycles_;
  compute_.record_ns(compute_ns);
  if (latency_ns >= 0) latency_.record_ns(latency_ns);
  tick();
}

void Node::tick() {
  if (monotonic_ns() >= next_status_ns_) publish_status();
}

void Node::publish_status() {
  const std::int64_t now = monotonic_ns();
  next_status_ns_ = now + static_cast<std::int64_t>(status_period_s_ * 1e9);
  status_.cycle(cycle_);
  status_.sim_time(sim_time_);
  status_.stamp_ns(now);
  status_.cycles(cycles_);
  status_.missed_cycles(missed_);
  status_.rejected_inputs(rejected_);
  status_.late_inputs(late_);
  status_.compute_us_mean(compute_.mean_us());
  status_.compute_us_p99(compute_.percentile_us(0.99));
  status_.compute_us_max(compute_.max_us());
  status_.latency_us_p50(latency_.percentile_us(0.50));
  status_.latency_us_p99(latency_.percentile_us(0.99));
  status_.latency_us_max(latency_.max_us());
  status_.state(static_cast<uint32_t>(state_));
  status_.flags(flags_);
  status_.swap_role(swap_.role);
  status_.shadow_cycles(swap_.shadow_cycles);
  status_.takeover_cycle(swap_.takeover_cycle);
  status_.shadow_diff_max(swap_.diff_max);
  status_.shadow_diff_rms(swap_.diff_rms);
  status_writer_->write(status_);
}

namespace {

// The stack of every thread but the main one: the DDS threads, the
// writers' and the signal thread. glibc gives each 8 MiB (RLIMIT_STACK),
// and a real-time node locks all its memory (mlockall), which faults every
// stack in whole: 9 threads made 72 of a balance node's 119 MiB resident,
// all of it zeroed and mapped by a swap's replacement while it starts up
// beside the running loop. The loops run on the main thread, whose stack
// is not this.
constexpr std::size_t kThreadStackBytes = 1 << 20;

void set_default_thread_stack() {
  pthread_attr_t attr;
  if (pthread_attr_init(&attr) != 0) return;
  if (pthread_attr_setstacksize(&attr, kThreadStackBytes) == 0 && pthread_setattr_default_np(&attr) != 0) {
    std::fprintf(stderr, "skinwbc: warning: the default thread stack size was refused; threads keep 8 MiB\n");
  }
  pthread_attr_destroy(&attr);
}

// Signals are blocked in every thread (DDS threads inherit the mask) and
// taken synchronously by one thread, which may then safely trigger the
// guard condition that wakes the component's loop.
class SignalThread {
 public:
  SignalThread(std::atomic<bool>& stop, dds::GuardCondition& guard) {
    sigemptyset(&set_);
    sigaddset(&set_, SIGINT);
    sigaddset(&set_, SIGTERM);
    sigaddset(&set_, SIGUSR1);  // internal: "the body returned, stop waiting"
    pthread_sigmask(SIG_BLOCK, &set_, nullptr);
    thread_ = std::thread([this, &stop, &guard] {
      for (;;) {
        int sig = 0;
        if (sigwait(&set_, &sig) != 0) continue;
        if (sig == SIGUSR1 && done_.load()) return;
        if (sig == SIGINT || sig == SIGTERM) {
          stop.store(true);
          guard.set_trigger_value(true);
        }
      }
    });
  }
  ~SignalThread() {
    done_.store(true);
    pthread_kill(thread_.native_handle(), SIGUSR1);
    thread_.join();
  }

 private:
  sigset_t set_{};
  std::atomic<bool> done_{false};
  std::thread thread_;
};

}  // namespace

int run_component(int argc, char** argv, const std::string& kind,
                  const std::function<void(Node&)>& body) {
  NodeOptions opt;
  opt.name = kind;
  CLI::App app("skinwbc " + kind + " component");
  app.add_option("--graph", opt.graph_path, "deployment graph XML file")->required();
  app.add_option("--name", opt.name, "this component's name in the graph")
      ->capture_default_str();
  app.add_option("--domain", opt.domain, "DDS domain id (overrides the graph's)")
      ->check(CLI::Range(0, 232));
  app.add_option("--instance", opt.instance,
                 "how many instances of this component ran before (set by the launcher on a restart)")
      ->check(CLI::Range(0, 1000000));
  app.add_option("--dds-profile", opt.profile_path,
                 "Fast DDS XML profile (default: $SKINWBC_DDS_PROFILE or the shipped one)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }

  set_default_thread_stack();  // before any thread of this process exists
  std::atomic<bool> stop{false};
  dds::GuardCondition guard;
  SignalThread signals(stop, guard);
  const std::string who = "skinwbc_" + kind + " '" + opt.name + "'";
  std::unique_ptr<Node> node;
  try {
    node = std::make_unique<Node>(opt, stop, guard);
    body(*node);
    node->set_state(LifecycleState::kShutdown);
    node->flush_status();
    return 0;
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "%s: configuration error: %s\n", who.c_str(), e.what());
    if (node) {
      node->set_state(LifecycleState::kError);
      node->flush_status();
    }
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", who.c_str(), e.what());
    if (node) {
      node->set_state(LifecycleState::kError);
      node->flush_status();
    }
    return 1;
  }
}

}  // namespace skinwbc::runtime
