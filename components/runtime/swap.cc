#include "components/runtime/swap.h"

#include "components/runtime/msg_text.h"

namespace skinwbc::runtime {

const char* to_string(SwapRole r) {
  switch (r) {
    case SwapRole::kNone: return "-";
    case SwapRole::kShadow: return "shadow";
    case SwapRole::kLive: return "live";
    case SwapRole::kRetired: return "retired";
    case SwapRole::kAborted: return "aborted";
  }
  return "?";
}

SwapOrders::SwapOrders(Node& node) : node_(node), slot_(node.graph().component(node.name()).slot) {
  shadow_ = node.params().get_bool(kSwapShadowParam, false);
  blend_ = static_cast<std::uint64_t>(node.params().get_int(kSwapBlendParam, 0, 0, 1000000));
  role_ = shadow_ ? SwapRole::kShadow : SwapRole::kNone;
  reader_ = std::make_unique<Reader<msg::SwapCommand>>(node.participant(), "swap", qos::kEvents);
  if (shadow_) {
    confirm_out_ = std::make_unique<AsyncWriter<msg::SwapCommand, 4>>(node.participant(), "swap", qos::kEvents);
  }
}

void SwapOrders::poll() {
  while (reader_->take(order_)) {
    const unsigned action = order_.action();
    if (action == kSwapConfirm) {
      // A replacement in this component's slot confirmed the takeover at
      // its K; kept, should the retire order for that K come after it.
      if (text_equals(order_.slot(), slot_)) {
        confirmed_k_ = order_.takeover_cycle();
        confirmed_from_ = order_.cycle();
        have_confirm_ = true;
      }
      continue;
    }
    if (!text_equals(order_.target(), node_.name())) continue;
    if (action != kSwapTakeOver && action != kSwapRetire) continue;
    if (have_order_ && action == action_ && order_.takeover_cycle() == cycle_) continue;  // the same order again
    have_order_ = true;
    action_ = action;
    cycle_ = order_.takeover_cycle();
    decide_ = order_.decide_cycle();
    tolerance_ = order_.tolerance();
    confirmed_ = false;
    from_ = cycle_;
  }
  if (have_order_ && action_ == kSwapRetire && !confirmed_ && have_confirm_ && confirmed_k_ == cycle_) {
    confirmed_ = true;
    from_ = std::max(cycle_, confirmed_from_);
  }
}

void SwapOrders::decide(std::uint64_t cycle, double diff_max) {
  if (!have_order_ || action_ != kSwapTakeOver || role_ != SwapRole::kShadow || confirmed_) return;
  if (tolerance_ >= 0.0 && diff_max > tolerance_) {
    role_ = SwapRole::kAborted;  // never confirmed: the incumbent keeps commanding
    return;
  }
  if (cycle < decide_) return;
  confirmed_ = true;
  from_ = std::max(cycle_, cycle);
  msg::SwapCommand& c = confirm_;
  c.cycle(from_);
  c.stamp_ns(realtime_ns());
  c.takeover_cycle(cycle_);
  c.decide_cycle(decide_);
  c.tolerance(tolerance_);
  c.order(1);
  c.action(kSwapConfirm);
  set_text(c.target(), node_.name());
  set_text(c.slot(), slot_);
  confirm_out_->write(c);
}

bool SwapOrders::commands(std::uint64_t cycle) {
  if (have_order_ && confirmed_ && cycle >= from_) {
    if (action_ == kSwapTakeOver && role_ == SwapRole::kShadow) {
      role_ = SwapRole::kLive;
      live_since_ = from_;
    }
    if (action_ == kSwapRetire && (role_ == SwapRole::kNone || role_ == SwapRole::kLive)) {
      role_ = SwapRole::kRetired;
    }
  }
  return role_ == SwapRole::kNone || role_ == SwapRole::kLive;
}

}  // namespace skinwbc::runtime
