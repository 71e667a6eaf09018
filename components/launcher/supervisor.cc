#include "components/launcher/supervisor.h"

#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>
#include <tinyxml2.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <thread>

#include "components/launcher/graph_check.h"
#include "components/launcher/graph_edit.h"
#include "components/runtime/swap.h"
#include "components/runtime/clock.h"
#include "components/runtime/cycle_buffer.h"
#include "components/runtime/msg_text.h"
#include "components/runtime/types.h"

namespace skinwbc::launcher {

namespace fs = std::filesystem;
using runtime::LifecycleState;
using Steady = std::chrono::steady_clock;

using runtime::set_text;
using runtime::text_of;

namespace {

std::string fmt(double v, int prec = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", prec, v);
  return buf;
}

bool is_sim(const runtime::ComponentSpec& c) { return runtime::executable_name(c.executable) == "skinwbc_sim"; }

}  // namespace

std::string run_dir_for(int domain) {
  const char* base = std::getenv("SKINWBC_RUN_DIR");
  return std::string(base && *base ? base : "/tmp/skinwbc") + "/domain-" + std::to_string(domain);
}

// -- swap requests ------------------------------------------------------------

std::string SwapRequest::encode() const {
  std::ostringstream os;
  os << "warmup=" << warmup << ";tolerance=" << tolerance << ";margin=" << margin_s << ";blend=" << blend;
  if (!with.empty()) os << ";with=" << with;
  for (const auto& [k, v] : set) os << ";set:" << k << "=" << v;
  for (const auto& k : unset) os << ";unset=" << k;
  return os.str();
}

SwapRequest SwapRequest::decode(const std::string& target, const std::string& argument) {
  SwapRequest r;
  r.target = target;
  std::size_t start = 0;
  while (start < argument.size()) {
    std::size_t end = argument.find(';', start);
    if (end == std::string::npos) end = argument.size();
    const std::string item = argument.substr(start, end - start);
    start = end + 1;
    if (item.empty()) continue;
    const auto eq = item.find('=');
    if (eq == std::string::npos) throw std::invalid_argument("swap argument '" + item + "': expected key=value");
    const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
    if (key == "warmup") {
      r.warmup = std::stoull(value);
    } else if (key == "tolerance") {
      r.tolerance = std::stod(value);
    } else if (key == "margin") {
      r.margin_s = std::stod(value);
    } else if (key == "blend") {
      r.blend = std::stoull(value);
    } else if (key == "unset") {
      r.unset.push_back(value);
    } else if (key == "with") {
      r.with = value;
    } else if (key.rfind("set:", 0) == 0) {
      r.set.emplace_back(key.substr(4), value);
    } else {
      throw std::invalid_argument("swap argument '" + key + "': unknown (expected warmup, tolerance, margin, blend, with, set:NAME, unset)");
    }
  }
  return r;
}

// -- the supervisor -----------------------------------------------------------

Supervisor::Supervisor(SupervisorOptions options) : options_(std::move(options)) {
  const runtime::GraphSpec spec = runtime::load_graph(options_.graph_path);
  const int domain = options_.domain >= 0 ? options_.domain : spec.domain;
  run_dir_ = options_.run_dir.empty() ? run_dir_for(domain) : options_.run_dir;
  fs::create_directories(run_dir_ + "/log");
  RunnerOptions ro;
  ro.graph_path = options_.graph_path;
  ro.domain = domain;
  ro.profile_path = options_.profile_path;
  ro.log_dir = run_dir_ + "/log";
  ro.edit_spec = options_.edit_spec;
  ro.on_event = [this](const Event& e) { publish(e); };
  runner_ = std::make_unique<GraphRunner>(ro);  // checks the graph: nothing runs on a fault
  auto& p = runner_->participant();
  events_out_ = std::make_unique<runtime::Writer<msg::GraphEvent>>(p, kEventsTopic, runtime::qos::kEvents);
  commands_in_ = std::make_unique<runtime::Reader<msg::GraphCommand>>(p, kCommandTopic, runtime::qos::kEvents);
  swap_out_ = std::make_unique<runtime::Writer<msg::SwapCommand>>(p, kSwapTopic, runtime::qos::kEvents);
  for (const auto& name : start_order(runner_->graph())) {
    const auto& names = runner_->components();
    if (std::find(names.begin(), names.end(), name) != names.end()) order_.push_back(name);
  }
  started_realtime_ns_ = runtime::realtime_ns();
}

Supervisor::~Supervisor() {
  if (!down_) down("supervisor ending");
}

void Supervisor::publish(const Event& e) {
  if (!events_out_) return;
  msg::GraphEvent m{};
  to_message(e, ++serial_, m);
  m.reply_to(reply_to_);
  events_out_->write(m);
  std::fprintf(stderr, "[%s] %-16s %-14s %s\n", runner_ ? runner_->graph().name.c_str() : "",
               to_string(e.kind), e.component.c_str(), e.text.c_str());
}

void Supervisor::up() {
  runner_->emit(EventKind::kGraphStarting, "", getpid(), runner_->domain(),
                "graph '" + runner_->graph().name + "' from " + runner_->graph().file + " on domain " +
                    std::to_string(runner_->domain()));
  try {
    for (const auto& name : order_) runner_->start_component(name);
    runner_->wait_active(std::chrono::milliseconds(static_cast<long>(options_.start_timeout_s * 1000)));
  } catch (const std::exception& e) {
    down(std::string("bring-up failed: ") + e.what());
    throw LaunchError(e.what());
  }
  runner_->emit(EventKind::kGraphUp, "", getpid(), static_cast<long>(order_.size()),
                std::to_string(order_.size()) + " components active");
}

bool Supervisor::sim_finished() const {
  for (const auto& [name, s] : runner_->statuses()) {
    if (static_cast<LifecycleState>(s.state()) == LifecycleState::kFinished) {
      for (const auto& c : runner_->graph().components) {
        if (c.name == name && is_sim(c)) return true;
      }
    }
  }
  return false;
}

std::uint64_t Supervisor::loop_cycle() const {
  std::uint64_t c = 0;
  for (const auto& [name, s] : runner_->statuses()) c = std::max<std::uint64_t>(c, s.cycle());
  return c;
}

double Supervisor::loop_rate_hz() const {
  if (progress_.size() < 2) return 0.0;
  const auto& a = progress_.front();
  const auto& b = progress_.back();
  const double dt = std::chrono::duration<double>(b.first - a.first).count();
  return dt > 0.05 && b.second > a.second ? static_cast<double>(b.second - a.second) / dt : 0.0;
}

bool Supervisor::step(std::chrono::milliseconds wait) {
  if (down_) return false;
  runner_->poll();
  const auto now = Steady::now();
  progress_.emplace_back(now, loop_cycle());
  while (progress_.size() > 2 && now - progress_.front().first > std::chrono::seconds(2)) {
    progress_.pop_front();
  }
  if (const msg::ComponentStatus* s = local_realtime_sim(); s != nullptr && s->cycle() > 0) {
    tick_phase_.add(s->stamp_ns(), s->cycle(), runtime::period_of_state(s->cycle(), s->sim_time()));
  }
  handle_commands();
  if (swap_) advance_swap();
  if (!down_ && wait.count() > 0) std::this_thread::sleep_for(wait);
  return !down_;
}

void Supervisor::handle_commands() {
  while (!down_ && commands_in_->take(command_)) {
    if (command_.stamp_ns() < started_realtime_ns_) continue;  // meant for an earlier graph
    reply_to_ = command_.serial();
    const std::string target = text_of(command_.target());
    const std::string arg = text_of(command_.argument());
    const auto verb = static_cast<CommandVerb>(command_.verb());
    const auto& names = runner_->components();
    const bool known = std::find(names.begin(), names.end(), target) != names.end();
    try {
      switch (verb) {
        case CommandVerb::kDown:
          down("requested by `skinwbc down`");
          break;
        case CommandVerb::kStop:
          if (!known) throw std::invalid_argument("no component '" + target + "'");
          runner_->stop_component(target);
          break;
        case CommandVerb::kStart:
          if (!known) throw std::invalid_argument("no component '" + target + "'");
          runner_->start_component(target);
          break;
        case CommandVerb::kSwap:
          begin_swap(SwapRequest::decode(target, arg), command_.serial());
          break;
        default:
          throw std::invalid_argument("unknown command verb " + std::to_string(command_.verb()));
      }
    } catch (const std::exception& e) {
      runner_->emit(EventKind::kCommandRefused, target, 0, static_cast<long>(command_.verb()), e.what());
    }
    reply_to_ = 0;
  }
}

void Supervisor::down(const std::string& why, std::chrono::milliseconds grace) {
  if (down_) return;
  down_ = true;
  if (swap_) finish_swap(false, "graph going down");
  // Reverse start order: the controllers first (the sim's watchdog then
  // holds the robot), the robot's process last.
  std::vector<std::string> rev = order_;
  std::reverse(rev.begin(), rev.end());
  for (const auto& name : rev) {
    if (!runner_->running(name)) continue;
    runner_->stop_component(name);
    const auto until = Steady::now() + grace;
    while (runner_->running(name) && Steady::now() < until) {
      runner_->poll();
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (runner_->running(name)) runner_->processes().signal(name, SIGKILL);
  }
  runner_->stop(grace);
  runner_->poll();
  runner_->emit(EventKind::kGraphDown, "", getpid(), 0, why);
  if (events_out_) events_out_->flush(std::chrono::milliseconds(500));
}

// -- live swap ----------------------------------------------------------------

std::string Supervisor::write_swap_graph(const SwapRequest& req, const std::string& replacement,
                                         int strength) {
  // The file that defines the target: the graph's own, or that of the swap
  // that brought it in. Its element is copied, so the replacement gets the
  // target's wiring, slot and parameters exactly as written.
  const auto it = graph_of_.find(req.target);
  const std::string source = it != graph_of_.end() ? it->second : runner_->graph().file;
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(source.c_str()) != tinyxml2::XML_SUCCESS) {
    throw std::runtime_error("cannot re-read " + source + ": " + doc.ErrorStr());
  }
  tinyxml2::XMLElement* root = doc.RootElement();
  tinyxml2::XMLElement* incumbent = find_component(root, req.target);
  if (incumbent == nullptr) throw std::logic_error(source + " has no component '" + req.target + "'");
  tinyxml2::XMLElement* repl = incumbent->DeepClone(&doc)->ToElement();
  if (!req.with.empty()) {
    // The replacement's element from a file: its executable and parameters;
    // the slot, wiring and strength stay the slot's.
    tinyxml2::XMLDocument frag;
    if (frag.LoadFile(req.with.c_str()) != tinyxml2::XML_SUCCESS) {
      throw std::invalid_argument(req.with + ": " + (frag.ErrorStr() ? frag.ErrorStr() : "cannot read"));
    }
    const auto* fc = frag.RootElement();
    if (fc == nullptr || std::string(fc->Name()) != "component") {
      throw std::invalid_argument(req.with + ":" + std::to_string(fc ? fc->GetLineNum() : 1) +
                                  ": expected a <component> element");
    }
    if (const char* exe = fc->Attribute("executable")) repl->SetAttribute("executable", exe);
    for (auto* p = repl->FirstChildElement("param"); p;) {
      auto* next = p->NextSiblingElement("param");
      repl->DeleteChild(p);
      p = next;
    }
    for (auto* p = fc->FirstChildElement("param"); p; p = p->NextSiblingElement("param")) {
      repl->InsertEndChild(p->DeepClone(&doc));
    }
  }
  repl->SetAttribute("name", replacement.c_str());
  repl->SetAttribute("strength", strength);
  for (const auto& name : req.unset) {
    if (find_param(repl, name) == nullptr) {
      throw std::invalid_argument("--unset " + name + ": '" + req.target + "' has no such parameter");
    }
    remove_param(repl, name);
  }
  for (const auto& [k, v] : req.set) set_param(repl, k, v);
  set_param(repl, runtime::kSwapShadowParam, "true");
  set_param(repl, runtime::kSwapBlendParam, std::to_string(req.blend));
  root->InsertEndChild(repl);
  // The copy lives in the run directory: files named relative to the
  // graph's folder (a config file, a motion file) are anchored there.
  anchor_relative_paths(root, fs::path(runner_->graph().file).parent_path().string());
  const std::string path = run_dir_ + "/swap-" + std::to_string(swap_count_) + "-" + replacement + ".xml";
  if (doc.SaveFile(path.c_str()) != tinyxml2::XML_SUCCESS) {
    throw std::runtime_error("cannot write " + path);
  }
  return path;
}

void Supervisor::begin_swap(const SwapRequest& req, std::uint32_t reply_to) {
  const auto saved = reply_to_;
  reply_to_ = reply_to;
  try {
    if (swap_) throw std::invalid_argument("a swap of '" + swap_->req.target + "' is in progress");
    const auto& names = runner_->components();
    if (std::find(names.begin(), names.end(), req.target) == names.end() || !runner_->running(req.target)) {
      throw std::invalid_argument("no running component '" + req.target + "'");
    }
    // A copy: add_component() below grows the graph's component list.
    const runtime::ComponentSpec spec = runner_->graph().component(req.target);
    if (spec.slot.empty()) {
      throw std::invalid_argument("component '" + req.target + "' (" + runner_->graph().file + ":" +
                                  std::to_string(spec.line) +
                                  ") has no slot: only a slotted component can be swapped live");
    }
    int strongest = 0;
    for (const auto& c : runner_->graph().components) {
      if (c.slot == spec.slot) strongest = std::max(strongest, c.strength);
    }
    ++swap_count_;
    // X, X~1, X~2 ...: the base name, then the swap's number.
    const std::string base = req.target.substr(0, req.target.find('~'));
    std::string replacement = base + "~" + std::to_string(swap_count_);
    if (replacement.size() >= msg::kNameLength) {
      throw std::invalid_argument("replacement name '" + replacement + "' longer than " +
                                  std::to_string(msg::kNameLength - 1) + " characters");
    }
    SwapState st;
    st.req = req;
    st.reply_to = reply_to;
    st.replacement = replacement;
    st.graph_file = write_swap_graph(req, replacement, strongest + 10);
    st.begun = Steady::now();
    st.phase_since = st.begun;
    runner_->add_component(st.graph_file, replacement);
    swap_ = st;
    const std::optional<double> waited_ms = wait_for_quiet_instant();
    runner_->start_component(replacement);
    runner_->emit(EventKind::kSwapShadow, replacement, runner_->pid(replacement), 0,
                  "shadowing '" + req.target + "' (slot " + spec.slot + ", strength " +
                      std::to_string(strongest + 10) + ") from " + st.graph_file +
                      (waited_ms ? "; started " + fmt(*waited_ms) + " ms later, after the loop's chain" : ""));
  } catch (const std::exception& e) {
    runner_->emit(EventKind::kSwapAborted, req.target, 0, 0, e.what());
    SwapOutcome out;
    out.why = e.what();
    outcomes_.push_back(out);
    swap_.reset();
  }
  reply_to_ = saved;
}

const msg::ComponentStatus* Supervisor::local_realtime_sim() const {
  for (const auto& c : runner_->graph().components) {
    if (!is_sim(c) || runner_->pid(c.name) <= 0) continue;  // on this host: its stamps are on our clock
    const msg::ComponentStatus* s = runner_->status(c.name);
    if (s != nullptr && (s->flags() & runtime::status_flags::kRealTime) != 0) return s;
  }
  return nullptr;
}

std::optional<double> Supervisor::wait_for_quiet_instant() {
  // A process's exec holds its CPU for up to 1.7 ms (tick_phase.h): room
  // for that, after the sim's command latency p99, before the next state.
  constexpr std::int64_t kExecNs = 1'700'000, kLeadNs = 200'000;
  const msg::ComponentStatus* sim = local_realtime_sim();
  if (sim == nullptr) return std::nullopt;
  const auto after_ns = static_cast<std::int64_t>(sim->latency_us_p99() * 1e3);
  const std::int64_t now = runtime::monotonic_ns();
  const auto at = tick_phase_.next_quiet(now, after_ns, kExecNs, kLeadNs);
  if (!at) return std::nullopt;
  runtime::sleep_until_ns(*at);
  return static_cast<double>(*at - now) * 1e-6;
}

void Supervisor::finish_swap(bool done, const std::string& why) {
  SwapState& st = *swap_;
  const auto saved = reply_to_;
  reply_to_ = st.reply_to;
  SwapOutcome out;
  out.done = done;
  out.replacement = st.replacement;
  out.takeover_cycle = st.takeover_cycle;
  if (const auto* s = runner_->status(st.replacement)) {
    out.shadow_cycles = s->shadow_cycles();
    out.diff_max = s->shadow_diff_max();
    out.diff_rms = s->shadow_diff_rms();
  }
  out.seconds = std::chrono::duration<double>(Steady::now() - st.begun).count();
  out.why = why;
  if (done) {
    runner_->emit(EventKind::kSwapDone, st.replacement, runner_->pid(st.replacement),
                  static_cast<long>(st.takeover_cycle),
                  "'" + st.replacement + "' replaced '" + st.req.target + "' at cycle " +
                      std::to_string(st.takeover_cycle) + " after " + std::to_string(out.shadow_cycles) +
                      " shadow cycles (max difference " + fmt(out.diff_max) + ", rms " + fmt(out.diff_rms) +
                      "); " + fmt(out.seconds) + " s");
    auto it = std::find(order_.begin(), order_.end(), st.req.target);
    if (it != order_.end()) *it = st.replacement;
    graph_of_[st.replacement] = st.graph_file;
  } else {
    runner_->stop_component(st.replacement);
    runner_->emit(EventKind::kSwapAborted, st.replacement, 0, 0,
                  "swap of '" + st.req.target + "' abandoned: " + why + "; '" + st.req.target +
                      "' kept commanding");
  }
  outcomes_.push_back(out);
  reply_to_ = saved;
  swap_.reset();
}

namespace {
std::string over_tolerance(const msg::ComponentStatus& replacement, double tolerance) {
  return "in shadow its output differed from the incumbent's by up to " + fmt(replacement.shadow_diff_max()) +
         " (tolerance " + fmt(tolerance) + ")";
}
}  // namespace

void Supervisor::advance_swap() {
  SwapState& st = *swap_;
  const auto now = Steady::now();
  const double in_phase = std::chrono::duration<double>(now - st.phase_since).count();
  if (!runner_->running(st.replacement) && runner_->restarts(st.replacement) == 0 &&
      st.phase != SwapState::Phase::kRetiring) {
    finish_swap(false, "the replacement '" + st.replacement + "' exited (see " + run_dir_ + "/log/" +
                           st.replacement + ".log)");
    return;
  }
  const auto* mine = runner_->status(st.replacement);
  const auto* theirs = runner_->status(st.req.target);
  switch (st.phase) {
    case SwapState::Phase::kShadow: {
      if (in_phase > 60.0) {
        finish_swap(false, "no " + std::to_string(st.req.warmup) + " compared cycles within 60 s");
        return;
      }
      if (mine == nullptr || mine->swap_role() != static_cast<unsigned>(runtime::SwapRole::kShadow) ||
          mine->shadow_cycles() < st.req.warmup) {
        return;
      }
      if (st.req.tolerance >= 0.0 && mine->shadow_diff_max() > st.req.tolerance) {
        finish_swap(false, over_tolerance(*mine, st.req.tolerance));
        return;
      }
      runner_->emit(EventKind::kSwapCompared, st.replacement, runner_->pid(st.replacement),
                    static_cast<long>(mine->shadow_cycles()),
                    std::to_string(mine->shadow_cycles()) + " cycles compared: max difference " +
                        fmt(mine->shadow_diff_max()) + ", rms " + fmt(mine->shadow_diff_rms()));
      // K ahead of every cycle anyone reported, by the margin at the rate the loop runs.
      const double rate = loop_rate_hz();
      const auto ahead = static_cast<std::uint64_t>(
          std::max(20.0, std::ceil(rate * st.req.margin_s)));
      st.takeover_cycle = loop_cycle() + ahead;
      // The replacement checks the tolerance up to D, then confirms: the
      // orders and the confirmation have the other half of the margin.
      st.decide_cycle = loop_cycle() + ahead / 2;
      msg::SwapCommand cmd{};
      cmd.cycle(loop_cycle());
      cmd.stamp_ns(runtime::realtime_ns());
      cmd.takeover_cycle(st.takeover_cycle);
      cmd.decide_cycle(st.decide_cycle);
      cmd.tolerance(st.req.tolerance);
      set_text(cmd.slot(), runner_->graph().component(st.req.target).slot);
      cmd.order(++orders_);
      cmd.action(runtime::kSwapTakeOver);
      set_text(cmd.target(), st.replacement);
      swap_out_->write(cmd);
      cmd.order(++orders_);
      cmd.action(runtime::kSwapRetire);
      set_text(cmd.target(), st.req.target);
      swap_out_->write(cmd);
      runner_->emit(EventKind::kSwapTakeover, st.replacement, runner_->pid(st.replacement),
                    static_cast<long>(st.takeover_cycle),
                    "takes over from '" + st.req.target + "' at cycle " + std::to_string(st.takeover_cycle) +
                        " (" + std::to_string(ahead) + " cycles ahead at " + fmt(rate, 4) +
                        " Hz), if within tolerance up to cycle " + std::to_string(st.decide_cycle));
      st.phase = SwapState::Phase::kTakeover;
      st.phase_since = now;
      return;
    }
    case SwapState::Phase::kTakeover: {
      if (mine && mine->swap_role() == static_cast<unsigned>(runtime::SwapRole::kAborted)) {
        // It never confirmed, so the incumbent never stopped commanding.
        finish_swap(false, over_tolerance(*mine, st.req.tolerance) + " before its decide cycle " +
                               std::to_string(st.decide_cycle));
        return;
      }
      const bool live = mine && mine->swap_role() == static_cast<unsigned>(runtime::SwapRole::kLive);
      const bool retired = theirs == nullptr || !runner_->running(st.req.target) ||
                           theirs->swap_role() == static_cast<unsigned>(runtime::SwapRole::kRetired);
      if (live && retired) {
        runner_->stop_component(st.req.target);
        st.phase = SwapState::Phase::kRetiring;
        st.phase_since = now;
      } else if (in_phase > 30.0) {
        // Past the takeover the replacement commands: going back would be a
        // second swap. Say what was seen; the incumbent is stopped anyway.
        runner_->emit(EventKind::kSwapAborted, st.replacement, 0, 0,
                      std::string("takeover not confirmed within 30 s (replacement ") +
                          (live ? "live" : "not live") + ", incumbent " + (retired ? "retired" : "not retired") + ")");
        runner_->stop_component(st.req.target);
        st.phase = SwapState::Phase::kRetiring;
        st.phase_since = now;
      }
      return;
    }
    case SwapState::Phase::kRetiring:
      if (!runner_->running(st.req.target)) {
        finish_swap(true, "");
      } else if (in_phase > 5.0) {
        runner_->processes().signal(st.req.target, SIGKILL);
      }
      return;
  }
}

// -- status table ---------------------------------------------------------------

void print_status(std::FILE* out, const StatusMap& statuses, const std::vector<std::string>& order,
                  const std::vector<msg::GraphEvent>& events, std::size_t n_events) {
  std::map<std::string, int> restarts;
  std::map<std::string, std::string> ended;  // components whose last word was a stop or a death
  for (const auto& e : events) {
    const auto k = static_cast<EventKind>(e.kind());
    const std::string who = text_of(e.subject());
    if (k == EventKind::kRestarted) ++restarts[who];
    if (k == EventKind::kStopped) ended[who] = "stopped";
    if (k == EventKind::kDied || k == EventKind::kGaveUp) ended[who] = to_string(k);
    if (k == EventKind::kStarted || k == EventKind::kRestarted || k == EventKind::kActive) ended.erase(who);
  }
  std::vector<std::string> names = order;
  for (const auto& [name, s] : statuses) {
    if (std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
  }
  std::fprintf(out, "%-16s %7s %-10s %-8s %10s %11s %7s %7s %8s %8s %11s %11s  %s\n", "component", "pid",
               "state", "swap", "cycle", "sim time s", "missed", "late", "rejected", "restarts",
               "compute p99", "latency p99", "flags");
  for (const auto& name : names) {
    auto it = statuses.find(name);
    if (it == statuses.end() || ended.count(name)) {
      std::fprintf(out, "%-16s %7s %-10s\n", name.c_str(), "-",
                   ended.count(name) ? ended[name].c_str() : "no status");
      continue;
    }
    const auto& s = it->second;
    std::string flags;
    if (s.flags() & runtime::status_flags::kDamping) flags += "damping ";
    if (s.flags() & runtime::status_flags::kWaitingCommand) flags += "waiting ";
    if (s.flags() & runtime::status_flags::kRealTime) flags += "realtime ";
    if (s.flags() & runtime::status_flags::kDegraded) flags += "degraded ";
    if (s.flags() & ~0xfu) flags += "flags=0x" + [&] {
      char b[16];
      std::snprintf(b, sizeof b, "%x", static_cast<unsigned>(s.flags()));
      return std::string(b);
    }();
    std::fprintf(out, "%-16s %7ld %-10s %-8s %10llu %11.3f %7llu %7llu %8llu %8d %8.1f us %8.1f us  %s\n",
                 name.c_str(), static_cast<long>(s.pid()),
                 runtime::to_string(static_cast<LifecycleState>(s.state())),
                 runtime::to_string(static_cast<runtime::SwapRole>(s.swap_role())),
                 static_cast<unsigned long long>(s.cycle()), s.sim_time(),
                 static_cast<unsigned long long>(s.missed_cycles()),
                 static_cast<unsigned long long>(s.late_inputs()),
                 static_cast<unsigned long long>(s.rejected_inputs()), restarts[name], s.compute_us_p99(),
                 s.latency_us_p99(), flags.c_str());
  }
  if (n_events == 0 || events.empty()) return;
  std::fprintf(out, "\nevents (newest %zu of %zu):\n", std::min(n_events, events.size()), events.size());
  const std::size_t from = events.size() > n_events ? events.size() - n_events : 0;
  for (std::size_t i = from; i < events.size(); ++i) {
    const auto& e = events[i];
    const std::time_t secs = static_cast<std::time_t>(e.stamp_ns() / 1'000'000'000);
    std::tm tm{};
    localtime_r(&secs, &tm);
    char when[32];
    std::strftime(when, sizeof when, "%H:%M:%S", &tm);
    std::fprintf(out, "  %s.%03lld  cycle %8llu  %-15s %-16s %s\n", when,
                 static_cast<long long>((e.stamp_ns() / 1'000'000) % 1000),
                 static_cast<unsigned long long>(e.cycle()),
                 to_string(static_cast<EventKind>(e.kind())), text_of(e.subject()).c_str(),
                 text_of(e.text()).c_str());
  }
}

}  // namespace skinwbc::launcher
