#pragma once
/// @file
/// The last N samples of a topic indexed by cycle: how a component joins
/// inputs that belong to the same control cycle (a state and the reference
/// for its cycle, later τ_ID and τ_CM of that cycle) without allocating.
///
/// Samples may arrive early (a producer that previews a cycle ahead) or in
/// bursts; a sample for cycle c occupies slot c mod N and replaces an older
/// cycle there.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

namespace skinwbc::runtime {

template <typename T, std::size_t N = 8>
class CycleBuffer {
 public:
  void store(const T& sample) {
    Slot& s = slots_[sample.cycle() % N];
    s.sample = sample;
    s.valid = true;
    if (!any_ || sample.cycle() > newest_) newest_ = sample.cycle();
    any_ = true;
  }
  /// The sample of exactly `cycle`, or nullptr.
  const T* find(std::uint64_t cycle) const {
    const Slot& s = slots_[cycle % N];
    return s.valid && s.sample.cycle() == cycle ? &s.sample : nullptr;
  }
  /// The newest sample whose cycle is <= `cycle` still held, or nullptr.
  const T* latest_up_to(std::uint64_t cycle) const {
    const T* best = nullptr;
    for (const Slot& s : slots_) {
      if (s.valid && s.sample.cycle() <= cycle && (!best || s.sample.cycle() > best->cycle())) {
        best = &s.sample;
      }
    }
    return best;
  }
  /// The input to join with `cycle`: exactly that cycle's sample, or — when
  /// `exact` is false (real-time `sync = latest`) — the newest one up to it.
  const T* match(std::uint64_t cycle, bool exact) const {
    const T* s = find(cycle);
    return s != nullptr || exact ? s : latest_up_to(cycle);
  }
  bool empty() const { return !any_; }

 private:
  struct Slot {
    T sample{};
    bool valid = false;
  };
  std::array<Slot, N> slots_{};
  std::uint64_t newest_ = 0;
  bool any_ = false;
};

/// How long a real-time (`sync = latest`) consumer waits for an input's
/// sample of the cycle it serves before it joins the newest older one. A
/// consumer scheduled above its producers runs first on each driving
/// sample, before they have answered it; without a wait it would join the
/// cycle before's, every cycle.
///
/// The deadline is a point of the sim's cycle, not a time after the
/// consumer woke: `fraction` of the period after the moment the cycle's
/// joint state is published when the sim is quick. The sim ticks on a
/// grid dt apart, so a state's stamp_ns (the machine's monotonic clock)
/// less cycle · dt is the grid plus that step's own time; a low quantile
/// of it over the last states seen is the grid plus a quick step. A state
/// published late, or seen late, waits less, not the whole budget again:
/// the rest of the period stays for the consumer's own computation and the
/// command's way to the sim before its next tick. Past the deadline the
/// consumer serves with what it has (counted late), so a slow or dying
/// producer costs its consumer no cycle. While the deadline is open the
/// consumer asks CycleBuffer::match for the exact cycle.
///
/// The grid estimate is a low quantile (the 1/32) of the phases of the
/// last kWindow states: each state's stamp − cycle · dt, moved by whole
/// periods to within [−dt/4, 3dt/4) of the estimate it is read against.
/// An overrun makes the sim skip whole ticks, which shifts stamp − cycle ·
/// dt by whole periods and leaves the phase as it was, so the deadline
/// stays on the sim's grid across it. A stretch of late states shorter
/// than the window leaves the estimate alone (their deadlines stay the
/// cycle's, not their stamps'); a sim slower for longer is followed once
/// its quicker states have left the window. A state more than 3/4 of a
/// period late reads as early; a few of them in the window do not move a
/// quantile, as they would move a least value. A state that reads as
/// early waits from its own stamp. A state stamped after it was seen, or
/// a second or more before (another host's clock), anchors the deadline
/// at the moment of sight instead.
class JoinDeadline {
 public:
  /// States the grid estimate remembers: a second at 250 Hz.
  static constexpr std::size_t kWindow = 256;

  /// `fraction` of the period, clamped to [0, 1); 0 waits for nothing.
  explicit JoinDeadline(double fraction) : fraction_(fraction > 0.0 ? std::min(fraction, 0.999) : 0.0) {}
  /// `cycle` is pending, its state published at `state_stamp_ns` and seen
  /// at `now_ns`, the sim's period `period_s`; its deadline is set if it
  /// is a new cycle.
  void start(std::uint64_t cycle, std::int64_t state_stamp_ns, double period_s, std::int64_t now_ns) {
    if (started_ && cycle == cycle_) return;
    cycle_ = cycle;
    started_ = true;
    // Rounded, not truncated: sim time / cycle may come out a hair under dt.
    std::int64_t period_ns = period_s > 0.0 ? std::llround(period_s * 1e9) : 0;
    if (period_ns <= 0 || fraction_ <= 0.0) {
      deadline_ns_ = now_ns;  // no period known yet, or no wait
      return;
    }
    // No real-time path takes a second; a stamp that far off, or after
    // the moment of sight, is another clock's.
    constexpr std::int64_t kOtherClockNs = 1'000'000'000;
    const std::int64_t fraction_ns = static_cast<std::int64_t>(fraction_ * static_cast<double>(period_ns));
    if (!(state_stamp_ns <= now_ns && now_ns - state_stamp_ns < kOtherClockNs)) {
      deadline_ns_ = now_ns + fraction_ns;
      return;
    }
    // The first state, or another sim's (a period 0.1 % off): start over.
    // Else the period first seen, so that a rounding's nanosecond does not
    // move stamp − cycle · dt by a microsecond every thousand cycles.
    if (count_ == 0 || std::abs(period_ns - period_ns_) > period_ns_ / 1000) {
      period_ns_ = period_ns;
      grid_ns_ = state_stamp_ns - static_cast<std::int64_t>(cycle) * period_ns;
      count_ = 0;
      next_ = 0;
    }
    period_ns = period_ns_;
    const std::int64_t offset = state_stamp_ns - static_cast<std::int64_t>(cycle) * period_ns;
    // This state's lateness after the grid, as a phase in [−dt/4, 3dt/4).
    const std::int64_t quarter = period_ns / 4;
    std::int64_t lateness = (offset - grid_ns_ + quarter) % period_ns;
    if (lateness < 0) lateness += period_ns;
    lateness -= quarter;
    window_[next_] = grid_ns_ + lateness;
    next_ = (next_ + 1) % kWindow;
    count_ = std::min(count_ + 1, kWindow);
    const auto n = static_cast<std::ptrdiff_t>(count_);
    std::copy(window_.begin(), window_.begin() + n, scratch_.begin());
    const auto rank = scratch_.begin() + n / 32;
    std::nth_element(scratch_.begin(), rank, scratch_.begin() + n);
    grid_ns_ = *rank;
    // The moment this cycle's state is published when the sim is quick.
    const std::int64_t behind = window_[(next_ + kWindow - 1) % kWindow] - grid_ns_;
    deadline_ns_ = state_stamp_ns - std::max<std::int64_t>(behind, 0) + fraction_ns;
  }
  /// True while waiting for an input of the started cycle is in budget.
  bool open(std::int64_t now_ns) const { return started_ && now_ns < deadline_ns_; }
  /// How long the next input wait may block: what is left of the budget
  /// (at least 1 µs) while it is open, else `idle`.
  std::int64_t timeout_us(std::int64_t now_ns, std::int64_t idle_us) const {
    if (!open(now_ns)) return idle_us;
    return std::max<std::int64_t>(1, (deadline_ns_ - now_ns + 999) / 1000);
  }
  /// The cycle was served (or dropped): nothing is waited for.
  void stop() { started_ = false; }
  bool started() const { return started_; }

 private:
  double fraction_;
  std::int64_t deadline_ns_ = 0;
  std::int64_t period_ns_ = 0;
  std::int64_t grid_ns_ = 0;  // the window's 1/32 quantile: stamp − cycle · dt when the sim is quick
  // The last states' stamp − cycle · dt, each moved by whole periods to
  // within [−dt/4, 3dt/4) of the estimate it was read against.
  std::array<std::int64_t, kWindow> window_{};
  std::array<std::int64_t, kWindow> scratch_{};  // the quantile's workspace
  std::size_t count_ = 0;
  std::size_t next_ = 0;
  std::uint64_t cycle_ = 0;
  bool started_ = false;
};

/// The sim's period, s, from one of its states: its sim time is cycle · dt
/// (0 for cycle 0, which carries no period).
inline double period_of_state(std::uint64_t cycle, double sim_time) {
  return cycle > 0 ? sim_time / static_cast<double>(cycle) : 0.0;
}

/// The newest sample of the topic that drives a component's cycle (the
/// joint state), held until the component has served it. A sample replaced
/// before it was served is a cycle the component missed; drain() counts
/// those so each node need not. A re-send of the cycle last served (the
/// lock-step sim repeats its state when the answer is slow, and the answer
/// may cross the repeat) is not a miss when a newer cycle replaces it.
template <typename T>
class PendingSample {
 public:
  /// Take everything waiting in `reader`; returns how many pending samples
  /// were replaced unserved (a newer cycle overtook them).
  template <typename Reader>
  std::uint64_t drain(Reader& reader) {
    std::uint64_t missed = 0;
    while (reader.take(incoming_)) {
      if (pending_ && incoming_.cycle() != sample_.cycle() &&
          !(served_any_ && sample_.cycle() == served_)) {
        ++missed;
      }
      sample_ = incoming_;
      pending_ = true;
    }
    return missed;
  }
  bool pending() const { return pending_; }
  const T& get() const { return sample_; }
  /// The sample is served (or rejected): wait for the next one.
  void clear() {
    pending_ = false;
    served_ = sample_.cycle();
    served_any_ = true;
  }

 private:
  T sample_{};
  T incoming_{};
  std::uint64_t served_ = 0;
  bool pending_ = false;
  bool served_any_ = false;
};

}  // namespace skinwbc::runtime
