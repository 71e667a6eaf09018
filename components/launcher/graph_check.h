#pragma once
/// @file
/// The graph as a whole, checked before anything starts (docs/GRAPHS.md).
///
/// runtime::parse_graph checks each element on its own; check_graph checks
/// what only the whole graph can tell: that every executable exists, that
/// every required input has a producer of the same type, that a topic has
/// one producer (or alternatives of one slot, or producers that all mark it
/// shared), and that the alternatives of a slot write the same outputs.
/// start_order() gives the order the launcher starts components in, and
/// to_dot() draws the wiring.
#include <string>
#include <vector>

#include "components/runtime/params.h"

namespace skinwbc::launcher {

/// Throws runtime::ConfigError "file:line: ..." at the first problem:
/// - an executable that resolve_executable() cannot find;
/// - a component with no <input> and no <output> at all;
/// - a required (not optional="true") input no component produces;
/// - a producer and a consumer of one topic disagreeing on its type (both
///   components, lines and types named);
/// - two producers of one topic that neither share a slot nor both mark
///   the output shared="true";
/// - components of one slot whose outputs (topic and type) differ.
void check_graph(const runtime::GraphSpec& graph);

/// Component names, producers before consumers: Kahn's algorithm on the
/// required inputs (an input is met once one of its producers is placed),
/// ties in file order. The lock-step loop (sim <-> optimizer) is a cycle:
/// it is broken at the component with the fewest unmet required inputs,
/// ties in file order. Stop in the reverse order.
std::vector<std::string> start_order(const runtime::GraphSpec& graph);

/// Graphviz DOT: components as nodes (name, executable, slot, host, rate),
/// one edge per producer -> consumer of a topic labelled "topic\nType"
/// (dashed for optional inputs), hosts as clusters; inputs nobody produces
/// and outputs nobody reads end at a plain topic node.
std::string to_dot(const runtime::GraphSpec& graph);

/// A human-readable listing: the components in start order (slot, host,
/// rate, strength, restart) and the wiring, one line per topic.
std::string describe_graph(const runtime::GraphSpec& graph);

}  // namespace skinwbc::launcher
