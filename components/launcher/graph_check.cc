#include "components/launcher/graph_check.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "components/launcher/process_group.h"

namespace skinwbc::launcher {

using runtime::ComponentSpec;
using runtime::ConfigError;
using runtime::GraphSpec;
using runtime::PortSpec;

namespace {

std::string at(const GraphSpec& g, int line) { return g.file + ":" + std::to_string(line) + ": "; }

struct Producer {
  const ComponentSpec* component;
  const PortSpec* port;
};

// topic -> its producers, in file order.
std::map<std::string, std::vector<Producer>> producers_of(const GraphSpec& g) {
  std::map<std::string, std::vector<Producer>> out;
  for (const auto& c : g.components) {
    for (const auto& o : c.outputs) out[o.topic].push_back({&c, &o});
  }
  return out;
}

std::string port_text(const char* element, const PortSpec& p) {
  return std::string("<") + element + " topic='" + p.topic + "' type='" + p.type + "'>";
}

// The outputs of a component as a set of "topic:Type", for comparing slots.
std::set<std::string> output_set(const ComponentSpec& c) {
  std::set<std::string> s;
  for (const auto& o : c.outputs) s.insert(o.topic + ":" + o.type);
  return s;
}

std::string join(const std::set<std::string>& s) {
  std::string out;
  for (const auto& x : s) out += (out.empty() ? "" : ", ") + x;
  return out.empty() ? "none" : out;
}

}  // namespace

void check_graph(const GraphSpec& g) {
  for (const auto& c : g.components) {
    try {
      resolve_executable(c.executable);
    } catch (const std::runtime_error& e) {
      throw ConfigError(at(g, c.line) + "<component name='" + c.name +
                        "'>: missing executable: " + e.what());
    }
    if (c.inputs.empty() && c.outputs.empty()) {
      throw ConfigError(at(g, c.line) + "<component name='" + c.name +
                        "'>: no <input> and no <output>: declare the topics it reads and "
                        "writes, e.g. <input topic=\"joint_state\" type=\"JointState\"/>");
    }
  }
  const auto producers = producers_of(g);
  // One producer per topic, unless alternatives of one slot or all shared.
  for (const auto& [topic, list] : producers) {
    for (std::size_t i = 1; i < list.size(); ++i) {
      const Producer& a = list[0];
      const Producer& b = list[i];
      if (a.port->type != b.port->type) {
        throw ConfigError(at(g, b.port->line) + "type mismatch on topic '" + topic +
                          "': component '" + b.component->name + "' writes '" + b.port->type +
                          "' (line " + std::to_string(b.port->line) + "), component '" +
                          a.component->name + "' writes '" + a.port->type + "' (line " +
                          std::to_string(a.port->line) + ")");
      }
      const bool same_slot = !a.component->slot.empty() && a.component->slot == b.component->slot;
      const bool shared = a.port->shared && b.port->shared;
      if (!same_slot && !shared) {
        throw ConfigError(
            at(g, b.port->line) + "two producers of topic '" + topic + "': component '" +
            b.component->name + "' (line " + std::to_string(b.port->line) +
            (b.component->slot.empty() ? ", no slot" : ", slot '" + b.component->slot + "'") +
            ") and component '" + a.component->name + "' (line " +
            std::to_string(a.port->line) +
            (a.component->slot.empty() ? ", no slot" : ", slot '" + a.component->slot + "'") +
            "): expected one producer, or alternatives sharing one slot, or outputs that "
            "all say shared=\"true\"");
      }
    }
  }
  // The alternatives of a slot are interchangeable: the same outputs.
  std::map<std::string, const ComponentSpec*> first_of_slot;
  for (const auto& c : g.components) {
    if (c.slot.empty()) continue;
    auto [it, inserted] = first_of_slot.emplace(c.slot, &c);
    if (inserted) continue;
    const ComponentSpec& a = *it->second;
    if (output_set(a) != output_set(c)) {
      throw ConfigError(at(g, c.line) + "slot '" + c.slot + "': component '" + c.name +
                        "' writes {" + join(output_set(c)) + "} but component '" + a.name +
                        "' (line " + std::to_string(a.line) + ") of the same slot writes {" +
                        join(output_set(a)) + "}: alternatives of a slot must write the same "
                        "outputs");
    }
  }
  // Every input: a producer of its type; required ones must have one.
  for (const auto& c : g.components) {
    for (const auto& in : c.inputs) {
      const auto it = producers.find(in.topic);
      if (it == producers.end()) {
        if (in.optional) continue;
        throw ConfigError(at(g, in.line) + "component '" + c.name + "': unwired input " +
                          port_text("input", in) +
                          ": no component of the graph produces it (expected a component "
                          "with <output topic=\"" + in.topic + "\" type=\"" + in.type +
                          "\"/>, or optional=\"true\" if it runs without)");
      }
      for (const auto& p : it->second) {
        if (p.port->type != in.type) {
          throw ConfigError(at(g, in.line) + "type mismatch on topic '" + in.topic +
                            "': component '" + c.name + "' reads '" + in.type + "' (line " +
                            std::to_string(in.line) + "), component '" + p.component->name +
                            "' writes '" + p.port->type + "' (line " +
                            std::to_string(p.port->line) + ")");
        }
      }
    }
  }
}

std::vector<std::string> start_order(const GraphSpec& g) {
  const auto producers = producers_of(g);
  const std::size_t n = g.components.size();
  std::vector<bool> placed(n, false);
  std::set<std::string> available;  // topics with a placed producer
  std::vector<std::string> order;
  order.reserve(n);
  auto unmet = [&](const ComponentSpec& c) {
    int k = 0;
    for (const auto& in : c.inputs) {
      // Only inputs some component produces can hold a component back.
      if (!in.optional && producers.count(in.topic) != 0 && available.count(in.topic) == 0) ++k;
    }
    return k;
  };
  while (order.size() < n) {
    // The first ready component in file order; if none (a cycle), the one
    // with the fewest unmet inputs, first in file order among equals.
    std::size_t pick = n;
    int best = -1;
    for (std::size_t i = 0; i < n; ++i) {
      if (placed[i]) continue;
      const int k = unmet(g.components[i]);
      if (best < 0 || k < best) {
        best = k;
        pick = i;
      }
      if (k == 0) break;
    }
    placed[pick] = true;
    order.push_back(g.components[pick].name);
    for (const auto& o : g.components[pick].outputs) available.insert(o.topic);
  }
  return order;
}

namespace {

std::string dot_id(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') out += '\\';
    out += ch;
  }
  return out + "\"";
}

std::string fmt_rate(double hz) {
  std::ostringstream os;
  os << hz;
  return os.str();
}

std::string node_label(const ComponentSpec& c) {
  std::string l = c.name + "\\n" + c.executable;
  if (!c.slot.empty()) l += "\\nslot " + c.slot;
  if (!c.host.empty()) l += "\\nhost " + c.host;
  if (c.rate_hz > 0) l += "\\n" + fmt_rate(c.rate_hz) + " Hz";
  return l;
}

std::string node_line(const ComponentSpec& c) {
  std::string attrs = "label=\"" + node_label(c) + "\"";
  if (!c.slot.empty()) attrs += ", style=bold";
  return "    " + dot_id(c.name) + " [" + attrs + "];\n";
}

}  // namespace

std::string to_dot(const GraphSpec& g) {
  const auto producers = producers_of(g);
  std::ostringstream os;
  os << "digraph " << dot_id(g.name) << " {\n"
     << "  rankdir=LR;\n  node [shape=box, fontname=\"Helvetica\"];\n"
     << "  edge [fontname=\"Helvetica\", fontsize=10];\n";
  // Hosts as clusters; components without a host outside any.
  for (std::size_t h = 0; h < g.hosts.size(); ++h) {
    os << "  subgraph " << dot_id("cluster_" + g.hosts[h].name) << " {\n"
       << "    label=\"" << g.hosts[h].name << " (" << g.hosts[h].address << ")\";\n";
    for (const auto& c : g.components) {
      if (c.host == g.hosts[h].name) os << node_line(c);
    }
    os << "  }\n";
  }
  for (const auto& c : g.components) {
    const bool in_cluster =
        !c.host.empty() && std::any_of(g.hosts.begin(), g.hosts.end(),
                                       [&](const runtime::HostSpec& h) { return h.name == c.host; });
    if (!in_cluster) os << node_line(c).substr(2);
  }
  std::set<std::string> consumed;
  for (const auto& c : g.components) {
    for (const auto& in : c.inputs) {
      consumed.insert(in.topic);
      const std::string label = "label=\"" + in.topic + "\\n" + in.type + "\"";
      const std::string style = in.optional ? ", style=dashed" : "";
      const auto it = producers.find(in.topic);
      if (it == producers.end()) {
        os << "  " << dot_id("topic:" + in.topic) << " [shape=plaintext, label=\"" << in.topic
           << "\"];\n";
        os << "  " << dot_id("topic:" + in.topic) << " -> " << dot_id(c.name) << " [" << label
           << style << "];\n";
        continue;
      }
      for (const auto& p : it->second) {
        os << "  " << dot_id(p.component->name) << " -> " << dot_id(c.name) << " [" << label
           << style << "];\n";
      }
    }
  }
  for (const auto& [topic, list] : producers) {
    if (consumed.count(topic) != 0) continue;
    os << "  " << dot_id("topic:" + topic) << " [shape=plaintext, label=\"" << topic << "\"];\n";
    for (const auto& p : list) {
      os << "  " << dot_id(p.component->name) << " -> " << dot_id("topic:" + topic)
         << " [label=\"" << topic << "\\n" << p.port->type << "\", style=dotted];\n";
    }
  }
  os << "}\n";
  return os.str();
}

std::string describe_graph(const GraphSpec& g) {
  std::ostringstream os;
  os << "graph '" << g.name << "' (" << g.file << "), domain " << g.domain << ", "
     << g.components.size() << " components";
  if (!g.hosts.empty()) {
    os << ", hosts:";
    for (const auto& h : g.hosts) os << " " << h.name << "=" << h.address;
  }
  os << "\n\n";
  const auto order = start_order(g);
  char line[512];
  std::snprintf(line, sizeof line, "  %-3s %-14s %-28s %-10s %-6s %-6s %-8s %s\n", "#",
                "component", "executable", "slot", "host", "rate", "strength", "restart");
  os << line;
  for (std::size_t i = 0; i < order.size(); ++i) {
    const auto& c = g.component(order[i]);
    const std::string rate = c.rate_hz > 0 ? fmt_rate(c.rate_hz) : "-";
    std::snprintf(line, sizeof line, "  %-3zu %-14s %-28s %-10s %-6s %-6s %-8s %s", i + 1,
                  c.name.c_str(), c.executable.c_str(), c.slot.empty() ? "-" : c.slot.c_str(),
                  c.host.empty() ? "-" : c.host.c_str(), rate.c_str(),
                  c.slot.empty() ? "-" : std::to_string(c.strength).c_str(),
                  runtime::to_string(c.restart));
    os << line;
    if (c.restart != runtime::RestartPolicy::kNever) os << " (max " << c.max_restarts << ")";
    os << "\n";
  }
  os << "\nwiring (topic  type: producers -> consumers)\n";
  const auto producers = producers_of(g);
  std::map<std::string, std::pair<std::string, std::vector<std::string>>> topics;
  for (const auto& [topic, list] : producers) topics[topic].first = list.front().port->type;
  for (const auto& c : g.components) {
    for (const auto& in : c.inputs) {
      auto& t = topics[in.topic];
      if (t.first.empty()) t.first = in.type;
      t.second.push_back(c.name + (in.optional ? " (optional)" : ""));
    }
  }
  for (const auto& [topic, t] : topics) {
    std::string from, to;
    const auto it = producers.find(topic);
    if (it != producers.end()) {
      for (const auto& p : it->second) from += (from.empty() ? "" : ", ") + p.component->name;
    }
    for (const auto& c : t.second) to += (to.empty() ? "" : ", ") + c;
    os << "  " << topic << "  " << t.first << ": " << (from.empty() ? "(nobody)" : from)
       << " -> " << (to.empty() ? "(nobody)" : to) << "\n";
  }
  return os.str();
}

}  // namespace skinwbc::launcher
