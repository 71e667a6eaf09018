#pragma once
/// @file
/// The output of a swappable component, and the component's half of a live
/// swap.
///
/// A component with a `slot` in the graph writes its per-cycle output
/// through SlotOutput. The graph gives the writer the slot's EXCLUSIVE
/// ownership (qos::kControlExclusive) and the component's `strength`: of
/// the writers that write, readers deliver only the strongest.
///
/// A live swap (run by the supervisor, components/launcher/supervisor.h):
///  1. the replacement starts with `swap_shadow = true`: it reads the live
///     inputs and computes every cycle, but does not write. It reads the
///     slot's topic (the incumbent's output), compares its own output with
///     the incumbent's of the same cycle (swap_distance below) and reports
///     the comparison in its status (shadow_cycles, shadow_diff_max/rms);
///  2. the supervisor picks a takeover cycle K ahead of the loop and sends
///     a SwapCommand "take over at K" to the replacement and "retire at K"
///     to the incumbent (topic "swap", transient local, so a late reader
///     still gets it). The take-over order carries a decide cycle D, half
///     way from the order to K, and the tolerance;
///  3. the replacement keeps comparing. Should its difference exceed the
///     tolerance at any cycle up to D, it aborts (role `aborted`): it never
///     writes, and the incumbent, never confirmed, keeps commanding. At D
///     it instead confirms (action 3, by slot and K): it commands from K;
///  4. from cycle K on the replacement writes and the incumbent, holding
///     the confirmation, does not: every cycle has exactly one output, the
///     switch falls on a cycle boundary, and it does not depend on when DDS
///     delivers the orders as long as they arrive in the D..K cycles.
///     There is never a cycle without an output: the incumbent stops only
///     once confirmed, the replacement writes every cycle from the one it
///     confirmed at (if that is past K) on. A late confirmation makes both
///     write a few cycles: the replacement's greater strength makes readers
///     take its samples;
///  5. for `swap_blend` cycles from K the replacement adds the offset the
///     two outputs had at the last cycle compared, fading linearly to zero
///     (bumpless transfer: the command turns from one model's value into
///     the other's instead of stepping);
///  6. the supervisor stops the incumbent (or, on an abort, the replacement).
/// The replacement's writer exists, matched and with its strength known to
/// every reader, from its start-up: nothing about the switch waits on
/// discovery.
///
/// Per cycle this allocates nothing: the orders and the incumbent's samples
/// are taken into preallocated samples and fixed rings.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>

#include "components/runtime/async_writer.h"
#include "components/runtime/cycle_buffer.h"
#include "components/runtime/dds.h"
#include "components/runtime/node.h"

namespace skinwbc::runtime {

/// ComponentStatus::swap_role.
enum class SwapRole : unsigned {
  kNone = 0,     // not part of a swap: commands every cycle
  kShadow = 1,   // computing and comparing, not commanding
  kLive = 2,     // a replacement that took over (from takeover_cycle)
  kRetired = 3,  // an incumbent that stopped commanding (from takeover_cycle)
  kAborted = 4,  // a replacement whose shadow difference exceeded the tolerance before its decide cycle
};

const char* to_string(SwapRole r);

inline constexpr const char* kSwapShadowParam = "swap_shadow";
inline constexpr const char* kSwapBlendParam = "swap_blend";  // cycles of bumpless transfer
inline constexpr unsigned kSwapTakeOver = 1;  // SwapCommand::action
inline constexpr unsigned kSwapRetire = 2;
inline constexpr unsigned kSwapConfirm = 3;  // from the replacement, at its decide cycle

/// How far two outputs of the same cycle are apart, in the output's own
/// unit: N m for torques, m for a COP, experts for an activation.
inline double swap_distance(const msg::JointTorques& a, const msg::JointTorques& b) {
  double d = 0.0;
  const auto n = std::min<std::uint32_t>(std::max(a.n_joints(), b.n_joints()), msg::kMaxJoints);
  for (std::uint32_t j = 0; j < n; ++j) d = std::max(d, std::abs(a.torque()[j] - b.torque()[j]));
  return d;
}
inline double swap_distance(const msg::ContactTorque& a, const msg::ContactTorque& b) {
  // What reaches the command: an inactive expert contributes nothing (eq. 6).
  double d = 0.0;
  const auto n = std::min<std::uint32_t>(std::max(a.n_joints(), b.n_joints()), msg::kMaxJoints);
  for (std::uint32_t j = 0; j < n; ++j) {
    const double ta = a.active() ? a.torque()[j] : 0.0;
    const double tb = b.active() ? b.torque()[j] : 0.0;
    d = std::max(d, std::abs(ta - tb));
  }
  return d;
}
inline double swap_distance(const msg::ExpertActivation& a, const msg::ExpertActivation& b) {
  return static_cast<double>(__builtin_popcount(a.mask() ^ b.mask()));
}
inline double swap_distance(const msg::BalanceCommand& a, const msg::BalanceCommand& b) {
  return std::max(std::abs(a.cop()[0] - b.cop()[0]), std::abs(a.cop()[1] - b.cop()[1]));
}

/// Bumpless transfer (`swap_blend` cycles): for a while after the takeover
/// the replacement adds the offset the two outputs had at the last cycle
/// compared in shadow, fading linearly to zero, so the consumer sees the
/// incumbent's value turn into the replacement's instead of a step.
/// `w` is the weight of the offset, 1 → 0. Discrete outputs do not blend.
inline void swap_blend(msg::JointTorques& out, const msg::JointTorques& inc, const msg::JointTorques& own,
                       double w) {
  const auto n = std::min<std::uint32_t>(out.n_joints(), msg::kMaxJoints);
  for (std::uint32_t j = 0; j < n; ++j) out.torque()[j] += w * (inc.torque()[j] - own.torque()[j]);
}
inline void swap_blend(msg::ContactTorque& out, const msg::ContactTorque& inc, const msg::ContactTorque& own,
                       double w) {
  const auto n = std::min<std::uint32_t>(out.n_joints(), msg::kMaxJoints);
  bool any = out.active() != 0;
  for (std::uint32_t j = 0; j < n; ++j) {
    const double mine = out.active() ? out.torque()[j] : 0.0;
    const double offset = (inc.active() ? inc.torque()[j] : 0.0) - (own.active() ? own.torque()[j] : 0.0);
    out.torque()[j] = mine + w * offset;
    any = any || out.torque()[j] != 0.0;
  }
  out.active(any ? 1u : 0u);  // what reaches the command is the blended torque
}
inline void swap_blend(msg::BalanceCommand& out, const msg::BalanceCommand& inc, const msg::BalanceCommand& own,
                       double w) {
  for (int i = 0; i < 2; ++i) out.cop()[i] += w * (inc.cop()[i] - own.cop()[i]);
}
inline void swap_blend(msg::ExpertActivation&, const msg::ExpertActivation&, const msg::ExpertActivation&,
                       double) {}  // a mask is on or off

/// The component's own swap state, fed by the "swap" topic.
class SwapOrders {
 public:
  explicit SwapOrders(Node& node);
  /// Take the orders that arrived (for this component); cheap, no allocation.
  void poll();
  /// In shadow, after comparing up to `cycle` (largest difference so far
  /// `diff_max`): abort if over the tolerance before the decide cycle,
  /// confirm at it. Writes the confirmation once.
  void decide(std::uint64_t cycle, double diff_max);
  /// Whether this component writes its output for `cycle`; updates the role.
  bool commands(std::uint64_t cycle);
  SwapRole role() const { return role_; }
  /// Whether this component's output is not the loop's, now or at the
  /// coming takeover: a replacement in shadow until it confirms at D, a
  /// retired incumbent, an aborted replacement (Node::set_background). A
  /// replacement turns foreground at D, not at K, so that it runs at the
  /// loop's priority before its first command.
  bool background() const {
    return (role_ == SwapRole::kShadow && !confirmed_) || role_ == SwapRole::kRetired ||
           role_ == SwapRole::kAborted;
  }
  std::uint64_t takeover_cycle() const { return cycle_; }
  /// Cycles of bumpless transfer after a takeover (parameter swap_blend).
  std::uint64_t blend_cycles() const { return blend_; }
  /// The cycle this component went live at (valid in role kLive). Not
  /// takeover_cycle(): a live component that is told to retire at a later
  /// cycle holds that one there.
  std::uint64_t live_since() const { return live_since_; }

 private:
  Node& node_;
  std::unique_ptr<Reader<msg::SwapCommand>> reader_;
  std::unique_ptr<AsyncWriter<msg::SwapCommand, 4>> confirm_out_;  // a replacement's
  std::string slot_;
  msg::SwapCommand order_{};
  SwapRole role_ = SwapRole::kNone;
  bool shadow_ = false;
  bool have_order_ = false;
  unsigned action_ = 0;
  std::uint64_t cycle_ = 0;       // K
  std::uint64_t decide_ = 0;      // D (take over)
  double tolerance_ = -1.0;       // take over
  bool confirmed_ = false;        // take over: sent; retire: received
  std::uint64_t from_ = 0;        // the first cycle the replacement commands
  msg::SwapCommand confirm_{};    // a replacement's confirmation
  bool have_confirm_ = false;     // the newest confirmation in this slot
  std::uint64_t confirmed_k_ = 0, confirmed_from_ = 0;
  std::uint64_t blend_ = 0;
  std::uint64_t live_since_ = 0;
};

template <typename T, std::size_t Capacity = 64>
class SlotOutput {
 public:
  /// Reads the parameter `swap_shadow` (call before ParamSet::finish()).
  /// A component without a slot gets a plain output, as before.
  SlotOutput(Node& node, const std::string& topic)
      : node_(node),
        slotted_(!node.graph().component(node.name()).slot.empty()),
        // The graph picks the QoS (node.h): EXCLUSIVE with this component's
        // strength for a slot's output, the same for every reader of it.
        out_(node.participant(), topic, qos::kControl) {
    if (slotted_) {
      orders_ = std::make_unique<SwapOrders>(node);
      if (orders_->role() == SwapRole::kShadow) {
        incumbent_ = std::make_unique<Reader<T>>(node.participant(), topic, qos::kControl);
      }
      node_.set_background(orders_->background());
      publish_stats();
    }
  }

  const std::string& topic_name() const { return out_.topic_name(); }
  int matched() const { return out_.matched(); }
  AsyncWriter<T, Capacity>& writer() { return out_; }
  bool flush(std::chrono::milliseconds timeout) { return out_.flush(timeout); }
  SwapRole role() const { return orders_ ? orders_->role() : SwapRole::kNone; }

  /// In shadow mode: the incumbent's newest output (what the loop is
  /// actually given), or nullptr. A controller with state of its own (the
  /// balance controller integrates its COP) tracks it while in shadow, as a
  /// standby controller tracks the active one: run open loop on its own
  /// commands it would drift off the state the loop is in.
  const T* incumbent_latest() {
    if (!incumbent_) return nullptr;
    while (incumbent_->take(scratch_)) theirs_.store(scratch_);
    return theirs_.empty() ? nullptr : theirs_.latest_up_to(~std::uint64_t{0});
  }

  /// In shadow mode: the incumbent's output for `cycle` if it has come,
  /// else its newest (incumbent_latest()), or nullptr.
  const T* incumbent_at(std::uint64_t cycle) {
    const T* newest = incumbent_latest();
    const T* at = newest ? theirs_.find(cycle) : nullptr;
    return at ? at : newest;
  }

  /// This cycle's output: written if this component commands its cycle; in
  /// shadow mode compared with the incumbent's instead.
  void write(const T& sample) {
    if (!slotted_) {
      out_.write(sample);
      return;
    }
    orders_->poll();
    const SwapRole before = orders_->role();
    if (orders_->role() == SwapRole::kShadow) {
      compare(sample);
      orders_->decide(sample.cycle(), stats_.diff_max);
    }
    const bool commands = orders_->commands(sample.cycle());
    const std::uint64_t since = orders_->live_since();
    if (commands && orders_->role() == SwapRole::kLive && have_pair_ && sample.cycle() >= since &&
        sample.cycle() < since + orders_->blend_cycles()) {
      // Bumpless transfer: the offset of the last cycle compared, fading out.
      const double steps = static_cast<double>(orders_->blend_cycles() + 1);
      const double w = 1.0 - static_cast<double>(sample.cycle() - since + 1) / steps;
      blended_ = sample;
      swap_blend(blended_, inc_last_, own_last_, w);
      out_.write(blended_);
    } else if (commands) {
      out_.write(sample);
    }
    node_.set_background(orders_->background());
    if (orders_->role() != before) publish_stats();
  }

 private:
  // Join own and incumbent samples by cycle; each cycle compared once.
  void compare(const T& own) {
    own_.store(own);
    incumbent_latest();
    bool any = false;
    if (compared_ + 64 < own.cycle()) compared_ = own.cycle() - 64;  // the rings hold 64
    for (std::uint64_t c = compared_ + 1; c <= own.cycle(); ++c) {
      const T* a = own_.find(c);
      const T* b = theirs_.find(c);
      if (a == nullptr || b == nullptr) continue;
      const double d = swap_distance(*a, *b);
      own_last_ = *a;
      inc_last_ = *b;
      have_pair_ = true;
      stats_.diff_max = std::max(stats_.diff_max, d);
      sum_sq_ += d * d;
      ++stats_.shadow_cycles;
      compared_ = c;
      any = true;
    }
    if (any) publish_stats();
  }
  void publish_stats() {
    stats_.role = static_cast<unsigned>(orders_->role());
    stats_.takeover_cycle = orders_->takeover_cycle();
    stats_.diff_rms =
        stats_.shadow_cycles > 0 ? std::sqrt(sum_sq_ / static_cast<double>(stats_.shadow_cycles)) : 0.0;
    node_.set_swap_stats(stats_);
  }

  Node& node_;
  bool slotted_;
  AsyncWriter<T, Capacity> out_;
  std::unique_ptr<SwapOrders> orders_;
  std::unique_ptr<Reader<T>> incumbent_;
  CycleBuffer<T, 64> own_;
  CycleBuffer<T, 64> theirs_;
  T scratch_{};
  T own_last_{}, inc_last_{}, blended_{};  // the last pair compared in shadow
  bool have_pair_ = false;
  std::uint64_t compared_ = 0;
  double sum_sq_ = 0.0;
  Node::SwapStats stats_;
};

}  // namespace skinwbc::runtime
