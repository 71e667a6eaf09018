/// skinwbc_launch: bring a component graph up, run it, bring it down.
///
///   skinwbc_launch --graph deploy/arm_pd.xml [--domain N] [--timeout S]
///
/// Starts every component of the graph as its own process, waits until all
/// report active, then runs until a component reports finished (the sim
/// reaching its duration), SIGINT/SIGTERM, or the timeout. It then stops them
/// all, prints each component's final status, and exits non-zero if any
/// component died or failed to come up.
#include <CLI/CLI.hpp>
#include <signal.h>

#include <atomic>
#include <cstdio>

#include "components/launcher/graph_runner.h"
#include "components/runtime/types.h"

using namespace skinwbc;

namespace {
std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }
}  // namespace

int main(int argc, char** argv) {
  launcher::RunnerOptions opt;
  double timeout_s = 0.0;
  double start_timeout_s = 60.0;
  CLI::App app("skinwbc launcher: run a component graph");
  app.add_option("--graph", opt.graph_path, "deployment graph XML file")->required();
  app.add_option("--domain", opt.domain, "DDS domain id (overrides the graph's)")
      ->check(CLI::Range(0, 232));
  app.add_option("--dds-profile", opt.profile_path, "Fast DDS XML profile");
  app.add_option("--timeout", timeout_s, "stop after this many seconds (0: until finished)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--start-timeout", start_timeout_s, "seconds allowed for the graph to come up")
      ->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  int rc = 0;
  try {
    launcher::GraphRunner runner(opt);
    std::printf("skinwbc_launch: graph '%s' (%zu components) on DDS domain %d\n",
                runner.graph().name.c_str(), runner.components().size(), runner.domain());
    std::fflush(stdout);
    runner.start();
    runner.wait_active(std::chrono::milliseconds(static_cast<long>(start_timeout_s * 1000)));
    std::printf("skinwbc_launch: all components active\n");
    std::fflush(stdout);
    std::string why;
    const auto limit = timeout_s > 0 ? std::chrono::milliseconds(static_cast<long>(timeout_s * 1000))
                                     : std::chrono::hours(24 * 365);
    const bool finished = runner.wait_until(
        [](const launcher::StatusMap& st) {
          for (const auto& [name, s] : st) {
            if (static_cast<runtime::LifecycleState>(s.state()) == runtime::LifecycleState::kFinished)
              return true;
          }
          return false;
        },
        limit, &why, [] { return !g_stop.load(); });
    if (!finished && !runner.unexpected_exits().empty()) {
      std::fprintf(stderr, "skinwbc_launch: component died: %s\n", why.c_str());
      rc = 1;
    } else if (!finished && timeout_s == 0 && why != "interrupted") {
      std::fprintf(stderr, "skinwbc_launch: %s\n", why.c_str());
      rc = 1;
    }
    const auto exits = runner.stop();
    runner.poll();  // the components' last words: their shutdown status
    const auto statuses = runner.statuses();
    std::printf("skinwbc_launch: final status\n");
    std::printf("  %-20s %-10s %10s %8s %8s %8s %12s %12s\n", "component", "state", "cycles",
                "missed", "late", "rejected", "compute p99", "latency p99");
    for (const auto& name : runner.components()) {
      auto it = statuses.find(name);
      if (it == statuses.end()) {
        std::printf("  %-20s %-10s\n", name.c_str(), "no status");
        continue;
      }
      const auto& s = it->second;
      std::printf("  %-20s %-10s %10llu %8llu %8llu %8llu %9.1f us %9.1f us\n", name.c_str(),
                  runtime::to_string(static_cast<runtime::LifecycleState>(s.state())),
                  static_cast<unsigned long long>(s.cycles()),
                  static_cast<unsigned long long>(s.missed_cycles()),
                  static_cast<unsigned long long>(s.late_inputs()),
                  static_cast<unsigned long long>(s.rejected_inputs()), s.compute_us_p99(),
                  s.latency_us_p99());
    }
    for (const auto& e : exits) {
      if (!e.expected || (e.signal != 0 && e.signal != SIGTERM) || e.exit_code > 0) {
        std::fprintf(stderr, "skinwbc_launch: %s\n", e.describe().c_str());
        rc = 1;
      }
    }
  } catch (const runtime::ConfigError& e) {
    std::fprintf(stderr, "skinwbc_launch: configuration error: %s\n", e.what());
    rc = 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skinwbc_launch: error: %s\n", e.what());
    rc = 1;
  }
  // Every participant, ours included, is gone now: remove what they left.
  launcher::clean_stale_shm();
  return rc;
}
