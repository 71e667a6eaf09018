/// `skinwbc agent --graph FILE --host NAME [--domain N] [--log-dir D]`: the
/// part of a multi-host graph that runs on one host.
///
/// It starts the components the graph places on NAME (launcher::GraphRunner
/// with `only`), every one of them — and its own participant — on NAME's
/// DDS profile (components/launcher/multihost.h: UDP on NAME's address only,
/// initial peers on every host, no multicast, no shared memory), waits until
/// they are active and prints a line saying so, then supervises them:
/// GraphRunner::poll() restarts by each component's restart policy; the
/// agent prints a line for each of the runner's events, each state change of
/// its components and each participant it discovers (with the address it
/// came from, so a log shows what crossed hosts). It stops them cleanly on
/// SIGINT/SIGTERM, on a GraphCommand with verb kDown on "graph_command"
/// (target empty, the graph's name or this host's), or when one dies and is
/// not restarted; it exits 1 if any of them died (restarted or not) or did
/// not come up, 2 on a bad graph or host, 0 otherwise. docs/MULTIHOST.md.
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastrtps/utils/IPLocator.h>
#include <pthread.h>
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <set>
#include <string>

#include "components/cli/commands.h"
#include "components/launcher/events.h"
#include "components/launcher/graph_runner.h"
#include "components/launcher/multihost.h"
#include "components/runtime/msg_text.h"
#include "components/runtime/dds.h"
#include "components/runtime/types.h"

namespace skinwbc::launcher {
namespace {

namespace dds = eprosima::fastdds::dds;

struct AgentOptions {
  std::string graph_path;
  std::string host;
  int domain = -1;
  std::string log_dir;
  std::string base_profile;  // empty: the shipped profile
  double active_timeout_s = 120.0;
};

std::mutex print_mu;

void say(const std::string& host, const std::string& line) {
  std::lock_guard<std::mutex> lock(print_mu);
  std::printf("agent %s: %s\n", host.c_str(), line.c_str());
  std::fflush(stdout);
}

/// Logs every participant this agent's own participant discovers, with the
/// addresses of its discovery locators: the evidence that the graph's
/// traffic crosses hosts. Called on Fast DDS's discovery thread.
class DiscoveryLog : public dds::DomainParticipantListener {
 public:
  explicit DiscoveryLog(std::string host) : host_(std::move(host)) {}
  void on_participant_discovery(dds::DomainParticipant*,
                                eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
    using Status = eprosima::fastrtps::rtps::ParticipantDiscoveryInfo::DISCOVERY_STATUS;
    const std::string name = info.info.m_participantName.c_str();
    std::string addresses;
    for (const auto& l : info.info.metatraffic_locators.unicast) {
      addresses += (addresses.empty() ? "" : ",") +
                   eprosima::fastrtps::rtps::IPLocator::ip_to_string(l);
    }
    if (info.status == Status::DISCOVERED_PARTICIPANT) {
      say(host_, "discovered participant '" + name + "' at " + addresses);
    } else if (info.status == Status::REMOVED_PARTICIPANT ||
               info.status == Status::DROPPED_PARTICIPANT) {
      say(host_, "lost participant '" + name + "' at " + addresses);
    }
  }

 private:
  std::string host_;
};

int run_agent(const AgentOptions& o) {
  // SIGINT/SIGTERM are taken with sigtimedwait() in the supervision loop:
  // blocked here, before any thread (Fast DDS's included) exists, so no
  // thread gets them asynchronously. Children start with a clean mask
  // (ProcessGroup sets it).
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  auto take_signal = [&](long wait_ms) {
    timespec ts{wait_ms / 1000, (wait_ms % 1000) * 1'000'000};
    return sigtimedwait(&stop_signals, nullptr, &ts);  // > 0: the signal
  };

  runtime::GraphSpec graph;
  std::vector<std::string> names;
  std::unique_ptr<HostProfile> profile;
  try {
    graph = runtime::load_graph(o.graph_path);
    names = components_on_host(graph, o.host);
    if (names.empty()) {
      throw runtime::ConfigError(graph.file + ": graph '" + graph.name +
                                 "' places no component on host '" + o.host + "'");
    }
    profile = std::make_unique<HostProfile>(
        graph, o.host, o.base_profile.empty() ? runtime::default_profile_path() : o.base_profile);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skinwbc agent: %s\n", e.what());
    return 2;
  }
  const std::string address = find_host(graph, o.host).address;

  RunnerOptions ro;
  ro.graph_path = o.graph_path;
  ro.domain = o.domain;
  ro.profile_path = profile->path();
  ro.only = names;
  ro.log_dir = o.log_dir;
  // The runner's supervision events (died, restarted, gave up, deadline
  // missed, ...), one line each.
  ro.on_event = [host = o.host](const Event& e) {
    std::string line = std::string("event ") + to_string(e.kind);
    if (!e.component.empty()) line += " " + e.component;
    if (e.pid != 0) line += " (pid " + std::to_string(e.pid) + ")";
    if (e.detail != 0) line += " detail " + std::to_string(e.detail);
    if (!e.text.empty()) line += ": " + e.text;
    say(host, line);
  };
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;

  // On the participant from its creation: set after it, the listener
  // missed the peers discovered in between (a CI run's sim host logged
  // none of the other hosts' components, only their loss at the end).
  DiscoveryLog discovery(o.host);
  ro.participant_listener = &discovery;
  int rc = 0;
  try {
    GraphRunner runner(ro);
    runtime::Reader<msg::GraphCommand> commands(runner.participant(), kCommandTopic,
                                                runtime::qos::kEvents);
    say(o.host, "graph '" + graph.name + "', domain " + std::to_string(runner.domain()) +
                    ", DDS on " + address + " (profile " + profile->path() + "), starting: " +
                    list);

    std::string stop_reason;
    msg::GraphCommand cmd{};
    auto down_requested = [&] {
      while (commands.take(cmd)) {
        if (cmd.verb() != static_cast<unsigned>(CommandVerb::kDown)) continue;
        const std::string target = runtime::text_of(cmd.target());
        if (target.empty() || target == graph.name || target == o.host) {
          stop_reason = "graph_command down (serial " + std::to_string(cmd.serial()) + ")";
          return true;
        }
      }
      return false;
    };
    auto keep_going = [&] {
      if (take_signal(0) > 0) {
        stop_reason = "signal";
        return false;
      }
      return !down_requested();
    };

    runner.start();
    std::string why;
    const bool up = runner.wait_until(
        [&](const StatusMap& st) {
          for (const auto& n : names) {
            auto it = st.find(n);
            if (it == st.end()) return false;
            const auto s = static_cast<runtime::LifecycleState>(it->second.state());
            if (s != runtime::LifecycleState::kActive && s != runtime::LifecycleState::kFinished)
              return false;
          }
          return true;
        },
        std::chrono::milliseconds(static_cast<long>(o.active_timeout_s * 1000.0)), &why,
        keep_going);
    if (up) {
      say(o.host, "all " + std::to_string(names.size()) + " components active: " + list);
    } else if (stop_reason.empty()) {
      say(o.host, "components did not come up: " + why);
      rc = 1;
    }

    // Supervise: log state changes, notice deaths, wait for a stop.
    std::map<std::string, unsigned> last_state;
    for (const auto& n : names) {
      if (const auto* s = runner.status(n)) last_state[n] = s->state();
    }
    while (up && stop_reason.empty()) {
      runner.poll();
      for (const auto& n : names) {
        const auto* s = runner.status(n);
        if (s == nullptr) continue;
        auto& prev = last_state[n];
        if (prev != s->state()) {
          prev = s->state();
          say(o.host, n + " " +
                          runtime::to_string(static_cast<runtime::LifecycleState>(s->state())) +
                          " (cycle " + std::to_string(s->cycle()) + ", cycles " +
                          std::to_string(s->cycles()) + ")");
        }
      }
      // A death the restart policy answers is supervised on; one it does
      // not (policy never, or restarts used up) stops this host.
      if (!runner.fatal_exits().empty()) {
        for (const auto& e : runner.fatal_exits()) say(o.host, "died: " + e.describe());
        stop_reason = "a component died";
        break;
      }
      if (down_requested()) break;
      if (take_signal(20) > 0) stop_reason = "signal";
    }

    say(o.host, "stopping (" + (stop_reason.empty() ? std::string("start-up failed") : stop_reason) +
                    ")");
    for (const auto& e : runner.stop()) say(o.host, "exit: " + e.describe());
    // Non-zero if any component died, even one its policy restarted.
    if (!runner.unexpected_exits().empty()) rc = 1;
    runner.participant().get()->set_listener(nullptr, dds::StatusMask::none());
  } catch (const runtime::ConfigError& e) {
    // The whole graph's check (GraphRunner, before anything starts).
    std::fprintf(stderr, "skinwbc agent %s: %s\n", o.host.c_str(), e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skinwbc agent %s: %s\n", o.host.c_str(), e.what());
    return 1;
  }
  say(o.host, rc == 0 ? "done" : "done, with failures");
  return rc;
}

}  // namespace
}  // namespace skinwbc::launcher

namespace skinwbc::cli {

void add_agent_command(CLI::App& app, int& rc) {
  auto o = std::make_shared<launcher::AgentOptions>();
  CLI::App* cmd = app.add_subcommand(
      "agent",
      "Run the components a multi-host graph places on one host (docs/MULTIHOST.md).\n"
      "Start one agent per host, each on its host:\n"
      "  skinwbc agent --graph deploy/arm_calandra_3hosts.xml --host h1\n"
      "The graph's <host name=.. address=..> elements give every host's address; DDS\n"
      "uses UDP on this host's address only, discovers the other hosts by unicast\n"
      "(initial peers), no multicast, no shared memory. Prints a line when this host's\n"
      "components are active, one per state change and per discovered participant;\n"
      "stops them on SIGINT/SIGTERM or `down`. Exit: 0 clean, 1 a component died (even\n"
      "if restarted) or did not come up, 2 bad graph or host.");
  cmd->add_option("--graph", o->graph_path, "graph file with <host> elements")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--host", o->host, "this host's name in the graph")->required();
  cmd->add_option("--domain", o->domain, "DDS domain (default: the graph's)")
      ->check(CLI::Range(0, 232));
  cmd->add_option("--log-dir", o->log_dir, "write each component's output to DIR/NAME.log");
  cmd->add_option("--dds-profile", o->base_profile,
                  "base DDS profile whose QoS profiles are used (default: the shipped one)");
  cmd->add_option("--active-timeout", o->active_timeout_s,
                  "seconds to wait for this host's components to become active")
      ->check(CLI::PositiveNumber);
  cmd->callback([o, &rc] { rc = launcher::run_agent(*o); });
}

}  // namespace skinwbc::cli
