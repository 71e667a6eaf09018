#pragma once
/// @file
/// Whether each component keeps up with the sim, judged from the status
/// samples the supervisor reads (GraphRunner::poll, every status period):
/// bookkeeping only, no DDS.
///
/// A component has fallen behind when its reported cycle has not moved
/// while the sim's advanced by more than the allowance, and its cycle is
/// that far behind the sim's. The allowance is `deadline_cycles` plus
/// twice the largest advance seen between two of the sim's statuses: a
/// healthy component's newest report may trail the sim's newest by one
/// status period's advance, twice for the two samples' phases.
///
/// Nothing is judged before the sim's first status, and no component's
/// silence before it counts. The supervisor may match the sim's status
/// writer after the loop has begun, and then its first sight of the sim
/// is tens of cycles in. Every component seen active before that moment
/// would otherwise have been reported behind by that many cycles (it
/// happened once, in a clean-clone CI run: six deadline-missed events at
/// the sim's first status, cycle 58, all recovered at their next status).

#include <algorithm>
#include <cstdint>

namespace skinwbc::launcher {

class ProgressWatch {
 public:
  /// One component's progress.
  struct Track {
    bool have_cycle = false;
    std::uint64_t cycle = 0;           // its newest reported cycle
    std::uint64_t sim_at_advance = 0;  // the sim's cycle when `cycle` last moved
    bool late = false;                 // in a deadline-missed episode
  };

  explicit ProgressWatch(std::uint64_t deadline_cycles) : deadline_cycles_(deadline_cycles) {}

  /// A status of the sim, at `cycle`; `finished` once its run is over.
  void sim(std::uint64_t cycle, bool finished) {
    if (!seen_) {
      judged_from_ = cycle;
    } else if (cycle > cycle_) {
      step_max_ = std::max(step_max_, cycle - cycle_);
    }
    cycle_ = std::max(cycle_, cycle);
    seen_ = true;
    finished_ = finished;
  }
  /// A new instance of a component: nothing known of it yet.
  static void reset(Track& t) { t = Track{}; }
  /// The component reported active: its progress is judged from now.
  void activated(Track& t) const { t.sim_at_advance = cycle_; }
  /// A status of an active component at `cycle` (having served cycles):
  /// true if its cycle moved again after it had fallen behind.
  bool report(Track& t, std::uint64_t cycle) const {
    if (t.have_cycle && cycle <= t.cycle) return false;
    t.have_cycle = true;
    t.cycle = cycle;
    t.sim_at_advance = cycle_;
    const bool recovered = t.late;
    t.late = false;
    return recovered;
  }
  /// True, once per episode, when the component has fallen behind (see
  /// the file comment); marks it late.
  bool fell_behind(Track& t) const {
    if (!seen_ || finished_ || !t.have_cycle || t.late) return false;
    const std::uint64_t allowance = deadline_cycles_ + 2 * step_max_;
    const std::uint64_t since = std::max(t.sim_at_advance, judged_from_);
    if (cycle_ > since + allowance && cycle_ > t.cycle + allowance) {
      t.late = true;
      return true;
    }
    return false;
  }

  std::uint64_t sim_cycle() const { return cycle_; }

 private:
  std::uint64_t deadline_cycles_;
  std::uint64_t cycle_ = 0;        // the sim's newest reported cycle
  std::uint64_t judged_from_ = 0;  // the sim's cycle at its first status
  std::uint64_t step_max_ = 0;     // largest advance between two sim statuses
  bool seen_ = false;
  bool finished_ = false;
};

}  // namespace skinwbc::launcher
