#pragma once
/// @file
/// The vocabulary of a running graph's event log (GraphEvent::kind) and of
/// the requests the `skinwbc` command line sends its supervisor
/// (GraphCommand::verb). Topics: "graph_events", "graph_command", both with
/// the qos::kEvents profile (reliable, transient local, deep history).
namespace skinwbc::launcher {

inline constexpr const char* kEventsTopic = "graph_events";
inline constexpr const char* kCommandTopic = "graph_command";
inline constexpr const char* kSwapTopic = "swap";

enum class EventKind : unsigned {
  kGraphStarting = 1,  // the supervisor began bringing the graph up
  kGraphUp = 2,        // every component active
  kGraphDown = 3,      // every component stopped (text: why)
  kStarted = 10,       // a component's process was spawned (pid)
  kActive = 11,        // it reported active
  kDied = 12,          // its process ended unasked (detail: exit code, or -signal)
  kRestarted = 13,     // spawned again by its restart policy (detail: restart count)
  kGaveUp = 14,        // restart policy exhausted (detail: restarts made)
  kStopped = 15,       // stopped on request
  kDeadlineMissed = 16,  // no progress while the loop ran (detail: cycles behind)
  kDegraded = 20,      // a consumer runs without an input (text: which, and how)
  kRecovered = 21,     // the input is back
  kSwapShadow = 30,    // replacement started in shadow mode
  kSwapCompared = 31,  // shadow comparison result (text)
  kSwapTakeover = 32,  // replacement commands from cycle (detail: cycle)
  kSwapDone = 33,      // the incumbent retired and stopped
  kSwapAborted = 34,   // swap refused or abandoned (text: why)
  kCommandRefused = 40,  // a GraphCommand that could not be carried out (text: why)
};

enum class CommandVerb : unsigned {
  kDown = 1,   // ordered shutdown of the whole graph
  kStop = 2,   // stop one component (target)
  kSwap = 3,   // live swap (target: the component; argument: see supervisor.h)
  kStart = 4,  // start a stopped component (target)
};

const char* to_string(EventKind k);

}  // namespace skinwbc::launcher
