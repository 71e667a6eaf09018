/// @file
/// skinwbc_hop_bench: one DDS hop against the machine's IPC floor, side by side.
///
///     skinwbc_hop_bench [--iterations 20000] [--warmup 1000]
///                       [--placement all|same-core|cross-core|unpinned]
///                       [--domain 201] [--csv FILE] [--dds-listener]
///
/// What is measured: the round-trip latency between TWO PROCESSES, A and B,
/// over three transports, each with the same CPU placement:
///
///   - dds:   A writes a msg::JointState on "bench_ping" stamped with
///            runtime::monotonic_ns(); B blocks in runtime::InputWait, takes it
///            and answers with a msg::TorqueCommand on "bench_pong"; A blocks in
///            its own InputWait, takes the answer and records now - stamp. Both
///            use the project's runtime (runtime::Participant, Writer, Reader)
///            with the runtime::qos::kControl profiles of the shipped profile
///            file (runtime::default_profile_path(), or $SKINWBC_DDS_PROFILE
///            to try another), i.e. the path a control-loop sample takes.
///   - pipe:  two pipes, A writes an 8-byte sequence number, B reads it and
///            writes it back, A reads it.
///   - futex: one 32-bit word in a MAP_SHARED | MAP_ANONYMOUS page; A and B
///            take turns storing a sequence number and FUTEX_WAKE-ing the
///            other, which sleeps in FUTEX_WAIT (no spinning, so a wake-up
///            costs what the scheduler charges for it).
///
/// pipe and futex are the floor: the cheapest way one process can wake
/// another. The project goal is one DDS hop within 1.5x of that floor
/// (min(pipe, futex)), measured in the same run on the same placement.
///
/// Placements (sched_setaffinity in both processes, before anything else):
///   same-core   A and B on CPU 0: every wake-up is a context switch.
///   cross-core  A on CPU 0, B on CPU 1: every wake-up is an IPI to the other
///               vCPU, which on a VM may first have to be woken from idle.
///   unpinned    the mask the benchmark was started with; the scheduler picks.
/// For dds the affinity is set before the participant exists, so every Fast
/// DDS thread of a process (receive, data-sharing listener, events) inherits it.
///
/// How: the main process never creates a DDS entity. It is A for pipe and
/// futex and fork()s B (safe: it is still single-threaded, which is checked).
/// For dds it re-executes itself twice with a hidden --role flag, so each
/// participant is created after exec in a fresh process; the ping process
/// sends its samples back through a pipe. Each transport does --warmup round
/// trips, then records --iterations round trips into a vector reserved before
/// the loop (no allocation while measuring); percentiles are nearest-rank on
/// the sorted nanosecond samples (DurationHistogram's 1 us bins are too coarse
/// for a round trip of a few us). A round trip is two hops; the one-hop
/// figure printed is round trip / 2. Before the first measured ping the two
/// DDS processes shake hands (see "Start-up handshake" below): matching
/// alone does not guarantee the first sample arrives.
///
/// --dds-listener adds an informational "dds-listener" row: the same
/// ping-pong answered inside DataReaderListener::on_data_available, to show
/// what the hand-off from Fast DDS's receiving thread to a thread blocked in
/// InputWait costs. The verdict is always on the "dds" row, the path the
/// project's nodes take.
///
/// Termination: every wait is bounded. DDS waits time out after 5 s per
/// round trip (30 s for matching and the first round trip); pipe and futex
/// run under a SIGALRM watchdog that ends the process (and its partner) when
/// no round trip completed for 5 s, which keeps timer arming off the measured
/// path so the floor is the bare mechanism. Any failure exits non-zero with a
/// message naming what was lost. At the end all children are reaped and
/// launcher::clean_stale_shm() removes Fast DDS shared-memory files that no
/// live process uses.
///
/// Exit codes: 0 measured (whether or not the goal is met: this is a
/// benchmark, not a test), 1 a failure or timeout, 130 interrupted.

#include <CLI/CLI.hpp>
#include <dirent.h>
#include <fcntl.h>
#include <linux/futex.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <sys/mman.h>
#include <sys/syscall.h>
#include <sys/time.h>
#include <sys/utsname.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <mutex>
#include <new>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "components/launcher/process_group.h"
#include "components/runtime/clock.h"
#include "components/runtime/dds.h"
#include "components/runtime/types.h"

extern char** environ;

namespace skinwbc::bench {
namespace {

using runtime::monotonic_ns;

constexpr const char* kPingTopic = "bench_ping";
constexpr const char* kPongTopic = "bench_pong";
constexpr std::int64_t kRoundTripTimeoutNs = 5'000'000'000;  // a lost partner, not a slow one
constexpr std::chrono::milliseconds kMatchTimeout{30'000};
constexpr const char* kReadyTopic = "bench_ready";  // start-up handshake, see below
constexpr int kWatchdogStallTicks = 5;  // 1 s ticks: no progress for 5 s ends the run
constexpr int kResultFd = 3;            // where the dds ping process writes its samples
constexpr double kGoalRatio = 1.5;
constexpr int kExitFailure = 1;
constexpr int kExitInterrupted = 130;

class BenchError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

std::string errno_text(const std::string& what) { return what + ": " + std::strerror(errno); }

// Set by SIGINT/SIGTERM in the main process; the measuring loops poll it
// (one relaxed load per round trip) so Ctrl-C still reaps the children.
std::atomic<bool> g_interrupted{false};
extern "C" void on_interrupt(int) { g_interrupted.store(true, std::memory_order_relaxed); }

// ---------------------------------------------------------------------------
// Placement

struct Placement {
  const char* name;
  int cpu_a;  // -1: leave the initial mask
  int cpu_b;
};
constexpr Placement kPlacements[] = {
    {"same-core", 0, 0},
    {"cross-core", 0, 1},
    {"unpinned", -1, -1},
};

cpu_set_t g_initial_mask;  // what we were started with: "unpinned" restores it

void set_affinity(int cpu) {
  cpu_set_t set;
  if (cpu < 0) {
    set = g_initial_mask;
  } else {
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
  }
  if (sched_setaffinity(0, sizeof(set), &set) != 0) {
    throw BenchError(errno_text("sched_setaffinity(CPU " + std::to_string(cpu) + ")"));
  }
}

std::string describe(const Placement& p) {
  if (p.cpu_a < 0) return std::string(p.name) + " (no affinity set)";
  return std::string(p.name) + " (A on CPU " + std::to_string(p.cpu_a) + ", B on CPU " +
         std::to_string(p.cpu_b) + ")";
}

// ---------------------------------------------------------------------------
// Statistics

struct Summary {
  std::size_t count = 0;
  double p50_us = 0, p90_us = 0, p99_us = 0, max_us = 0, mean_us = 0;
};

/// Nearest-rank percentiles of round trips in ns; sorts `ns` in place.
Summary summarize(std::vector<std::int64_t>& ns) {
  Summary s;
  s.count = ns.size();
  if (ns.empty()) return s;
  std::sort(ns.begin(), ns.end());
  auto at = [&ns](double q) {
    auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(ns.size())));
    rank = std::clamp<std::size_t>(rank, 1, ns.size());
    return static_cast<double>(ns[rank - 1]) / 1000.0;
  };
  s.p50_us = at(0.50);
  s.p90_us = at(0.90);
  s.p99_us = at(0.99);
  s.max_us = static_cast<double>(ns.back()) / 1000.0;
  double sum = 0;
  for (const auto v : ns) sum += static_cast<double>(v);
  s.mean_us = sum / static_cast<double>(ns.size()) / 1000.0;
  return s;
}

// ---------------------------------------------------------------------------
// Stall watchdog for the pipe and futex loops (and their forked partners)

namespace watchdog {
std::atomic<std::uint64_t> g_progress{0};
std::uint64_t g_last_seen = 0;
int g_idle_ticks = 0;
pid_t g_partner = 0;
char g_message[200] = {};

extern "C" void on_tick(int) {
  const std::uint64_t now = g_progress.load(std::memory_order_relaxed);
  if (now != g_last_seen) {
    g_last_seen = now;
    g_idle_ticks = 0;
    return;
  }
  if (++g_idle_ticks < kWatchdogStallTicks) return;
  // Only async-signal-safe calls from here on.
  if (g_partner > 0) kill(g_partner, SIGKILL);
  const ssize_t ignored = write(STDERR_FILENO, g_message, std::strlen(g_message));
  (void)ignored;
  _exit(kExitFailure);
}
}  // namespace watchdog

/// Ends the process when no round trip completes for kWatchdogStallTicks s.
/// A SIGALRM tick instead of a timeout on each blocking call: arming a timer
/// per wait would add its cost to the very floor we measure.
class StallWatchdog {
 public:
  StallWatchdog(const std::string& what, pid_t partner_to_kill) {
    std::snprintf(watchdog::g_message, sizeof(watchdog::g_message),
                  "skinwbc_hop_bench: %s: no round trip for %d s, partner lost; giving up\n",
                  what.c_str(), kWatchdogStallTicks);
    watchdog::g_partner = partner_to_kill;
    watchdog::g_progress.store(0, std::memory_order_relaxed);
    watchdog::g_last_seen = 0;
    watchdog::g_idle_ticks = 0;
    struct sigaction sa {};
    sa.sa_handler = watchdog::on_tick;
    sa.sa_flags = SA_RESTART;  // blocking read/futex resume after a tick
    sigaction(SIGALRM, &sa, nullptr);
    const itimerval tick{{1, 0}, {1, 0}};
    setitimer(ITIMER_REAL, &tick, nullptr);
  }
  ~StallWatchdog() {
    const itimerval off{{0, 0}, {0, 0}};
    setitimer(ITIMER_REAL, &off, nullptr);
    signal(SIGALRM, SIG_DFL);
  }
  StallWatchdog(const StallWatchdog&) = delete;
  StallWatchdog& operator=(const StallWatchdog&) = delete;

  // A plain store, not a read-modify-write: cheap enough for the hot loop.
  static void progress(std::uint64_t i) {
    watchdog::g_progress.store(i + 1, std::memory_order_relaxed);
  }
};

// ---------------------------------------------------------------------------
// Child processes

/// A child we started; killed and reaped on destruction if still running, so
/// an exception never leaves one behind.
class Child {
 public:
  Child(std::string name, pid_t pid) : name_(std::move(name)), pid_(pid) {}
  ~Child() {
    if (pid_ > 0 && !reaped_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, &status_, 0);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  pid_t pid() const { return pid_; }
  bool reaped() const { return reaped_; }
  bool succeeded() const { return reaped_ && WIFEXITED(status_) && WEXITSTATUS(status_) == 0; }

  /// Non-blocking: true once the child has ended (and was reaped).
  bool poll_exit() {
    if (reaped_) return true;
    const pid_t r = waitpid(pid_, &status_, WNOHANG);
    if (r == pid_) reaped_ = true;
    return reaped_;
  }

  /// Wait up to `timeout` for the child to end by itself, then SIGKILL it.
  /// Throws unless it exited with code 0.
  void finish(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (!poll_exit() && std::chrono::steady_clock::now() < deadline) {
      // A short sleep is fine here: we are waiting for an exit, not for data.
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    if (!reaped_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, &status_, 0);
      reaped_ = true;
      throw BenchError(name_ + " did not exit within " + std::to_string(timeout.count()) +
                       " ms; killed");
    }
    if (!succeeded()) throw BenchError(describe_exit());
  }

  std::string describe_exit() const {
    std::string s = name_ + " (pid " + std::to_string(pid_) + ")";
    if (!reaped_) return s + " is still running";
    if (WIFSIGNALED(status_)) return s + " was killed by signal " + std::to_string(WTERMSIG(status_));
    return s + " exited with code " + std::to_string(WEXITSTATUS(status_));
  }

 private:
  std::string name_;
  pid_t pid_;
  bool reaped_ = false;
  int status_ = 0;
};

/// fork() is only safe while we are single-threaded (a forked copy of a
/// process with Fast DDS threads would hold their locks forever), so check.
void require_single_threaded() {
  int threads = 0;
  if (DIR* d = opendir("/proc/self/task")) {
    while (dirent* e = readdir(d)) {
      if (e->d_name[0] != '.') ++threads;
    }
    closedir(d);
  }
  if (threads != 1) {
    throw BenchError("refusing to fork with " + std::to_string(threads) +
                     " threads in the main process");
  }
}

std::string self_exe() {
  char buf[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n <= 0) throw BenchError(errno_text("readlink /proc/self/exe"));
  buf[n] = '\0';
  return buf;
}

// ---------------------------------------------------------------------------
// The run parameters every role shares

struct Config {
  int iterations = 20000;
  int warmup = 1000;
  int domain = 201;
  std::string placement = "all";
  std::string csv_path;
  bool dds_listener = false;  // also measure the listener-callback variant
  // Hidden: set when re-executed as a DDS partner.
  std::string role;
  int cpu = -1;
  int result_fd = -1;

  int total() const { return warmup + iterations; }
};

// ---------------------------------------------------------------------------
// futex ping-pong

static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t) &&
                  std::atomic<std::uint32_t>::is_always_lock_free,
              "the futex word must be a plain 32-bit word");

long futex(std::atomic<std::uint32_t>* word, int op, std::uint32_t value) {
  // Not FUTEX_PRIVATE_FLAG: the word is shared between two address spaces.
  return syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(word), op, value, nullptr,
                 nullptr, 0);
}

void futex_publish(std::atomic<std::uint32_t>& word, std::uint32_t value) {
  word.store(value, std::memory_order_release);
  futex(&word, FUTEX_WAKE, 1);
}

/// Sleep until `word` holds `expected`. Sleeps in the kernel only: a
/// spinning waiter would hide the wake-up cost this benchmark is about.
void futex_await(std::atomic<std::uint32_t>& word, std::uint32_t expected) {
  for (std::uint32_t v; (v = word.load(std::memory_order_acquire)) != expected;) {
    // EAGAIN (changed meanwhile) and EINTR (watchdog tick) just re-check.
    futex(&word, FUTEX_WAIT, v);
    if (g_interrupted.load(std::memory_order_relaxed)) return;
  }
}

/// One page shared with the children we fork (MAP_SHARED survives fork).
struct SharedPage {
  void* addr;
  SharedPage()
      : addr(mmap(nullptr, kPageBytes, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0)) {
    if (addr == MAP_FAILED) throw BenchError(errno_text("mmap"));
  }
  ~SharedPage() { munmap(addr, kPageBytes); }
  SharedPage(const SharedPage&) = delete;
  SharedPage& operator=(const SharedPage&) = delete;
  static constexpr std::size_t kPageBytes = 4096;
};

std::vector<std::int64_t> run_futex(const Config& cfg, const Placement& placement) {
  SharedPage page;
  auto* word = new (page.addr) std::atomic<std::uint32_t>(0);
  const auto total = static_cast<std::uint32_t>(cfg.total());

  // Protocol: A stores 2i+1 ("ping i"), B answers 2i+2 ("pong i").
  set_affinity(placement.cpu_a);
  require_single_threaded();
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw BenchError(errno_text("fork"));
  if (pid == 0) {
    int rc = 0;
    try {
      set_affinity(placement.cpu_b);
      StallWatchdog wd("futex partner", 0);
      for (std::uint32_t i = 0; i < total && !g_interrupted.load(std::memory_order_relaxed); ++i) {
        futex_await(*word, 2 * i + 1);
        futex_publish(*word, 2 * i + 2);
        StallWatchdog::progress(i);
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "skinwbc_hop_bench: futex partner: %s\n", e.what());
      rc = kExitFailure;
    }
    _exit(rc);  // not exit(): the parent's atexit handlers and buffers are not ours
  }
  Child partner("futex partner", pid);
  std::vector<std::int64_t> samples;
  samples.reserve(static_cast<std::size_t>(cfg.iterations));
  {
    StallWatchdog wd("futex", pid);
    for (std::uint32_t i = 0; i < total && !g_interrupted.load(std::memory_order_relaxed); ++i) {
      const std::int64_t t0 = monotonic_ns();
      futex_publish(*word, 2 * i + 1);
      futex_await(*word, 2 * i + 2);
      const std::int64_t t1 = monotonic_ns();
      if (i >= static_cast<std::uint32_t>(cfg.warmup)) samples.push_back(t1 - t0);
      StallWatchdog::progress(i);
    }
  }
  set_affinity(-1);
  if (g_interrupted.load()) return {};
  partner.finish(std::chrono::milliseconds(5000));
  return samples;
}

// ---------------------------------------------------------------------------
// pipe ping-pong

/// Closes a pair of pipe descriptors on scope exit.
struct PipePair {
  int fd[2] = {-1, -1};
  PipePair() {
    if (pipe2(fd, O_CLOEXEC) != 0) throw BenchError(errno_text("pipe2"));
  }
  ~PipePair() { close_both(); }
  PipePair(const PipePair&) = delete;
  PipePair& operator=(const PipePair&) = delete;
  void close_end(int i) {
    if (fd[i] >= 0) close(fd[i]);
    fd[i] = -1;
  }
  void close_both() {
    close_end(0);
    close_end(1);
  }
};

/// One 8-byte message; false when the partner closed its end (it died).
bool read_word(int fd, std::uint64_t& v) {
  for (;;) {
    const ssize_t n = read(fd, &v, sizeof(v));
    if (n == static_cast<ssize_t>(sizeof(v))) return true;
    if (n < 0 && errno == EINTR) {
      if (g_interrupted.load(std::memory_order_relaxed)) return false;
      continue;
    }
    if (n == 0) return false;
    throw BenchError(n < 0 ? errno_text("pipe read") : "pipe read: short message");
  }
}

void write_word(int fd, std::uint64_t v) {
  for (;;) {
    const ssize_t n = write(fd, &v, sizeof(v));
    if (n == static_cast<ssize_t>(sizeof(v))) return;
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno == EPIPE) throw BenchError("pipe: the partner closed its end (it died)");
    throw BenchError(n < 0 ? errno_text("pipe write") : "pipe write: short message");
  }
}

std::vector<std::int64_t> run_pipe(const Config& cfg, const Placement& placement) {
  PipePair ping;  // A -> B
  PipePair pong;  // B -> A
  const auto total = static_cast<std::uint64_t>(cfg.total());
  set_affinity(placement.cpu_a);
  require_single_threaded();
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw BenchError(errno_text("fork"));
  if (pid == 0) {
    int rc = 0;
    try {
      // Close the ends we do not use, so a dead parent reads as EOF at once.
      ping.close_end(1);
      pong.close_end(0);
      set_affinity(placement.cpu_b);
      StallWatchdog wd("pipe partner", 0);
      for (std::uint64_t i = 0; i < total; ++i) {
        std::uint64_t v = 0;
        if (!read_word(ping.fd[0], v)) {
          if (!g_interrupted.load()) std::fprintf(stderr, "skinwbc_hop_bench: pipe partner: A is gone\n");
          rc = kExitFailure;
          break;
        }
        write_word(pong.fd[1], v);
        StallWatchdog::progress(i);
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "skinwbc_hop_bench: pipe partner: %s\n", e.what());
      rc = kExitFailure;
    }
    _exit(rc);
  }
  Child partner("pipe partner", pid);
  ping.close_end(0);
  pong.close_end(1);
  std::vector<std::int64_t> samples;
  samples.reserve(static_cast<std::size_t>(cfg.iterations));
  {
    StallWatchdog wd("pipe", pid);
    for (std::uint64_t i = 0; i < total && !g_interrupted.load(std::memory_order_relaxed); ++i) {
      const std::int64_t t0 = monotonic_ns();
      write_word(ping.fd[1], i);
      std::uint64_t echo = 0;
      if (!read_word(pong.fd[0], echo)) {
        if (g_interrupted.load()) break;
        partner.poll_exit();
        throw BenchError("pipe: partner closed its pipe: " + partner.describe_exit());
      }
      const std::int64_t t1 = monotonic_ns();
      if (echo != i) throw BenchError("pipe: answer " + std::to_string(echo) + " to ping " + std::to_string(i));
      if (i >= static_cast<std::uint64_t>(cfg.warmup)) samples.push_back(t1 - t0);
      StallWatchdog::progress(i);
    }
  }
  set_affinity(-1);
  if (g_interrupted.load()) return {};
  partner.finish(std::chrono::milliseconds(5000));
  return samples;
}

// ---------------------------------------------------------------------------
// DDS ping-pong: the two re-executed roles

/// Block until `reader` yields a sample, at most until `deadline_ns`.
/// Returns false on timeout. Counts wake-ups that found nothing to take.
template <typename T>
bool take_before(runtime::Reader<T>& reader, runtime::InputWait& input, T& out,
                 std::int64_t deadline_ns, std::uint64_t& empty_wakeups) {
  for (;;) {
    const std::int64_t left_ns = deadline_ns - monotonic_ns();
    if (left_ns <= 0) return false;
    // Wait first, take second: the normal node pattern. A sample that came
    // before the wait leaves data_available set, so wait returns at once.
    const bool woke = input.wait(std::chrono::microseconds(left_ns / 1000 + 1));
    if (reader.take(out)) return true;  // also catches one landing at the timeout
    if (woke) ++empty_wakeups;
  }
}

void require_matched(bool writer_matched, bool reader_matched, int domain,
                     const std::string& who) {
  if (!writer_matched || !reader_matched) {
    throw BenchError(who + ": partner did not match within " +
                     std::to_string(kMatchTimeout.count() / 1000) + " s on DDS domain " +
                     std::to_string(domain) + " (writer matched: " +
                     (writer_matched ? "yes" : "no") + ", reader matched: " +
                     (reader_matched ? "yes" : "no") + ")");
  }
}

// Start-up handshake. Matching is only known per side: A's writer reports
// B's reader matched well before B's reader has matched A's writer (measured
// ~70 ms earlier with both processes on one CPU). With data sharing on, a
// ping written in that window never arrived, reliability notwithstanding (a
// VOLATILE data-sharing reader that matches late starts at the writer's
// current position); every same-core run hung on its first ping.
// So B, once both of ITS endpoints matched, publishes one "ready" sample on
// kReadyTopic with the kStatus QoS (TRANSIENT_LOCAL: A gets it whenever A's
// reader matches), and A sends its first ping only after reading it, i.e.
// once all four endpoint pairs are known matched. No sleeping: every step
// waits on a DDS condition.
//
// Not a hello repeated on the control topic itself until A answers: that was
// tried, and (with data sharing off) when A's reader matched while B kept
// writing hellos, A's reader was sometimes left with samples it counted as
// unread but would not return from take() (about 1 run in 15: unread count
// 6, nothing taken for 5 s), so B's answers never arrived.

// Listener variant (--dds-listener, informational): each process answers
// inside DataReaderListener::on_data_available, i.e. on the Fast DDS thread
// that received the sample, instead of handing it to a thread blocked in a
// WaitSet. It shows what that hand-off costs; the project's nodes use
// InputWait, which is what the "dds" row and the verdict measure.

/// Runs `step` for every sample a reader receives, on the listener thread,
/// until `step` returns false or fails; the main thread only waits for the
/// end, waking once a second to check that round trips still complete.
class ListenerLoop : public runtime::dds::DataReaderListener {
 public:
  /// `step` takes and handles every sample waiting; returns false when the
  /// run is complete. Called with the loop's mutex held; throws on error.
  using Step = std::function<bool()>;

  ListenerLoop(runtime::dds::DataReader* reader, Step step)
      : reader_(reader), step_(std::move(step)) {}
  ~ListenerLoop() override {
    reader_->set_listener(nullptr);
    std::lock_guard<std::mutex> lock(mu_);  // let a callback in progress finish first
  }
  ListenerLoop(const ListenerLoop&) = delete;
  ListenerLoop& operator=(const ListenerLoop&) = delete;

  /// Install the listener, then run `first` under the mutex so that the
  /// callback it provokes cannot overtake it. `first` may only write: Fast
  /// DDS calls on_data_available with the reader's lock held, so touching
  /// this reader while holding our mutex would invert the lock order. Nothing
  /// can be waiting in the reader yet, because only `first` provokes the
  /// partner's next sample.
  void start(const std::function<void()>& first) {
    reader_->set_listener(this, runtime::dds::StatusMask::data_available());
    std::lock_guard<std::mutex> lock(mu_);
    guarded([&] {
      first();
      return true;
    });
  }

  void on_data_available(runtime::dds::DataReader*) override {
    std::lock_guard<std::mutex> lock(mu_);
    guarded(step_);
  }

  /// Block until the run completes; throws on a failure in `step` or when
  /// `progress()` did not move for kRoundTripTimeoutNs.
  void wait(const std::function<std::uint64_t()>& progress, const std::string& who) {
    std::unique_lock<std::mutex> lock(mu_);
    std::uint64_t last = progress();
    std::int64_t last_move_ns = monotonic_ns();
    while (!done_) {
      // Woken only at the end: a notify per sample would put the hand-off
      // this variant avoids back in.
      cv_.wait_for(lock, std::chrono::seconds(1));
      if (progress() != last) {
        last = progress();
        last_move_ns = monotonic_ns();
      } else if (!done_ && monotonic_ns() - last_move_ns > kRoundTripTimeoutNs) {
        throw BenchError(who + ": no round trip for " +
                         std::to_string(kRoundTripTimeoutNs / 1'000'000'000) +
                         " s (partner lost?)");
      }
    }
    if (!error_.empty()) throw BenchError(who + ": " + error_);
  }

 private:
  void guarded(const Step& step) {
    if (done_) return;
    try {
      if (step()) return;
    } catch (const std::exception& e) {
      error_ = e.what();
    }
    done_ = true;
    cv_.notify_all();
  }

  runtime::dds::DataReader* reader_;
  Step step_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_ = false;
  std::string error_;
};

int run_dds_pong(const Config& cfg) {
  set_affinity(cfg.cpu);  // before the participant: its threads inherit the mask
  runtime::Participant participant("hop_bench_pong", cfg.domain, runtime::default_profile_path());
  runtime::Reader<msg::JointState> ping_in(participant, kPingTopic, runtime::qos::kControl);
  runtime::Writer<msg::TorqueCommand> pong_out(participant, kPongTopic, runtime::qos::kControl);
  runtime::Writer<msg::ComponentStatus> ready_out(participant, kReadyTopic, runtime::qos::kStatus);
  runtime::dds::GuardCondition shutdown;  // never triggered: the run is bounded
  runtime::InputWait input(shutdown);
  input.attach(ping_in);
  // Both directions, seen from this side: a VOLATILE sample written before
  // its reader matched is lost.
  const bool w = pong_out.wait_matched(1, kMatchTimeout);
  const bool r = ping_in.wait_matched(1, kMatchTimeout);
  require_matched(w, r, cfg.domain, "dds pong");

  msg::JointState state{};
  msg::TorqueCommand command{};
  command.n_joints(msg::kMaxJoints);
  std::uint64_t empty_wakeups = 0;

  // Ready (see the start-up handshake above); the first ping follows it.
  msg::ComponentStatus ready{};
  ready.state(static_cast<std::uint32_t>(runtime::LifecycleState::kActive));
  ready.pid(static_cast<std::int32_t>(getpid()));
  ready.stamp_ns(monotonic_ns());
  if (!ready_out.write(ready)) throw BenchError("dds pong: writing ready failed");
  std::uint64_t ignored = 0;
  if (!take_before(ping_in, input, state, monotonic_ns() + kMatchTimeout.count() * 1'000'000LL,
                   ignored)) {
    throw BenchError("dds pong: no first ping within " +
                     std::to_string(kMatchTimeout.count() / 1000) +
                     " s of being ready (ping process lost?)");
  }

  const auto total = static_cast<std::uint64_t>(cfg.total());
  auto answer = [&](std::uint64_t i) {
    if (state.cycle() != i) {
      throw BenchError("dds pong: got ping " + std::to_string(state.cycle()) + ", expected " +
                       std::to_string(i));
    }
    command.cycle(state.cycle());
    command.source_stamp_ns(state.stamp_ns());
    command.stamp_ns(monotonic_ns());
    if (!pong_out.write(command)) throw BenchError("dds pong: write failed");
  };
  if (cfg.dds_listener) {
    std::atomic<std::uint64_t> next{1};  // ping 0 is already in `state`
    ListenerLoop loop(ping_in.get(), [&] {
      while (next.load(std::memory_order_relaxed) < total && ping_in.take(state)) {
        answer(next.load(std::memory_order_relaxed));
        next.fetch_add(1, std::memory_order_relaxed);
      }
      return next.load(std::memory_order_relaxed) < total;
    });
    loop.start([&] { answer(0); });
    loop.wait([&] { return next.load(std::memory_order_relaxed); }, "dds pong (listener)");
  }
  for (std::uint64_t i = 0; i < total && !cfg.dds_listener; ++i) {
    if (i > 0 &&
        !take_before(ping_in, input, state, monotonic_ns() + kRoundTripTimeoutNs, empty_wakeups)) {
      throw BenchError("dds pong: no ping " + std::to_string(i) + " within " +
                       std::to_string(kRoundTripTimeoutNs / 1'000'000'000) +
                       " s (ping process lost?)");
    }
    answer(i);
  }
  // The last answer must be acknowledged before this writer goes away.
  if (!pong_out.flush(std::chrono::milliseconds(5000))) {
    throw BenchError("dds pong: last answer not acknowledged within 5 s");
  }
  if (empty_wakeups > 0) {
    std::fprintf(stderr, "skinwbc_hop_bench: dds pong: %llu wake-ups found nothing to take\n",
                 static_cast<unsigned long long>(empty_wakeups));
  }
  return 0;
}

/// What the ping process sends back: a header, then `count` samples in ns.
struct ResultHeader {
  std::uint64_t count;
  std::uint64_t empty_wakeups;
};

void write_all(int fd, const void* data, std::size_t size) {
  const auto* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = write(fd, p, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw BenchError(errno_text("writing results"));
    p += n;
    size -= static_cast<std::size_t>(n);
  }
}

int run_dds_ping(const Config& cfg) {
  if (cfg.result_fd < 0) throw BenchError("dds ping: no --result-fd");
  set_affinity(cfg.cpu);
  runtime::Participant participant("hop_bench_ping", cfg.domain, runtime::default_profile_path());
  runtime::Writer<msg::JointState> ping_out(participant, kPingTopic, runtime::qos::kControl);
  runtime::Reader<msg::TorqueCommand> pong_in(participant, kPongTopic, runtime::qos::kControl);
  runtime::Reader<msg::ComponentStatus> ready_in(participant, kReadyTopic, runtime::qos::kStatus);
  runtime::dds::GuardCondition shutdown;
  runtime::InputWait input(shutdown);
  input.attach(pong_in);
  runtime::InputWait ready_wait(shutdown);
  ready_wait.attach(ready_in);
  const bool w = ping_out.wait_matched(1, kMatchTimeout);
  const bool r = pong_in.wait_matched(1, kMatchTimeout);
  require_matched(w, r, cfg.domain, "dds ping");

  // A realistic sample: the full fixed-size JointState the sim sends.
  msg::JointState state{};
  state.n_joints(msg::kMaxJoints);
  for (unsigned j = 0; j < msg::kMaxJoints; ++j) {
    state.position()[j] = 0.01 * j;
    state.velocity()[j] = -0.01 * j;
    state.torque()[j] = 0.1 * j;
  }
  msg::TorqueCommand command{};
  std::uint64_t empty_wakeups = 0;
  // B's ready: from now on every endpoint pair is matched on both sides.
  msg::ComponentStatus ready{};
  if (!take_before(ready_in, ready_wait, ready,
                   monotonic_ns() + kMatchTimeout.count() * 1'000'000LL, empty_wakeups)) {
    throw BenchError("dds ping: the pong process did not say ready within " +
                     std::to_string(kMatchTimeout.count() / 1000) + " s");
  }
  empty_wakeups = 0;

  std::vector<std::int64_t> samples;
  samples.reserve(static_cast<std::size_t>(cfg.iterations));
  const auto total = static_cast<std::uint64_t>(cfg.total());
  if (cfg.dds_listener) {
    std::atomic<std::uint64_t> next{0};  // the ping whose answer we wait for
    std::int64_t t0 = 0;
    auto send = [&] {
      t0 = monotonic_ns();
      state.cycle(next.load(std::memory_order_relaxed));
      state.stamp_ns(t0);
      if (!ping_out.write(state)) throw BenchError("dds ping: write failed");
    };
    ListenerLoop loop(pong_in.get(), [&] {
      while (pong_in.take(command)) {
        const std::int64_t t1 = monotonic_ns();
        const std::uint64_t i = next.load(std::memory_order_relaxed);
        if (command.cycle() != i || command.source_stamp_ns() != t0) {
          throw BenchError("dds ping: answer for cycle " + std::to_string(command.cycle()) +
                           " to ping " + std::to_string(i));
        }
        if (i >= static_cast<std::uint64_t>(cfg.warmup)) samples.push_back(t1 - t0);
        next.store(i + 1, std::memory_order_relaxed);
        if (i + 1 == total) return false;
        send();
      }
      return true;
    });
    loop.start(send);
    loop.wait([&] { return next.load(std::memory_order_relaxed); }, "dds ping (listener)");
  }
  for (std::uint64_t i = 0; i < total && !cfg.dds_listener; ++i) {
    const std::int64_t t0 = monotonic_ns();
    state.cycle(i);
    state.stamp_ns(t0);
    if (!ping_out.write(state)) throw BenchError("dds ping: write failed");
    if (!take_before(pong_in, input, command, t0 + kRoundTripTimeoutNs, empty_wakeups)) {
      throw BenchError("dds ping: no answer to ping " + std::to_string(i) + " within " +
                       std::to_string(kRoundTripTimeoutNs / 1'000'000'000) +
                       " s (pong process lost?)");
    }
    const std::int64_t t1 = monotonic_ns();
    if (command.cycle() != i || command.source_stamp_ns() != t0) {
      throw BenchError("dds ping: answer for cycle " + std::to_string(command.cycle()) +
                       " to ping " + std::to_string(i));
    }
    if (i >= static_cast<std::uint64_t>(cfg.warmup)) samples.push_back(t1 - t0);
  }
  const ResultHeader header{samples.size(), empty_wakeups};
  write_all(cfg.result_fd, &header, sizeof(header));
  write_all(cfg.result_fd, samples.data(), samples.size() * sizeof(samples[0]));
  close(cfg.result_fd);
  return 0;
}

// ---------------------------------------------------------------------------
// DDS ping-pong: the main process's side

pid_t spawn_role(const Config& cfg, const std::string& role, int cpu, int result_fd,
                 bool listener) {
  std::vector<std::string> args = {self_exe(), "--role", role, "--cpu", std::to_string(cpu),
                                   "--domain", std::to_string(cfg.domain),
                                   "--iterations", std::to_string(cfg.iterations),
                                   "--warmup", std::to_string(cfg.warmup)};
  if (listener) args.push_back("--dds-listener");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (result_fd >= 0) {
    // dup2 onto a fixed number clears O_CLOEXEC on the copy only.
    posix_spawn_file_actions_adddup2(&actions, result_fd, kResultFd);
    args.push_back("--result-fd");
    args.push_back(std::to_string(kResultFd));
  }
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw BenchError("posix_spawn " + role + ": " + std::strerror(rc));
  return pid;
}

struct DdsResult {
  std::vector<std::int64_t> samples;
  std::uint64_t empty_wakeups = 0;
};

DdsResult run_dds(const Config& cfg, const Placement& placement, bool listener) {
  PipePair results;  // close-on-exec: only the ping process gets a copy, by dup2

  Child pong("dds pong process", spawn_role(cfg, "dds-pong", placement.cpu_b, -1, listener));
  Child ping("dds ping process",
             spawn_role(cfg, "dds-ping", placement.cpu_a, results.fd[1], listener));
  results.close_end(1);  // EOF once the ping process is done or dead

  DdsResult out;
  ResultHeader header{};
  const std::size_t expected = static_cast<std::size_t>(cfg.iterations);
  out.samples.resize(expected);
  std::vector<char> buffer(sizeof(header) + expected * sizeof(std::int64_t));
  std::size_t got = 0;
  // Last resort only: both children bound each of their own waits.
  const std::int64_t deadline =
      monotonic_ns() + 2 * kMatchTimeout.count() * 1'000'000LL +
      static_cast<std::int64_t>(cfg.total()) * 2'000'000LL + 60'000'000'000LL;
  for (;;) {
    if (g_interrupted.load()) return {};
    if (monotonic_ns() > deadline) throw BenchError("dds: run did not finish in time");
    pollfd pfd{results.fd[0], POLLIN, 0};
    // Long slices: this process should not compete with the measured ones.
    const int n = poll(&pfd, 1, 250);
    if (n < 0 && errno != EINTR) throw BenchError(errno_text("poll"));
    if (n > 0) {
      const ssize_t r = read(results.fd[0], buffer.data() + got, buffer.size() - got);
      if (r < 0 && errno != EINTR) throw BenchError(errno_text("reading results"));
      if (r == 0) break;  // EOF
      if (r > 0) got += static_cast<std::size_t>(r);
      continue;
    }
    // Nothing to read: is a partner already gone? (pong dying first would
    // otherwise only show up as the ping's 5 s timeout.)
    if (pong.poll_exit() && !pong.succeeded() && !ping.reaped()) {
      throw BenchError("dds: " + pong.describe_exit());
    }
  }
  ping.finish(std::chrono::milliseconds(10'000));
  pong.finish(std::chrono::milliseconds(10'000));
  if (got != buffer.size()) {
    throw BenchError("dds: ping process sent " + std::to_string(got) + " bytes of results, " +
                     "expected " + std::to_string(buffer.size()));
  }
  std::memcpy(&header, buffer.data(), sizeof(header));
  if (header.count != expected) throw BenchError("dds: result count mismatch");
  std::memcpy(out.samples.data(), buffer.data() + sizeof(header), expected * sizeof(std::int64_t));
  out.empty_wakeups = header.empty_wakeups;
  return out;
}

// ---------------------------------------------------------------------------
// Report

struct PlacementResult {
  const Placement* placement = nullptr;
  Summary dds, pipe, futex;
  bool has_listener = false;  // --dds-listener
  Summary dds_listener;
  std::uint64_t dds_empty_wakeups = 0;

  double floor_p50() const { return std::min(pipe.p50_us, futex.p50_us); }
  double floor_p99() const { return std::min(pipe.p99_us, futex.p99_us); }
  std::vector<std::pair<const char*, const Summary*>> rows() const {
    std::vector<std::pair<const char*, const Summary*>> out = {
        {"dds", &dds}, {"pipe", &pipe}, {"futex", &futex}};
    if (has_listener) out.insert(out.begin() + 1, {"dds-listener", &dds_listener});
    return out;
  }
};

void print_rows(const char* title, const PlacementResult& r, double scale) {
  std::printf("  %-30s %9s %9s %9s %9s\n", title, "p50", "p90", "p99", "max");
  for (const auto& [name, s] : r.rows()) {
    std::printf("    %-28s %9.2f %9.2f %9.2f %9.2f\n", name, s->p50_us * scale,
                s->p90_us * scale, s->p99_us * scale, s->max_us * scale);
  }
}

void print_ratios(const char* name, const Summary& s, const PlacementResult& r) {
  std::printf("    %s/futex %*s %6.2fx %6.2fx\n", name, static_cast<int>(12 - std::strlen(name)),
              "", s.p50_us / r.futex.p50_us, s.p99_us / r.futex.p99_us);
  std::printf("    %s/pipe  %*s %6.2fx %6.2fx\n", name, static_cast<int>(12 - std::strlen(name)),
              "", s.p50_us / r.pipe.p50_us, s.p99_us / r.pipe.p99_us);
}

void print_placement(const PlacementResult& r, const Config& cfg) {
  const double ratio_p50 = r.dds.p50_us / r.floor_p50();
  const double ratio_p99 = r.dds.p99_us / r.floor_p99();
  std::printf("\n== placement: %s; %d round trips each after %d warm-up\n",
              describe(*r.placement).c_str(), cfg.iterations, cfg.warmup);
  print_rows("round trip (2 hops), us", r, 1.0);
  print_rows("one hop (round trip / 2), us", r, 0.5);
  std::printf("  ratios                    p50     p99\n");
  print_ratios("dds", r.dds, r);
  if (r.has_listener) print_ratios("dds-listener", r.dds_listener, r);
  std::printf("  floor = min(pipe, futex): p50 %.2f us, p99 %.2f us round trip "
              "(one hop %.2f / %.2f us)\n",
              r.floor_p50(), r.floor_p99(), r.floor_p50() / 2, r.floor_p99() / 2);
  std::printf("  verdict [%s]: DDS hop p50 is %.2fx the floor -> %s the goal (<= %.1fx); "
              "p99 %.2fx\n",
              r.placement->name, ratio_p50, ratio_p50 <= kGoalRatio ? "MEETS" : "MISSES",
              kGoalRatio, ratio_p99);
  if (r.has_listener) {
    std::printf("  (dds-listener, informational: p50 %.2fx, p99 %.2fx the floor)\n",
                r.dds_listener.p50_us / r.floor_p50(), r.dds_listener.p99_us / r.floor_p99());
  }
  if (r.dds_empty_wakeups > 0) {
    std::printf("  note: %llu DDS wake-ups in the ping process found nothing to take\n",
                static_cast<unsigned long long>(r.dds_empty_wakeups));
  }
  std::fflush(stdout);
}

void print_summary(const std::vector<PlacementResult>& results) {
  std::printf("\n== summary (round trip p50 / p99, us; ratio = dds / min(pipe, futex))\n");
  std::printf("  %-11s %17s %17s %17s %9s %9s  %s\n", "placement", "dds", "pipe", "futex",
              "ratio p50", "ratio p99", "goal <= 1.5x");
  for (const auto& r : results) {
    const double rp50 = r.dds.p50_us / r.floor_p50();
    const double rp99 = r.dds.p99_us / r.floor_p99();
    std::printf("  %-11s %8.2f /%7.2f %8.2f /%7.2f %8.2f /%7.2f %8.2fx %8.2fx  %s\n",
                r.placement->name, r.dds.p50_us, r.dds.p99_us, r.pipe.p50_us, r.pipe.p99_us,
                r.futex.p50_us, r.futex.p99_us, rp50, rp99, rp50 <= kGoalRatio ? "met" : "missed");
  }
}

void write_csv(const std::string& path, const std::vector<PlacementResult>& results) {
  std::ofstream f(path);
  if (!f) throw BenchError(path + ": cannot open for writing");
  f << "placement,transport,round_trips,rtt_p50_us,rtt_p90_us,rtt_p99_us,rtt_max_us,"
       "rtt_mean_us,hop_p50_us,hop_p99_us,ratio_to_floor_p50,ratio_to_floor_p99\n";
  for (const auto& r : results) {
    for (const auto& [name, s] : r.rows()) {
      char line[512];
      std::snprintf(line, sizeof(line), "%s,%s,%zu,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f\n",
                    r.placement->name, name, s->count, s->p50_us, s->p90_us, s->p99_us,
                    s->max_us, s->mean_us, s->p50_us / 2, s->p99_us / 2,
                    s->p50_us / r.floor_p50(), s->p99_us / r.floor_p99());
      f << line;
    }
  }
  if (!f.flush()) throw BenchError(path + ": write failed");
}

std::string cpu_model() {
  std::ifstream f("/proc/cpuinfo");
  for (std::string line; std::getline(f, line);) {
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) return line.substr(colon + 2);
    }
  }
  return "unknown";
}

int run_main(const Config& cfg) {
  std::vector<const Placement*> placements;
  for (const auto& p : kPlacements) {
    if (cfg.placement == "all" || cfg.placement == p.name) placements.push_back(&p);
  }
  utsname u{};
  uname(&u);
  std::printf("skinwbc_hop_bench: %ld CPUs online (%d in our mask), %s, Linux %s\n",
              sysconf(_SC_NPROCESSORS_ONLN), CPU_COUNT(&g_initial_mask), cpu_model().c_str(),
              u.release);
  std::printf("  DDS: domain %d, profile %s, QoS '%s', JointState -> TorqueCommand\n",
              cfg.domain, runtime::default_profile_path().c_str(), runtime::qos::kControl);
  std::fflush(stdout);

  std::vector<PlacementResult> results;
  for (const Placement* p : placements) {
    for (const int cpu : {p->cpu_a, p->cpu_b}) {
      if (cpu >= 0 && !CPU_ISSET(cpu, &g_initial_mask)) {
        throw BenchError(std::string("placement ") + p->name + " needs CPU " +
                         std::to_string(cpu) + ", which is not in this process's affinity mask");
      }
    }
    PlacementResult r;
    r.placement = p;
    // The floors first, then DDS, every placement: each transport runs in
    // the same conditions, minutes apart at most.
    auto futex_ns = run_futex(cfg, *p);
    if (g_interrupted.load()) return kExitInterrupted;
    auto pipe_ns = run_pipe(cfg, *p);
    if (g_interrupted.load()) return kExitInterrupted;
    auto dds = run_dds(cfg, *p, false);
    if (g_interrupted.load()) return kExitInterrupted;
    if (cfg.dds_listener) {
      auto listener = run_dds(cfg, *p, true);
      if (g_interrupted.load()) return kExitInterrupted;
      r.has_listener = true;
      r.dds_listener = summarize(listener.samples);
    }
    r.futex = summarize(futex_ns);
    r.pipe = summarize(pipe_ns);
    r.dds = summarize(dds.samples);
    r.dds_empty_wakeups = dds.empty_wakeups;
    print_placement(r, cfg);
    results.push_back(r);
  }

  print_summary(results);
  if (!cfg.csv_path.empty()) {
    write_csv(cfg.csv_path, results);
    std::printf("  csv: %s\n", cfg.csv_path.c_str());
  }
  return 0;
}

}  // namespace
}  // namespace skinwbc::bench

int main(int argc, char** argv) {
  using namespace skinwbc::bench;
  Config cfg;
  CLI::App app("skinwbc_hop_bench: DDS ping-pong vs pipe and futex round trips between two "
               "processes, side by side");
  app.add_option("--iterations", cfg.iterations, "recorded round trips per transport and placement")
      ->check(CLI::Range(1, 10'000'000))
      ->capture_default_str();
  app.add_option("--warmup", cfg.warmup, "round trips before recording starts")
      ->check(CLI::Range(0, 10'000'000))
      ->capture_default_str();
  app.add_option("--placement", cfg.placement, "CPU placement of the two processes")
      ->check(CLI::IsMember({"all", "same-core", "cross-core", "unpinned"}))
      ->capture_default_str();
  app.add_option("--domain", cfg.domain, "DDS domain id")
      ->check(CLI::Range(0, 232))
      ->capture_default_str();
  app.add_option("--csv", cfg.csv_path, "also write the results as CSV to this file");
  app.add_flag("--dds-listener", cfg.dds_listener,
               "also measure a 'dds-listener' row: both processes answer inside "
               "on_data_available instead of a WaitSet (informational, not in the verdict)");
  // Hidden: how the benchmark re-executes itself as a DDS partner.
  app.add_option("--role", cfg.role)->check(CLI::IsMember({"dds-ping", "dds-pong"}))->group("");
  app.add_option("--cpu", cfg.cpu)->group("");
  app.add_option("--result-fd", cfg.result_fd)->group("");
  CLI11_PARSE(app, argc, argv);

  // A partner that died must read as EPIPE and a clear message, not kill us.
  signal(SIGPIPE, SIG_IGN);
  if (sched_getaffinity(0, sizeof(g_initial_mask), &g_initial_mask) != 0) {
    std::perror("skinwbc_hop_bench: sched_getaffinity");
    return kExitFailure;
  }

  if (!cfg.role.empty()) {
    try {
      return cfg.role == "dds-ping" ? run_dds_ping(cfg) : run_dds_pong(cfg);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "skinwbc_hop_bench: %s\n", e.what());
      return kExitFailure;
    }
  }

  struct sigaction sa {};
  sa.sa_handler = on_interrupt;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  int rc = 0;
  try {
    rc = run_main(cfg);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skinwbc_hop_bench: error: %s\n", e.what());
    rc = kExitFailure;
  }
  // Children are reaped by now (Child's destructor kills and reaps any that
  // were not); remove what a crashed participant may have left in /dev/shm.
  const int removed = skinwbc::launcher::clean_stale_shm();
  if (removed > 0) std::printf("removed %d stale Fast DDS shared-memory files\n", removed);
  if (rc == kExitInterrupted) std::fprintf(stderr, "skinwbc_hop_bench: interrupted\n");
  return rc;
}
