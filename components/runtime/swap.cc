#include "components/runtime/swap.h"

#include "components/runtime/msg_text.h"

namespace skinwbc::runtime {

const char* to_string(SwapRole r) {
  switch (r) {
    case SwapRole::kNone: return "-";
    case SwapRole::kShadow: return "shadow";
    case SwapRole::kLive: return "live";
    case SwapRole::kRetired: return "retired";
  }
  return "?";
}

SwapOrders::SwapOrders(Node& node) : node_(node) {
  shadow_ = node.params().get_bool(kSwapShadowParam, false);
  blend_ = static_cast<std::uint64_t>(node.params().get_int(kSwapBlendParam, 0, 0, 1000000));
  role_ = shadow_ ? SwapRole::kShadow : SwapRole::kNone;
  reader_ = std::make_unique<Reader<msg::SwapCommand>>(node.participant(), "swap", qos::kEvents);
}

void SwapOrders::poll() {
  while (reader_->take(order_)) {
    if (!text_equals(order_.target(), node_.name())) continue;
    if (order_.action() != kSwapTakeOver && order_.action() != kSwapRetire) continue;
    have_order_ = true;
    action_ = order_.action();
    cycle_ = order_.takeover_cycle();
  }
}

bool SwapOrders::commands(std::uint64_t cycle) {
  if (have_order_ && cycle >= cycle_) {
    if (action_ == kSwapTakeOver && role_ == SwapRole::kShadow) {
      role_ = SwapRole::kLive;
      live_since_ = cycle_;
    }
    if (action_ == kSwapRetire && (role_ == SwapRole::kNone || role_ == SwapRole::kLive)) {
      role_ = SwapRole::kRetired;
    }
  }
  return role_ == SwapRole::kNone || role_ == SwapRole::kLive;
}

}  // namespace skinwbc::runtime
