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
#include <cstddef>
#include <cstdint>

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
/// cycle before's, every cycle. The budget runs from the moment the
/// cycle's driving sample was first seen, and is meant to be a fraction
/// of the period: past it the consumer serves with what it has (counted
/// late), so a slow or dying producer costs its consumer no cycle. While
/// it is open the consumer asks CycleBuffer::match for the exact cycle.
class JoinDeadline {
 public:
  explicit JoinDeadline(std::int64_t budget_ns) : budget_ns_(budget_ns > 0 ? budget_ns : 0) {}
  /// `cycle` is pending; its budget starts at `now_ns` if it is a new one.
  void start(std::uint64_t cycle, std::int64_t now_ns) {
    if (started_ && cycle == cycle_) return;
    cycle_ = cycle;
    since_ns_ = now_ns;
    started_ = true;
  }
  /// True while waiting for an input of the started cycle is in budget.
  bool open(std::int64_t now_ns) const { return started_ && now_ns - since_ns_ < budget_ns_; }
  /// How long the next input wait may block: what is left of the budget
  /// (at least 1 µs) while it is open, else `idle`.
  std::int64_t timeout_us(std::int64_t now_ns, std::int64_t idle_us) const {
    if (!open(now_ns)) return idle_us;
    return std::max<std::int64_t>(1, (since_ns_ + budget_ns_ - now_ns + 999) / 1000);
  }
  /// The cycle was served (or dropped): nothing is waited for.
  void stop() { started_ = false; }
  bool started() const { return started_; }

 private:
  std::int64_t budget_ns_;
  std::int64_t since_ns_ = 0;
  std::uint64_t cycle_ = 0;
  bool started_ = false;
};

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
