#pragma once
/// @file
/// Component graphs and parameters from XML (tinyxml2).
///
/// A graph file lists the components of a deployment, each with its
/// executable and parameters:
///
///     <graph name="arm_pd" domain="0">
///       <component name="sim" executable="skinwbc_sim">
///         <param name="dt" value="0.001"/>
///       </component>
///     </graph>
///
/// Every error is a ConfigError whose message names the file, the line, the
/// component and the field, and what was expected against what was found.
/// A component must ask for every parameter it understands and then call
/// ParamSet::finish(): a parameter nobody asked for is an error (a typo in a
/// gain must never be silently replaced by a default).

#include <cstddef>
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
  bool used = false;
};

struct ComponentSpec {
  std::string name;
  std::string executable;
  int line = 0;
  std::vector<ParamEntry> params;
};

struct GraphSpec {
  std::string file;
  std::string name;
  int domain = 0;
  std::vector<ComponentSpec> components;

  /// The component called `name`; ConfigError if there is none.
  const ComponentSpec& component(const std::string& name) const;
};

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
