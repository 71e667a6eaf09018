#pragma once
/// @file
/// The `skinwbc` command line is assembled from parts, each adding its
/// subcommands to one CLI11 app. A subcommand's callback stores the process
/// exit code in `rc` (0 ok, 1 failure, 2 bad input such as an invalid graph).
#include <CLI/CLI.hpp>

namespace skinwbc::cli {

/// up, status, swap, stop, down, supervise (components/launcher/supervisor.cc)
void add_deploy_commands(CLI::App& app, int& rc);
/// graph, validate (components/launcher/graph_check.cc)
void add_graph_commands(CLI::App& app, int& rc);
/// topics, echo, hz, record, replay (components/tools/observe.cc)
void add_observe_commands(CLI::App& app, int& rc);
/// agent (components/launcher/agent.cc)
void add_agent_command(CLI::App& app, int& rc);

}  // namespace skinwbc::cli
