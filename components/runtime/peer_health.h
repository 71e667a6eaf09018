#pragma once
/// @file
/// Whether the producers of a component's inputs are alive: what a consumer
/// asks before it waits for an input in lock-step, so that it degrades when
/// a producer died instead of waiting forever, and never degrades while the
/// producer lives (a lock-step run stays deterministic).
///
/// PeerHealth reads the supervisor's event log ("graph_events",
/// qos::kEvents: reliable, transient local, so a consumer that starts late
/// or restarts sees the history). A component is dead from kDied, kGaveUp
/// or kStopped, and also from kRestarted until its new instance is
/// kActive. Before any event, everyone is alive: without a supervisor
/// nothing changes.
///
/// A missed deadline (kDeadlineMissed) is not a death: a component that is
/// late in lock-step is waited for (degrading on it would make the run
/// depend on the machine's load), and in real time staleness covers it
/// (fresh()). The supervisor's log still shows it.
///
/// A live swap's replacement "X~k" counts as an instance of X: the slot's
/// input stays live while the incumbent is retired and stopped.
///
/// A consumer that starts while a graph runs (a restart, a swap's
/// replacement) gets the log's history, and may take it in parts: a
/// restarted optimizer once held 28 of the log's 55-odd events in its first
/// cycles, among them an expert's "restarted" but not the "active" after
/// it, and served a cycle without tau_CM although the expert was alive. So
/// the log counts only once it holds this process's own kActive (its name,
/// its pid): the supervisor writes that after everything before it, and a
/// reliable reader takes a writer's samples in order. Until then every
/// input is live (a lock-step consumer waits, as with no supervisor), and
/// the event that completes the history wakes the loop like any other.
///
/// A producer that comes back is live from its kActive. (Live only from its
/// first sample was tried: a restarted producer's first sample came 1.5-2.5 s
/// after its kActive here, the humanoid's hold did not stand that long, and
/// the arm's loop stalled on a cycle the producer had missed inputs of:
/// docs/SUPERVISION.md, known limits.)
///
/// Liveness is transitive: an input is live if some producer of its topic
/// is alive and that producer's required inputs are live (a dead gating
/// classifier makes the optimizer's tau_cm input dead, through the experts,
/// which wait for it). Cycles in the graph count as live; a topic no
/// component of the graph produces is live (it comes from outside).
///
/// The wiring comes from the graph's <input>/<output> declarations
/// (ComponentSpec::inputs/outputs; optional inputs do not propagate death).
///
/// In real-time mode an input may also be stale: its newest sample is more
/// than `stale_cycles` older than the cycle being served (usable()).
///
/// After construction nothing allocates or blocks: update() takes the
/// waiting events into a preallocated sample and recomputes the liveness
/// over preallocated tables.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "components/runtime/dds.h"
#include "components/runtime/node.h"
#include "components/runtime/params.h"

namespace skinwbc::runtime {

/// Per-cycle output flag set by a consumer for a cycle it served degraded:
/// ControlTerms::flags and ContactForces::flags bit 1 (bit 0 is theirs).
inline constexpr unsigned kCycleDegraded = 2u;

class PeerHealth {
 public:
  /// Reads the graph and `self`'s place in it from `node`, and creates the
  /// "graph_events" reader on its participant. The log counts from the
  /// node's own kActive event on (above).
  explicit PeerHealth(Node& node);
  /// The same from parts (unit tests): `participant` may be null (no
  /// reader; feed events with apply()). With `self` empty the log counts
  /// from its first event; else from the kActive of `self` with `self_pid`.
  PeerHealth(const GraphSpec& graph, Participant* participant, std::string self = "", std::int64_t self_pid = 0);

  /// Declare one of this component's input topics (set-up only). Returns
  /// the index the other calls take. `stale_cycles` > 0: in real-time mode
  /// a sample older than that many cycles is stale.
  int watch(const std::string& topic, std::uint64_t stale_cycles = 0);
  /// The same for the samples of one producer of a topic several write,
  /// told apart by a key (ContactTorque's expert_id): the producers are the
  /// components of the graph writing `topic` whose parameter `param` is
  /// `value` (`absent` is what a component without it counts as, its
  /// default). Liveness and staleness are then that producer's alone: one
  /// dead expert of several is noticed although the topic stays live.
  int watch_keyed(const std::string& topic, const std::string& param, const std::string& value,
                  const std::string& absent, std::uint64_t stale_cycles = 0);

  /// The event reader, to attach to the loop's InputWait so an event wakes
  /// the loop (nullptr when built without a participant).
  Reader<msg::GraphEvent>* events() { return events_.get(); }

  /// Take waiting events; true if some input's liveness changed.
  bool update();
  /// Apply one event (what update() does with each).
  void apply(const msg::GraphEvent& e);

  /// The input's producers are alive, transitively.
  bool live(int input) const { return inputs_[static_cast<std::size_t>(input)].live; }
  /// Note the cycle of the input's newest sample (for staleness).
  void saw(int input, std::uint64_t cycle);
  /// The newest sample (if any was seen) is not more than `stale_cycles`
  /// older than `cycle` (always true when stale_cycles is 0: lock-step).
  bool fresh(int input, std::uint64_t cycle) const;
  /// live() and fresh().
  bool usable(int input, std::uint64_t cycle) const { return live(input) && fresh(input, cycle); }
  /// Whether the component `name` of the graph is alive (false if unknown).
  bool alive(const std::string& name) const;
  /// Events applied so far.
  std::uint64_t events_seen() const { return events_seen_; }
  /// The log holds this process's own kActive, so everything before it
  /// (always true when built without a `self`).
  bool synced() const { return synced_; }
  const std::string& topic(int input) const { return inputs_[static_cast<std::size_t>(input)].topic; }

 private:
  struct Component {
    std::string name;
    // Live instances: bit 0 the component itself, bit k its live-swap
    // replacement "name~k" (same slot, same topics). Alive while any is.
    std::uint64_t instances = 1;
    bool alive = true;
    bool live = true;                 // alive and its required inputs live
    std::vector<int> required;        // topic indices
  };
  struct Topic {
    std::string name;
    std::vector<int> producers;       // component indices
  };
  struct Input {
    std::string topic;
    int topic_index = -1;             // -1: no producer in the graph
    bool keyed = false;               // watch_keyed: only `producers` count
    std::vector<int> producers;       // component indices (keyed)
    std::uint64_t stale_cycles = 0;
    bool live = true;                 // producers live, and not awaiting
    bool producers_live = true;
    bool seen = false;
    std::uint64_t newest = 0;
  };
  int topic_index(const std::string& name, bool create);
  void recompute();
  bool topic_live(int t) const;
  bool any_live(const std::vector<int>& producers) const;
  int add(Input in);

  const GraphSpec* graph_ = nullptr;  // for watch_keyed (set-up only)
  std::vector<Component> components_;
  std::vector<Topic> topics_;
  std::vector<Input> inputs_;
  std::vector<char> before_;          // update()'s copy of the liveness, one per input
  std::unique_ptr<Reader<msg::GraphEvent>> events_;
  msg::GraphEvent sample_{};
  std::uint64_t events_seen_ = 0;
  bool dirty_ = false;
  std::string self_;                  // empty: synced from the start
  std::int64_t self_pid_ = 0;
  bool synced_ = true;
};

/// An input a consumer serves with its last sample once the input's
/// producers are dead, and waits for while they live (the reference: a
/// dead trajectory source leaves the robot held where it was last asked to
/// be; docs/SUPERVISION.md). No allocation.
template <typename T>
class HeldInput {
 public:
  /// What to serve this cycle with: `matched` (this cycle's sample) if
  /// there is one; else, once `live` is false and a sample was kept, the
  /// kept one (held() is then true); else nullptr: wait for it.
  const T* pick(const T* matched, bool live) {
    held_ = matched == nullptr && !live && have_;
    if (matched != nullptr) return matched;
    return held_ ? &last_ : nullptr;
  }
  /// The last pick() was the kept sample.
  bool held() const { return held_; }
  /// Keeps `sample`, this cycle's and served whole, for holding later.
  void keep(const T& sample) {
    last_ = sample;
    have_ = true;
  }

 private:
  T last_{};
  bool have_ = false, held_ = false;
};

}  // namespace skinwbc::runtime
