#pragma once
/// @file
/// How the real-time tests and benchmarks place a graph on this 2-core
/// machine, as deploy/arm_pd_realtime.xml does: the sim (the hardware)
/// alone on CPU 0 at priority 60, every other component on CPU 1, all
/// SCHED_RR. Among those, the one the sim waits for (the optimizer) is
/// highest, so a state is answered before the components that prepare the
/// next cycle's terms run; the controllers read the newest input
/// (`sync = latest`). swap_test's real-time swaps and skinwbc_deploy_bench
/// (`realtime`, `hangs`) place their graphs by these tables, so they agree.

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

}  // namespace skinwbc::test
