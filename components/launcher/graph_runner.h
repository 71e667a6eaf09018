#pragma once
/// @file
/// Bring a component graph up, watch it, bring it down.
///
/// GraphRunner starts every component of a graph file as its own process
/// (`<executable> --graph <file> --name <component> --domain <id>`), follows
/// their ComponentStatus samples on DDS, notices processes that die, and
/// stops them all. It is what `skinwbc_launch` and the integration tests use.

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "components/launcher/process_group.h"
#include "components/runtime/dds.h"
#include "components/runtime/params.h"

namespace skinwbc::launcher {

class LaunchError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct RunnerOptions {
  std::string graph_path;
  int domain = -1;             // < 0: the graph's own
  std::string profile_path;    // empty: the shipped profile
  std::vector<std::string> only;  // if not empty, start just these components
  std::string log_dir;         // if set, each component's output goes to <log_dir>/<name>.log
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
  /// Take new status samples and reap exited processes.
  void poll();
  /// Latest status of `name`, or nullptr if none was seen yet.
  const skinwbc::msg::ComponentStatus* status(const std::string& name) const;
  const StatusMap& statuses() const { return statuses_; }

  /// Wait until every started component reports active (or finished).
  /// Throws LaunchError naming any that died or did not get there.
  void wait_active(std::chrono::milliseconds timeout);
  /// Wait until `done(statuses)` holds. Returns false, with `why` filled, if
  /// a component died first, `keep_waiting()` turned false, or `timeout`
  /// passed.
  bool wait_until(const std::function<bool(const StatusMap&)>& done,
                  std::chrono::milliseconds timeout, std::string* why,
                  const std::function<bool()>& keep_waiting = [] { return true; });
  /// Processes that ended without being asked to, so far.
  const std::vector<ProcessExit>& unexpected_exits() const { return unexpected_; }
  /// Stop all processes (SIGTERM, then SIGKILL after `grace`) and remove the
  /// shared-memory files dead participants left. Returns every exit.
  std::vector<ProcessExit> stop(std::chrono::milliseconds grace = std::chrono::milliseconds(3000));

 private:
  RunnerOptions options_;
  runtime::GraphSpec graph_;
  int domain_;
  std::vector<std::string> names_;
  std::unique_ptr<runtime::Participant> participant_;
  std::unique_ptr<runtime::Reader<skinwbc::msg::ComponentStatus>> status_reader_;
  ProcessGroup processes_;
  StatusMap statuses_;
  std::vector<ProcessExit> unexpected_;
  std::vector<ProcessExit> exits_;
  skinwbc::msg::ComponentStatus scratch_{};
};

/// The component name carried in a status sample.
std::string status_name(const skinwbc::msg::ComponentStatus& s);

}  // namespace skinwbc::launcher
