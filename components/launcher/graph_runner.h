#pragma once
/// @file
/// Bring a component graph up, watch it, restart what dies, bring it down.
///
/// GraphRunner starts every component of a graph file as its own process
/// (`<executable> --graph <file> --name <component> --domain <id>`), follows
/// their ComponentStatus samples on DDS, notices processes that die or stop
/// advancing, restarts them by their restart policy, and stops them all. It
/// is what `skinwbc_launch`, the `skinwbc` supervisor and the integration
/// tests use. Everything it notices is an Event (events()), handed also to
/// `RunnerOptions::on_event` (the supervisor publishes those as GraphEvent
/// on "graph_events", which runtime::PeerHealth reads in the consumers).
///
/// Supervision, all done in poll() (docs/SUPERVISION.md):
///  - an exit nobody asked for is kDied (detail: exit code, or −signal);
///    then, by the component's RestartPolicy (never; on-failure: non-zero
///    exit or a signal; always) and max_restarts, the same command line is
///    spawned again (kRestarted, detail: the restart count) or kGaveUp;
///  - a component that was active and whose reported cycle stops advancing
///    while the sim's advances by more than `deadline_cycles` (beyond what
///    one status period accounts for) is kDeadlineMissed, once per episode,
///    and kRecovered when its cycle moves again;
///  - kStarted at each first spawn, kActive when an instance first reports
///    active, kStopped for an exit that was asked for.

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "components/launcher/events.h"
#include "components/launcher/process_group.h"
#include "components/launcher/progress_watch.h"
#include "components/runtime/dds.h"
#include "components/runtime/params.h"

namespace skinwbc::launcher {

class LaunchError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One entry of the runner's event log.
struct Event {
  EventKind kind = EventKind::kStarted;
  std::string component;  // empty: the graph
  pid_t pid = 0;
  long detail = 0;        // by kind: exit code / −signal, restart count, cycles behind
  std::string text;
  std::chrono::steady_clock::time_point steady{};
  std::int64_t realtime_ns = 0;  // CLOCK_REALTIME
  std::uint64_t cycle = 0;       // the sim's newest reported cycle then
  double sim_time = 0.0;
};

struct RunnerOptions {
  std::string graph_path;
  int domain = -1;             // < 0: the graph's own
  std::string profile_path;    // empty: the shipped profile
  std::vector<std::string> only;  // if not empty, start just these components
  std::string log_dir;         // if set, each component's output goes to <log_dir>/<name>.log (appended, restarts too)
  /// Sim cycles a component may fall behind, beyond one status period,
  /// before it is kDeadlineMissed.
  std::uint64_t deadline_cycles = 50;
  /// Called for every event, in poll()'s thread, after it is logged.
  std::function<void(const Event&)> on_event;
  /// Applied to the parsed graph before anything starts: how a test sets
  /// restart policies a graph file does not state.
  std::function<void(runtime::GraphSpec&)> edit_spec;
  /// Installed on the runner's participant at its creation
  /// (runtime::Participant); it must outlive the runner, or be removed first.
  eprosima::fastdds::dds::DomainParticipantListener* participant_listener = nullptr;
};

using StatusMap = std::map<std::string, skinwbc::msg::ComponentStatus>;

class GraphRunner {
 public:
  explicit GraphRunner(RunnerOptions options);
  ~GraphRunner();

  const runtime::GraphSpec& graph() const { return graph_; }
  int domain() const { return domain_; }
  runtime::Participant& participant() { return *participant_; }
  ProcessGroup& processes() { return processes_; }
  const std::vector<std::string>& components() const { return names_; }

  /// Spawn every component. Throws LaunchError if one cannot be started.
  void start();
  /// Take new status samples, reap exited processes, restart by policy,
  /// check deadlines; emits the events of what it found. Non-blocking.
  void poll();
  /// Latest status of `name`'s current instance, or nullptr if none seen.
  const skinwbc::msg::ComponentStatus* status(const std::string& name) const;
  const StatusMap& statuses() const { return statuses_; }

  /// Wait until every started component reports active (or finished).
  /// Throws LaunchError naming any that died or did not get there.
  void wait_active(std::chrono::milliseconds timeout);
  /// Wait until `done(statuses)` holds. Returns false, with `why` filled, if
  /// a component died and is not being restarted, `keep_waiting()` turned
  /// false, or `timeout` passed.
  bool wait_until(const std::function<bool(const StatusMap&)>& done,
                  std::chrono::milliseconds timeout, std::string* why,
                  const std::function<bool()>& keep_waiting = [] { return true; });
  /// Processes that ended without being asked to, so far (restarted or not).
  const std::vector<ProcessExit>& unexpected_exits() const { return unexpected_; }
  /// Unasked exits that no restart followed (policy never, or gave up).
  const std::vector<ProcessExit>& fatal_exits() const { return fatal_; }
  /// The event log, oldest first.
  const std::vector<Event>& events() const { return events_; }
  /// The current (or last) pid of `name`; 0 if never started.
  pid_t pid(const std::string& name) const;
  /// Restarts made for `name` so far.
  int restarts(const std::string& name) const;
  /// Whether `name`'s current instance is running.
  bool running(const std::string& name) const;
  /// Ask `name` to stop (SIGTERM; reaped, and kStopped, by poll()). It is
  /// not restarted.
  void stop_component(const std::string& name);
  /// Start a component that is not running (after stop_component, or gave
  /// up): a new instance with a fresh restart budget.
  void start_component(const std::string& name);
  /// Make `name`, a component of the graph file `graph_file` (a copy of
  /// this graph with one component added: a live swap's replacement), a
  /// member of this graph; not started. Its process reads `graph_file`.
  void add_component(const std::string& graph_file, const std::string& name);
  /// Log an event from outside (the supervisor's own: graph up, swaps ...).
  void emit(EventKind kind, const std::string& component, pid_t pid, long detail,
            const std::string& text);
  /// Stop all processes (SIGTERM, then SIGKILL after `grace`) and remove the
  /// shared-memory files dead participants left. Returns every exit.
  std::vector<ProcessExit> stop(std::chrono::milliseconds grace = std::chrono::milliseconds(3000));

 private:
  struct Member {
    std::string name;
    ProcessSpec spec;
    runtime::RestartPolicy policy = runtime::RestartPolicy::kNever;
    int max_restarts = 0;
    bool is_sim = false;
    pid_t pid = 0;
    bool running = false;
    bool stop_asked = false;
    int restarts = 0;
    int spawns = 0;                // processes started for it so far
    bool active_seen = false;      // this instance reported active
    bool degraded = false;         // its status flags kDegraded
    ProgressWatch::Track progress;  // its cycle against the sim's
  };
  /// A member for `spec`, whose process reads the graph file `graph_abs`.
  Member make_member(const runtime::ComponentSpec& spec, const std::string& graph_abs) const;
  Member* member(const std::string& name);
  const Member* member(const std::string& name) const;
  void spawn(Member& m);
  void on_exit(const ProcessExit& e);
  void check_deadlines();

  RunnerOptions options_;
  runtime::GraphSpec graph_;
  int domain_;
  std::vector<std::string> names_;
  std::vector<Member> members_;
  std::unique_ptr<runtime::Participant> participant_;
  std::unique_ptr<runtime::Reader<skinwbc::msg::ComponentStatus>> status_reader_;
  ProcessGroup processes_;
  StatusMap statuses_;
  std::vector<ProcessExit> unexpected_;
  std::vector<ProcessExit> fatal_;
  std::vector<ProcessExit> exits_;
  std::vector<Event> events_;
  skinwbc::msg::ComponentStatus scratch_{};
  // The sim's progress, for deadlines and event stamps.
  ProgressWatch progress_;
  double sim_time_ = 0.0;
};

/// The component name carried in a status sample.
std::string status_name(const skinwbc::msg::ComponentStatus& s);

/// `e` as the GraphEvent the supervisor publishes (serial: per writer, from 1).
void to_message(const Event& e, std::uint32_t serial, skinwbc::msg::GraphEvent& out);

}  // namespace skinwbc::launcher
