#pragma once
/// @file
/// What every multi-process integration test needs: a graph file of its own
/// in a temporary folder, its own DDS domain, the real executables started
/// by the launcher library, readers on the test's own participant, and
/// cleanup of processes and /dev/shm files whatever the outcome.

#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <string>

#include "components/launcher/graph_runner.h"
#include "components/runtime/dds.h"

namespace skinwbc::test {

/// A temporary folder removed at destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::string& path() const { return path_; }
  /// Write `text` to `name` inside the folder; returns its path.
  std::string write(const std::string& name, const std::string& text) const;

 private:
  std::string path_;
};

/// Replace every "{key}" in `text`.
std::string substitute(std::string text,
                       const std::vector<std::pair<std::string, std::string>>& values);

/// The arm graph (sim + trajectory + PD optimizer) used by the tests, with
/// `sim_extra` / `wbo_extra` param lines appended to those components.
std::string arm_graph_xml(double duration, const std::string& sim_extra = "",
                          const std::string& wbo_extra = "");

/// Owns a GraphRunner and tears everything down (processes, shm) at the end.
class GraphFixture {
 public:
  GraphFixture(const std::string& graph_path, int domain, std::vector<std::string> only = {});
  ~GraphFixture();
  launcher::GraphRunner& runner() { return *runner_; }
  runtime::Participant& participant() { return runner_->participant(); }
  /// Wait until `component` reports `state`; fails the test with the reason
  /// (a dead process, a timeout) otherwise.
  ::testing::AssertionResult wait_state(const std::string& component, runtime::LifecycleState state,
                                        std::chrono::milliseconds timeout);

 private:
  std::unique_ptr<launcher::GraphRunner> runner_;
};

/// Run `command` through the shell, capturing stdout+stderr; returns the
/// exit code (or 128+signal).
int run_capture(const std::string& command, std::string& output);

/// Folder holding the built executables.
std::string bin_dir();

}  // namespace skinwbc::test
