/// `skinwbc up | supervise | status | down | stop | start | swap`: the
/// deploy verbs, over the Supervisor (supervisor.h) and DDS.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <thread>

#include "components/cli/commands.h"
#include "components/launcher/graph_check.h"
#include "components/launcher/supervisor.h"
#include "components/runtime/msg_text.h"
#include "components/runtime/types.h"

namespace skinwbc::cli {
namespace {

namespace fs = std::filesystem;
using launcher::CommandVerb;
using launcher::EventKind;
using Steady = std::chrono::steady_clock;
using runtime::realtime_ns;
using runtime::set_text;
using runtime::text_of;

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }
void catch_signals() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

// -- which graph --------------------------------------------------------------

struct Target {
  int domain = -1;
  std::string graph;  // --graph FILE
};

/// Whether `pid` (not our child) is gone within `timeout`.
bool wait_exit(pid_t pid, std::chrono::milliseconds timeout) {
  const auto until = Steady::now() + timeout;
  while (launcher::process_running(pid)) {
    if (Steady::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

/// The supervisor recorded in `run_dir`, if it is alive: pid and graph file.
std::optional<std::pair<pid_t, std::string>> live_supervisor(const std::string& run_dir) {
  std::ifstream in(run_dir + "/supervisor.pid");
  long pid = 0;
  std::string graph;
  if (!(in >> pid)) return std::nullopt;
  in >> graph;
  if (!launcher::process_running(static_cast<pid_t>(pid))) return std::nullopt;
  return std::make_pair(static_cast<pid_t>(pid), graph);
}

/// --domain, else --graph's domain, else the one running supervisor.
int resolve_domain(const Target& t, const char* cmd) {
  if (t.domain >= 0) return t.domain;
  if (!t.graph.empty()) return runtime::load_graph(t.graph).domain;
  const char* base = std::getenv("SKINWBC_RUN_DIR");
  const fs::path root(base && *base ? base : "/tmp/skinwbc");
  std::vector<int> live;
  std::error_code ec;
  for (const auto& d : fs::directory_iterator(root, ec)) {
    const std::string n = d.path().filename().string();
    if (n.rfind("domain-", 0) != 0) continue;
    if (live_supervisor(d.path().string())) live.push_back(std::stoi(n.substr(7)));
  }
  if (live.size() == 1) return live.front();
  std::string list;
  for (int d : live) list += (list.empty() ? "" : ", ") + std::to_string(d);
  throw std::invalid_argument(std::string("skinwbc ") + cmd + ": " +
                              (live.empty() ? "no running graph found (under " + root.string() + ")"
                                            : "several graphs running (domains " + list + ")") +
                              "; say which with --domain N or --graph FILE");
}

// -- a client of a supervisor -------------------------------------------------

class Client {
 public:
  explicit Client(int domain)
      : participant_("skinwbc-cli", domain, runtime::default_profile_path()),
        status_(participant_, "status", runtime::qos::kStatus),
        events_(participant_, launcher::kEventsTopic, runtime::qos::kEvents),
        commands_(participant_, launcher::kCommandTopic, runtime::qos::kEvents) {}

  /// Wait until a supervisor's event writer is matched.
  bool supervisor_present(std::chrono::milliseconds timeout) {
    return events_.wait_matched(1, timeout, [] { return !g_stop.load(); });
  }
  /// Take what arrived; `on_event` sees each new event.
  void take(const std::function<void(const msg::GraphEvent&)>& on_event = nullptr) {
    while (status_.take(st_)) statuses_[launcher::status_name(st_)] = st_;
    while (events_.take(ev_)) {
      events_list_.push_back(ev_);
      if (on_event) on_event(ev_);
    }
  }
  void gather(std::chrono::milliseconds d) {
    const auto until = Steady::now() + d;
    while (Steady::now() < until) {
      take();
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  /// Send a request; returns its serial. Throws if no supervisor listens.
  std::uint32_t send(CommandVerb verb, const std::string& target, const std::string& argument) {
    if (!commands_.wait_matched(1, std::chrono::seconds(5), [] { return !g_stop.load(); })) {
      throw std::runtime_error("no supervisor answers on domain " + std::to_string(participant_.domain()) +
                               " (is the graph up? `skinwbc up FILE`)");
    }
    if (argument.size() >= msg::kTextLength) {
      throw std::invalid_argument("request too long (" + std::to_string(argument.size()) + " characters, at most " +
                                  std::to_string(msg::kTextLength - 1) + ")");
    }
    msg::GraphCommand c{};
    c.stamp_ns(realtime_ns());
    const std::uint32_t serial = (static_cast<std::uint32_t>(getpid()) << 8) ^ static_cast<std::uint32_t>(++sent_);
    c.serial(serial);
    c.verb(static_cast<std::uint32_t>(verb));
    set_text(c.target(), target);
    set_text(c.argument(), argument);
    commands_.write(c);
    return serial;
  }
  /// Wait for an event answering `serial` whose kind is in `final_kinds`;
  /// every answer on the way is printed.
  std::optional<msg::GraphEvent> await(std::uint32_t serial, const std::set<EventKind>& final_kinds,
                                       std::chrono::milliseconds timeout, bool print = true,
                                       const std::function<bool(const msg::GraphEvent&)>& also = nullptr) {
    std::optional<msg::GraphEvent> got;
    const auto until = Steady::now() + timeout;
    while (!got && Steady::now() < until && !g_stop.load()) {
      take([&](const msg::GraphEvent& e) {
        const bool mine = e.reply_to() == serial || (also && also(e));
        if (!mine) return;
        if (print) {
          std::printf("  %-15s %-16s %s\n", launcher::to_string(static_cast<EventKind>(e.kind())),
                      text_of(e.subject()).c_str(), text_of(e.text()).c_str());
          std::fflush(stdout);
        }
        if (final_kinds.count(static_cast<EventKind>(e.kind())) && !got) got = e;
      });
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return got;
  }
  const launcher::StatusMap& statuses() const { return statuses_; }
  const std::vector<msg::GraphEvent>& events() const { return events_list_; }
  int domain() const { return participant_.domain(); }

 private:
  runtime::Participant participant_;
  runtime::Reader<msg::ComponentStatus> status_;
  runtime::Reader<msg::GraphEvent> events_;
  runtime::Writer<msg::GraphCommand> commands_;
  msg::ComponentStatus st_{};
  msg::GraphEvent ev_{};
  launcher::StatusMap statuses_;
  std::vector<msg::GraphEvent> events_list_;
  std::uint32_t sent_ = 0;
};

/// Components in the order the supervisor started them (its events).
std::vector<std::string> started_order(const std::vector<msg::GraphEvent>& events) {
  std::vector<std::string> order;
  for (const auto& e : events) {
    if (static_cast<EventKind>(e.kind()) != EventKind::kStarted) continue;
    const std::string n = text_of(e.subject());
    if (std::find(order.begin(), order.end(), n) == order.end()) order.push_back(n);
  }
  return order;
}

std::vector<msg::GraphEvent> as_messages(const std::vector<launcher::Event>& events) {
  std::vector<msg::GraphEvent> out(events.size());
  for (std::size_t i = 0; i < events.size(); ++i) launcher::to_message(events[i], static_cast<std::uint32_t>(i + 1), out[i]);
  return out;
}

// -- the supervisor process -----------------------------------------------------

struct UpOptions {
  std::string graph;
  int domain = -1;
  std::string profile;
  bool foreground = false;
  bool until_finished = false;
  double timeout_s = 0.0;
  double start_timeout_s = 60.0;
  std::size_t n_events = 12;
  std::string transport;  // SKINWBC_DDS_TRANSPORT for the supervisor and its components
};

class PidFile {
 public:
  PidFile(const std::string& run_dir, const std::string& graph) : path_(run_dir + "/supervisor.pid") {
    if (auto other = live_supervisor(run_dir)) {
      throw std::runtime_error("a graph already runs on this domain (supervisor pid " +
                               std::to_string(other->first) + ", " + other->second +
                               "): `skinwbc down` it first, or use --domain");
    }
    std::ofstream(path_) << getpid() << " " << fs::absolute(graph).string() << "\n";
  }
  ~PidFile() {
    std::error_code ec;
    fs::remove(path_, ec);
  }

 private:
  std::string path_;
};

/// The supervisor's life in this process, until down. Returns the exit code.
int supervise_graph(const UpOptions& o, bool print_tables) {
  catch_signals();
  launcher::SupervisorOptions so;
  so.graph_path = o.graph;
  so.domain = o.domain;
  so.profile_path = o.profile;
  so.start_timeout_s = o.start_timeout_s;
  launcher::Supervisor sup(so);
  PidFile pid_file(sup.run_dir(), o.graph);
  sup.up();
  if (print_tables) {
    std::printf("skinwbc: graph '%s' up on DDS domain %d (%zu components); logs in %s/log\n",
                sup.runner().graph().name.c_str(), sup.domain(), sup.members().size(), sup.run_dir().c_str());
    launcher::print_status(stdout, sup.runner().statuses(), sup.members(), as_messages(sup.runner().events()), 0);
    std::fflush(stdout);
  }
  const auto start = Steady::now();
  while (!g_stop.load() && sup.step()) {
    if (o.until_finished && sup.sim_finished()) break;
    if (o.timeout_s > 0 && std::chrono::duration<double>(Steady::now() - start).count() > o.timeout_s) break;
  }
  const bool finished = sup.sim_finished();
  if (!sup.is_down()) sup.down(g_stop.load() ? "signal" : finished ? "the sim finished" : "timeout");
  if (print_tables) {
    std::printf("skinwbc: graph '%s' down; final status:\n", sup.runner().graph().name.c_str());
    launcher::print_status(stdout, sup.runner().statuses(), sup.members(), as_messages(sup.runner().events()),
                           o.n_events);
  }
  for (const auto& e : sup.runner().fatal_exits()) {
    std::fprintf(stderr, "skinwbc: %s\n", e.describe().c_str());
  }
  return sup.runner().fatal_exits().empty() ? 0 : 1;
}

/// Run the supervisor in this process until down. Returns the exit code.
int supervise(const UpOptions& o, bool print_tables) {
  const int rc = supervise_graph(o, print_tables);
  // The supervisor's participant is gone now: the shared-memory files no
  // live process holds go too (the runner's own clean-up ran while this
  // process, and perhaps a `skinwbc down` client, still mapped them).
  launcher::clean_stale_shm();
  return rc;
}

int run_up(const UpOptions& o) {
  // Inherited by the supervisor and every component it starts.
  if (!o.transport.empty()) setenv("SKINWBC_DDS_TRANSPORT", o.transport.c_str(), 1);
  // Everything is checked before anything starts.
  const runtime::GraphSpec spec = runtime::load_graph(o.graph);
  launcher::check_graph(spec);
  if (o.foreground) return supervise(o, true);

  const int domain = o.domain >= 0 ? o.domain : spec.domain;
  const std::string run_dir = launcher::run_dir_for(domain);
  fs::create_directories(run_dir);
  if (auto other = live_supervisor(run_dir)) {
    throw std::runtime_error("a graph already runs on domain " + std::to_string(domain) + " (supervisor pid " +
                             std::to_string(other->first) + ", " + other->second + "): `skinwbc down --domain " +
                             std::to_string(domain) + "` it first");
  }
  // Before this client's participant too (GraphRunner's constructor does
  // it for the supervisor's): stale shared-memory ports are not reused.
  launcher::clean_stale_shm();
  const std::string log = run_dir + "/supervisor.log";
  const pid_t child = fork();
  if (child < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (child == 0) {
    setsid();
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int null = open("/dev/null", O_RDONLY);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
    }
    if (null >= 0) dup2(null, 0);
    std::vector<std::string> args = {"skinwbc", "supervise", fs::absolute(o.graph).string(), "--domain",
                                     std::to_string(domain), "--start-timeout", std::to_string(o.start_timeout_s)};
    if (!o.profile.empty()) {
      args.push_back("--dds-profile");
      args.push_back(o.profile);
    }
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv("/proc/self/exe", argv.data());
    _exit(127);
  }
  catch_signals();
  Client client(domain);
  std::printf("skinwbc: bringing up '%s' on DDS domain %d (supervisor pid %d, log %s)\n", spec.name.c_str(),
              domain, static_cast<int>(child), log.c_str());
  std::fflush(stdout);
  const auto until = Steady::now() + std::chrono::milliseconds(static_cast<long>((o.start_timeout_s + 15) * 1000));
  bool up = false;
  std::string failure;
  while (!up && failure.empty() && Steady::now() < until && !g_stop.load()) {
    client.take([&](const msg::GraphEvent& e) {
      if (e.pid() != child && static_cast<EventKind>(e.kind()) != EventKind::kStarted &&
          static_cast<EventKind>(e.kind()) != EventKind::kActive)
        return;
      const auto k = static_cast<EventKind>(e.kind());
      if (k == EventKind::kGraphUp) up = true;
      if (k == EventKind::kGraphDown) failure = text_of(e.text());
    });
    int status = 0;
    if (!up && waitpid(child, &status, WNOHANG) == child) {
      failure = "the supervisor exited (" +
                (WIFEXITED(status) ? "code " + std::to_string(WEXITSTATUS(status))
                                   : "signal " + std::to_string(WTERMSIG(status))) + ")";
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (!up) {
    if (failure.empty()) failure = g_stop.load() ? "interrupted" : "not up in time";
    std::fprintf(stderr, "skinwbc up: %s; supervisor log %s:\n", failure.c_str(), log.c_str());
    std::ifstream in(log);
    std::string line;
    while (std::getline(in, line)) std::fprintf(stderr, "  %s\n", line.c_str());
    if (launcher::process_running(child)) kill(child, SIGTERM);
    return 1;
  }
  client.gather(std::chrono::milliseconds(300));
  std::printf("skinwbc: graph '%s' up; `skinwbc status`, `skinwbc down` (domain %d)\n", spec.name.c_str(), domain);
  launcher::print_status(stdout, client.statuses(), started_order(client.events()), client.events(), 0);
  return 0;
}

int run_status(const Target& t, std::size_t n_events, double watch_s) {
  catch_signals();
  const int domain = resolve_domain(t, "status");
  Client client(domain);
  const bool sup = client.supervisor_present(std::chrono::milliseconds(1500));
  do {
    client.gather(std::chrono::milliseconds(watch_s > 0 ? static_cast<long>(watch_s * 1000) : 400));
    std::vector<std::string> order = started_order(client.events());
    if (!t.graph.empty()) {
      for (const auto& c : runtime::load_graph(t.graph).components) {
        if (std::find(order.begin(), order.end(), c.name) == order.end()) order.push_back(c.name);
      }
    }
    std::printf("domain %d%s\n", domain, sup ? "" : " (no supervisor answers: statuses only)");
    launcher::print_status(stdout, client.statuses(), order, client.events(), n_events);
    std::fflush(stdout);
  } while (watch_s > 0 && !g_stop.load());
  return client.statuses().empty() && !sup ? 1 : 0;
}

int run_request(const Target& t, CommandVerb verb, const std::string& name, const std::string& argument,
                double timeout_s) {
  catch_signals();
  const char* cmd = verb == CommandVerb::kDown ? "down" : verb == CommandVerb::kStop ? "stop"
                    : verb == CommandVerb::kStart ? "start" : "swap";
  const int domain = resolve_domain(t, cmd);
  // Down: the supervisor leaves once the graph is; this client then
  // removes the shared-memory files both held at the end (below).
  const auto supervisor = verb == CommandVerb::kDown ? live_supervisor(launcher::run_dir_for(domain)) : std::nullopt;
  std::optional<Client> client_holder(std::in_place, domain);
  Client& client = *client_holder;
  client.supervisor_present(std::chrono::seconds(3));
  client.gather(std::chrono::milliseconds(100));  // the history, so it is not taken for replies
  const std::uint32_t serial = client.send(verb, name, argument);
  std::set<EventKind> final_kinds = {EventKind::kCommandRefused};
  std::function<bool(const msg::GraphEvent&)> also;
  switch (verb) {
    case CommandVerb::kDown:
      final_kinds.insert(EventKind::kGraphDown);
      also = [](const msg::GraphEvent& e) {
        const auto k = static_cast<EventKind>(e.kind());
        return k == EventKind::kStopped || k == EventKind::kGraphDown;
      };
      break;
    case CommandVerb::kStop:
      final_kinds.insert(EventKind::kStopped);
      also = [name](const msg::GraphEvent& e) {
        return static_cast<EventKind>(e.kind()) == EventKind::kStopped && text_of(e.subject()) == name;
      };
      break;
    case CommandVerb::kStart:
      final_kinds.insert(EventKind::kActive);
      also = [](const msg::GraphEvent& e) { return static_cast<EventKind>(e.kind()) == EventKind::kActive; };
      break;
    case CommandVerb::kSwap:
      final_kinds.insert(EventKind::kSwapDone);
      final_kinds.insert(EventKind::kSwapAborted);
      break;
  }
  const auto got = client.await(serial, final_kinds,
                                std::chrono::milliseconds(static_cast<long>(timeout_s * 1000)), true, also);
  if (!got) {
    std::fprintf(stderr, "skinwbc %s: no answer within %.0f s (the supervisor's log: %s/supervisor.log)\n", cmd,
                 timeout_s, launcher::run_dir_for(domain).c_str());
    return 1;
  }
  const auto k = static_cast<EventKind>(got->kind());
  if (k == EventKind::kCommandRefused || k == EventKind::kSwapAborted) {
    std::fprintf(stderr, "skinwbc %s: %s\n", cmd, text_of(got->text()).c_str());
    return 1;
  }
  if (verb == CommandVerb::kDown) {
    client_holder.reset();
    if (supervisor && !wait_exit(supervisor->first, std::chrono::seconds(10))) {
      std::fprintf(stderr, "skinwbc down: the graph is down, but its supervisor (pid %d) is still running\n",
                   static_cast<int>(supervisor->first));
      return 1;
    }
    launcher::clean_stale_shm();
  }
  return 0;
}

}  // namespace

void add_deploy_commands(CLI::App& app, int& rc) {
  auto guard = [&rc](const char* cmd, const std::function<int()>& f) {
    try {
      rc = f();
    } catch (const runtime::ConfigError& e) {
      std::fprintf(stderr, "skinwbc %s: %s\n", cmd, e.what());
      rc = 2;
    } catch (const std::invalid_argument& e) {
      std::fprintf(stderr, "skinwbc %s: %s\n", cmd, e.what());
      rc = 2;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "skinwbc %s: %s\n", cmd, e.what());
      rc = 1;
    }
  };
  auto add_target = [](CLI::App* sub, Target& t) {
    sub->add_option("--domain", t.domain, "DDS domain of the graph (default: the one running graph)")
        ->check(CLI::Range(0, 232));
    sub->add_option("--graph", t.graph, "the graph file, for its domain and component list");
  };

  // up / supervise
  auto up_opts = std::make_shared<UpOptions>();
  for (const char* name : {"up", "supervise"}) {
    const bool is_up = std::string(name) == "up";
    auto* sub = app.add_subcommand(
        name, is_up ? "Check a graph file, start its components in dependency order, wait until every one "
                      "is active and print the status table. The graph then runs under a background "
                      "supervisor (restart policies, swaps) until `skinwbc down`; with --foreground it runs "
                      "in this terminal until Ctrl-C, --timeout or (--until-finished) the sim's end, then "
                      "goes down and prints the final table.\n"
                      "  skinwbc up deploy/humanoid_stand.xml\n"
                      "  skinwbc up deploy/arm_pd_id.xml --foreground --until-finished"
                    : "Run a graph's supervisor in this process until it is brought down (what `up` starts "
                      "in the background).");
    sub->add_option("graph", up_opts->graph, "the graph file (deploy/*.xml)")->required()->check(CLI::ExistingFile);
    sub->add_option("--domain", up_opts->domain, "DDS domain id (default: the graph's)")->check(CLI::Range(0, 232));
    sub->add_option("--dds-profile", up_opts->profile, "Fast DDS XML profile (default: the shipped one)");
    sub->add_option("--start-timeout", up_opts->start_timeout_s, "seconds allowed to come up")
        ->check(CLI::PositiveNumber);
    sub->add_option("--transport", up_opts->transport,
                    "DDS transport of every component: udp (the default: UDP on 127.0.0.1 only) or shm "
                    "(shared memory beside it; not kill-safe: a killed component can stall its peers 1-2 s, "
                    "docs/SUPERVISION.md)")
        ->check(CLI::IsMember({"shm", "udp"}));
    if (is_up) {
      sub->add_flag("--foreground", up_opts->foreground, "supervise in this terminal instead of the background");
      sub->add_flag("--until-finished", up_opts->until_finished,
                    "with --foreground: go down when the sim reaches its duration");
      sub->add_option("--timeout", up_opts->timeout_s, "with --foreground: go down after this many seconds")
          ->check(CLI::NonNegativeNumber);
      sub->add_option("--events", up_opts->n_events, "events shown in the final table");
      sub->callback([=, &rc] { guard("up", [&] { return run_up(*up_opts); }); });
    } else {
      sub->group("");  // internal
      sub->callback([=, &rc] { guard("supervise", [&] { return supervise(*up_opts, false); }); });
    }
  }

  // status
  {
    auto t = std::make_shared<Target>();
    auto n = std::make_shared<std::size_t>(15);
    auto watch = std::make_shared<double>(0.0);
    auto* sub = app.add_subcommand(
        "status",
        "Show a running graph: per component its pid, lifecycle state, swap role, cycle and sim time, missed "
        "and late cycles, rejected inputs, restarts, compute and latency p99, flags (damping, degraded); then "
        "the newest events (starts, deaths, restarts, degradations, swaps).\n  skinwbc status --events 30");
    add_target(sub, *t);
    sub->add_option("--events", *n, "how many of the newest events to show");
    sub->add_option("--watch", *watch, "refresh every this many seconds until Ctrl-C")->check(CLI::NonNegativeNumber);
    sub->callback([=, &rc] { guard("status", [&] { return run_status(*t, *n, *watch); }); });
  }

  // down / stop / start
  {
    auto t = std::make_shared<Target>();
    auto timeout = std::make_shared<double>(60.0);
    auto* sub = app.add_subcommand(
        "down", "Ordered clean shutdown of the running graph: components stopped in reverse start order "
                "(controllers first, the sim last), each waited for, shared memory cleaned.");
    add_target(sub, *t);
    sub->add_option("--timeout", *timeout, "seconds to wait for the graph to be down");
    sub->callback([=, &rc] { guard("down", [&] { return run_request(*t, CommandVerb::kDown, "", "", *timeout); }); });
  }
  for (const char* name : {"stop", "start"}) {
    auto t = std::make_shared<Target>();
    auto component = std::make_shared<std::string>();
    const bool stop = std::string(name) == "stop";
    auto* sub = app.add_subcommand(
        name, stop ? "Stop one component of the running graph (it is not restarted; its consumers degrade as "
                     "docs/SUPERVISION.md describes).\n  skinwbc stop expert0"
                   : "Start a stopped component of the running graph again.\n  skinwbc start expert0");
    sub->add_option("component", *component, "component name")->required();
    add_target(sub, *t);
    const CommandVerb verb = stop ? CommandVerb::kStop : CommandVerb::kStart;
    sub->callback([=, &rc] { guard(name, [&] { return run_request(*t, verb, *component, "", 30.0); }); });
  }

  // swap
  {
    auto t = std::make_shared<Target>();
    auto req = std::make_shared<launcher::SwapRequest>();
    auto sets = std::make_shared<std::vector<std::string>>();
    auto timeout = std::make_shared<double>(120.0);
    auto* sub = app.add_subcommand(
        "swap",
        "Replace a component live, without a missed cycle: the replacement (the component with parameters "
        "changed by --set, or the <component> element of --with FILE) starts in shadow mode on the live "
        "inputs, is compared with the incumbent for --warmup cycles, takes over at a cycle boundary, and "
        "the incumbent stops. Only components with a `slot` in the graph can be swapped.\n"
        "  skinwbc swap balance --set design=lqr\n"
        "  skinwbc swap id_model --set model=gp --set model_file=id_model.gp --set mass_scale=1\n"
        "  skinwbc swap expert0 --set model=retrained.gp --tolerance 2.0\n"
        "  skinwbc swap gating --set mode=svm --set model=gating.svm --unset on_threshold ...");
    sub->add_option("component", req->target, "the component to replace")->required();
    sub->add_option("--set", *sets, "NAME=VALUE: a parameter of the replacement (repeatable)");
    sub->add_option("--unset", req->unset, "NAME: a parameter the replacement must not get (repeatable)");
    sub->add_option("--blend", req->blend,
                    "cycles over which the offset between the two outputs fades out after the takeover "
                    "(bumpless transfer; 0: none)");
    sub->add_option("--with", req->with, "a file holding the replacement's <component> element")
        ->check(CLI::ExistingFile);
    sub->add_option("--warmup", req->warmup, "cycles compared in shadow before the takeover (200)");
    sub->add_option("--tolerance", req->tolerance,
                    "abandon the swap if the shadow's output differs from the incumbent's by more "
                    "(N m for torques, m for a COP, experts for an activation)");
    sub->add_option("--margin", req->margin_s, "seconds of loop cycles between the order and the takeover (0.2)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--timeout", *timeout, "seconds to wait for the outcome");
    add_target(sub, *t);
    sub->callback([=, &rc] {
      guard("swap", [&] {
        launcher::SwapRequest r = *req;
        for (const auto& s : *sets) {
          const auto eq = s.find('=');
          if (eq == std::string::npos || eq == 0) {
            throw std::invalid_argument("--set '" + s + "': expected NAME=VALUE");
          }
          r.set.emplace_back(s.substr(0, eq), s.substr(eq + 1));
        }
        if (!r.with.empty()) r.with = fs::absolute(r.with).string();
        return run_request(*t, CommandVerb::kSwap, r.target, r.encode(), *timeout);
      });
    });
  }
}

}  // namespace skinwbc::cli
