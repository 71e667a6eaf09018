#include "tests/support/stall_probe.h"

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <dirent.h>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "components/runtime/clock.h"

namespace skinwbc::test {
namespace {

using runtime::monotonic_ns;
using runtime::sleep_until_ns;

// A probe stores at most this many stalls per CPU (a few per second here).
constexpr std::size_t kMaxStalls = 1 << 16;

/// `cpu`'s steal ticks and all its ticks from /proc/stat ("cpuN user nice
/// system idle iowait irq softirq steal guest guest_nice"; guest time is
/// inside user already); false if that line is not there.
bool read_cpu_ticks(int cpu, std::uint64_t& steal, std::uint64_t& ticks) {
  std::ifstream f("/proc/stat");
  const std::string want = "cpu" + std::to_string(cpu);
  std::string line;
  while (std::getline(f, line)) {
    std::istringstream in(line);
    std::string name;
    in >> name;
    if (name != want) continue;
    std::uint64_t v[8] = {};
    for (auto& x : v) {
      if (!(in >> x)) return false;
    }
    steal = v[7];
    ticks = 0;
    for (const auto x : v) ticks += x;
    return true;
  }
  return false;
}

}  // namespace

std::vector<StallProbe::Watched> StallProbe::platform_threads() {
  std::vector<Watched> out;
  DIR* d = opendir("/proc");
  if (d == nullptr) return out;
  while (const dirent* e = readdir(d)) {
    char* end = nullptr;
    const long pid = std::strtol(e->d_name, &end, 10);
    if (end == e->d_name || *end != '\0') continue;
    std::ifstream f(std::string("/proc/") + e->d_name + "/stat");
    std::string line;
    if (!std::getline(f, line)) continue;
    // "pid (comm) state ppid ...": comm may hold spaces and parentheses.
    const auto open = line.find('('), close = line.rfind(')');
    if (open == std::string::npos || close == std::string::npos || close < open) continue;
    const std::string comm = line.substr(open + 1, close - open - 1);
    std::istringstream rest(line.substr(close + 1));
    std::string state;
    long ppid = -1;
    rest >> state >> ppid;
    if (ppid != 2) continue;  // kthreadd's children are the kernel threads
    for (const char* prefix : {"kdamond", "kswapd", "kcompactd"}) {
      if (comm.rfind(prefix, 0) == 0) out.push_back({comm, static_cast<int>(pid)});
    }
  }
  closedir(d);
  return out;
}

StallProbe::StallProbe(std::vector<int> cpus, std::chrono::microseconds period, std::chrono::microseconds threshold,
                       std::vector<Watched> watch)
    : period_ns_(period.count() * 1000), threshold_ns_(threshold.count() * 1000), per_cpu_(cpus.size()) {
  if (cpus.empty() || period.count() <= 0 || threshold.count() <= 0) {
    throw std::invalid_argument("StallProbe: needs at least one CPU, period > 0 and threshold > 0");
  }
  for (Watched& w : watch) {
    clockid_t clock{};
    timespec t{};
    if (clock_getcpuclockid(w.pid, &clock) != 0 || clock_gettime(clock, &t) != 0) continue;
    watch_.push_back(std::move(w));
    clocks_.push_back(clock);
    last_cpu_.push_back(static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec);
    open_run_.push_back(-1);
  }
  runs_.reserve(kMaxStalls);
  last_wake_ns_ = started_ns_ = monotonic_ns();
  for (std::size_t i = 0; i < cpus.size(); ++i) {
    per_cpu_[i].cpu = cpus[i];
    per_cpu_[i].stalls.reserve(kMaxStalls);
    per_cpu_[i].ticks_read = read_cpu_ticks(cpus[i], per_cpu_[i].steal0, per_cpu_[i].ticks0);
  }
  for (PerCpu& p : per_cpu_) {
    const bool first = &p == &per_cpu_.front();
    p.thread = std::thread([this, &p, first] { run(p, first); });
  }
  // Each thread says whether it got its CPU and priority.
  for (const PerCpu& p : per_cpu_) {
    while (p.started.load() == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    if (p.started.load() == 2) {
      const std::string e = p.error;
      stop();
      throw std::runtime_error(e);
    }
  }
}

StallProbe::~StallProbe() { stop(); }

void StallProbe::read_watched(std::int64_t now) {
  for (std::size_t i = 0; i < clocks_.size(); ++i) {
    timespec t{};
    if (clock_gettime(clocks_[i], &t) != 0) continue;  // the thread is gone
    const std::int64_t cpu = static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
    const std::int64_t ran = cpu - last_cpu_[i];
    last_cpu_[i] = cpu;
    if (ran <= 0) {
      open_run_[i] = -1;
      continue;
    }
    // A run that goes on from the last wake-up extends the one recorded.
    if (open_run_[i] >= 0) {
      Run& r = runs_[static_cast<std::size_t>(open_run_[i])];
      r.end_ns = now;
      r.ran_ns += ran;
    } else if (runs_.size() < kMaxStalls) {
      open_run_[i] = static_cast<std::ptrdiff_t>(runs_.size());
      runs_.push_back({i, last_wake_ns_, now, ran});
    }
  }
  last_wake_ns_ = now;
}

void StallProbe::run(PerCpu& p, bool reads_watched) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(p.cpu, &set);
  if (int e = pthread_setaffinity_np(pthread_self(), sizeof set, &set); e != 0) {
    p.error = "StallProbe: cannot pin a thread to CPU " + std::to_string(p.cpu) + ": " + std::strerror(e);
    p.started = 2;
    return;
  }
  sched_param sp{};
  sp.sched_priority = 99;
  if (int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp); e != 0) {
    p.error = "StallProbe: SCHED_FIFO 99 refused on CPU " + std::to_string(p.cpu) + ": " + std::strerror(e) +
              " (run as root, as the real-time graphs need)";
    p.started = 2;
    return;
  }
  p.started = 1;
  std::int64_t deadline = monotonic_ns() + period_ns_;
  while (!stop_.load(std::memory_order_relaxed)) {
    sleep_until_ns(deadline);
    const std::int64_t t = monotonic_ns();
    const std::int64_t late = t - deadline;
    ++p.wakeups;
    p.max_late_ns = std::max(p.max_late_ns, late);
    if (late > threshold_ns_ && p.stalls.size() < kMaxStalls) p.stalls.push_back({p.cpu, deadline, t});
    if (reads_watched) read_watched(t);
    deadline += period_ns_;
    if (deadline <= t) deadline = t + period_ns_;  // the deadlines inside a stall are one stall
  }
}

void StallProbe::stop() {
  if (stopped_) return;
  stopped_ = true;
  stop_ = true;
  stopped_ns_ = monotonic_ns();
  for (PerCpu& p : per_cpu_) {
    if (p.thread.joinable()) p.thread.join();
    if (p.ticks_read) p.ticks_read = read_cpu_ticks(p.cpu, p.steal1, p.ticks1);
  }
  for (const PerCpu& p : per_cpu_) {
    all_.insert(all_.end(), p.stalls.begin(), p.stalls.end());
    wakeups_ += p.wakeups;
    max_late_ns_ = std::max(max_late_ns_, p.max_late_ns);
  }
  std::sort(all_.begin(), all_.end(), [](const Stall& a, const Stall& b) { return a.begin_ns < b.begin_ns; });
}

double StallProbe::steal_share(int cpu) const {
  for (const PerCpu& p : per_cpu_) {
    if (p.cpu != cpu) continue;
    if (!stopped_ || !p.ticks_read || p.ticks1 < p.ticks0) return -1.0;
    if (p.ticks1 == p.ticks0) return 0.0;  // shorter than a tick: none seen
    return static_cast<double>(p.steal1 - p.steal0) / static_cast<double>(p.ticks1 - p.ticks0);
  }
  return -1.0;
}

std::int64_t StallProbe::stalled_ns(const PerCpu& p) {
  std::int64_t total = 0;
  for (const Stall& s : p.stalls) total += s.end_ns - s.begin_ns;
  return total;
}

double StallProbe::stall_share(int cpu) const {
  if (!stopped_ || stopped_ns_ <= started_ns_) return -1.0;
  for (const PerCpu& p : per_cpu_) {
    if (p.cpu != cpu) continue;
    return static_cast<double>(stalled_ns(p)) / static_cast<double>(stopped_ns_ - started_ns_);
  }
  return -1.0;
}

std::string StallProbe::summary() const {
  std::string out;
  char buf[160];
  for (const PerCpu& p : per_cpu_) {
    const std::int64_t total = stalled_ns(p);
    std::int64_t longest = 0;
    for (const Stall& s : p.stalls) longest = std::max(longest, s.end_ns - s.begin_ns);
    std::snprintf(buf, sizeof buf, "%scpu%d: %zu stalls over %.2f ms, %.2f ms in all, longest %.2f ms",
                  out.empty() ? "" : "; ", p.cpu, p.stalls.size(), static_cast<double>(threshold_ns_) * 1e-6,
                  static_cast<double>(total) * 1e-6, static_cast<double>(longest) * 1e-6);
    out += buf;
    if (const double steal = steal_share(p.cpu); steal >= 0) {
      std::snprintf(buf, sizeof buf, ", steal %.1f %%", 100.0 * steal);
      out += buf;
    }
  }
  for (std::size_t i = 0; i < watch_.size(); ++i) {
    std::size_t n = 0;
    std::int64_t ran = 0;
    for (const Run& r : runs_) {
      if (r.thread != i) continue;
      ++n;
      ran += r.ran_ns;
    }
    std::snprintf(buf, sizeof buf, "; %s ran %zu times, %.2f ms in all", watch_[i].name.c_str(), n,
                  static_cast<double>(ran) * 1e-6);
    out += buf;
  }
  return out;
}

}  // namespace skinwbc::test
