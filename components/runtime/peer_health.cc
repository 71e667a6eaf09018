#include "components/runtime/peer_health.h"

#include <algorithm>
#include <cstring>
#include <unistd.h>
#include <utility>

#include "components/launcher/events.h"  // EventKind (header only)

namespace skinwbc::runtime {
namespace {

/// Inputs the shipped executables never wait for, whatever a graph
/// declares: they run degraded without them (docs/SUPERVISION.md). "*": all.
/// Without this a loop's cycle would make every component dead with one:
/// the sim reads the optimizer's command, which reads everything.
struct Degrades {
  const char* executable;
  std::vector<const char*> inputs;
};

const std::vector<Degrades>& degrading_inputs() {
  static const std::vector<Degrades> table = {
      {"skinwbc_sim", {"*"}},          // no command: the watchdog damps
      {"skinwbc_wbo", {"*"}},          // PD+ID, PD, hold: wbo_main.cc, floating_base_node.cc
      {"skinwbc_humanoid_id", {"reference"}},  // the last reference held
  };
  return table;
}

bool degrades_without(const std::string& exe, const std::string& topic) {
  for (const auto& d : degrading_inputs()) {
    if (exe != d.executable) continue;
    for (const char* t : d.inputs) {
      if (std::strcmp(t, "*") == 0 || topic == t) return true;
    }
  }
  return false;
}

/// Which instance of component `b` the event's subject names: 0 for "b"
/// itself, k for its live-swap replacement "b~k"; -1 for another component.
template <std::size_t N>
int instance_of(const std::array<std::uint8_t, N>& a, const std::string& b) {
  if (b.size() >= N || std::memcmp(a.data(), b.data(), b.size()) != 0) return -1;
  if (a[b.size()] == 0) return 0;
  if (a[b.size()] != '~') return -1;
  int k = 0;
  std::size_t i = b.size() + 1;
  for (; i < N && a[i] >= '0' && a[i] <= '9'; ++i) k = std::min(k * 10 + (a[i] - '0'), 63);
  return i > b.size() + 1 && i < N && a[i] == 0 ? k : -1;
}

}  // namespace

PeerHealth::PeerHealth(Node& node) : PeerHealth(node.graph(), &node.participant(), node.name(), getpid()) {}

PeerHealth::PeerHealth(const GraphSpec& graph, Participant* participant, std::string self, std::int64_t self_pid)
    : graph_(&graph), self_(std::move(self)), self_pid_(self_pid), synced_(self_.empty()) {
  components_.reserve(graph.components.size());
  for (const auto& c : graph.components) {
    Component comp;
    comp.name = c.name;
    components_.push_back(std::move(comp));
  }
  for (std::size_t i = 0; i < graph.components.size(); ++i) {
    const auto& c = graph.components[i];
    const std::string exe = executable_name(c.executable);
    // Every component declares its wiring (check_graph refuses one that does not).
    std::vector<std::string> required, outputs;
    for (const auto& in : c.inputs) {
      if (!in.optional && !degrades_without(exe, in.topic)) required.push_back(in.topic);
    }
    for (const auto& out : c.outputs) outputs.push_back(out.topic);
    for (const auto& t : outputs) topics_[static_cast<std::size_t>(topic_index(t, true))].producers.push_back(static_cast<int>(i));
    for (const auto& t : required) components_[i].required.push_back(topic_index(t, true));
  }
  if (participant != nullptr) {
    events_ = std::make_unique<Reader<msg::GraphEvent>>(*participant, "graph_events", qos::kEvents);
  }
}

int PeerHealth::topic_index(const std::string& name, bool create) {
  for (std::size_t t = 0; t < topics_.size(); ++t) {
    if (topics_[t].name == name) return static_cast<int>(t);
  }
  if (!create) return -1;
  Topic t;
  t.name = name;
  topics_.push_back(std::move(t));
  return static_cast<int>(topics_.size() - 1);
}

int PeerHealth::watch(const std::string& topic, std::uint64_t stale_cycles) {
  Input in;
  in.topic = topic;
  const int t = topic_index(topic, false);
  in.topic_index = t >= 0 && !topics_[static_cast<std::size_t>(t)].producers.empty() ? t : -1;
  in.stale_cycles = stale_cycles;
  return add(std::move(in));
}

int PeerHealth::watch_keyed(const std::string& topic, const std::string& param, const std::string& value,
                            const std::string& absent, std::uint64_t stale_cycles) {
  Input in;
  in.topic = topic;
  in.keyed = true;
  in.stale_cycles = stale_cycles;
  const int t = topic_index(topic, false);
  if (t >= 0) {
    for (int p : topics_[static_cast<std::size_t>(t)].producers) {
      const auto& spec = graph_->components[static_cast<std::size_t>(p)];
      std::string v = absent;
      for (const auto& e : spec.params) {
        if (e.name == param) v = e.value;
      }
      if (v == value) in.producers.push_back(p);
    }
  }
  return add(std::move(in));  // no such producer in the graph: it comes from outside, live
}

int PeerHealth::add(Input in) {
  inputs_.push_back(std::move(in));
  before_.resize(inputs_.size());
  recompute();
  return static_cast<int>(inputs_.size() - 1);
}

bool PeerHealth::any_live(const std::vector<int>& producers) const {
  for (int p : producers) {
    if (components_[static_cast<std::size_t>(p)].live) return true;
  }
  return false;
}

bool PeerHealth::topic_live(int t) const {
  const auto& producers = topics_[static_cast<std::size_t>(t)].producers;
  return producers.empty() || any_live(producers);  // none: from outside the graph
}

void PeerHealth::recompute() {
  // The greatest fixed point: start from "alive", remove what waits on a
  // dead topic until nothing changes (a cycle of live components stays live).
  // A log not yet whole says nothing (the class comment).
  for (auto& c : components_) c.live = c.alive || !synced_;
  for (bool changed = true; changed;) {
    changed = false;
    for (auto& c : components_) {
      if (!c.live) continue;
      for (int t : c.required) {
        if (!topic_live(t)) {
          c.live = false;
          changed = true;
          break;
        }
      }
    }
  }
  for (auto& in : inputs_) {
    const bool now = in.keyed ? in.producers.empty() || any_live(in.producers)
                              : in.topic_index < 0 || topic_live(in.topic_index);
    in.producers_live = now;
    in.live = now;
  }
  dirty_ = false;
}

void PeerHealth::apply(const msg::GraphEvent& e) {
  using launcher::EventKind;
  ++events_seen_;
  if (!synced_ && static_cast<EventKind>(e.kind()) == EventKind::kActive && e.pid() == self_pid_ &&
      instance_of(e.subject(), self_) == 0) {
    synced_ = true;  // the history before this event is all here
    dirty_ = true;
  }
  for (auto& c : components_) {
    const int k = instance_of(e.subject(), c.name);
    if (k < 0) continue;
    const bool was = c.alive;
    const std::uint64_t bit = std::uint64_t{1} << k;
    switch (static_cast<EventKind>(e.kind())) {
      case EventKind::kDied:
      case EventKind::kGaveUp:
      case EventKind::kStopped:
      case EventKind::kRestarted:  // dead until the new instance is active
        c.instances &= ~bit;
        break;
      case EventKind::kActive:
        c.instances |= bit;
        break;
      default:  // kStarted: a first start is covered by the match wait;
        break;  // kDeadlineMissed / kRecovered: late is not dead (above)
    }
    c.alive = c.instances != 0;
    dirty_ = dirty_ || was != c.alive;
  }
}

bool PeerHealth::update() {
  if (events_) {
    while (events_->take(sample_)) apply(sample_);
  }
  if (!dirty_) return false;
  for (std::size_t i = 0; i < inputs_.size(); ++i) before_[i] = inputs_[i].live;
  recompute();
  for (std::size_t i = 0; i < inputs_.size(); ++i) {
    if ((before_[i] != 0) != inputs_[i].live) return true;
  }
  return false;
}

void PeerHealth::saw(int input, std::uint64_t cycle) {
  auto& in = inputs_[static_cast<std::size_t>(input)];
  if (!in.seen || cycle > in.newest) in.newest = cycle;
  in.seen = true;
}

bool PeerHealth::fresh(int input, std::uint64_t cycle) const {
  const auto& in = inputs_[static_cast<std::size_t>(input)];
  if (in.stale_cycles == 0 || !in.seen) return true;
  return cycle <= in.newest + in.stale_cycles;
}

bool PeerHealth::alive(const std::string& name) const {
  for (const auto& c : components_) {
    if (c.name == name) return c.live;
  }
  return false;
}

}  // namespace skinwbc::runtime
