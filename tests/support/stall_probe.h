#pragma once
/// @file
/// Finds the moments when a CPU ran none of our threads: the platform's
/// stalls (on this VM, a vCPU the hypervisor did not schedule for a
/// millisecond or more, docs/PERFORMANCE.md). One thread per CPU, pinned,
/// at SCHED_FIFO 99 — above every component — sleeps to an absolute
/// deadline every `period`; a wake-up later than `threshold` past its
/// deadline means that, from the deadline to the wake-up, nothing of ours
/// could run on that CPU. The idea of cyclictest, kept in memory so a
/// real-time test can tell a missed cycle that fell in such a stall from
/// one the software caused.
///
/// It also watches the kernel's memory-management threads (kdamond,
/// kswapd, kcompactd: platform_threads()). On this VM their runs slow the
/// other CPU without stalling it: the guest's page tables are shadowed by
/// the hypervisor (PVM, `pvm.vtlb=1`), and DAMON's access sampling clears
/// accessed bits in every process's page tables twice a second; while it
/// does, the sim's 0.8 ms step took 2.5 ms on the other CPU and a probe
/// wake-up of 10 µs took 300–500 µs, its deadline met (ftrace;
/// docs/SWAP.md, "The kernel's memory monitor"). The first probe thread reads each watched thread's CPU
/// clock at every wake-up and records the intervals in which it ran.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>
#include <thread>
#include <time.h>
#include <vector>

namespace skinwbc::test {

class StallProbe {
 public:
  struct Stall {
    int cpu = 0;
    std::int64_t begin_ns = 0;  // CLOCK_MONOTONIC: the missed deadline
    std::int64_t end_ns = 0;    // the late wake-up
  };

  /// What the real-time tests and the benchmark use: a wake-up every
  /// 1 ms; more than 300 µs late is a stall (its p99 here is 50-100 µs).
  /// Every stall longer than period + threshold (1.3 ms) is seen; a
  /// shorter one of length L with a chance of (L - 0.3 ms) / 1 ms. The
  /// probe is not free: on this VM a wake-up costs about 12 µs of CPU, and
  /// each one preempts whatever of ours runs there. At 250 µs (5 % of each
  /// CPU) it doubled the humanoid graph's missed cycles at 400 Hz, so half
  /// of what the instrument measured was its own; at 1 ms it adds about
  /// 40 % (docs/PERFORMANCE.md, "The stall probe").
  static constexpr std::chrono::microseconds kPeriod{1000};
  static constexpr std::chrono::microseconds kThreshold{300};

  /// A thread of another process whose runs the probe records.
  struct Watched {
    std::string name;
    int pid = 0;
  };
  /// An interval [begin_ns, end_ns] (CLOCK_MONOTONIC, between two wake-ups
  /// of the first probe thread) in which `watched()[thread]` ran `ran_ns`.
  struct Run {
    std::size_t thread = 0;
    std::int64_t begin_ns = 0, end_ns = 0, ran_ns = 0;
  };
  /// The kernel threads whose runs slow this machine's CPUs: every
  /// kdamond*, kswapd* and kcompactd* (children of kthreadd) now running.
  static std::vector<Watched> platform_threads();

  /// Starts one probe thread per CPU in `cpus`; throws std::runtime_error
  /// if a thread cannot be pinned or given SCHED_FIFO 99 (needs root or
  /// CAP_SYS_NICE, as the real-time graphs do).
  /// `watch` (platform_threads() by default) are read by the first CPU's
  /// thread; one that cannot be read (gone, or no permission) is dropped.
  StallProbe(std::vector<int> cpus, std::chrono::microseconds period = kPeriod,
             std::chrono::microseconds threshold = kThreshold, std::vector<Watched> watch = platform_threads());
  ~StallProbe();
  StallProbe(const StallProbe&) = delete;
  StallProbe& operator=(const StallProbe&) = delete;

  /// Stops the threads (idempotent); stalls() and the counts are final then.
  void stop();
  /// Every stall seen on any CPU, by their start. After stop().
  const std::vector<Stall>& stalls() const { return all_; }
  /// The first of `intervals` (stalls, or runs) that overlaps [from_ns,
  /// to_ns], or nullptr.
  template <typename Interval>
  static const Interval* first_overlapping(const std::vector<Interval>& intervals, std::int64_t from_ns,
                                           std::int64_t to_ns) {
    for (const Interval& i : intervals) {
      if (i.begin_ns <= to_ns && i.end_ns >= from_ns) return &i;
    }
    return nullptr;
  }
  /// The first stall that overlaps the step which ended when a state
  /// stamped `stamp_ns` was published: from the state before it
  /// (`prev_stamp_ns`; < 0 if that one was not recorded, and then from two
  /// periods back). nullptr if none.
  static const Stall* in_step(const std::vector<Stall>& stalls, std::int64_t prev_stamp_ns, std::int64_t stamp_ns,
                              std::int64_t period_ns) {
    return first_overlapping(stalls, prev_stamp_ns >= 0 ? prev_stamp_ns : stamp_ns - 2 * period_ns, stamp_ns);
  }
  /// The first stall on `cpu` (the sim's) that delayed a state stamped
  /// `stamp_ns` which came out `late_ns` after it would have (its tick plus
  /// the quickest step nearby): one overlapping [stamp_ns - late_ns,
  /// stamp_ns], that span at most a period. A state less than kThreshold
  /// late was not delayed by a stall: nullptr then, and if none overlaps.
  /// The command for such a state had that much less than its period, so
  /// a miss at the next state is the platform's too (docs/SWAP.md).
  static const Stall* delaying(const std::vector<Stall>& stalls, int cpu, std::int64_t stamp_ns,
                               std::int64_t late_ns, std::int64_t period_ns) {
    if (late_ns < std::chrono::nanoseconds(kThreshold).count()) return nullptr;
    const std::int64_t from = stamp_ns - std::min(late_ns, period_ns);
    for (const Stall& s : stalls) {
      if (s.cpu == cpu && s.begin_ns <= stamp_ns && s.end_ns >= from) return &s;
    }
    return nullptr;
  }
  /// The first watched thread's run in the time the command before that
  /// state was made in: as in_step, but from one period earlier, the tick
  /// of the state before (a run there slows its step, then the chain).
  static const Run* run_in_step(const std::vector<Run>& runs, std::int64_t prev_stamp_ns, std::int64_t stamp_ns,
                                std::int64_t period_ns) {
    return first_overlapping(runs, (prev_stamp_ns >= 0 ? prev_stamp_ns : stamp_ns - 2 * period_ns) - period_ns,
                             stamp_ns);
  }
  /// What the probe watched, and its runs by their start. After stop().
  const std::vector<Watched>& watched() const { return watch_; }
  const std::vector<Run>& runs() const { return runs_; }

  std::uint64_t wakeups() const { return wakeups_; }
  /// The latest wake-up past its deadline, on any CPU (ns).
  std::int64_t max_late_ns() const { return max_late_ns_; }
  /// The share of `cpu`'s time the hypervisor gave to others while the
  /// probe ran (its steal time in /proc/stat, over all of that CPU's time
  /// there, in 10 ms ticks: 0 for a probe shorter than a tick); -1 if not
  /// probed or not readable. After stop().
  /// Nothing a process of ours does adds to it: the one measure of the
  /// platform that the load under test cannot move.
  double steal_share(int cpu) const;
  /// The share of the probe's time that `cpu` spent in stalls (their
  /// total length over the time from the start to stop()); -1 if not
  /// probed. After stop().
  double stall_share(int cpu) const;
  /// "N stalls over T ms on cpu0 ..., longest L ms, steal S %; kdamond.0
  /// ran N times, T ms in all" for a test's output.
  std::string summary() const;

 private:
  struct PerCpu {
    int cpu = 0;
    std::vector<Stall> stalls;  // reserved before the thread starts
    std::uint64_t wakeups = 0;
    std::int64_t max_late_ns = 0;
    std::string error;
    // /proc/stat's steal and all ticks of this CPU at the start and at stop().
    std::uint64_t steal0 = 0, ticks0 = 0, steal1 = 0, ticks1 = 0;
    bool ticks_read = false;
    std::atomic<int> started{0};  // 1 running, 2 refused (error says why)
    std::thread thread;
  };
  void run(PerCpu& p, bool reads_watched);
  static std::int64_t stalled_ns(const PerCpu& p);  // its stalls' total length
  void read_watched(std::int64_t now);

  std::int64_t period_ns_, threshold_ns_;
  std::vector<Watched> watch_;
  std::vector<clockid_t> clocks_;         // one per watch_
  std::vector<std::int64_t> last_cpu_;    // each one's CPU time at the last wake-up
  std::vector<std::ptrdiff_t> open_run_;  // each one's run going on at the last wake-up, or -1
  std::int64_t last_wake_ns_ = 0;
  std::int64_t started_ns_ = 0, stopped_ns_ = 0;
  std::vector<Run> runs_;                 // reserved before the threads start
  std::atomic<bool> stop_{false};
  std::vector<PerCpu> per_cpu_;
  std::vector<Stall> all_;
  std::uint64_t wakeups_ = 0;
  std::int64_t max_late_ns_ = 0;
  bool stopped_ = false;
};

}  // namespace skinwbc::test
