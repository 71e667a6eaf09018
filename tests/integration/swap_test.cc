// Live swap, proved on the real graphs: every slot of issue 5 swapped while
// the lock-step loop runs (and one in real time), by the supervisor the
// `skinwbc swap` command talks to.
//
// Each swap run is compared with two runs without a swap, one of the
// incumbent alone and one of the replacement alone, all on the same seeds:
//  - no missed cycle: the sim serves every cycle of its duration, its
//    watchdog never trips, and neither the sim nor the optimizer counts a
//    missed or late cycle;
//  - the shadow disturbs nothing: up to the takeover cycle K the swap run's
//    torque commands equal the incumbent-only run's bit for bit (lock-step
//    is deterministic, and a shadow only listens);
//  - the takeover falls on K: the replacement reports live from K, the
//    incumbent retired from K;
//  - no jump: the largest cycle-to-cycle step of the command in the cycles
//    around K is no larger than the largest step the incumbent-only run
//    makes in steady operation (the swap makes no step the controller does
//    not make on its own; the replacement fades the two models' offset out
//    over `blend` cycles). Printed beside it: the step itself and |u_swap(K) − u_inc(K)|,
//    which for an additive term (τ_ID, τ_CM) is exactly how far the two
//    models disagree at K;
//  - the tracking error (RMS of q_des − q over all joints from cycle 100)
//    no worse than the worse of the two runs without a swap: a swap between
//    two models costs nothing beyond the models themselves.
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>
#include <tinyxml2.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "components/launcher/graph_edit.h"
#include "components/launcher/process_group.h"
#include "components/launcher/supervisor.h"
#include "components/runtime/cycle_buffer.h"
#include "components/runtime/inbox.h"
#include "components/runtime/stats.h"
#include "components/runtime/swap.h"
#include "components/runtime/types.h"
#include "tests/integration/harness.h"
#include "tests/support/realtime_placement.h"
#include "tests/support/stall_probe.h"

#ifndef SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS
#error "SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS must be defined by the build"
#endif

using namespace skinwbc;

namespace {

constexpr int kDomainArm = 140;
constexpr int kDomainHumanoid = 141;
constexpr int kDomainRealtime = 142;
// The real-time tick of the Calandra graph (250 Hz): see arm_realtime.
constexpr double kArmRealtimeDt = test::kCalandraRealtimeDt;

std::string deploy(const std::string& name) { return std::string(SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS) + "/" + name; }

/// A copy of a shipped graph with the edits of a run.
struct GraphEdit {
  std::string base;  // deploy/*.xml
  std::vector<std::tuple<std::string, std::string, std::string>> params;  // component, param, value
  std::vector<std::string> drop;  // components removed
  std::vector<std::pair<std::string, std::string>> unread;  // component, input it does not read in this mode
  std::vector<std::pair<std::string, std::string>> unset_params;  // component, parameter removed
  std::string record_dir;         // if set: a skinwbc_record of the topics below
  std::vector<std::pair<std::string, std::string>> record;  // topic, type
};

GraphEdit edit(std::string base, std::vector<std::tuple<std::string, std::string, std::string>> params) {
  GraphEdit e;
  e.base = std::move(base);
  e.params = std::move(params);
  return e;
}

std::string write_graph(const test::TempDir& dir, const std::string& name, const GraphEdit& e) {
  tinyxml2::XMLDocument doc;
  EXPECT_EQ(doc.LoadFile(e.base.c_str()), tinyxml2::XML_SUCCESS) << e.base;
  auto* root = doc.RootElement();
  for (const auto& [comp, param, value] : e.params) {
    auto* c = launcher::find_component(root, comp);
    EXPECT_NE(c, nullptr) << comp;
    if (c) launcher::set_param(c, param, value);
  }
  for (const auto& [comp, param] : e.unset_params) launcher::remove_param(launcher::find_component(root, comp), param);
  for (const auto& [comp, topic] : e.unread) launcher::remove_input(launcher::find_component(root, comp), topic);
  for (const auto& d : e.drop) launcher::drop_component(root, d);
  launcher::anchor_relative_paths(root, SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS);
  if (!e.record_dir.empty()) {
    std::string topics;
    for (const auto& [topic, type] : e.record) topics += (topics.empty() ? "" : ",") + topic + ":" + type;
    launcher::add_recorder(root, "recorder", e.record_dir, topics);
  }
  const std::string path = dir.path() + "/" + name + ".xml";
  EXPECT_EQ(doc.SaveFile(path.c_str()), tinyxml2::XML_SUCCESS);
  return path;
}

struct RunRecord {
  std::map<std::uint64_t, msg::TorqueCommand> cmd;   // by cycle
  std::map<std::uint64_t, msg::JointState> state;
  std::map<std::uint64_t, msg::ReferenceSample> ref;
  msg::ComponentStatus sim{}, wbo{}, replacement{}, incumbent{};
  std::vector<launcher::SwapOutcome> swaps;
  std::uint64_t last_cycle = 0;
  bool sim_damped = false;
  double wall_s = 0.0;
  // Real-time runs: the platform's stalls over the run (StallProbe).
  std::vector<test::StallProbe::Stall> stalls;
  // ... and the probe's stalls that were the swap's own start of its
  // replacement (own_start_stalls): not the platform's, so not in `stalls`.
  std::vector<test::StallProbe::Stall> start_stalls;
  // ... and the runs of the kernel's memory threads (kdamond on this VM).
  std::vector<test::StallProbe::Run> kernel_runs;
  std::vector<std::string> kernel_threads;  // by StallProbe::Run::thread
  std::string stall_summary;
  // ... and each CPU's share of the run in stalls and in the hypervisor's
  // steal (StallProbe::stall_share, steal_share); -1 if not probed.
  std::array<double, 2> stall_share{-1.0, -1.0}, steal_share{-1.0, -1.0};
  std::vector<launcher::Event> events;
  std::string run_dir;  // the supervisor's: component logs in run_dir/log/
  // The humanoid's pelvis height (sim truth): first seen and lowest; < 0
  // if the graph publishes no humanoid_truth.
  double pelvis_z0 = -1.0, pelvis_min_z = -1.0;
};

/// The stall probe's period: StallProbe::kPeriod (1 ms), or
/// SKINWBC_TEST_STALL_PROBE_US to see what a busier probe costs the loop.
std::chrono::microseconds stall_probe_period() {
  const char* env = std::getenv("SKINWBC_TEST_STALL_PROBE_US");
  if (env == nullptr) return test::StallProbe::kPeriod;
  char* end = nullptr;
  const long us = std::strtol(env, &end, 10);
  if (end == env || *end != '\0' || us <= 0 || us > 100000) {
    throw std::invalid_argument(std::string("SKINWBC_TEST_STALL_PROBE_US: expected a period in us, 1-100000, got '") +
                                env + "'");
  }
  return std::chrono::microseconds(us);
}

/// Takes out of `stalls` those that the swap's start of its replacement
/// made, and returns them. A probe wake-up is late there not because of
/// the platform but because the replacement's exec held its CPU: on this
/// PREEMPT_NONE kernel about 0.5 ms in which nothing else can run there
/// (docs/PERFORMANCE.md, "What holds a loop off its CPU"). A cycle missed
/// then is the swap's. The start is the 2 ms up to the replacement's
/// `started` event (the supervisor emits it as soon as posix_spawn
/// returns, which is after the child's exec), and 0.5 ms after it for the
/// probe's own wake-up.
std::vector<test::StallProbe::Stall> own_start_stalls(std::vector<test::StallProbe::Stall>& stalls,
                                                      const std::vector<launcher::Event>& events,
                                                      const std::vector<launcher::SwapOutcome>& swaps) {
  std::vector<test::StallProbe::Stall> own;
  if (swaps.empty()) return own;
  const auto started = std::find_if(events.begin(), events.end(), [&](const launcher::Event& e) {
    return e.kind == launcher::EventKind::kStarted && e.component == swaps.front().replacement;
  });
  if (started == events.end()) return own;
  // Event::steady is std::chrono::steady_clock, CLOCK_MONOTONIC on Linux:
  // the probe's clock (runtime::monotonic_ns).
  const std::int64_t at =
      std::chrono::duration_cast<std::chrono::nanoseconds>(started->steady.time_since_epoch()).count();
  const std::int64_t from = at - 2'000'000, to = at + 500'000;
  std::vector<test::StallProbe::Stall> platform;
  std::partition_copy(stalls.begin(), stalls.end(), std::back_inserter(own), std::back_inserter(platform),
                      [&](const test::StallProbe::Stall& x) { return x.end_ns >= from && x.begin_ns <= to; });
  stalls = std::move(platform);
  return own;
}

/// Run `graph` to its end under a Supervisor; at sim cycle `swap_at` (if
/// `req`) start the swap.
RunRecord run_graph(const std::string& graph, int domain, const test::TempDir& dir,
              const std::optional<launcher::SwapRequest>& req = std::nullopt, std::uint64_t swap_at = 0) {
  struct CleanShm {
    ~CleanShm() { launcher::clean_stale_shm(); }
  } clean;
  RunRecord run;
  launcher::SupervisorOptions so;
  so.graph_path = graph;
  so.domain = domain;
  // A swap run of a graph gets its own directory: the component logs of
  // the run without the swap stay beside it.
  so.run_dir =
      dir.path() + "/run-" + std::to_string(std::hash<std::string>{}(graph) % 100000) + (req ? "-swap" : "");
  run.run_dir = so.run_dir;
  launcher::Supervisor sup(so);
  auto& part = sup.runner().participant();
  // On the heap: 8192 samples each are megabytes.
  auto cmd_inbox = std::make_unique<runtime::Inbox<msg::TorqueCommand, 8192>>(part, "torque_command",
                                                                              runtime::qos::kControl);
  auto state_inbox = std::make_unique<runtime::Inbox<msg::JointState, 8192>>(part, "joint_state",
                                                                            runtime::qos::kControl);
  auto ref_inbox = std::make_unique<runtime::Inbox<msg::ReferenceSample, 8192>>(part, "reference",
                                                                               runtime::qos::kControl);
  auto truth_inbox = std::make_unique<runtime::Inbox<msg::HumanoidTruth, 1024>>(part, "humanoid_truth",
                                                                               runtime::qos::kControl);
  auto& cmd_in = *cmd_inbox;
  auto& state_in = *state_inbox;
  auto& ref_in = *ref_inbox;
  // The real-time runs (their own domain) watch both CPUs for the
  // platform's stalls, to tell a cycle missed in one from one we caused.
  std::optional<test::StallProbe> probe;
  if (domain == kDomainRealtime) probe.emplace(std::vector<int>{0, 1}, stall_probe_period());
  auto drain = [&] {
    std::int64_t t = 0;
    msg::TorqueCommand c{};
    while (cmd_in.take(c, t)) run.cmd.emplace(c.cycle(), c);
    msg::JointState s{};
    while (state_in.take(s, t)) {
      run.state.emplace(s.cycle(), s);
      run.sim_damped = run.sim_damped || (s.flags() & 1u);
    }
    msg::ReferenceSample r{};
    while (ref_in.take(r, t)) run.ref.emplace(r.cycle(), r);
    msg::HumanoidTruth h{};
    while (truth_inbox->take(h, t)) {
      const double z = h.base_position()[2];
      if (run.pelvis_z0 < 0) run.pelvis_z0 = run.pelvis_min_z = z;
      run.pelvis_min_z = std::min(run.pelvis_min_z, z);
    }
  };
  const auto t0 = std::chrono::steady_clock::now();
  sup.up();
  // The test's own readers are nobody's expected readers: wait until each
  // has matched its writer (VOLATILE samples before that are lost), so a
  // run is never compared on nothing. The first cycles may pass meanwhile;
  // every check starts later.
  {
    const auto match_limit = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while ((cmd_in.matched() < 1 || state_in.matched() < 1 || ref_in.matched() < 1) &&
           std::chrono::steady_clock::now() < match_limit) {
      sup.step(std::chrono::milliseconds(1));
      drain();
    }
    EXPECT_GE(cmd_in.matched(), 1) << "the test's torque_command reader never matched (" << graph << ")";
    EXPECT_GE(ref_in.matched(), 1) << "the test's reference reader never matched (" << graph << ")";
    EXPECT_GE(state_in.matched(), 1) << "the test's joint_state reader never matched (" << graph << ")";
  }
  bool swapped = false;
  const auto limit = t0 + std::chrono::seconds(240);
  while (std::chrono::steady_clock::now() < limit && sup.step(std::chrono::milliseconds(1))) {
    drain();
    const auto* sim = sup.runner().status("sim");
    if (req && !swapped && sim != nullptr && sim->cycle() >= swap_at) {
      sup.begin_swap(*req);
      swapped = true;
    }
    if (sup.sim_finished() && !sup.swapping()) break;
  }
  run.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // The final statuses: the sim's says finished with its counts.
  for (int i = 0; i < 20; ++i) {
    sup.step(std::chrono::milliseconds(10));
    drain();
  }
  if (const auto* s = sup.runner().status("sim")) run.sim = *s;
  for (const auto& name : sup.members()) {
    const auto* s = sup.runner().status(name);
    if (s == nullptr) continue;
    if (name.rfind("wbo", 0) == 0) run.wbo = *s;
  }
  if (!sup.swaps().empty() && sup.swaps().front().done) {
    if (const auto* s = sup.runner().status(sup.swaps().front().replacement)) run.replacement = *s;
  }
  if (req) {
    if (const auto* s = sup.runner().status(req->target)) run.incumbent = *s;
  }
  run.swaps = sup.swaps();
  run.events = sup.runner().events();
  sup.down("test over");
  drain();
  run.last_cycle = run.sim.cycle();
  if (probe) {
    probe->stop();
    run.stalls = probe->stalls();
    run.start_stalls = own_start_stalls(run.stalls, run.events, run.swaps);
    run.kernel_runs = probe->runs();
    for (const auto& w : probe->watched()) run.kernel_threads.push_back(w.name);
    run.stall_summary = probe->summary();
    for (int cpu : {0, 1}) {
      run.stall_share[static_cast<std::size_t>(cpu)] = probe->stall_share(cpu);
      run.steal_share[static_cast<std::size_t>(cpu)] = probe->steal_share(cpu);
    }
  }
  return run;
}

double max_step(const RunRecord& r, std::uint64_t from, std::uint64_t to, std::size_t n) {
  double m = 0.0;
  for (std::uint64_t k = std::max<std::uint64_t>(from, 1); k <= to; ++k) {
    auto a = r.cmd.find(k - 1), b = r.cmd.find(k);
    if (a == r.cmd.end() || b == r.cmd.end()) continue;
    for (std::size_t j = 0; j < n; ++j) m = std::max(m, std::abs(b->second.torque()[j] - a->second.torque()[j]));
  }
  return m;
}

double tracking_rms(const RunRecord& r, std::uint64_t from, std::size_t n) {
  double sum = 0.0;
  std::size_t count = 0;
  for (const auto& [k, s] : r.state) {
    if (k < from) continue;
    auto ref = r.ref.find(k);
    if (ref == r.ref.end()) continue;
    for (std::size_t j = 0; j < n; ++j) {
      const double e = ref->second.position()[j] - s.position()[j];
      sum += e * e;
      ++count;
    }
  }
  return count ? std::sqrt(sum / static_cast<double>(count)) : NAN;
}

/// Commands of `a` and `b` for the same cycles in [from, to): how many
/// cycles both have, and how many joint torques differ in them.
struct CommandDiff {
  std::size_t compared = 0, differing = 0;
};
CommandDiff compare_commands(const RunRecord& a, const RunRecord& b, std::size_t n, std::uint64_t from,
                             std::uint64_t to) {
  CommandDiff d;
  for (auto it = a.cmd.lower_bound(from); it != a.cmd.end() && it->first < to; ++it) {
    auto o = b.cmd.find(it->first);
    if (o == b.cmd.end()) continue;
    ++d.compared;
    for (std::size_t j = 0; j < n; ++j) d.differing += it->second.torque()[j] != o->second.torque()[j];
  }
  return d;
}

/// How far the humanoid's pelvis may sink below its start in a swap run, m.
/// Measured 1.4-1.6 mm in real time at 250 Hz and 2 mm at 400 Hz, swap or
/// not (11-24 mm while the posture PD's gains were scaled by M_jj and
/// chattered, docs/YAMANE.md).
constexpr double kPelvisSagLimit = 0.01;
/// How far it sank in `r`, m; < 0 if `r` has no humanoid.
double pelvis_sag(const RunRecord& r) { return r.pelvis_z0 > 0 ? r.pelvis_z0 - r.pelvis_min_z : -1.0; }

/// Tracking no worse than the worse of the two runs without a swap, within
/// 5 %. Before K the run is the incumbent's, from K the replacement acts on
/// a state the incumbent's history made: the run is a mix of the two, and
/// a contact episode can fall a little differently in it (in real time the
/// runs differ by the machine's timing too). 5 % covers that; a swap that
/// cost tracking (a jump, a lost cycle, a stale model) is far beyond it.
struct Tracking {
  double sw, inc, repl;
};
Tracking expect_tracking_no_worse(const RunRecord& inc, const RunRecord& repl, const RunRecord& sw,
                                  std::size_t n_joints) {
  const Tracking t{tracking_rms(sw, 100, n_joints), tracking_rms(inc, 100, n_joints),
                   tracking_rms(repl, 100, n_joints)};
  // NaN: the test recorded no state with its reference in that run (a
  // bound against NaN would pass).
  EXPECT_FALSE(std::isnan(t.inc)) << "no tracking recorded in the incumbent-only run";
  EXPECT_FALSE(std::isnan(t.repl)) << "no tracking recorded in the replacement-only run";
  EXPECT_LE(t.sw, std::max(t.inc, t.repl) * 1.05);
  // The humanoid stands through the swap whatever the runs without it did
  // (one of them fell in real time once, tracking 0.874 rad, and the bound
  // above alone let that swap run off): its pelvis stays within 5 cm of
  // where it started, as supervision_test holds it through its kills.
  if (sw.pelvis_z0 > 0) {
    EXPECT_LT(pelvis_sag(sw), kPelvisSagLimit)
        << "the humanoid sagged or fell in the swap run: its pelvis went " << pelvis_sag(sw)
        << " m below its start (incumbent alone " << pelvis_sag(inc) << " m, replacement alone " << pelvis_sag(repl)
        << " m)";
  }
  return t;
}

/// The log of `r`'s swap replacement, for a failed swap's message: the
/// test's directory is gone by the time anyone looks.
std::string replacement_log(const RunRecord& r) {
  if (r.swaps.empty()) return "";
  const std::string path = r.run_dir + "/log/" + r.swaps.front().replacement + ".log";
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return "\n--- " + path + " ---\n" + ss.str();
}

/// An event that says a component fell behind or a consumer served without
/// one of its inputs (supervisor: deadline missed, degraded).
bool falls_behind(const launcher::Event& e) {
  return e.kind == launcher::EventKind::kDeadlineMissed || e.kind == launcher::EventKind::kDegraded;
}
std::size_t falling_behind(const RunRecord& r) {
  return static_cast<std::size_t>(std::count_if(r.events.begin(), r.events.end(), falls_behind));
}
std::string event_list(const RunRecord& r) {
  std::string out;
  for (const auto& e : r.events) {
    if (falls_behind(e)) out += "\n  cycle " + std::to_string(e.cycle) + " " + e.component + ": " + e.text;
  }
  return out;
}

/// Everything a swap must show, against the incumbent-only and the
/// replacement-only runs.
void expect_clean_swap(const char* what, const RunRecord& inc, const RunRecord& repl, const RunRecord& sw, std::size_t n_joints,
                       std::uint64_t expected_last, std::uint64_t steady_from) {
  SCOPED_TRACE(what);
  ASSERT_EQ(sw.swaps.size(), 1u);
  const auto& o = sw.swaps.front();
  ASSERT_TRUE(o.done) << o.why << replacement_log(sw);
  const std::uint64_t K = o.takeover_cycle;
  // No missed cycle.
  for (const RunRecord* r : {&inc, &repl, &sw}) {
    EXPECT_EQ(r->last_cycle, expected_last) << "the sim served every cycle";
    EXPECT_FALSE(r->sim_damped) << "the sim's watchdog never tripped";
    EXPECT_EQ(r->sim.missed_cycles(), 0u);
    EXPECT_EQ(r->wbo.missed_cycles(), 0u);
  }
  // Roles and the takeover cycle.
  EXPECT_EQ(sw.replacement.swap_role(), static_cast<unsigned>(runtime::SwapRole::kLive));
  EXPECT_EQ(sw.replacement.takeover_cycle(), K);
  EXPECT_GE(o.shadow_cycles, 100u);
  // The shadow disturbed nothing: identical commands before K.
  const CommandDiff before_k = compare_commands(sw, inc, n_joints, 100, K);
  EXPECT_GT(before_k.compared, K / 2) << "commands recorded before the takeover";
  EXPECT_EQ(before_k.differing, 0u) << "the shadow changed the loop before the takeover";
  EXPECT_LE(falling_behind(sw), std::max(falling_behind(inc), falling_behind(repl)))
      << "components fell behind or consumers degraded during the swap:" << event_list(sw);
  // No jump.
  const double step_swap = max_step(sw, K - 1, K + 2, n_joints);
  // The controller's own steps in steady operation (the humanoid's first
  // seconds are the PD posture controller's blend, a start-up transient).
  // Up to K that is the incumbent, from K on the replacement: the bound is
  // the larger of the two runs' own steps (an SVM gating switches an
  // expert on or off where the threshold does not, and makes the step of
  // that expert's torque by itself, swap or no swap).
  const double step_inc = max_step(inc, steady_from, expected_last, n_joints);
  const double step_repl = max_step(repl, steady_from, expected_last, n_joints);
  double at_k = 0.0;
  if (sw.cmd.count(K) && inc.cmd.count(K)) {
    for (std::size_t j = 0; j < n_joints; ++j)
      at_k = std::max(at_k, std::abs(sw.cmd.at(K).torque()[j] - inc.cmd.at(K).torque()[j]));
  }
  // Within 1 %: a switch's step is the expert's torque at that cycle, a
  // function of the arm's state, and the swap run reaches K by another
  // gating history than the replacement-alone run reaches its switches
  // (tracking 0.0294 against 0.0293 rad). One run with K on a switch
  // stepped 2.68235 N m against the replacement's own 2.68131 (0.04 %).
  EXPECT_LE(step_swap, 1.01 * std::max(step_inc, step_repl))
      << "the swap's step exceeds any the two controllers make by themselves";
  const Tracking e = expect_tracking_no_worse(inc, repl, sw, n_joints);
  std::printf("%s: takeover at cycle %llu after %llu shadow cycles (max diff %.4g, rms %.4g), %.2f s from the "
              "request; command step around K %.4g N m (largest step of the incumbent's run %.4g, of the replacement's %.4g), "
              "|u_swap(K) - u_inc(K)| %.4g N m; tracking rms %.5f rad (incumbent alone %.5f, replacement alone "
              "%.5f); sim late (re-sent cycles answered twice) %llu; wall %.1f s\n",
              what, static_cast<unsigned long long>(K), static_cast<unsigned long long>(o.shadow_cycles), o.diff_max,
              o.diff_rms, o.seconds, step_swap, step_inc, step_repl, at_k, e.sw, e.inc, e.repl,
              static_cast<unsigned long long>(sw.sim.late_inputs()), sw.wall_s);
}

// -- the humanoid's balance controller: pole placement -> LQR ---------------------

TEST(LiveSwap, BalancePolePlacementToLqrInLockStep) {
  test::TempDir dir;
  GraphEdit base = edit(deploy("humanoid_stand.xml"), {{"sim", "duration", "6"}});
  GraphEdit lqr = base;
  lqr.params.emplace_back("balance", "design", "lqr");
  const RunRecord inc = run_graph(write_graph(dir, "pole", base), kDomainHumanoid, dir);
  const RunRecord repl = run_graph(write_graph(dir, "lqr", lqr), kDomainHumanoid, dir);
  launcher::SwapRequest req;
  req.target = "balance";
  req.set = {{"design", "lqr"}};
  const RunRecord sw = run_graph(write_graph(dir, "swap", base), kDomainHumanoid, dir, req, 1250);  // 2.5 s
  expect_clean_swap("balance pole placement -> LQR", inc, repl, sw, 28, 3000, 1100);
}

// A replacement that passes its warm-up and then differs by more than the
// tolerance before its decide cycle aborts: it never writes, the incumbent
// (never confirmed) never stops, and the loop is the incumbent's alone from
// start to end, bit for bit. The humanoid stands, the LQR replacement
// warms up (its COP within 0.4-1.0 mm of pole placement's), then a 40 N s
// push at 5 s makes the two designs answer differently.
TEST(LiveSwap, ReplacementOverToleranceBeforeTheDecideCycleAborts) {
  test::TempDir dir;
  const GraphEdit base =
      edit(deploy("humanoid_stand.xml"), {{"sim", "duration", "8"}, {"sim", "pushes", "5 utorso 200 0 0 0.2"}});
  const RunRecord inc = run_graph(write_graph(dir, "pole_push", base), kDomainHumanoid, dir);
  launcher::SwapRequest req;
  req.target = "balance";
  req.set = {{"design", "lqr"}};
  // m of COP: about twice the largest difference seen in warm-ups (0.4-1.0 mm);
  // the push drives it to 2.7 mm.
  req.tolerance = 0.0018;
  // K far ahead, D half way: the push (cycle 2500) must fall between the
  // warm-up's end and D. The margin is wall time at the loop's measured
  // rate, which in lock-step is the machine's: 350-600 Hz, but 165.8 Hz
  // in a clean-clone CI run on a loaded machine (2026-12-21), where 10 s
  // put D at cycle 2351, before the push, and the swap went through. 40 s
  // puts D past the push from 55 Hz up (the order goes out near cycle
  // 1500); K past the run's end is never reached, as the abort comes at
  // the push, 1 000 cycles after the order: 18 s at 55 Hz, within the
  // supervisor's 30 s for a takeover.
  req.margin_s = 40.0;
  const RunRecord sw = run_graph(write_graph(dir, "abort", base), kDomainHumanoid, dir, req, 1250);  // 2.5 s
  ASSERT_EQ(sw.swaps.size(), 1u);
  const auto& o = sw.swaps.front();
  EXPECT_FALSE(o.done);
  EXPECT_NE(o.why.find("before its decide cycle"), std::string::npos) << o.why;
  EXPECT_GT(o.diff_max, req.tolerance);
  EXPECT_GE(o.shadow_cycles, req.warmup);
  EXPECT_GT(o.takeover_cycle, 2500u) << "the push must fall before D, which is before K";
  for (const RunRecord* r : {&inc, &sw}) {
    EXPECT_EQ(r->last_cycle, 4000u);
    EXPECT_FALSE(r->sim_damped);
    EXPECT_EQ(r->sim.missed_cycles(), 0u);
    EXPECT_EQ(r->wbo.missed_cycles(), 0u);
  }
  // The incumbent commanded every cycle: the commands are its alone.
  const CommandDiff all = compare_commands(sw, inc, 28, 0, ~std::uint64_t{0});
  EXPECT_GT(all.compared, 3900u);
  EXPECT_EQ(all.differing, 0u) << "the aborted replacement reached the loop";
  EXPECT_EQ(sw.incumbent.swap_role(), static_cast<unsigned>(runtime::SwapRole::kNone));
  std::printf("aborted swap: %s; %llu shadow cycles, max diff %.4g m (tolerance %.3g); takeover would have been "
              "cycle %llu; %zu commands identical to the incumbent-only run's\n",
              o.why.c_str(), static_cast<unsigned long long>(o.shadow_cycles), o.diff_max, req.tolerance,
              static_cast<unsigned long long>(o.takeover_cycle), all.compared);
}

// -- the arm's slots: ID model, gating classifier, GP contact model -------------

// The threshold heuristic's parameters, which the SVM gating does not take.
const std::vector<std::string> kThresholdParams = {"n_experts",     "expert_region", "on_threshold",
                                                   "off_threshold", "min_on_frames", "min_off_frames"};

/// The Table II graph on the arm (PD + ID + CM, the bottle), 5 s, and the
/// models its swaps load, trained once from one recorded run: a learned ID
/// model, an SVM gating, and two contact models (the "old" one from fewer
/// samples, the "retrained" one from more, with another seed).
class ArmSwap : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir;
    const std::string rec = dir_->path() + "/training";
    GraphEdit train = arm();
    train.params.emplace_back("wbo", "mode", "pd_id");
    train.params.emplace_back("wbo", "expect_terms_readers", "1");
    train.params.emplace_back("sim", "seed", "1001");
    train.params.emplace_back("sim", "expect_readers", "4");  // trajectory, wbo, id_model, recorder
    train.params.emplace_back("gating", "expect_readers", "1");
    train.params.emplace_back("ft_reader", "expect_readers", "2");
    train.params.emplace_back("skin_reader", "expect_readers", "2");
    train.drop = {"expert0"};
    train.unread = {{"wbo", "tau_cm"}};
    train.record_dir = rec;
    train.record = {{"joint_state", "JointState"}, {"control_terms", "ControlTerms"}, {"ft", "Wrench"},
                    {"experts", "ExpertActivation"}, {"skin", "SkinActivation"},
                    {"contact_truth", "ContactTruth"}};
    const RunRecord r = run_graph(write_graph(*dir_, "training", train), kDomainArm, *dir_);
    ASSERT_GE(r.last_cycle, 5000u);
    std::string out;
    const std::string tr = test::bin_dir() + "/skinwbc_train ";
    ASSERT_EQ(test::run_capture(tr + "gp --recording " + rec + " --target id --max-samples 300 --restarts 0 --out " +
                                    model("id.gp"), out), 0) << out;
    ASSERT_EQ(test::run_capture(tr + "gp --recording " + rec + " --target contact --expert 0 --max-samples 120 " +
                                    "--restarts 0 --seed 1 --out " + model("old.gp"), out), 0) << out;
    ASSERT_EQ(test::run_capture(tr + "gp --recording " + rec + " --target contact --expert 0 --max-samples 250 " +
                                    "--restarts 0 --seed 2 --out " + model("retrained.gp"), out), 0) << out;
    ASSERT_EQ(test::run_capture(tr + "svm --recording " + rec + " --n-regions 1 --seed 1 --out " +
                                    model("gating.svm"), out), 0) << out;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string model(const std::string& name) { return dir_->path() + "/" + name; }
  /// The SVM gating in place of the threshold heuristic: `e` edited to run
  /// it from the start, and the swap request that puts it in live.
  static GraphEdit with_svm_gating(GraphEdit e) {
    e.params.emplace_back("gating", "mode", "svm");
    e.params.emplace_back("gating", "model", model("gating.svm"));
    for (const auto& p : kThresholdParams) e.unset_params.emplace_back("gating", p);
    return e;
  }
  static launcher::SwapRequest svm_gating_swap() {
    launcher::SwapRequest req;
    req.target = "gating";
    req.set = {{"mode", "svm"}, {"model", model("gating.svm")}};
    req.unset = kThresholdParams;
    return req;
  }
  /// The retrained contact model in place of the old one, likewise.
  static GraphEdit with_retrained_expert(GraphEdit e) {
    e.params.emplace_back("expert0", "model", model("retrained.gp"));
    return e;
  }
  static launcher::SwapRequest retrained_expert_swap() {
    launcher::SwapRequest req;
    req.target = "expert0";
    req.set = {{"model", model("retrained.gp")}};
    return req;
  }
  /// The base graph of every arm run: deploy/arm_calandra.xml, 5 s, the old contact model.
  static GraphEdit arm() {
    GraphEdit e = edit(deploy("arm_calandra.xml"), {{"sim", "duration", "5"}});
    if (dir_ != nullptr) e.params.emplace_back("expert0", "model", model("old.gp"));
    return e;
  }
  static test::TempDir* dir_;
};
test::TempDir* ArmSwap::dir_ = nullptr;

TEST_F(ArmSwap, IdModelRigidBodyToLearnedInLockStep) {
  GraphEdit gp = arm();
  gp.params.emplace_back("id_model", "model", "gp");
  gp.params.emplace_back("id_model", "model_file", model("id.gp"));
  gp.params.emplace_back("id_model", "mass_scale", "1");
  const RunRecord inc = run_graph(write_graph(*dir_, "id_rb", arm()), kDomainArm, *dir_);
  const RunRecord repl = run_graph(write_graph(*dir_, "id_gp", gp), kDomainArm, *dir_);
  launcher::SwapRequest req;
  req.target = "id_model";
  req.set = {{"model", "gp"}, {"model_file", model("id.gp")}, {"mass_scale", "1"}};
  const RunRecord sw = run_graph(write_graph(*dir_, "id_swap", arm()), kDomainArm, *dir_, req, 2000);
  expect_clean_swap("ID model rigid body -> learned", inc, repl, sw, 4, 5000, 100);
}

TEST_F(ArmSwap, GatingThresholdToSvmInLockStep) {
  const RunRecord inc = run_graph(write_graph(*dir_, "gate_thr", arm()), kDomainArm, *dir_);
  const RunRecord repl = run_graph(write_graph(*dir_, "gate_svm", with_svm_gating(arm())), kDomainArm, *dir_);
  const launcher::SwapRequest req = svm_gating_swap();
  const RunRecord sw = run_graph(write_graph(*dir_, "gate_swap", arm()), kDomainArm, *dir_, req, 2000);
  expect_clean_swap("gating threshold -> SVM", inc, repl, sw, 4, 5000, 100);
}

TEST_F(ArmSwap, ContactModelOldToRetrainedInLockStep) {
  const RunRecord inc = run_graph(write_graph(*dir_, "cm_old", arm()), kDomainArm, *dir_);
  const RunRecord repl = run_graph(write_graph(*dir_, "cm_new", with_retrained_expert(arm())), kDomainArm, *dir_);
  const launcher::SwapRequest req = retrained_expert_swap();
  // In the middle of the bottle's first contact (about 1.0-2.4 s): the
  // shadow compares, and the takeover falls, while the expert is active.
  const RunRecord sw = run_graph(write_graph(*dir_, "cm_swap", arm()), kDomainArm, *dir_, req, 1100);
  expect_clean_swap("contact model old -> retrained", inc, repl, sw, 4, 5000, 100);
}


// A slot swapped again and again in one run: the replacement of a
// replacement. A live component told to retire later must keep commanding
// unchanged until then (a first version re-ran its bumpless transfer
// against the retire cycle, with an unsigned underflow, and sent 1e16 N m).
TEST(LiveSwap, ChainedSwapsOfOneSlot) {
  test::TempDir dir;
  GraphEdit e = edit(deploy("arm_pd_id.xml"), {{"sim", "duration", "4"}});
  const std::string graph = write_graph(dir, "chain", e);
  struct CleanShm {
    ~CleanShm() { launcher::clean_stale_shm(); }
  } clean;
  launcher::SupervisorOptions so;
  so.graph_path = graph;
  so.domain = kDomainArm;
  so.run_dir = dir.path() + "/run-chain";
  launcher::Supervisor sup(so);
  auto cmd_in = std::make_unique<runtime::Inbox<msg::TorqueCommand, 8192>>(sup.runner().participant(),
                                                                           "torque_command", runtime::qos::kControl);
  std::map<std::uint64_t, msg::TorqueCommand> cmds;
  auto drain = [&] {
    std::int64_t t = 0;
    msg::TorqueCommand c{};
    while (cmd_in->take(c, t)) cmds.emplace(c.cycle(), c);
  };
  sup.up();
  std::string target = "id_model";
  const char* scales[] = {"1.0", "1.2", "1.0"};
  for (const char* scale : scales) {
    launcher::SwapRequest req;
    req.target = target;
    req.set = {{"mass_scale", scale}};
    req.warmup = 100;
    sup.begin_swap(req);
    while (sup.swapping() && sup.step(std::chrono::milliseconds(1))) drain();
    ASSERT_TRUE(sup.swaps().back().done) << sup.swaps().back().why;
    target = sup.swaps().back().replacement;
  }
  while (!sup.sim_finished() && sup.step(std::chrono::milliseconds(1))) drain();
  for (int i = 0; i < 20; ++i) {
    sup.step(std::chrono::milliseconds(10));
    drain();
  }
  const msg::ComponentStatus sim = *sup.runner().status("sim");
  sup.down("test over");
  drain();
  EXPECT_EQ(sim.cycle(), 4000u);
  EXPECT_EQ(sim.missed_cycles(), 0u);
  RunRecord r;
  r.cmd = cmds;
  const double steady = max_step(r, 1100, 4000, 4);  // after the 1 s ramp
  for (const auto& o : sup.swaps()) {
    // The two models differ by 20 % of the arm's inertia: about 0.45 N m.
    EXPECT_LT(o.diff_max, 1.0) << o.replacement << " compared against garbage";
    const double step = max_step(r, o.takeover_cycle - 1, o.takeover_cycle + 2, 4);
    EXPECT_LE(step, std::max(steady, 1e-9)) << o.replacement;
    std::printf("chained swap to %s at cycle %llu: shadow max diff %.3f N m, step %.4f N m (run's own %.4f)\n",
                o.replacement.c_str(), static_cast<unsigned long long>(o.takeover_cycle), o.diff_max, step, steady);
  }
  double biggest = 0.0;
  for (const auto& [k, c] : cmds)
    for (int j = 0; j < 4; ++j) biggest = std::max(biggest, std::abs(c.torque()[j]));
  EXPECT_LT(biggest, 84.0) << "a command at the torque limit";
}

// -- real time ------------------------------------------------------------------

/// `e` on the wall clock with a `dt` s tick, pinned as deploy/arm_pd_realtime.xml
/// pins it (test::realtime_edits): the sim alone on CPU 0, every other
/// component on CPU 1 at its priority in `others`, all SCHED_RR.
template <typename Places>
GraphEdit realtime(GraphEdit e, double dt, int duration_s, const Places& others) {
  for (auto& [c, param, value] : test::realtime_edits(dt, duration_s, others)) e.params.emplace_back(c, param, value);
  return e;
}

/// The sim's period, s, from one of its states (0 for cycle 0).
double period_of(const msg::JointState& s) { return runtime::period_of_state(s.cycle(), s.sim_time()); }

/// The platform stall of `r` that overlaps the step before state `it`
/// (StallProbe::in_step); nullptr if none.
const test::StallProbe::Stall* stall_in_step(const RunRecord& r,
                                            std::map<std::uint64_t, msg::JointState>::const_iterator it) {
  const bool prev = it != r.state.begin() && std::prev(it)->first + 1 == it->first;
  return test::StallProbe::in_step(r.stalls, prev ? std::prev(it)->second.stamp_ns() : -1, it->second.stamp_ns(),
                                   static_cast<std::int64_t>(period_of(it->second) * 1e9));
}

/// How much later after its tick state `it` was published than the
/// quickest of the 100 states around it: the sim steps at ticks dt apart,
/// so stamp − cycle·dt is the tick grid plus the step's own time, and its
/// least nearby is the grid plus the quickest step. About: an overrun's
/// skipped ticks within that span move the grid.
double published_late_us(const RunRecord& r, std::map<std::uint64_t, msg::JointState>::const_iterator it) {
  if (it->first == 0) return 0.0;
  const double dt = period_of(it->second);
  const auto offset = [dt](const msg::JointState& s) {
    return static_cast<double>(s.stamp_ns()) - static_cast<double>(s.cycle()) * dt * 1e9;
  };
  double least = offset(it->second);
  auto a = r.state.lower_bound(it->first > 50 ? it->first - 50 : 0), b = r.state.upper_bound(it->first + 50);
  for (auto j = a; j != b; ++j) least = std::min(least, offset(j->second));
  return (offset(it->second) - least) * 1e-3;
}

/// The run of a kernel memory thread (StallProbe::runs) in the time the
/// command before state `it` was made in: from the tick of the state
/// before it (a period before that state was out, at the latest) to `it`.
/// A run there slows the sim's step or the chain after it (docs/SWAP.md,
/// "The kernel's memory monitor"); nullptr if none.
const test::StallProbe::Run* kernel_run_in_step(const RunRecord& r,
                                                std::map<std::uint64_t, msg::JointState>::const_iterator it) {
  const bool prev = it != r.state.begin() && std::prev(it)->first + 1 == it->first;
  return test::StallProbe::run_in_step(r.kernel_runs, prev ? std::prev(it)->second.stamp_ns() : -1,
                                       it->second.stamp_ns(), static_cast<std::int64_t>(period_of(it->second) * 1e9));
}

/// The platform stall on the sim's CPU that delayed the state before `it`
/// (StallProbe::delaying): the command for that state, which `it` should
/// have applied, then had that much less than its period. nullptr if none,
/// or if the state before `it` was not recorded.
const test::StallProbe::Stall* stall_delaying_state_before(
    const RunRecord& r, std::map<std::uint64_t, msg::JointState>::const_iterator it) {
  if (it == r.state.begin() || std::prev(it)->first + 1 != it->first) return nullptr;
  const auto p = std::prev(it);
  return test::StallProbe::delaying(r.stalls, test::kRealtimeSimCpu, p->second.stamp_ns(),
                                    static_cast<std::int64_t>(published_late_us(r, p) * 1e3),
                                    static_cast<std::int64_t>(period_of(it->second) * 1e9));
}

/// What of the machine's took the step before a state without a fresh
/// command, if anything: a platform stall in it, a stall that delayed the
/// state before it, or (neither) a kernel memory thread's run in it.
struct MachineTook {
  const test::StallProbe::Stall* stall = nullptr;
  const test::StallProbe::Stall* delayed = nullptr;
  const test::StallProbe::Run* kernel = nullptr;
  bool stalled() const { return stall != nullptr || delayed != nullptr; }
  bool any() const { return stalled() || kernel != nullptr; }
};
MachineTook machine_took(const RunRecord& r, std::map<std::uint64_t, msg::JointState>::const_iterator it) {
  MachineTook m;
  m.stall = stall_in_step(r, it);
  if (m.stall == nullptr) m.delayed = stall_delaying_state_before(r, it);
  if (!m.stalled()) m.kernel = kernel_run_in_step(r, it);
  return m;
}

/// The states of `r` in [from, to] without a fresh command: `n` in all,
/// `in_stall` of them in a step the platform stalled (StallProbe) or after
/// a state a stall delayed (stall_delaying_state_before), `in_kernel` of
/// the others in one in which a kernel memory thread ran; `at` lists the
/// first few, each with its stall, its kernel thread's run, or how long
/// after the state before it the command for that state was written.
struct Stale {
  std::uint64_t n = 0, in_stall = 0, in_kernel = 0;
  std::string at;
  std::uint64_t ours() const { return n - in_stall - in_kernel; }
};
Stale stale_between(const RunRecord& r, std::uint64_t from, std::uint64_t to) {
  Stale st;
  for (auto it = r.state.lower_bound(std::max<std::uint64_t>(from, 1)); it != r.state.end() && it->first <= to;
       ++it) {
    if (msg::fresh_command(it->second)) continue;
    ++st.n;
    const MachineTook m = machine_took(r, it);
    const auto& [stall, delayed, kernel] = m;
    if (m.stalled()) ++st.in_stall;
    if (kernel != nullptr) ++st.in_kernel;
    if (st.at.size() > 600) continue;
    char buf[160];
    if (stall != nullptr) {
      std::snprintf(buf, sizeof buf, " %llu (platform stall %.2f ms on cpu%d)",
                    static_cast<unsigned long long>(it->first),
                    static_cast<double>(stall->end_ns - stall->begin_ns) * 1e-6, stall->cpu);
    } else if (delayed != nullptr) {
      std::snprintf(buf, sizeof buf, " %llu (state %llu out %.0f us late after a platform stall %.2f ms on cpu%d)",
                    static_cast<unsigned long long>(it->first), static_cast<unsigned long long>(it->first - 1),
                    published_late_us(r, std::prev(it)),
                    static_cast<double>(delayed->end_ns - delayed->begin_ns) * 1e-6, delayed->cpu);
    } else if (kernel != nullptr) {
      std::snprintf(buf, sizeof buf, " %llu (%s ran %.2f ms, %.1f to %.1f ms before the state)",
                    static_cast<unsigned long long>(it->first), r.kernel_threads.at(kernel->thread).c_str(),
                    static_cast<double>(kernel->ran_ns) * 1e-6,
                    static_cast<double>(it->second.stamp_ns() - kernel->begin_ns) * 1e-6,
                    static_cast<double>(it->second.stamp_ns() - kernel->end_ns) * 1e-6);
    } else if (auto c = r.cmd.find(it->first - 1); c != r.cmd.end() && it != r.state.begin() &&
                                                     std::prev(it)->first + 1 == it->first) {
      std::snprintf(buf, sizeof buf, " %llu (state %llu out %.0f us later after its tick than the quickest nearby, "
                    "its command written %.0f us after it)",
                    static_cast<unsigned long long>(it->first), static_cast<unsigned long long>(it->first - 1),
                    published_late_us(r, std::prev(it)),
                    static_cast<double>(c->second.stamp_ns() - std::prev(it)->second.stamp_ns()) * 1e-3);
    } else {
      std::snprintf(buf, sizeof buf, " %llu (no command for %llu)", static_cast<unsigned long long>(it->first),
                    static_cast<unsigned long long>(it->first - 1));
    }
    st.at += buf;
  }
  return st;
}

/// `h` as "p50/p99/max" in µs, or "none" if it is empty.
std::string p50_p99_max(const runtime::DurationHistogram& h) {
  if (h.count() == 0) return "none";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.0f/%.0f/%.0f", h.percentile_us(0.5), h.percentile_us(0.99), h.max_us());
  return buf;
}

/// How long after each state of [from, to] the command for it was written
/// (the chain's latency: state out → command out), µs: median, 99th
/// percentile and largest, as "p50/p99/max".
std::string chain_latency(const RunRecord& r, std::uint64_t from, std::uint64_t to) {
  runtime::DurationHistogram h;
  for (auto it = r.state.lower_bound(from); it != r.state.end() && it->first <= to; ++it) {
    const auto c = r.cmd.find(it->first);
    if (c != r.cmd.end()) h.record_ns(c->second.stamp_ns() - it->second.stamp_ns());
  }
  return p50_p99_max(h);
}

/// How much later after its tick than the quickest nearby each state of
/// [from, to] was published (published_late_us), µs, as "p50/p99/max".
std::string state_lateness(const RunRecord& r, std::uint64_t from, std::uint64_t to) {
  runtime::DurationHistogram h;
  for (auto it = r.state.lower_bound(from); it != r.state.end() && it->first <= to; ++it) {
    h.record_ns(static_cast<std::int64_t>(published_late_us(r, it) * 1e3));
  }
  return p50_p99_max(h);
}

/// A count the swap run may reach when the runs without it had `alone`:
/// `alone` plus its spread, as a Poisson count, 4 standard deviations, + 2.
double with_spread(std::uint64_t alone) {
  const auto mean = static_cast<double>(alone);
  return mean + 4.0 * std::sqrt(mean) + 2.0;
}

/// The three runs a real-time swap is judged on, on the same graph and
/// seeds: the incumbent alone, the replacement alone, and the swap.
struct RealtimeTake {
  RunRecord base, repl, sw;
};

/// What a real-time swap is judged over: `n_joints` commanded joints, the
/// request at cycle `requested_at`, a run of `last` cycles; the window
/// runs from the request to `after` cycles past the takeover K, and the
/// run's own steps are taken from `steady_from` on.
struct RealtimeWindow {
  const char* what;
  std::size_t n_joints;
  std::uint64_t requested_at, last, after, steady_from;
  /// [from, to]: the request to K + after (the run's end at most); to the
  /// run's end if the swap was not done.
  std::pair<std::uint64_t, std::uint64_t> span(const RunRecord& sw) const {
    const bool done = !sw.swaps.empty() && sw.swaps.front().done;
    return {requested_at, done ? std::min<std::uint64_t>(sw.swaps.front().takeover_cycle + after, last - 1) : last - 1};
  }
  /// The optimizer's late joins a run may have (expect_realtime_swap).
  std::uint64_t late_bound() const { return last / 4; }
};

/// A swap in real time, against runs of the incumbent alone (`base`) and of
/// the replacement alone (`repl`). Every state the sim published carries
/// the cycle of the command applied over the step before it; one whose
/// command_cycle is not the previous cycle is a cycle without a fresh
/// command (a missed cycle). Over the swap, from its request (the
/// replacement's start-up included) to `after` cycles past the takeover K:
///  - the cycles around K (K-2 .. K+2) all have a fresh command, but for
///    one the machine took (below);
///  - the swap adds no missed cycles. A cycle missed in a step where the
///    platform stalled a CPU (no thread of ours could run for over 0.3 ms,
///    StallProbe), or right after a state such a stall on the sim's CPU
///    delayed (its command then had that much less than its period), or
///    where a kernel memory thread ran (kdamond: it slows the other CPU
///    2-3x on this VM, docs/SWAP.md), is the machine's, and is not
///    counted; a stall of the replacement's own start is not the
///    machine's (own_start_stalls). The others are held
///    to the same window of the runs without the swap plus its spread (a
///    Poisson bound, 4 standard deviations, +2): this 2-core VM also misses
///    the odd cycle with no swap and no stall (docs/SWAP.md);
///  - no component falls behind and no consumer degrades more often than
///    in the runs without the swap: a replacement's start-up must not take
///    the CPU from the incumbent or its neighbours;
/// and the step at K is bounded by the run's own steps away from it (from
/// `steady_from`: the humanoid's first seconds are the posture PD's
/// blend), and the tracking is no worse than the worse of the runs without
/// a swap.
void expect_realtime_swap(const RealtimeWindow& w, const RealtimeTake& t) {
  const auto& [base, repl, sw] = t;
  const char* what = w.what;
  const std::size_t n_joints = w.n_joints;
  const std::uint64_t requested_at = w.requested_at, last = w.last, steady_from = w.steady_from;
  SCOPED_TRACE(what);
  ASSERT_EQ(sw.swaps.size(), 1u);
  const auto& o = sw.swaps.front();
  ASSERT_TRUE(o.done) << o.why << replacement_log(sw);
  const std::uint64_t K = o.takeover_cycle;
  EXPECT_EQ(sw.replacement.swap_role(), static_cast<unsigned>(runtime::SwapRole::kLive));
  const auto [from, to] = w.span(sw);
  const auto seen = static_cast<std::uint64_t>(
      std::distance(sw.state.lower_bound(from), sw.state.upper_bound(to)));
  EXPECT_GT(seen, (to - from) * 9 / 10) << "states recorded over the swap";
  for (std::uint64_t k = K - 2; k <= K + 2; ++k) {
    auto it = sw.state.find(k);
    ASSERT_NE(it, sw.state.end()) << "no state recorded at cycle " << k << ", around the takeover " << K;
    if (msg::fresh_command(it->second)) continue;
    if (const MachineTook m = machine_took(sw, it); m.any()) {
      std::printf("real time, %s: cycle %llu, around the takeover %llu, missed in a step the machine took (%s)\n",
                  what, static_cast<unsigned long long>(k), static_cast<unsigned long long>(K),
                  m.stall != nullptr     ? "a platform stall"
                  : m.delayed != nullptr ? "a platform stall delayed the state before"
                                         : sw.kernel_threads.at(m.kernel->thread).c_str());
      continue;
    }
    ADD_FAILURE() << "no fresh command at cycle " << k << ", around the takeover " << K
                  << ", and no platform stall or kernel memory-thread run in its step";
  }
  const Stale stale = stale_between(sw, from, to);
  const Stale base_w = stale_between(base, from, to), repl_w = stale_between(repl, from, to);
  const std::uint64_t alone = std::max(base_w.ours(), repl_w.ours());
  EXPECT_LE(static_cast<double>(stale.ours()), with_spread(alone))
      << "the swap added missed cycles, at" << stale.at << " (request " << requested_at << ", takeover " << K
      << "); the runs without it missed " << alone
      << " outside platform stalls and kernel memory-thread runs in the same window (incumbent alone:"
      << base_w.at << "; replacement alone:" << repl_w.at << ")";
  EXPECT_LE(falling_behind(sw), std::max(falling_behind(base), falling_behind(repl)))
      << "components fell behind or consumers degraded during the swap:" << event_list(sw);
  // The optimizer served its cycles with their own inputs (its join
  // deadline, `join_deadline`): a cycle served with an older τ_ID, τ_CM,
  // balance command or reference counts as late. Without the join that was
  // every cycle but one or two (1 248 of 1 250 in an ID-model run at
  // 250 Hz, all of the humanoid's, all of the Calandra graph's). With it,
  // per run of 1 250-1 500 cycles (2026-12-20, six arm passes and fifteen
  // humanoid runs): 0-20 (ID model), 9-87 (humanoid), 10-49 (Calandra:
  // τ_CM comes about 1 ms after the state, 2.7 ms at its p99, past the
  // deadline when the machine stalls). Bound: a quarter of the run, far
  // from the loss of the join and clear of the noisy hours.
  // The optimizer's status must be there: a missing one counts nothing.
  // The runs without the swap are held to the same bound before any of
  // this is judged (alone_not_held): over it, the platform did not hold
  // real time, and the take is void. Under it but close, the swap run may
  // have as many as the worse of them plus its spread, as for the missed
  // cycles: on a machine computing slower the chain nears the deadline
  // with or without a swap (2026-12-21 22:33: 348 in the swap run, chain
  // p50 1.51-1.85 ms in all three runs against a 2 ms deadline).
  for (const RunRecord* r : {&base, &repl, &sw}) EXPECT_GT(r->wbo.cycles(), 0u) << "no status of the optimizer recorded";
  const std::uint64_t late_alone = std::max(base.wbo.late_inputs(), repl.wbo.late_inputs());
  EXPECT_LE(static_cast<double>(sw.wbo.late_inputs()),
            std::max(static_cast<double>(w.late_bound()), with_spread(late_alone)))
      << "the optimizer joined older inputs than its cycle's in " << sw.wbo.late_inputs() << " of "
      << sw.wbo.cycles() << " cycles of the swap run, " << late_alone << " in the worse run without the swap";
  EXPECT_FALSE(sw.sim_damped);
  const double step_swap = max_step(sw, K - 1, K + 2, n_joints);
  const double step_run =
      std::max(max_step(sw, steady_from, K - 10, n_joints), max_step(sw, K + 10, last - 1, n_joints));
  EXPECT_LE(step_swap, step_run);
  const Tracking e = expect_tracking_no_worse(base, repl, sw, n_joints);
  std::printf("real time, %s: takeover at cycle %llu (%.2f s from the request); over cycles %llu-%llu (%llu states) "
              "%llu without a fresh command, %llu of them in platform stalls and %llu while a kernel memory "
              "thread ran (without the swap: %llu/%llu/%llu and %llu/%llu/%llu)%s; sim missed %llu in the whole "
              "run (%llu incumbent alone, %llu replacement alone); "
              "step at K %.4g N m (run's own %.4g); tracking rms %.5f rad (incumbent alone %.5f, replacement "
              "alone %.5f); optimizer late %llu (incumbent alone %llu, replacement alone %llu); "
              "platform stalls: %s\n",
              what, static_cast<unsigned long long>(K), o.seconds, static_cast<unsigned long long>(from),
              static_cast<unsigned long long>(to), static_cast<unsigned long long>(seen),
              static_cast<unsigned long long>(stale.n), static_cast<unsigned long long>(stale.in_stall),
              static_cast<unsigned long long>(stale.in_kernel), static_cast<unsigned long long>(base_w.n),
              static_cast<unsigned long long>(base_w.in_stall), static_cast<unsigned long long>(base_w.in_kernel),
              static_cast<unsigned long long>(repl_w.n), static_cast<unsigned long long>(repl_w.in_stall),
              static_cast<unsigned long long>(repl_w.in_kernel),
              stale.at.empty() ? "" : (", at" + stale.at).c_str(),
              static_cast<unsigned long long>(sw.sim.missed_cycles()),
              static_cast<unsigned long long>(base.sim.missed_cycles()),
              static_cast<unsigned long long>(repl.sim.missed_cycles()), step_swap, step_run, e.sw, e.inc, e.repl,
              static_cast<unsigned long long>(sw.wbo.late_inputs()),
              static_cast<unsigned long long>(base.wbo.late_inputs()),
              static_cast<unsigned long long>(repl.wbo.late_inputs()), sw.stall_summary.c_str());
  for (const auto& x : sw.start_stalls) {
    std::printf("real time, %s: the replacement's start held cpu%d for %.2f ms, a stall counted as the swap's, "
                "not the platform's\n",
                what, x.cpu, static_cast<double>(x.end_ns - x.begin_ns) * 1e-6);
  }
  std::printf("real time, %s: chain latency (state to command, us, p50/p99/max) from the request to K: %s "
              "(incumbent alone %s, replacement alone %s); from K to the window's end: %s (%s, %s)\n",
              what, chain_latency(sw, from, K).c_str(), chain_latency(base, from, K).c_str(),
              chain_latency(repl, from, K).c_str(), chain_latency(sw, K, to).c_str(), chain_latency(base, K, to).c_str(),
              chain_latency(repl, K, to).c_str());
  // The replacement's start-up and the discovery it causes in the running
  // nodes fall in the first half second after the request (docs/SWAP.md,
  // "What a newcomer costs the running nodes").
  const auto half_second = static_cast<std::uint64_t>(std::lround(0.5 / period_of(sw.state.rbegin()->second)));
  const std::uint64_t startup_end = std::min<std::uint64_t>(K, from + half_second);
  std::printf("real time, %s: in the first 0.5 s after the request, chain latency %s (incumbent alone %s, replacement "
              "alone %s), the sim's states later after their tick than the quickest nearby by %s (%s, %s) us\n",
              what, chain_latency(sw, from, startup_end).c_str(), chain_latency(base, from, startup_end).c_str(),
              chain_latency(repl, from, startup_end).c_str(), state_lateness(sw, from, startup_end).c_str(),
              state_lateness(base, from, startup_end).c_str(), state_lateness(repl, from, startup_end).c_str());
  std::printf("real time, %s: without the swap, the same window's missed cycles: incumbent alone%s; replacement "
              "alone%s\n",
              what, base_w.at.empty() ? " none" : base_w.at.c_str(), repl_w.at.empty() ? " none" : repl_w.at.c_str());
  if (sw.pelvis_z0 > 0) {
    std::printf("real time, %s: pelvis at most %.1f mm below its start (incumbent alone %.1f, replacement alone %.1f)\n",
                what, 1e3 * pelvis_sag(sw), 1e3 * pelvis_sag(base), 1e3 * pelvis_sag(repl));
  }
}

/// A swap run in which a CPU spent more than this share in platform
/// stalls (StallProbe::stall_share: no thread of ours could run there)
/// and that failed a check of the swap does not count against the swap.
/// On this VM (2026-12-21): swap runs that passed every check of the swap
/// had 0.02-3.87 % per CPU (five swap runs: two clean-clone CI logs, one
/// test run); the humanoid's runs without a swap fell at 1.7 and 2.2 %.
/// The probe is above every thread of ours; what the swap adds to it is the few
/// milliseconds of kernel work of the replacement's exec (Known limits in
/// docs/SWAP.md), against the tens of milliseconds that 1 % of a run of
/// several seconds is.
constexpr double kPlatformStallShare = 0.01;
/// A run without the swap that misses more than this share of its
/// window's cycles outside stalls and kernel memory-thread runs did not
/// hold real time: those runs missed 0-8 per window in the quiet hours
/// (docs/SWAP.md), 180-800 of about 875 in the spells.
constexpr double kPlatformMissShare = 0.02;
/// How many takes a real-time swap test makes at most.
constexpr int kRealtimeTakes = 3;

/// Why the runs without the swap in take `t` are no measure to hold the
/// swap run to, "" if they are: one over its own bounds (missed cycles
/// over kPlatformMissShare of the window, the optimizer's late joins, the
/// humanoid's stand). Nothing the swap does is in those runs: over their
/// bounds, the platform did not hold real time, and a swap run compared
/// with them proves nothing either way.
std::string alone_not_held(const RealtimeWindow& w, const RealtimeTake& t) {
  std::string why;
  char buf[240];
  const auto [from, to] = w.span(t.sw);
  const std::pair<const RunRecord*, const char*> runs[] = {{&t.base, "incumbent alone"},
                                                           {&t.repl, "replacement alone"}};
  for (const auto& [r, name] : runs) {
    const std::size_t before = why.size();
    const Stale stale = stale_between(*r, from, to);
    const auto cycles = static_cast<double>(to - from + 1);
    if (static_cast<double>(stale.ours()) > kPlatformMissShare * cycles) {
      std::snprintf(buf, sizeof buf, "%s%s: %llu of cycles %llu-%llu without a fresh command outside stalls (over %.0f %%), at",
                    why.empty() ? "" : "; ", name, static_cast<unsigned long long>(stale.ours()),
                    static_cast<unsigned long long>(from), static_cast<unsigned long long>(to),
                    100.0 * kPlatformMissShare);
      why += buf + stale.at;
    }
    if (r->wbo.late_inputs() > w.late_bound()) {
      std::snprintf(buf, sizeof buf, "%s%s: the optimizer joined older inputs in %llu of %llu cycles (over %llu)",
                    why.empty() ? "" : "; ", name, static_cast<unsigned long long>(r->wbo.late_inputs()),
                    static_cast<unsigned long long>(r->wbo.cycles()), static_cast<unsigned long long>(w.late_bound()));
      why += buf;
    }
    if (r->pelvis_z0 > 0 && pelvis_sag(*r) >= kPelvisSagLimit) {
      std::snprintf(buf, sizeof buf, "%s%s: the pelvis went %.1f mm below its start", why.empty() ? "" : "; ", name,
                    1e3 * pelvis_sag(*r));
      why += buf;
    }
    if (why.size() != before && !r->state.empty()) {
      // The budget, to tell a machine that computes slowly from one that
      // stalls: the sim's step and the chain after it share each period.
      std::snprintf(buf, sizeof buf, "; %s: the sim's step took %.0f us at the mean, state to command %s us "
                    "(p50/p99/max), of a %.0f us period", name, r->sim.compute_us_mean(),
                    chain_latency(*r, from, to).c_str(), 1e6 * period_of(r->state.rbegin()->second));
      why += buf;
    }
  }
  return why;
}

/// Why the swap run's own platform did not hold real time, "" if it did:
/// a CPU in stalls over kPlatformStallShare of the run.
std::string swap_run_stalled(const RealtimeTake& t) {
  std::string why;
  char buf[160];
  for (std::size_t cpu = 0; cpu < 2; ++cpu) {
    if (t.sw.stall_share[cpu] <= kPlatformStallShare) continue;
    std::snprintf(buf, sizeof buf, "%scpu%zu stalled %.1f %% of the swap run (over %.0f %%; hypervisor steal %.1f %%)",
                  why.empty() ? "" : "; ", cpu, 100.0 * t.sw.stall_share[cpu], 100.0 * kPlatformStallShare,
                  100.0 * t.sw.steal_share[cpu]);
    why += buf;
  }
  return why;
}

/// "incumbent alone a/b %, replacement alone c/d %, swap e/f %": each run's
/// stall share per CPU, for the output.
std::string stall_shares(const RealtimeTake& t) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "incumbent alone %.2f/%.2f %%, replacement alone %.2f/%.2f %%, swap %.2f/%.2f %%",
                100.0 * t.base.stall_share[0], 100.0 * t.base.stall_share[1], 100.0 * t.repl.stall_share[0],
                100.0 * t.repl.stall_share[1], 100.0 * t.sw.stall_share[0], 100.0 * t.sw.stall_share[1]);
  return buf;
}

/// A real-time swap test's outcome: the take that was judged, or none if
/// every take was void (`void_why` says why).
struct RealtimeVerdict {
  std::optional<RealtimeTake> take;
  std::string void_why;
};

/// Takes the three runs (`base_run`, `repl_run`, `swap_run`) and judges
/// the swap run (expect_realtime_swap) against the runs without it. A
/// real-time run is at the platform's mercy: this VM has spells in which
/// the hypervisor takes the CPUs for milliseconds at a time, and in them
/// the runs without a swap miss most cycles and the humanoid falls with no
/// swap at all (2026-12-21, 18:34: 818 of 875 cycles in the incumbent-alone
/// run, every run fell). So a take is void, printed with why and taken
/// again, when
///  - a run without the swap is over its own bounds (alone_not_held): the
///    swap is not judged on it;
///  - or the swap run failed a check in a run whose platform stalled
///    (swap_run_stalled): its failures are printed, and do not count.
/// A take that fails a check of the swap otherwise is printed with every
/// failure and taken once more; the next take not void is what counts. A
/// swap that costs cycles every time still fails; one that costs them in
/// one take of two would not. Up to kRealtimeTakes takes in all: if all
/// were void, nothing was judged, and the test says so and skips
/// (realtime_skip); if the only take not void failed, it fails the test.
/// Lock-step, where timing plays no part, every check counts the first
/// time.
RealtimeVerdict realtime_swap_checked(const RealtimeWindow& w, const std::function<RunRecord()>& base_run,
                                      const std::function<RunRecord()>& repl_run,
                                      const std::function<RunRecord()>& swap_run) {
  struct Failure {
    std::string file;
    int line;
    std::string message;
  };
  RealtimeVerdict v;
  std::optional<RealtimeTake> failed;  // the last take judged that failed
  std::vector<Failure> failed_with;
  const auto void_take = [&](int i, const std::string& why) {
    std::printf("real time, %s: take %d of %d is void: %s\n", w.what, i, kRealtimeTakes, why.c_str());
    v.void_why += (v.void_why.empty() ? "take " : "; take ") + std::to_string(i) + ": " + why;
  };
  for (int i = 1; i <= kRealtimeTakes; ++i) {
    RealtimeTake take{base_run(), repl_run(), swap_run()};
    std::printf("real time, %s: take %d, stall share per CPU (0/1): %s\n", w.what, i, stall_shares(take).c_str());
    if (const std::string why = alone_not_held(w, take); !why.empty()) {
      void_take(i, "the runs without the swap did not hold real time: " + why);
      continue;
    }
    ::testing::TestPartResultArray results;
    {
      ::testing::ScopedFakeTestPartResultReporter intercept(
          ::testing::ScopedFakeTestPartResultReporter::INTERCEPT_ONLY_CURRENT_THREAD, &results);
      expect_realtime_swap(w, take);
    }
    if (results.size() == 0) {
      v.take = std::move(take);
      return v;
    }
    std::vector<Failure> now;
    for (int j = 0; j < results.size(); ++j) {
      const auto& f = results.GetTestPartResult(j);
      now.push_back({f.file_name() ? f.file_name() : "?", f.line_number(), f.message()});
    }
    const std::string stalled = swap_run_stalled(take);
    const bool second = failed.has_value() && stalled.empty();
    std::printf("real time, %s: take %d failed %zu check(s)%s\n", w.what, i, now.size(),
                !stalled.empty() ? " in a swap run whose platform stalled; they do not count:"
                : second         ? "; it is the second take judged, and it counts:"
                                 : ":");
    for (const Failure& f : now) std::printf("  %s:%d: %s\n", f.file.c_str(), f.line, f.message.c_str());
    if (!stalled.empty()) {
      void_take(i, std::to_string(now.size()) + " check(s) of the swap failed while " + stalled);
      continue;
    }
    failed_with = std::move(now);
    failed = std::move(take);
    if (second) break;
  }
  if (!failed) return v;
  for (const Failure& f : failed_with) ADD_FAILURE_AT(f.file.c_str(), f.line) << f.message;
  v.take = std::move(failed);
  return v;
}

/// The same, for the usual take: `graph` alone (the incumbent), `graph_repl`
/// alone (the replacement), and `graph` with `req` at the window's request
/// cycle, each in real time under `dir`.
RealtimeVerdict realtime_swap_checked(const RealtimeWindow& w, const std::string& graph, const std::string& graph_repl,
                                      const test::TempDir& dir, const launcher::SwapRequest& req) {
  return realtime_swap_checked(
      w, [&] { return run_graph(graph, kDomainRealtime, dir); },
      [&] { return run_graph(graph_repl, kDomainRealtime, dir); },
      [&] { return run_graph(graph, kDomainRealtime, dir, req, w.requested_at); });
}

/// The test's message when realtime_swap_checked judged nothing.
std::string realtime_skip(const RealtimeVerdict& v) {
  return "all " + std::to_string(kRealtimeTakes) +
         " takes were void, the platform not holding real time, so the swap was not judged (docs/SWAP.md, \"A take "
         "the platform did not hold\"): " + v.void_why;
}

// The arms' real-time tick: 250 Hz. At 500 Hz this machine misses 0-6
// cycles per 5 s with no swap at all (the Calandra graph's eight processes,
// or the ID-model graph, on two cores), and a replacement's start-up on the
// shared core (loading a model, matching) added up to 12 more
// (docs/SWAP.md); SKINWBC_TEST_ARM_RT_DT sets another tick.
double arm_rt_dt() {
  const char* env = std::getenv("SKINWBC_TEST_ARM_RT_DT");
  return env ? std::atof(env) : kArmRealtimeDt;
}

// The ID-model graph at the arm's real-time tick (arm_rt_dt), the ID model
// swapped live for one with the robot's true masses (mass_scale 1.2 -> 1.0:
// the CAD corrected), 2 s into a 6 s run.
TEST(LiveSwap, IdModelInRealTime) {
  test::TempDir dir;
  const double dt = arm_rt_dt();
  const GraphEdit rt = realtime(edit(deploy("arm_pd_id.xml"), {}), dt, 6, test::kIdModelRealtime);
  const GraphEdit fixed =
      realtime(edit(deploy("arm_pd_id.xml"), {{"id_model", "mass_scale", "1.0"}}), dt, 6, test::kIdModelRealtime);
  launcher::SwapRequest req;
  req.target = "id_model";
  req.set = {{"mass_scale", "1.0"}};
  const auto at = static_cast<std::uint64_t>(std::lround(2.0 / dt));
  const auto last = static_cast<std::uint64_t>(std::lround(6.0 / dt));
  const std::string graph = write_graph(dir, "rt", rt), graph_fixed = write_graph(dir, "rt_fixed", fixed);
  const RealtimeVerdict v = realtime_swap_checked(
      {"ID model rigid body 1.2 -> 1.0", 4, at, last, 300, 100}, graph, graph_fixed, dir, req);
  if (!v.take) GTEST_SKIP() << realtime_skip(v);
}

// The humanoid's balance controller, pole placement -> LQR, at 250 Hz: the
// sim alone on CPU 0; the ID model / state estimator, the balance
// controller, the optimizer and the trajectory on CPU 1, the optimizer on
// top so that a replacement's start-up cannot delay it. It waits until
// `join_deadline` (half the period after the state) for the balance
// command of the dynamics' own cycle.
// Without that wait it ran first on each dynamics sample and took the
// cycle before's command, every cycle: at 250 Hz that 4 ms of delay in the
// balance loop made the pole-placement runs sag 69-76 mm and one swap run
// fall (at 400 Hz it stood).
// The chain state -> dynamics -> balance -> command takes about 0.8 ms at
// the median; at 400 Hz, beside the sim's 0.8 ms step, this machine
// missed 0.2-0.7 % of the cycles with or without a swap, at 250 Hz
// 0-8 in 1 500, most on DAMON's 0.51 s beat (docs/SWAP.md). (250 Hz used
// to fell the robot: the posture PD's limit cycle, docs/YAMANE.md.)
// SKINWBC_TEST_HUMANOID_RT_DT sets another tick.
TEST(LiveSwap, BalancePolePlacementToLqrInRealTime) {
  test::TempDir dir;
  const char* env = std::getenv("SKINWBC_TEST_HUMANOID_RT_DT");
  const double dt = env ? std::atof(env) : 0.004;
  const std::string dts = test::param_text(dt);
  constexpr test::RealtimePlace kHumanoidRealtime[] = {
      {"wbo", 58, true}, {"humanoid_id", 56, true}, {"balance", 54, false}, {"trajectory", 50, false}};
  GraphEdit pole = realtime(edit(deploy("humanoid_stand.xml"), {{"balance", "dt", dts}, {"trajectory", "dt", dts}}),
                            dt, 6, kHumanoidRealtime);
  GraphEdit lqr = pole;
  lqr.params.emplace_back("balance", "design", "lqr");
  launcher::SwapRequest req;
  req.target = "balance";
  req.set = {{"design", "lqr"}};
  const std::string graph = write_graph(dir, "pole_rt", pole), graph_lqr = write_graph(dir, "lqr_rt", lqr);
  const auto at = static_cast<std::uint64_t>(std::lround(2.5 / dt));
  const RealtimeVerdict v = realtime_swap_checked(
      {"balance pole placement -> LQR", 28, at, static_cast<std::uint64_t>(std::lround(6.0 / dt)), 500,
       static_cast<std::uint64_t>(std::lround(2.2 / dt))},
      graph, graph_lqr, dir, req);
  if (!v.take) GTEST_SKIP() << realtime_skip(v);
}

// The Calandra graph on the wall clock: eight processes, the sim alone on
// CPU 0 and the seven others on CPU 1 (tests/support/realtime_placement.h,
// by which the deploy benchmark places it too).
GraphEdit arm_realtime(GraphEdit e) { return realtime(std::move(e), arm_rt_dt(), 5, test::kCalandraRealtime); }

TEST_F(ArmSwap, GatingThresholdToSvmInRealTime) {
  const std::string graph = write_graph(*dir_, "gate_rt", arm_realtime(arm()));
  const double dt = arm_rt_dt();
  const auto at = static_cast<std::uint64_t>(std::lround(1.5 / dt));
  const auto last = static_cast<std::uint64_t>(std::lround(5.0 / dt));
  const std::string graph_svm = write_graph(*dir_, "gate_svm_rt", arm_realtime(with_svm_gating(arm())));
  const RealtimeVerdict v = realtime_swap_checked({"gating threshold -> SVM", 4, at, last, 500, 100}, graph,
                                                  graph_svm, *dir_, svm_gating_swap());
  if (!v.take) GTEST_SKIP() << realtime_skip(v);
}

// During contact. At the real-time tick the arm meets the bottle later than
// in lock-step: expert0 is active from about 3.75 s on (skinwbc echo tau_cm),
// not over 1.0-2.4 s. Requested at 2.6 s, the replacement's start-up (about
// 0.5 s at normal priority), its 200-cycle warm-up (0.8 s at 250 Hz) and the
// margin put the takeover at about 4.2 s, in that contact, and the
// comparison up to D over its start. (Requested at 1.1 s or 0.3 s both
// experts were compared while inactive: difference 0.)
TEST_F(ArmSwap, ContactModelOldToRetrainedInRealTime) {
  const std::string graph = write_graph(*dir_, "cm_rt", arm_realtime(arm()));
  const double dt = arm_rt_dt();
  const auto at = static_cast<std::uint64_t>(std::lround(2.6 / dt));
  const auto last = static_cast<std::uint64_t>(std::lround(5.0 / dt));
  const std::string graph_new = write_graph(*dir_, "cm_new_rt", arm_realtime(with_retrained_expert(arm())));
  // On the take that counts, the shadow compared the experts while active.
  const RealtimeVerdict v = realtime_swap_checked(
      {"contact model old -> retrained", 4, at, last, 300, 100}, graph, graph_new, *dir_, retrained_expert_swap());
  if (!v.take) GTEST_SKIP() << realtime_skip(v);
  ASSERT_FALSE(v.take->sw.swaps.empty());
  EXPECT_GT(v.take->sw.swaps.front().diff_max, 0.0) << "the two models were compared while the expert was active";
}

}  // namespace
