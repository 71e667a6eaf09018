#pragma once
/// @file
/// Component graphs and parameters from XML (tinyxml2).
///
/// A graph file lists the components of a deployment, each with its
/// executable, parameters and explicit topic wiring (docs/GRAPHS.md):
///
///     <graph name="humanoid_stand" domain="23">
///       <host name="h1" address="10.213.0.1"/>          <!-- optional -->
///       <component name="balance" executable="skinwbc_balance" rate="500"
///                  slot="balance" host="h1" strength="10" restart="always"
///                  max_restarts="3" config="configs/balance.xml">
///         <input topic="dynamics" type="DynamicsTerms"/>
///         <input topic="push" type="PushCommand" optional="true"/>
///         <output topic="balance" type="BalanceCommand"/>
///         <param name="design" value="pole_placement"/>
///       </component>
///     </graph>
///
/// A config file (`config=`, relative to the graph file's folder) is
/// `<config><param name=".." value=".."/>...</config>`; its parameters are
/// appended to the component's own. Parsing checks each element on its own
/// (attributes, numbers, names, types, hosts); the graph as a whole (every
/// input produced, types agreeing, slots) is checked by
/// launcher::check_graph (components/launcher/graph_check.h).
///
/// Every error is a ConfigError whose message names the file, the line, the
/// component and the field, and what was expected against what was found.
/// A component must ask for every parameter it understands and then call
/// ParamSet::finish(): a parameter nobody asked for is an error (a typo in a
/// gain must never be silently replaced by a default).

#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace skinwbc::runtime {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ParamEntry {
  std::string name;
  std::string value;
  int line = 0;
  std::string file;  // where it was given: empty for the graph file, else its config file
  bool used = false;
};

/// One end of the explicit topic wiring: a component's <input> or <output>.
struct PortSpec {
  std::string topic;
  std::string type;       // IDL struct name without module, e.g. "JointState"
  bool optional = false;  // input only: the component runs (degraded) without a producer
  // output only: several components publish this topic side by side, each
  // sample naming its source (the GP experts' tau_cm: ContactTorque::expert_id);
  // not "two producers", and never exclusive ownership, which would let
  // only the strongest through.
  bool shared = false;
  int line = 0;
};

/// What the supervisor does when a component's process ends unasked.
enum class RestartPolicy { kNever, kOnFailure, kAlways };

struct ComponentSpec {
  std::string name;
  std::string executable;
  int line = 0;
  std::vector<ParamEntry> params;  // its own <param>s, then those of its config file
  std::string config;          // config="file" (resolved against the graph's folder), or empty
  double rate_hz = 0.0;        // rate="500": the rate it runs at; 0: driven by its inputs
  std::string slot;            // slot="id_model": swappable role; empty: not swappable
  std::string host;            // host="h1": where it runs; empty: the graph's first host / local
  int strength = 0;            // strength="10": ownership strength of its slot output
  RestartPolicy restart = RestartPolicy::kNever;  // restart="never|on-failure|always"
  int max_restarts = 3;        // max_restarts="3"
  std::vector<PortSpec> inputs;
  std::vector<PortSpec> outputs;
};

/// A host of a multi-host graph: <host name="h1" address="10.213.0.1"/>.
struct HostSpec {
  std::string name;
  std::string address;  // IPv4 the host's DDS traffic uses
  int line = 0;
};

struct GraphSpec {
  std::string file;
  std::string name;
  int domain = 0;
  std::vector<ComponentSpec> components;
  std::vector<HostSpec> hosts;  // empty: a single-host graph on this machine

  /// The component called `name`; ConfigError if there is none.
  const ComponentSpec& component(const std::string& name) const;
};

/// Whether `type` is the name of a topic type (a MsgTraits<T>::kName).
bool is_known_type(const std::string& type);
/// The known type names, comma-separated, for messages.
std::string known_types();
/// "never", "on-failure", "always".
const char* to_string(RestartPolicy p);

/// The file name of an executable given with or without a path
/// ("build/bin/skinwbc_sim" -> "skinwbc_sim").
inline std::string executable_name(const std::string& exe) {
  const auto slash = exe.find_last_of('/');
  return slash == std::string::npos ? exe : exe.substr(slash + 1);
}

/// The CPUs of a `cpus` parameter: "1", "0,1" (each 0 to CPU_SETSIZE - 1);
/// nullopt for anything else ("any" included). The node pins itself by it,
/// and the launcher starts the node on it.
std::optional<std::vector<int>> parse_cpu_list(const std::string& text);

/// Parse a graph file. Throws ConfigError (file:line: what) on any problem.
GraphSpec load_graph(const std::string& path);
/// Parse graph XML held in memory; `origin` names it in error messages.
GraphSpec parse_graph(const std::string& xml, const std::string& origin);

/// Typed access to one component's parameters, with ranges and defaults.
class ParamSet {
 public:
  ParamSet(std::string file, ComponentSpec spec);

  const std::string& component() const { return spec_.name; }

  double get_double(const std::string& name, double def, double lo, double hi);
  long get_int(const std::string& name, long def, long lo, long hi);
  bool get_bool(const std::string& name, bool def);
  std::string get_string(const std::string& name, const std::string& def);
  /// One of `choices`.
  std::string get_choice(const std::string& name, const std::string& def,
                         const std::vector<std::string>& choices);
  /// Exactly `n` numbers in [lo, hi], separated by spaces or commas. A single
  /// number is not broadcast: a 4-joint gain needs 4 values.
  std::vector<double> get_vector(const std::string& name, const std::vector<double>& def,
                                 std::size_t n, double lo, double hi);

  /// Like get_vector, but the parameter must be given.
  std::vector<double> require_vector(const std::string& name, std::size_t n, double lo,
                                     double hi);

  /// Throw the ConfigError for a given parameter whose value a component
  /// found wrong by a check of its own (file:line, field, expected vs got).
  [[noreturn]] void reject(const std::string& name, const std::string& expected) const;

  /// Throw a ConfigError about the component as a whole (parameters that
  /// are fine alone but not together), at the component's line.
  [[noreturn]] void reject_component(const std::string& what) const;

  /// Throws ConfigError naming every parameter that no get_*() asked for.
  void finish() const;

 private:
  ParamEntry* find(const std::string& name);
  [[noreturn]] void fail(const ParamEntry& e, const std::string& expected) const;

  std::string file_;
  ComponentSpec spec_;
  std::vector<std::string> known_;
};

}  // namespace skinwbc::runtime
