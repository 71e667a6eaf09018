#include "components/launcher/graph_runner.h"

#include <fastdds/dds/core/condition/WaitSet.hpp>

#include <signal.h>
#include <time.h>

#include <algorithm>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <thread>

#include "components/launcher/graph_check.h"
#include "components/runtime/msg_text.h"
#include "components/runtime/types.h"

namespace skinwbc::launcher {

using runtime::LifecycleState;
using runtime::RestartPolicy;

std::string status_name(const skinwbc::msg::ComponentStatus& s) {
  const auto& n = s.name();
  const auto end = std::find(n.begin(), n.end(), 0);
  return std::string(n.begin(), end);
}

namespace {
std::string absolute(const std::string& path) {
  char buf[PATH_MAX];
  if (realpath(path.c_str(), buf) != nullptr) return buf;
  return path;
}

bool is_sim_executable(const std::string& exe) { return runtime::executable_name(exe) == "skinwbc_sim"; }

}  // namespace

void to_message(const Event& e, std::uint32_t serial, skinwbc::msg::GraphEvent& out) {
  out.cycle(e.cycle);
  out.sim_time(e.sim_time);
  out.stamp_ns(e.realtime_ns);
  out.serial(serial);
  out.kind(static_cast<std::uint32_t>(e.kind));
  out.pid(static_cast<std::int32_t>(e.pid));
  out.detail(static_cast<std::int32_t>(e.detail));
  out.reply_to(0);
  runtime::set_text(out.subject(), e.component);
  runtime::set_text(out.text(), e.text);
}

namespace {

/// The CPUs of a component's `cpus` parameter (runtime::parse_cpu_list);
/// empty for "any", none given, or anything the node itself will reject.
std::vector<int> cpus_of(const runtime::ComponentSpec& spec) {
  for (const auto& p : spec.params) {
    if (p.name == "cpus") return runtime::parse_cpu_list(p.value).value_or(std::vector<int>{});
  }
  return {};
}

}  // namespace

GraphRunner::Member GraphRunner::make_member(const runtime::ComponentSpec& spec,
                                             const std::string& graph_abs) const {
  Member m;
  m.name = spec.name;
  m.policy = spec.restart;
  m.max_restarts = spec.max_restarts;
  m.is_sim = is_sim_executable(spec.executable);
  m.spec.name = spec.name;
  m.spec.executable = spec.executable;
  m.spec.args = {"--graph", graph_abs, "--name", spec.name, "--domain", std::to_string(domain_)};
  m.spec.cpus = cpus_of(spec);
  // Appended: a restarted instance writes after its predecessor's last words.
  if (!options_.log_dir.empty()) m.spec.output_file = options_.log_dir + "/" + spec.name + ".log";
  if (!options_.profile_path.empty()) {
    m.spec.args.push_back("--dds-profile");
    m.spec.args.push_back(options_.profile_path);
  }
  return m;
}

GraphRunner::GraphRunner(RunnerOptions options)
    : options_(std::move(options)),
      graph_(runtime::load_graph(options_.graph_path)),
      domain_(options_.domain >= 0 ? options_.domain : graph_.domain),
      progress_(options_.deadline_cycles) {
  if (options_.edit_spec) options_.edit_spec(graph_);
  check_graph(graph_);
  runtime::use_graph_qos(graph_);  // before anything starts (graph_check.h)
  for (const auto& c : graph_.components) {
    if (options_.only.empty() ||
        std::find(options_.only.begin(), options_.only.end(), c.name) != options_.only.end()) {
      names_.push_back(c.name);
    }
  }
  const std::string graph_abs = absolute(options_.graph_path);
  for (const auto& name : names_) members_.push_back(make_member(graph_.component(name), graph_abs));
  // Fast DDS shared-memory files no live process holds, left by an earlier
  // run over shared memory (`--transport shm`): a participant that took
  // such a port over (Fast DDS 2.9.1 gives the lowest free id, so the same
  // port numbers come back on the same domain) could never receive on it,
  // and the graph hung at cycle 0 (4 of 4 runs of the humanoid kill test
  // over shared memory, with an earlier run's port files left;
  // docs/SUPERVISION.md). Gone before this graph's first participant, ours.
  clean_stale_shm();
  participant_ = std::make_unique<runtime::Participant>(
      "launcher", domain_,
      options_.profile_path.empty() ? runtime::default_profile_path() : options_.profile_path,
      options_.participant_listener);
  status_reader_ = std::make_unique<runtime::Reader<skinwbc::msg::ComponentStatus>>(
      *participant_, "status", runtime::qos::kStatus);
}

GraphRunner::~GraphRunner() {
  // The callback's owner may be gone already; the final stops are logged only.
  options_.on_event = nullptr;
  stop();
}

GraphRunner::Member* GraphRunner::member(const std::string& name) {
  for (auto& m : members_) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

const GraphRunner::Member* GraphRunner::member(const std::string& name) const {
  for (const auto& m : members_) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

void GraphRunner::emit(EventKind kind, const std::string& component, pid_t pid, long detail,
                       const std::string& text) {
  Event e;
  e.kind = kind;
  e.component = component;
  e.pid = pid;
  e.detail = detail;
  e.text = text;
  e.steady = std::chrono::steady_clock::now();
  e.realtime_ns = runtime::realtime_ns();
  e.cycle = progress_.sim_cycle();
  e.sim_time = sim_time_;
  events_.push_back(e);
  if (options_.on_event) options_.on_event(events_.back());
}

void GraphRunner::spawn(Member& m) {
  // A restarted instance says which it is: its slot outputs then outweigh
  // its dead predecessor's (runtime/node.h).
  ProcessSpec spec = m.spec;
  if (m.spawns > 0) {
    spec.args.push_back("--instance");
    spec.args.push_back(std::to_string(m.spawns));
  }
  m.pid = processes_.start(spec);
  ++m.spawns;
  m.running = true;
  m.stop_asked = false;
  m.active_seen = false;
  ProgressWatch::reset(m.progress);
  statuses_.erase(m.name);  // the previous instance's is no news of this one
}

void GraphRunner::start() {
  for (auto& m : members_) {
    if (m.running) continue;
    try {
      spawn(m);
    } catch (const std::exception& e) {
      throw LaunchError(graph_.file + ":" + std::to_string(graph_.component(m.name).line) +
                        ": component '" + m.name + "': " + e.what());
    }
    emit(EventKind::kStarted, m.name, m.pid, 0, m.spec.executable);
  }
}

void GraphRunner::on_exit(const ProcessExit& e) {
  exits_.push_back(e);
  Member* m = member(e.name);
  if (m == nullptr || m->pid != e.pid) return;  // an instance already replaced
  m->running = false;
  if (e.expected || m->stop_asked) {
    emit(EventKind::kStopped, m->name, e.pid, e.signal != 0 ? -e.signal : e.exit_code, e.describe());
    return;
  }
  unexpected_.push_back(e);
  const long detail = e.signal != 0 ? -e.signal : e.exit_code;
  emit(EventKind::kDied, m->name, e.pid, detail, e.describe());
  const bool failure = e.signal != 0 || e.exit_code != 0;
  const bool wanted = m->policy == RestartPolicy::kAlways ||
                      (m->policy == RestartPolicy::kOnFailure && failure);
  if (!wanted) {
    fatal_.push_back(e);
    return;
  }
  if (m->restarts >= m->max_restarts) {
    fatal_.push_back(e);
    emit(EventKind::kGaveUp, m->name, e.pid, m->restarts,
         "restart=" + std::string(runtime::to_string(m->policy)) + ": " + std::to_string(m->restarts) +
             " restarts made, max_restarts " + std::to_string(m->max_restarts));
    return;
  }
  try {
    spawn(*m);
  } catch (const std::exception& ex) {
    fatal_.push_back(e);
    emit(EventKind::kGaveUp, m->name, e.pid, m->restarts, std::string("cannot restart: ") + ex.what());
    return;
  }
  ++m->restarts;
  emit(EventKind::kRestarted, m->name, m->pid, m->restarts,
       "restart " + std::to_string(m->restarts) + " of " + std::to_string(m->max_restarts) +
           " (restart=" + runtime::to_string(m->policy) + ")");
}

void GraphRunner::poll() {
  while (status_reader_->take(scratch_)) {
    const std::string name = status_name(scratch_);
    Member* m = member(name);
    if (m != nullptr && scratch_.pid() != 0 && scratch_.pid() != m->pid) continue;  // a dead instance's
    statuses_[name] = scratch_;
    if (m == nullptr) continue;
    const auto state = static_cast<LifecycleState>(scratch_.state());
    if (m->is_sim) {
      progress_.sim(scratch_.cycle(), state == LifecycleState::kFinished);
      sim_time_ = scratch_.sim_time();
    }
    if (!m->active_seen && (state == LifecycleState::kActive || state == LifecycleState::kFinished)) {
      m->active_seen = true;
      progress_.activated(m->progress);
      emit(EventKind::kActive, m->name, m->pid, m->restarts, "");
    }
    // A consumer's own report that it runs without an input (PeerHealth).
    const bool degraded = (scratch_.flags() & runtime::status_flags::kDegraded) != 0;
    if (degraded != m->degraded) {
      m->degraded = degraded;
      emit(degraded ? EventKind::kDegraded : EventKind::kRecovered, m->name, m->pid, 0,
           degraded ? "serving without an input (status flag degraded)" : "all inputs back");
    }
    if (m->active_seen && scratch_.cycles() > 0 && progress_.report(m->progress, scratch_.cycle())) {
      emit(EventKind::kRecovered, m->name, m->pid, 0, "its cycle advances again");
    }
  }
  for (auto& e : processes_.reap()) on_exit(e);
  check_deadlines();
}

void GraphRunner::check_deadlines() {
  for (auto& m : members_) {
    if (m.is_sim || !m.running || !m.active_seen || !progress_.fell_behind(m.progress)) continue;
    const std::uint64_t sim = progress_.sim_cycle();
    emit(EventKind::kDeadlineMissed, m.name, m.pid, static_cast<long>(sim - m.progress.cycle),
         "cycle " + std::to_string(m.progress.cycle) + " while the sim is at " + std::to_string(sim));
  }
}

pid_t GraphRunner::pid(const std::string& name) const {
  const Member* m = member(name);
  return m == nullptr ? 0 : m->pid;
}

int GraphRunner::restarts(const std::string& name) const {
  const Member* m = member(name);
  return m == nullptr ? 0 : m->restarts;
}

bool GraphRunner::running(const std::string& name) const {
  const Member* m = member(name);
  return m != nullptr && m->running;
}

void GraphRunner::stop_component(const std::string& name) {
  Member* m = member(name);
  if (m == nullptr || !m->running) return;
  m->stop_asked = true;
  processes_.signal(name, SIGTERM);
}

void GraphRunner::start_component(const std::string& name) {
  Member* m = member(name);
  if (m == nullptr) throw LaunchError("no component '" + name + "' in graph '" + graph_.name + "'");
  if (m->running) return;
  m->restarts = 0;
  spawn(*m);
  emit(EventKind::kStarted, m->name, m->pid, 0, m->spec.executable);
}

void GraphRunner::add_component(const std::string& graph_file, const std::string& name) {
  if (member(name) != nullptr) throw LaunchError("component '" + name + "' is already in the graph");
  const runtime::GraphSpec other = runtime::load_graph(graph_file);
  const runtime::ComponentSpec& spec = other.component(name);
  members_.push_back(make_member(spec, absolute(graph_file)));
  names_.push_back(name);
  graph_.components.push_back(spec);
}

const skinwbc::msg::ComponentStatus* GraphRunner::status(const std::string& name) const {
  auto it = statuses_.find(name);
  return it == statuses_.end() ? nullptr : &it->second;
}

bool GraphRunner::wait_until(const std::function<bool(const StatusMap&)>& done,
                             std::chrono::milliseconds timeout, std::string* why,
                             const std::function<bool()>& keep_waiting) {
  namespace dds = eprosima::fastdds::dds;
  dds::WaitSet ws;
  ws.attach_condition(status_reader_->data_condition());
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    poll();
    if (!fatal_.empty()) {
      if (why) {
        *why = "";
        for (const auto& e : fatal_) *why += (why->empty() ? "" : "; ") + e.describe();
      }
      return false;
    }
    if (done(statuses_)) return true;
    if (!keep_waiting()) {
      if (why) *why = "interrupted";
      return false;
    }
    if (std::chrono::steady_clock::now() > deadline) {
      if (why) *why = "timed out after " + std::to_string(timeout.count()) + " ms";
      return false;
    }
    dds::ConditionSeq active;
    // Wake on new status, or every 20 ms to notice exits.
    ws.wait(active, eprosima::fastrtps::Duration_t(0, 20'000'000));
  }
}

void GraphRunner::wait_active(std::chrono::milliseconds timeout) {
  std::string why;
  const bool ok = wait_until(
      [this](const StatusMap& st) {
        for (const auto& n : names_) {
          auto it = st.find(n);
          if (it == st.end()) return false;
          const auto s = static_cast<LifecycleState>(it->second.state());
          if (s != LifecycleState::kActive && s != LifecycleState::kFinished) return false;
        }
        return true;
      },
      timeout, &why);
  if (!ok) {
    std::string pending;
    for (const auto& n : names_) {
      auto it = statuses_.find(n);
      const std::string st =
          it == statuses_.end() ? "no status"
                                : runtime::to_string(static_cast<LifecycleState>(it->second.state()));
      pending += (pending.empty() ? "" : ", ") + n + ": " + st;
    }
    throw LaunchError("graph '" + graph_.name + "' did not come up: " + why + " [" + pending + "]");
  }
}

std::vector<ProcessExit> GraphRunner::stop(std::chrono::milliseconds grace) {
  for (auto& m : members_) {
    if (m.running) m.stop_asked = true;
  }
  for (auto& e : processes_.stop_all(grace)) on_exit(e);
  clean_stale_shm();
  return exits_;
}

}  // namespace skinwbc::launcher
