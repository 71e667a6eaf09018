/// skinwbc_deploy_bench: what deploying, swapping and supervising cost, on
/// the real graphs (docs/PERFORMANCE.md, "Deploy, swap, failover").
///
///   skinwbc_deploy_bench up [--model M]  time from `up` to all-active, per shipped graph
///   skinwbc_deploy_bench swap      live-swap takeover time (humanoid balance, lock-step)
///   skinwbc_deploy_bench failover  kill -9 of each humanoid component: to noticed, to restarted-active
///   skinwbc_deploy_bench realtime  60 s at 1 kHz in real time with a swap in the middle: missed cycles
///   skinwbc_deploy_bench hangs --model M  graph-ups of the real-time Calandra graph: how many hang
///   skinwbc_deploy_bench newcomers  participants joining a real-time loop: what their discovery costs it
///
/// It reports; it asserts nothing (a benchmark's numbers depend on the
/// machine and its load).
#include <CLI/CLI.hpp>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <tinyxml2.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <numeric>
#include <optional>
#include <thread>
#include <vector>

#include "components/launcher/events.h"
#include "components/launcher/graph_edit.h"
#include "components/launcher/supervisor.h"
#include "components/runtime/inbox.h"
#include "components/runtime/stats.h"
#include "components/runtime/types.h"
#include "tests/support/realtime_placement.h"
#include "tests/support/stall_probe.h"

using namespace skinwbc;
namespace fs = std::filesystem;
using Steady = std::chrono::steady_clock;

namespace {

std::string g_deploy;  // the deploy/ folder
int g_domain = 150;

double seconds_since(Steady::time_point t) { return std::chrono::duration<double>(Steady::now() - t).count(); }

/// Where this run's edited graphs go; removed at exit.
fs::path graphs_dir() { return fs::temp_directory_path() / ("skinwbc_deploy_bench_" + std::to_string(getpid())); }

/// A copy of deploy/<name> with `edits` (component, param, value) in graphs_dir().
std::string edited(const std::string& name, const std::vector<std::array<std::string, 3>>& edits,
                   const std::string& tag) {
  tinyxml2::XMLDocument doc;
  const std::string src = g_deploy + "/" + name;
  if (doc.LoadFile(src.c_str()) != tinyxml2::XML_SUCCESS) throw std::runtime_error("cannot read " + src);
  auto* root = doc.RootElement();
  for (const auto& [comp, param, value] : edits) {
    auto* c = launcher::find_component(root, comp);
    if (c == nullptr) throw std::runtime_error(src + ": no component " + comp);
    launcher::set_param(c, param, value);
  }
  launcher::anchor_relative_paths(root, g_deploy);
  const fs::path dir = graphs_dir();
  fs::create_directories(dir);
  const std::string out = (dir / (tag + ".xml")).string();
  doc.SaveFile(out.c_str());
  return out;
}

struct Stats {
  double min = 0, median = 0, max = 0;
};
Stats stats(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  if (v.empty()) return {};
  return {v.front(), v[v.size() / 2], v.back()};
}

void wait_sim_cycle(launcher::Supervisor& sup, std::uint64_t cycle) {
  while (sup.step(std::chrono::milliseconds(2))) {
    const auto* s = sup.runner().status("sim");
    if (s != nullptr && s->cycle() >= cycle) return;
  }
}

/// `model`: a GP contact model for arm_calandra.xml's expert0; empty, and
/// that graph is left out.
int bench_up(int reps, const std::string& model) {
  std::vector<std::string> graphs = {"arm_pd.xml",        "arm_pd_id.xml",       "arm_pd_bottle.xml",
                                     "arm_pd_realtime.xml", "humanoid_stand.xml", "humanoid_teapot.xml"};
  if (!model.empty()) {
    if (!fs::is_regular_file(model)) throw std::runtime_error("--model " + model + ": no such file");
    graphs.push_back("arm_calandra.xml");
  }
  std::printf("time from `up` (parse, check, spawn in start order) to every component active, %d runs each:\n", reps);
  std::printf("  %-22s %11s %8s %8s %8s\n", "graph", "components", "min s", "median s", "max s");
  for (const auto& g : graphs) {
    std::vector<double> t;
    std::size_t n = 0;
    for (int r = 0; r < reps; ++r) {
      const auto t0 = Steady::now();
      launcher::SupervisorOptions so;
      so.graph_path = g == "arm_calandra.xml" ? edited(g, {{"expert0", "model", fs::absolute(model).string()}}, "up")
                                              : edited(g, {}, "up");
      so.domain = g_domain;
      launcher::Supervisor sup(so);
      sup.up();
      t.push_back(seconds_since(t0));
      n = sup.members().size();
      sup.down("bench");
      launcher::clean_stale_shm();
    }
    const Stats s = stats(t);
    std::printf("  %-22s %11zu %8.2f %8.2f %8.2f\n", g.c_str(), n, s.min, s.median, s.max);
    std::fflush(stdout);
  }
  if (model.empty()) {
    std::printf("  (arm_calandra.xml needs a trained contact model: --model, e.g. "
                "calandra_results/models/cm_bottle.model from `skinwbc_experiment calandra`)\n");
  }
  return 0;
}

int bench_swap(int reps) {
  launcher::SupervisorOptions so;
  so.graph_path = edited("humanoid_stand.xml", {{{"sim", "duration", "600"}}}, "swap");
  so.domain = g_domain;
  launcher::Supervisor sup(so);
  sup.up();
  wait_sim_cycle(sup, 1500);  // 3 s: after the blend and the IV-B estimates
  std::printf("live swap of the humanoid's balance controller in lock-step (warm-up 200 cycles, margin 0.2 s):\n");
  std::printf("  %-34s %10s %10s %10s %12s %10s\n", "swap", "to order s", "order->done", "total s", "takeover at",
              "max diff m");
  std::string target = "balance";
  for (int r = 0; r < reps; ++r) {
    launcher::SwapRequest req;
    req.target = target;
    // pole placement -> LQR, then LQR -> LQR with another control weight,
    // back and forth. (Swapping back to pole placement late in a run: the
    // new controller diverged in shadow, docs/SWAP.md "Known limits".)
    req.set = {{"design", "lqr"}, {"lqr_r", r % 2 == 0 ? "0.01" : "0.02"}};
    // A COP 5 cm off the incumbent's is no longer the same balance: abandon
    // (a pole-placement controller started late in a run was seen to diverge).
    req.tolerance = 0.05;
    const auto t0 = Steady::now();
    sup.begin_swap(req);
    double t_order = 0;
    while (sup.swapping() && sup.step(std::chrono::milliseconds(1))) {
      if (t_order == 0) {
        for (const auto& e : sup.runner().events()) {
          if (e.kind == launcher::EventKind::kSwapTakeover && e.steady >= t0) t_order = seconds_since(t0);
        }
      }
    }
    const auto& o = sup.swaps().back();
    std::printf("  %-34s %10.3f %10.3f %10.3f %12llu %10.2g%s\n",
                (target + " -> lqr r=" + req.set[1].second).c_str(), t_order, o.seconds - t_order, o.seconds,
                static_cast<unsigned long long>(o.takeover_cycle), o.diff_max, o.done ? "" : ("  FAILED: " + o.why).c_str());
    std::fflush(stdout);
    if (!o.done) break;
    target = o.replacement;
  }
  const auto* sim = sup.runner().status("sim");
  if (sim != nullptr) {
    std::printf("  sim: %llu cycles, %llu missed, %llu late\n", static_cast<unsigned long long>(sim->cycle()),
                static_cast<unsigned long long>(sim->missed_cycles()), static_cast<unsigned long long>(sim->late_inputs()));
  }
  sup.down("bench");
  launcher::clean_stale_shm();
  return 0;
}

int bench_failover() {
  launcher::SupervisorOptions so;
  so.graph_path = edited("humanoid_stand.xml", {{{"sim", "duration", "600"}}}, "failover");
  so.domain = g_domain;
  so.edit_spec = [](runtime::GraphSpec& g) {
    for (auto& c : g.components) {
      if (c.name != "sim") {
        c.restart = runtime::RestartPolicy::kAlways;
        c.max_restarts = 10;
      }
    }
  };
  launcher::Supervisor sup(so);
  sup.up();
  wait_sim_cycle(sup, 1500);
  std::printf("kill -9 of each humanoid component in lock-step, restart policy always:\n");
  std::printf("  %-12s %14s %16s %18s\n", "component", "to noticed ms", "to respawned ms", "to active again ms");
  for (const std::string name : {"trajectory", "balance", "humanoid_id", "wbo"}) {
    const pid_t pid = sup.runner().pid(name);
    const std::size_t seen = sup.runner().events().size();
    const auto t0 = Steady::now();
    kill(pid, SIGKILL);
    double died = -1, restarted = -1, active = -1;
    const auto limit = t0 + std::chrono::seconds(60);
    while (active < 0 && Steady::now() < limit && sup.step(std::chrono::milliseconds(0))) {
      const auto& ev = sup.runner().events();
      for (std::size_t i = seen; i < ev.size(); ++i) {
        if (ev[i].component != name) continue;
        const double ms = std::chrono::duration<double, std::milli>(ev[i].steady - t0).count();
        if (ev[i].kind == launcher::EventKind::kDied && died < 0) died = ms;
        if (ev[i].kind == launcher::EventKind::kRestarted && restarted < 0) restarted = ms;
        if (ev[i].kind == launcher::EventKind::kActive && restarted >= 0 && active < 0) active = ms;
      }
    }
    std::printf("  %-12s %14.1f %16.1f %18.1f\n", name.c_str(), died, restarted, active);
    std::fflush(stdout);
    // Let the loop run a while with the newcomer before the next kill.
    const auto* sim = sup.runner().status("sim");
    wait_sim_cycle(sup, (sim ? sim->cycle() : 0) + 500);
  }
  const auto* sim = sup.runner().status("sim");
  if (sim != nullptr) {
    std::printf("  sim after the four: cycle %llu, %llu missed, flags 0x%x\n", static_cast<unsigned long long>(sim->cycle()),
                static_cast<unsigned long long>(sim->missed_cycles()), static_cast<unsigned>(sim->flags()));
  }
  sup.down("bench");
  launcher::clean_stale_shm();
  return 0;
}

/// `param` = `value` on the sim and on every component of `places`
/// (RealtimePlace entries, as realtime_edits takes them).
template <typename Places>
void set_on_every_node(std::vector<test::ParamEdit>& edits, const Places& places, const std::string& param,
                       const std::string& value) {
  edits.push_back({"sim", param, value});
  for (const auto& p : places) edits.push_back({p.component, param, value});
}

int bench_realtime(double duration, int probe_us, int cpu_latency_us) {
  // The ID-model graph on the wall clock at 1 kHz, pinned as
  // deploy/arm_pd_realtime.xml pins it: the sim alone on CPU 0 at priority 60,
  // the rest on CPU 1. In the middle, the ID model is swapped live for one
  // with the robot's true masses (mass_scale 1.2 -> 1.0: the CAD corrected).
  launcher::SupervisorOptions so;
  // dt: the graph's own 1 ms.
  auto edits = test::realtime_edits(0.001, duration, test::kIdModelRealtime);
  // Each node's CPU-latency request (components/runtime/cpu_latency.h):
  // -1 lets the idle CPUs halt, as before the nodes made one.
  set_on_every_node(edits, test::kIdModelRealtime, "cpu_latency_us", std::to_string(cpu_latency_us));
  so.graph_path = edited("arm_pd_id.xml", edits, "realtime");
  so.domain = g_domain;
  // The platform's own stalls over the same run: the misses they explain
  // are the machine's (tests/support/stall_probe.h). --probe-us 0 runs
  // without it, to see what the probe itself costs the loop.
  std::optional<test::StallProbe> probe;
  if (probe_us > 0) probe.emplace(std::vector<int>{0, 1}, std::chrono::microseconds(probe_us));
  launcher::Supervisor sup(so);
  // Every state the sim publishes says which command it applied over the
  // step before it: a state without a fresh command is a cycle missed at a
  // tick, and its step either overlapped a platform stall or did not.
  struct Tick {
    std::uint64_t cycle;
    std::int64_t stamp_ns;
    bool fresh;
  };
  std::vector<Tick> ticks;
  ticks.reserve(static_cast<std::size_t>(duration * 1000) + 1000);
  auto state_in = std::make_unique<runtime::Inbox<msg::JointState, 4096>>(sup.runner().participant(), "joint_state",
                                                                          runtime::qos::kControl);
  msg::JointState st{};
  auto drain = [&] {
    std::int64_t arrival = 0;
    while (state_in->take(st, arrival)) {
      ticks.push_back({st.cycle(), st.stamp_ns(), msg::fresh_command(st)});
    }
  };
  sup.up();
  const std::uint64_t half = static_cast<std::uint64_t>(duration * 1000 / 2);
  std::uint64_t missed_before = 0;
  while (sup.step(std::chrono::milliseconds(2))) {
    drain();
    const auto* s = sup.runner().status("sim");
    if (s != nullptr && s->cycle() >= half) {
      missed_before = s->missed_cycles();
      break;
    }
  }
  launcher::SwapRequest req;
  req.target = "id_model";
  req.set = {{"mass_scale", "1.0"}};
  sup.begin_swap(req);
  while (sup.swapping() && sup.step(std::chrono::milliseconds(2))) drain();
  const std::uint64_t missed_after_swap = sup.runner().status("sim")->missed_cycles();
  while (!sup.sim_finished() && sup.step(std::chrono::milliseconds(2))) drain();
  for (int i = 0; i < 30; ++i) {
    sup.step(std::chrono::milliseconds(10));
    drain();
  }
  const auto* sim = sup.runner().status("sim");
  const auto& o = sup.swaps().back();
  std::printf("real time, 1 kHz, %.0f s, arm PD+ID, ID model swapped live at %.0f s, CPU latency request %s:\n",
              duration, duration / 2, cpu_latency_us < 0 ? "none" : (std::to_string(cpu_latency_us) + " us").c_str());
  std::printf("  swap: %s, takeover at cycle %llu, %.2f s from the request, shadow max diff %.3g N m\n",
              o.done ? "done" : ("FAILED " + o.why).c_str(), static_cast<unsigned long long>(o.takeover_cycle), o.seconds,
              o.diff_max);
  std::printf("  sim: %llu cycles, %llu missed in all (%llu before the swap, %llu during it), %llu late, "
              "latency p99 %.1f us\n",
              static_cast<unsigned long long>(sim->cycle()), static_cast<unsigned long long>(sim->missed_cycles()),
              static_cast<unsigned long long>(missed_before),
              static_cast<unsigned long long>(missed_after_swap - missed_before),
              static_cast<unsigned long long>(sim->late_inputs()), sim->latency_us_p99());
  if (probe) probe->stop();
  std::sort(ticks.begin(), ticks.end(), [](const Tick& a, const Tick& b) { return a.cycle < b.cycle; });
  std::uint64_t states = 0, stale = 0, in_stall = 0, in_kernel = 0;
  for (std::size_t i = 1; i < ticks.size(); ++i) {
    if (ticks[i].cycle == 0) continue;  // cycle 0, re-sent until the first command
    ++states;
    if (ticks[i].fresh) continue;
    ++stale;
    const std::int64_t prev = ticks[i - 1].cycle + 1 == ticks[i].cycle ? ticks[i - 1].stamp_ns : -1;
    if (probe && test::StallProbe::in_step(probe->stalls(), prev, ticks[i].stamp_ns, 1'000'000) != nullptr) {
      ++in_stall;
    } else if (probe && test::StallProbe::run_in_step(probe->runs(), prev, ticks[i].stamp_ns, 1'000'000) != nullptr) {
      ++in_kernel;
    }
  }
  std::printf("  states without a fresh command (no new command at the tick, or a late one): %llu of %llu, %llu of "
              "them in a step the platform stalled, %llu of the others while a kernel memory thread ran\n",
              static_cast<unsigned long long>(stale), static_cast<unsigned long long>(states),
              static_cast<unsigned long long>(in_stall), static_cast<unsigned long long>(in_kernel));
  if (probe) {
    std::printf("  platform stalls (no thread of ours could run for over 0.3 ms; probe every %d us): %s\n", probe_us,
                probe->summary().c_str());
  } else {
    std::printf("  platform stalls: not watched (--probe-us 0), so none is told apart\n");
  }
  sup.down("bench");
  launcher::clean_stale_shm();
  return 0;
}

/// What newcomers to the domain cost a running real-time loop: the ID-model
/// graph at 1 kHz, pinned as `realtime` pins it, and every 1.5 s a
/// participant joins the domain (a reader of joint_state and of reference,
/// as a swap's replacement or a restarted component has), stays 0.5 s and
/// leaves. Over the 0.4 s after each join, after each leave, and in the
/// quiet 0.4 s before the next join: the states without a fresh command,
/// the windows in which the sim published a state 1.5 ms or more later
/// after its tick than the state before it, and the chain's latency (state
/// to command of the same cycle). `rounds` graph-ups per setting of every node's
/// dds_background_priority (node.h: 2, below the loops; 0, at the loop's
/// own priority, as before), alternated. Without `state_reader` the
/// newcomer reads reference only: its discovery without the history the
/// sim's joint_state writer owes a new reader (thread_roles.h).
/// SKINWBC_BENCH_DUMP=PATH writes each graph-up's states, joins and stalls
/// to PATH.<round>.<priority>, for a look at the time line.
int bench_newcomers(int rounds, int joins, int probe_us, bool state_reader) {
  struct Window {
    std::uint64_t states = 0, stale = 0, stale_in_stall = 0;
    runtime::DurationHistogram chain;
    // Delays: a state out at least 1.5 ms later after its tick than the
    // state before it. How many windows had one, and the largest of each.
    std::uint64_t windows = 0, delayed = 0;
    double delay_min_ms = 0.0, delay_max_ms = 0.0;
  };
  constexpr double kWarmup = 2.0, kEvery = 1.5, kStay = 0.5, kSpan = 0.4;
  const double duration = kWarmup + joins * kEvery + 1.0;
  std::printf("newcomers joining a real-time loop: arm PD+ID at 1 kHz, sim on CPU 0, the rest on CPU 1; %d joins a "
              "graph-up, each for %.1f s, reading %s; %d graph-ups per dds_background_priority, alternated\n",
              joins, kStay, state_reader ? "joint_state and reference" : "reference only", rounds);
  std::map<int, std::array<Window, 3>> by_priority;  // after join, after leave, quiet
  for (int round = 0; round < rounds; ++round) {
    for (const int dp : {2, 0}) {
      auto edits = test::realtime_edits(0.001, duration, test::kIdModelRealtime);
      set_on_every_node(edits, test::kIdModelRealtime, "dds_background_priority", std::to_string(dp));
      launcher::SupervisorOptions so;
      so.graph_path = edited("arm_pd_id.xml", edits, "newcomers");
      so.domain = g_domain;
      std::optional<test::StallProbe> probe;
      if (probe_us > 0) probe.emplace(std::vector<int>{0, 1}, std::chrono::microseconds(probe_us));
      launcher::Supervisor sup(so);
      std::map<std::uint64_t, std::pair<std::int64_t, bool>> states;  // cycle -> stamp, fresh
      std::map<std::uint64_t, std::int64_t> commands;                 // cycle -> stamp
      auto state_in = std::make_unique<runtime::Inbox<msg::JointState, 4096>>(sup.runner().participant(),
                                                                              "joint_state", runtime::qos::kControl);
      auto cmd_in = std::make_unique<runtime::Inbox<msg::TorqueCommand, 4096>>(
          sup.runner().participant(), "torque_command", runtime::qos::kControl);
      msg::JointState st{};
      msg::TorqueCommand cmd{};
      auto drain = [&] {
        std::int64_t arrival = 0;
        while (state_in->take(st, arrival)) states[st.cycle()] = {st.stamp_ns(), msg::fresh_command(st)};
        while (cmd_in->take(cmd, arrival)) commands.emplace(cmd.cycle(), cmd.stamp_ns());
      };
      auto pump_until = [&](std::int64_t t_ns) {
        while (runtime::monotonic_ns() < t_ns && sup.step(std::chrono::milliseconds(2))) drain();
      };
      sup.up();
      const std::int64_t t0 = runtime::monotonic_ns();
      pump_until(t0 + static_cast<std::int64_t>(kWarmup * 1e9));
      std::vector<std::pair<std::int64_t, std::int64_t>> joined;  // join, leave stamps
      // The newcomer's threads and its creation's kernel work on the
      // controllers' CPU, where the launcher starts a swap's replacement;
      // a PREEMPT_NONE kernel would otherwise let them hold the sim's.
      cpu_set_t all, controllers;
      pthread_getaffinity_np(pthread_self(), sizeof all, &all);
      CPU_ZERO(&controllers);
      CPU_SET(1, &controllers);
      pthread_setaffinity_np(pthread_self(), sizeof controllers, &controllers);
      for (int j = 0; j < joins && !sup.sim_finished(); ++j) {
        const std::int64_t tj = runtime::monotonic_ns();
        {
          runtime::Participant newcomer("newcomer", g_domain, runtime::default_profile_path());
          std::optional<runtime::Inbox<msg::JointState, 16>> a;
          if (state_reader) a.emplace(newcomer, "joint_state", runtime::qos::kControl);
          runtime::Inbox<msg::ReferenceSample, 16> b(newcomer, "reference", runtime::qos::kControl);
          pump_until(tj + static_cast<std::int64_t>(kStay * 1e9));
        }
        const std::int64_t tl = runtime::monotonic_ns();
        joined.emplace_back(tj, tl);
        pump_until(tj + static_cast<std::int64_t>(kEvery * 1e9));
      }
      pthread_setaffinity_np(pthread_self(), sizeof all, &all);
      while (!sup.sim_finished() && sup.step(std::chrono::milliseconds(2))) drain();
      for (int i = 0; i < 30; ++i) {
        sup.step(std::chrono::milliseconds(10));
        drain();
      }
      if (probe) probe->stop();
      sup.down("bench");
      launcher::clean_stale_shm();
      if (const char* dump = std::getenv("SKINWBC_BENCH_DUMP")) {
        // Every state (cycle, stamp, fresh, its command's stamp or -1) and
        // every join and leave, for a look at a round's time line.
        const std::string path = std::string(dump) + "." + std::to_string(round) + "." + std::to_string(dp);
        if (FILE* f = std::fopen(path.c_str(), "w")) {
          for (const auto& [tj, tl] : joined) {
            std::fprintf(f, "join %lld %lld\n", static_cast<long long>(tj), static_cast<long long>(tl));
          }
          for (const auto& [c, v] : states) {
            const auto it = commands.find(c);
            std::fprintf(f, "state %llu %lld %d %lld\n", static_cast<unsigned long long>(c),
                         static_cast<long long>(v.first),
                         v.second ? 1 : 0, it == commands.end() ? -1LL : static_cast<long long>(it->second));
          }
          if (probe) {
            for (const auto& sl : probe->stalls()) {
              std::fprintf(f, "stall %d %lld %lld\n", sl.cpu, static_cast<long long>(sl.begin_ns),
                           static_cast<long long>(sl.end_ns));
            }
          }
          std::fclose(f);
        }
      }
      // Each state's offset from the tick grid, stamp - cycle * dt. An
      // overrun skips ticks, not cycles, and moves the grid by whole
      // periods: a delay is a step up between consecutive states.
      std::vector<std::pair<std::uint64_t, std::int64_t>> offs;
      for (const auto& [c, v] : states) offs.emplace_back(c, v.first - static_cast<std::int64_t>(c) * 1'000'000);
      auto& w = by_priority[dp];
      // Window k of join j: after the join, after the leave, the quiet one.
      const auto span_ns = static_cast<std::int64_t>(kSpan * 1e9);
      const auto quiet_ns = static_cast<std::int64_t>((kEvery - kSpan) * 1e9);
      const auto window_of = [&](std::int64_t stamp) -> std::pair<int, int> {
        for (std::size_t j = 0; j < joined.size(); ++j) {
          const auto [tj, tl] = joined[j];
          const std::int64_t begins[3] = {tj, tl, tj + quiet_ns};
          for (int k = 0; k < 3; ++k) {
            if (stamp >= begins[k] && stamp < begins[k] + span_ns) return {static_cast<int>(j), k};
          }
        }
        return {-1, -1};
      };
      std::vector<std::array<double, 3>> worst_ms(joined.size(), std::array<double, 3>{});
      for (std::size_t i = 1; i < offs.size(); ++i) {
        const std::uint64_t c = offs[i].first;
        const auto& [stamp, fresh] = states[c];
        const auto [j, k] = window_of(stamp);
        if (j < 0) continue;
        Window& win = w[k];
        ++win.states;
        const bool follows = offs[i - 1].first + 1 == c;
        if (follows) {
          double& worst = worst_ms[j][k];
          worst = std::max(worst, static_cast<double>(offs[i].second - offs[i - 1].second) * 1e-6);
        }
        if (const auto it = commands.find(c); it != commands.end()) win.chain.record_ns(it->second - stamp);
        if (!fresh) {
          ++win.stale;
          const std::int64_t prev = follows ? states[offs[i - 1].first].first : -1;
          if (probe && test::StallProbe::in_step(probe->stalls(), prev, stamp, 1'000'000) != nullptr) {
            ++win.stale_in_stall;
          }
        }
      }
      for (const auto& per_join : worst_ms) {
        for (int k = 0; k < 3; ++k) {
          Window& win = w[k];
          ++win.windows;
          if (per_join[k] >= 1.5) {
            win.delay_min_ms = win.delayed == 0 ? per_join[k] : std::min(win.delay_min_ms, per_join[k]);
            win.delay_max_ms = std::max(win.delay_max_ms, per_join[k]);
            ++win.delayed;
          }
        }
      }
      std::printf("  round %d, dds_background_priority %d: %zu joins, sim missed %llu in all%s%s\n", round + 1, dp,
                  joined.size(), static_cast<unsigned long long>(sup.runner().status("sim")->missed_cycles()),
                  probe ? "; stalls: " : "", probe ? probe->summary().c_str() : "");
    }
  }
  const char* names[] = {"0.4 s after a join", "0.4 s after a leave", "the quiet 0.4 s before a join"};
  for (const auto& [dp, w] : by_priority) {
    std::printf("dds_background_priority %d%s:\n", dp, dp == 0 ? " (the loop's own)" : "");
    for (int k = 0; k < 3; ++k) {
      std::printf("  %-30s %6llu states, %4llu without a fresh command (%llu in stalls); sim delayed by 1.5 ms or "
                  "more in %llu of %llu (%.1f-%.1f ms); chain us p50/p99/max %.0f/%.0f/%.0f\n",
                  names[k], static_cast<unsigned long long>(w[k].states), static_cast<unsigned long long>(w[k].stale),
                  static_cast<unsigned long long>(w[k].stale_in_stall), static_cast<unsigned long long>(w[k].delayed),
                  static_cast<unsigned long long>(w[k].windows), w[k].delay_min_ms, w[k].delay_max_ms,
                  w[k].chain.percentile_us(0.5), w[k].chain.percentile_us(0.99), w[k].chain.max_us());
    }
  }
  return 0;
}

/// Graph-ups of the real-time Calandra graph, placed as swap_test places it
/// (tests/support/realtime_placement.h: the sim alone on CPU 0, the seven
/// others on CPU 1, all SCHED_RR, 250 Hz), back to back, each run for
/// `run_s` of sim time; a hang is a graph not up within `timeout_s`
/// (docs/PERFORMANCE.md, "A livelock under SCHED_FIFO"). `model` is a GP
/// contact model for expert0.
int bench_hangs(const std::string& model, int reps, double timeout_s, double run_s) {
  if (!fs::is_regular_file(model)) {
    throw std::runtime_error("--model " + model +
                             ": no such file (`skinwbc_experiment calandra` writes calandra_results/models/cm_bottle.model)");
  }
  auto placement = test::realtime_edits(test::kCalandraRealtimeDt, run_s, test::kCalandraRealtime);
  placement.push_back({"expert0", "model", fs::absolute(model).string()});
  launcher::SupervisorOptions so;
  so.graph_path = edited("arm_calandra.xml", placement, "hangs");
  so.domain = g_domain;
  so.start_timeout_s = timeout_s;
  std::printf("graph-ups of the real-time Calandra graph (8 processes, 250 Hz, %.2f s each); a hang: not up within "
              "%.0f s\n",
              run_s, timeout_s);
  int hangs = 0;
  std::vector<double> up_s;  // one per graph that came up
  const auto t_all = Steady::now();
  for (int r = 0; r < reps; ++r) {
    const auto t0 = Steady::now();
    launcher::Supervisor sup(so);
    try {
      sup.up();
    } catch (const launcher::LaunchError& e) {
      ++hangs;
      std::printf("  up %d: HANG after %.1f s: %s\n", r + 1, seconds_since(t0), e.what());
      std::fflush(stdout);
      launcher::clean_stale_shm();
      continue;
    }
    up_s.push_back(seconds_since(t0));
    const auto t_run = Steady::now();
    while (!sup.sim_finished() && seconds_since(t_run) < run_s + 30.0 && sup.step(std::chrono::milliseconds(5))) {
    }
    sup.down("bench");
    launcher::clean_stale_shm();
    if ((r + 1) % 25 == 0) {
      std::printf("  %d of %d graph-ups, %d hangs, %.0f s so far\n", r + 1, reps, hangs, seconds_since(t_all));
      std::fflush(stdout);
    }
  }
  const Stats s = stats(up_s);
  std::printf("%d graph-ups in %.0f s: %d hangs; up in %.2f / %.2f / %.2f s (min / median / max of the %zu that came "
              "up)\n",
              reps, seconds_since(t_all), hangs, s.min, s.median, s.max, up_s.size());
  if (hangs == 0 && reps >= 30) {  // the rule of three holds for 30 or more
    std::printf("  none: a rate above %.2f %% would give none this often only 5 %% of the time (3 / %d)\n",
                300.0 / reps, reps);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("skinwbc_deploy_bench: up, swap, failover and real-time-swap figures on the shipped graphs");
  app.require_subcommand(1);
  g_deploy = SKINWBC_DEPLOY_DIR;
  app.add_option("--deploy", g_deploy, "the deploy/ folder");
  app.add_option("--domain", g_domain, "DDS domain")->check(CLI::Range(0, 232));
  int reps = 3;
  double duration = 60.0;
  auto* up = app.add_subcommand("up", "time from `up` to all-active per shipped graph");
  up->add_option("--reps", reps, "runs per graph");
  std::string up_model;
  up->add_option("--model", up_model, "GP contact model for arm_calandra.xml's expert0; without it that graph is left out");
  auto* sw = app.add_subcommand("swap", "live-swap takeover time");
  sw->add_option("--reps", reps, "swaps in a row");
  auto* fo = app.add_subcommand("failover", "kill -9 to noticed and to active again, per humanoid component");
  auto* rt = app.add_subcommand("realtime", "missed cycles over a real-time run at 1 kHz with a swap in the middle");
  rt->add_option("--duration", duration, "seconds")->check(CLI::PositiveNumber);
  int probe_us = static_cast<int>(test::StallProbe::kPeriod.count());
  rt->add_option("--probe-us", probe_us,
                 "stall probe period, us (0: no probe; each wake-up costs the loop's CPUs about 12 us here)")
      ->check(CLI::Range(0, 100000));
  int cpu_latency_us = 0;
  rt->add_option("--cpu-latency-us", cpu_latency_us,
                 "every node's cpu_latency_us (-1: no request, the idle CPUs halt; docs/PERFORMANCE.md)")
      ->check(CLI::Range(-1, 1000000))
      ->capture_default_str();
  auto* nc = app.add_subcommand("newcomers", "what participants joining and leaving cost a real-time loop, by "
                                            "dds_background_priority");
  int nc_rounds = 3, nc_joins = 12;
  nc->add_option("--rounds", nc_rounds, "graph-ups per dds_background_priority")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  nc->add_option("--joins", nc_joins, "newcomers a graph-up")->check(CLI::PositiveNumber)->capture_default_str();
  nc->add_option("--probe-us", probe_us, "stall probe period, us (0: no probe)")->check(CLI::Range(0, 100000));
  bool nc_no_state = false;
  nc->add_flag("--no-state-reader", nc_no_state, "the newcomer reads reference only, not joint_state");
  auto* hg = app.add_subcommand("hangs", "graph-ups of the real-time Calandra graph, back to back: how many never come up");
  std::string model;
  hg->add_option("--model", model, "GP contact model for expert0 (e.g. calandra_results/models/cm_bottle.model)")
      ->required();
  int hang_reps = 100;
  double hang_timeout = 10.0, hang_run = 0.5;
  hg->add_option("--reps", hang_reps, "graph-ups")->check(CLI::PositiveNumber)->capture_default_str();
  hg->add_option("--timeout", hang_timeout, "s a graph-up may take before it counts as a hang")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  hg->add_option("--run", hang_run, "s of sim time each graph runs once up")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  int rc = 0;
  try {
    if (*up) rc = bench_up(reps, up_model);
    if (*sw) rc = bench_swap(reps);
    if (*fo) rc = bench_failover();
    if (*rt) rc = bench_realtime(duration, probe_us, cpu_latency_us);
    if (*hg) rc = bench_hangs(model, hang_reps, hang_timeout, hang_run);
    if (*nc) rc = bench_newcomers(nc_rounds, nc_joins, probe_us, !nc_no_state);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skinwbc_deploy_bench: %s\n", e.what());
    rc = 1;
  }
  // Every supervisor (and its participant) is gone by now: what the last
  // graph left in /dev/shm is no longer mapped by anyone, so it goes too.
  launcher::clean_stale_shm();
  std::error_code ec;
  fs::remove_all(graphs_dir(), ec);
  return rc;
}
