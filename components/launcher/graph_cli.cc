/// `skinwbc graph FILE [--dot out.dot] [--svg out.svg]` and
/// `skinwbc validate FILE`: a graph file parsed and checked as a whole
/// (launcher/graph_check.h) before anything is started.
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>

#include "components/cli/commands.h"
#include "components/launcher/graph_check.h"

namespace skinwbc::cli {

namespace {

bool write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  return static_cast<bool>(out);
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// Parse and check: the graph, or nullptr after printing the error.
std::unique_ptr<runtime::GraphSpec> load_checked(const std::string& file) {
  try {
    auto g = std::make_unique<runtime::GraphSpec>(runtime::load_graph(file));
    launcher::check_graph(*g);
    return g;
  } catch (const runtime::ConfigError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return nullptr;
  }
}

}  // namespace

void add_graph_commands(CLI::App& app, int& rc) {
  auto file = std::make_shared<std::string>();
  auto dot = std::make_shared<std::string>();
  auto svg = std::make_shared<std::string>();

  auto* graph = app.add_subcommand(
      "graph",
      "Check a graph file and show it: its components in start order (slot, host, rate,\n"
      "ownership strength, restart policy) and its wiring (each topic: type, producers,\n"
      "consumers). --dot writes Graphviz DOT, --svg renders it with `dot -Tsvg`.\n"
      "Exit 0, or 2 if the graph is invalid (the error names file:line).");
  graph->add_option("FILE", *file, "graph file (deploy/*.xml)")->required();
  graph->add_option("--dot", *dot, "write the graph as Graphviz DOT to this file");
  graph->add_option("--svg", *svg, "write the graph as SVG to this file (needs graphviz)");
  graph->callback([file, dot, svg, &rc] {
    const auto g = load_checked(*file);
    if (!g) {
      rc = 2;
      return;
    }
    std::printf("%s", launcher::describe_graph(*g).c_str());
    const std::string text = launcher::to_dot(*g);
    if (!dot->empty()) {
      if (!write_text(*dot, text)) {
        std::fprintf(stderr, "%s: cannot write DOT file\n", dot->c_str());
        rc = 1;
        return;
      }
      std::printf("DOT written to %s\n", dot->c_str());
    }
    if (!svg->empty()) {
      const std::string tmp = *svg + ".dot";
      if (!write_text(tmp, text)) {
        std::fprintf(stderr, "%s: cannot write\n", tmp.c_str());
        rc = 1;
        return;
      }
      const std::string cmd = "dot -Tsvg " + shell_quote(tmp) + " -o " + shell_quote(*svg);
      const int status = std::system(cmd.c_str());
      std::remove(tmp.c_str());
      if (status != 0) {
        std::fprintf(stderr,
                     "%s: `dot -Tsvg` failed (exit status %d): is graphviz installed? "
                     "(scripts/install_deps.sh)\n",
                     svg->c_str(), WIFEXITED(status) ? WEXITSTATUS(status) : status);
        rc = 1;
        return;
      }
      std::printf("SVG written to %s\n", svg->c_str());
    }
    rc = 0;
  });

  auto vfile = std::make_shared<std::string>();
  auto* validate = app.add_subcommand(
      "validate",
      "Parse and check a graph file without starting anything: unknown elements or\n"
      "attributes, bad numbers, duplicate names, unknown types, missing executables,\n"
      "unwired inputs, type mismatches, two producers of a topic outside a slot.\n"
      "Prints \"ok\" (exit 0) or the error with file:line (exit 2).");
  validate->add_option("FILE", *vfile, "graph file (deploy/*.xml)")->required();
  validate->callback([vfile, &rc] {
    const auto g = load_checked(*vfile);
    if (!g) {
      rc = 2;
      return;
    }
    std::printf("ok: %s: graph '%s', %zu components\n", vfile->c_str(), g->name.c_str(),
                g->components.size());
    rc = 0;
  });
}

}  // namespace skinwbc::cli
