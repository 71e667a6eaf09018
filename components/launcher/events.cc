#include "components/launcher/events.h"

namespace skinwbc::launcher {

const char* to_string(EventKind k) {
  switch (k) {
    case EventKind::kGraphStarting: return "graph-starting";
    case EventKind::kGraphUp: return "graph-up";
    case EventKind::kGraphDown: return "graph-down";
    case EventKind::kStarted: return "started";
    case EventKind::kActive: return "active";
    case EventKind::kDied: return "died";
    case EventKind::kRestarted: return "restarted";
    case EventKind::kGaveUp: return "gave-up";
    case EventKind::kStopped: return "stopped";
    case EventKind::kDeadlineMissed: return "deadline-missed";
    case EventKind::kDegraded: return "degraded";
    case EventKind::kRecovered: return "recovered";
    case EventKind::kSwapShadow: return "swap-shadow";
    case EventKind::kSwapCompared: return "swap-compared";
    case EventKind::kSwapTakeover: return "swap-takeover";
    case EventKind::kSwapDone: return "swap-done";
    case EventKind::kSwapAborted: return "swap-aborted";
    case EventKind::kCommandRefused: return "command-refused";
  }
  return "unknown";
}

}  // namespace skinwbc::launcher
