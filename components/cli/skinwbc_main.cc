/// skinwbc: deploy a component graph, watch it, swap its components live,
/// bring it down. `skinwbc --help` lists the subcommands, `skinwbc CMD
/// --help` explains each.
#include <cstdio>

#include "components/cli/commands.h"

int main(int argc, char** argv) {
  CLI::App app(
      "skinwbc: run a contact-aware whole-body control graph.\n\n"
      "  skinwbc up deploy/humanoid_stand.xml   start it, wait until all active, show status\n"
      "  skinwbc status                         components, cycles, misses, events\n"
      "  skinwbc swap balance --set design=lqr  replace a component live\n"
      "  skinwbc down                           ordered clean shutdown\n",
      "skinwbc");
  app.require_subcommand(1);
  int rc = 0;
#ifdef SKINWBC_HAVE_DEPLOY
  skinwbc::cli::add_deploy_commands(app, rc);
#endif
#ifdef SKINWBC_HAVE_GRAPH_CHECK
  skinwbc::cli::add_graph_commands(app, rc);
#endif
#ifdef SKINWBC_HAVE_OBSERVE
  skinwbc::cli::add_observe_commands(app, rc);
#endif
#ifdef SKINWBC_HAVE_AGENT
  skinwbc::cli::add_agent_command(app, rc);
#endif
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return rc;
}
