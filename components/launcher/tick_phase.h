#pragma once
/// @file
/// When a real-time loop's CPU is quietest: the supervisor starts a swap's
/// replacement there (docs/SWAP.md, "What a newcomer costs the running
/// nodes").
///
/// On this PREEMPT_NONE kernel a new process's exec can hold its CPU
/// without a break: in three traced humanoid swap tests (16 component
/// starts each) the stall probe's FIFO-99 thread waited 0.3–0.8 ms, with
/// the new component on the CPU within 5 ms of its exec, at 2, 6 and 4 of
/// the starts, and 1.66 ms once for a swap's replacement. No real-time thread runs on that
/// CPU meanwhile. Started at a random moment, that lands in a cycle's
/// chain as often as not; started just after the chain has answered, in
/// the idle rest of the period, when the period leaves room for it.
///
/// The phase comes from the sim's status: it is published right after a
/// state, so stamp − cycle · period is the tick grid plus that cycle's
/// step, least for the quickest step. The chain answers a state within the
/// sim's command latency (its p99, state to command).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <deque>
#include <optional>

namespace skinwbc::launcher {

class TickPhase {
 public:
  /// A status of a real-time sim: its stamp (CLOCK_MONOTONIC, ns), the cycle
  /// it reports and the loop's period, s. A new period forgets the old
  /// samples; the newest 64 are kept.
  void add(std::int64_t stamp_ns, std::uint64_t cycle, double period_s) {
    if (period_s <= 0.0 || !std::isfinite(period_s)) return;
    const auto period_ns = static_cast<std::int64_t>(std::llround(period_s * 1e9));
    if (period_ns != period_ns_) {
      samples_.clear();
      period_ns_ = period_ns;
    }
    if (!samples_.empty() && samples_.back().cycle == cycle) return;  // the same status again
    samples_.push_back({stamp_ns, cycle});
    while (samples_.size() > kKept) samples_.pop_front();
  }

  std::size_t samples() const { return samples_.size(); }
  std::int64_t period_ns() const { return period_ns_; }

  /// The first instant at least `lead_ns` after `now_ns` that is `after_ns`
  /// past the publication of a state (the quickest seen), if `need_ns` from
  /// there still ends before the next state's; nullopt if the period leaves
  /// no such room, or fewer than `kMinSamples` statuses were seen.
  std::optional<std::int64_t> next_quiet(std::int64_t now_ns, std::int64_t after_ns, std::int64_t need_ns,
                                         std::int64_t lead_ns) const {
    if (samples_.size() < kMinSamples || period_ns_ <= 0) return std::nullopt;
    if (after_ns < 0 || after_ns + need_ns >= period_ns_) return std::nullopt;
    // The least stamp − cycle · period, relative to the oldest sample's
    // (whose own is 0).
    const std::uint64_t c0 = samples_.front().cycle;
    const std::int64_t t0 = samples_.front().stamp_ns;
    std::int64_t least = 0;
    for (const Sample& s : samples_) {
      least = std::min(least, s.stamp_ns - t0 - static_cast<std::int64_t>(s.cycle - c0) * period_ns_);
    }
    const std::int64_t base = t0 + least + after_ns;  // a quiet instant
    const std::int64_t from = now_ns + lead_ns;
    const std::int64_t k = from <= base ? -((base - from) / period_ns_)
                                        : (from - base + period_ns_ - 1) / period_ns_;
    return base + k * period_ns_;
  }

  static constexpr std::size_t kKept = 64;
  static constexpr std::size_t kMinSamples = 8;

 private:
  struct Sample {
    std::int64_t stamp_ns;
    std::uint64_t cycle;
  };
  std::deque<Sample> samples_;
  std::int64_t period_ns_ = 0;
};

}  // namespace skinwbc::launcher
