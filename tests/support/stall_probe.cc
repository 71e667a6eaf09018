#include "tests/support/stall_probe.h"

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace skinwbc::test {
namespace {

std::int64_t now_ns() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

// A probe stores at most this many stalls per CPU (a few per second here).
constexpr std::size_t kMaxStalls = 1 << 16;

}  // namespace

StallProbe::StallProbe(std::vector<int> cpus, std::chrono::microseconds period, std::chrono::microseconds threshold)
    : period_ns_(period.count() * 1000), threshold_ns_(threshold.count() * 1000), per_cpu_(cpus.size()) {
  if (cpus.empty() || period.count() <= 0 || threshold.count() <= 0) {
    throw std::invalid_argument("StallProbe: needs at least one CPU, period > 0 and threshold > 0");
  }
  for (std::size_t i = 0; i < cpus.size(); ++i) {
    per_cpu_[i].cpu = cpus[i];
    per_cpu_[i].stalls.reserve(kMaxStalls);
  }
  for (PerCpu& p : per_cpu_) p.thread = std::thread([this, &p] { run(p); });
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

void StallProbe::run(PerCpu& p) {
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
  std::int64_t deadline = now_ns() + period_ns_;
  while (!stop_.load(std::memory_order_relaxed)) {
    const timespec ts{static_cast<time_t>(deadline / 1'000'000'000), static_cast<long>(deadline % 1'000'000'000)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    const std::int64_t t = now_ns();
    const std::int64_t late = t - deadline;
    ++p.wakeups;
    p.max_late_ns = std::max(p.max_late_ns, late);
    if (late > threshold_ns_ && p.stalls.size() < kMaxStalls) p.stalls.push_back({p.cpu, deadline, t});
    deadline += period_ns_;
    if (deadline <= t) deadline = t + period_ns_;  // the deadlines inside a stall are one stall
  }
}

void StallProbe::stop() {
  if (stopped_) return;
  stopped_ = true;
  stop_ = true;
  for (PerCpu& p : per_cpu_) {
    if (p.thread.joinable()) p.thread.join();
  }
  for (const PerCpu& p : per_cpu_) {
    all_.insert(all_.end(), p.stalls.begin(), p.stalls.end());
    wakeups_ += p.wakeups;
    max_late_ns_ = std::max(max_late_ns_, p.max_late_ns);
  }
  std::sort(all_.begin(), all_.end(), [](const Stall& a, const Stall& b) { return a.begin_ns < b.begin_ns; });
}

const StallProbe::Stall* StallProbe::first_overlapping(const std::vector<Stall>& stalls, std::int64_t from_ns,
                                                        std::int64_t to_ns) {
  for (const Stall& s : stalls) {
    if (s.begin_ns <= to_ns && s.end_ns >= from_ns) return &s;
  }
  return nullptr;
}

std::string StallProbe::summary() const {
  std::string out;
  char buf[160];
  for (const PerCpu& p : per_cpu_) {
    std::int64_t total = 0, longest = 0;
    for (const Stall& s : p.stalls) {
      total += s.end_ns - s.begin_ns;
      longest = std::max(longest, s.end_ns - s.begin_ns);
    }
    std::snprintf(buf, sizeof buf, "%scpu%d: %zu stalls over %.2f ms, %.2f ms in all, longest %.2f ms",
                  out.empty() ? "" : "; ", p.cpu, p.stalls.size(), static_cast<double>(threshold_ns_) * 1e-6,
                  static_cast<double>(total) * 1e-6, static_cast<double>(longest) * 1e-6);
    out += buf;
  }
  return out;
}

}  // namespace skinwbc::test
