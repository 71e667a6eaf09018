#pragma once
/// @file
/// How the real-time tests and benchmarks place a graph on this 2-core
/// machine, as deploy/arm_pd_realtime.xml does: the sim (the hardware)
/// alone on CPU 0 at priority 60, every other component on CPU 1, all
/// SCHED_RR. Among those, the one the sim waits for (the optimizer) is
/// highest, so a state is answered before the components that prepare the
/// next cycle's terms run; the controllers read the newest input
/// (`sync = latest`). swap_test's real-time swaps and skinwbc_deploy_bench
/// (`realtime`, `hangs`) take their edits from realtime_edits(), so they
/// agree.

#include <array>
#include <cstdio>
#include <string>
#include <vector>

namespace skinwbc::test {

inline constexpr int kRealtimeSimPriority = 60;
inline constexpr int kRealtimeSimCpu = 0;
inline constexpr int kRealtimeOthersCpu = 1;

/// The Calandra graph's tick on the wall clock: 250 Hz (docs/SWAP.md).
inline constexpr double kCalandraRealtimeDt = 0.004;

struct RealtimePlace {
  const char* component;
  int priority;
  bool sync_latest;  // has a `sync` parameter, set to "latest"
};

/// deploy/arm_calandra.xml's components other than the sim, highest first.
inline constexpr RealtimePlace kCalandraRealtime[] = {
    {"wbo", 58, true},    {"id_model", 56, true}, {"ft_reader", 55, false},  {"skin_reader", 54, false},
    {"gating", 53, true}, {"expert0", 52, true},  {"trajectory", 50, false},
};

/// deploy/arm_pd_id.xml's components other than the sim.
inline constexpr RealtimePlace kIdModelRealtime[] = {
    {"wbo", 55, true}, {"id_model", 52, true}, {"trajectory", 50, false}};

/// A parameter edit: component, parameter, value.
using ParamEdit = std::array<std::string, 3>;

/// A number as a graph parameter's text ("%.6g": 0.004, 60).
inline std::string param_text(double v) {
  char s[32];
  std::snprintf(s, sizeof s, "%.6g", v);
  return s;
}

/// The edits that run a graph on the wall clock: its sim in real-time mode
/// with tick `dt` for `duration_s`, placed as above, and each of `others`
/// (RealtimePlace entries: every component but the sim) at its priority.
template <typename Places>
std::vector<ParamEdit> realtime_edits(double dt, double duration_s, const Places& others) {
  std::vector<ParamEdit> e = {{"sim", "mode", "realtime"},
                              {"sim", "duration", param_text(duration_s)},
                              {"sim", "dt", param_text(dt)},
                              {"sim", "rt_priority", std::to_string(kRealtimeSimPriority)},
                              {"sim", "cpus", std::to_string(kRealtimeSimCpu)}};
  for (const RealtimePlace& p : others) {
    e.push_back({p.component, "rt_priority", std::to_string(p.priority)});
    e.push_back({p.component, "cpus", std::to_string(kRealtimeOthersCpu)});
    if (p.sync_latest) e.push_back({p.component, "sync", "latest"});
  }
  return e;
}

}  // namespace skinwbc::test
