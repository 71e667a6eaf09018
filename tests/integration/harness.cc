#include "tests/integration/harness.h"

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "components/launcher/process_group.h"

#ifndef SKINWBC_BIN_DIR
#error "SKINWBC_BIN_DIR must be defined by the build"
#endif

namespace skinwbc::test {

namespace fs = std::filesystem;

TempDir::TempDir() {
  std::string templ = (fs::temp_directory_path() / "skinwbc_test_XXXXXX").string();
  if (mkdtemp(templ.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
  path_ = templ;
}

TempDir::~TempDir() {
  // SKINWBC_TEST_KEEP_TMP=1 keeps the folder (graphs, logs, recordings) to look at a failure.
  if (const char* keep = std::getenv("SKINWBC_TEST_KEEP_TMP"); keep != nullptr && std::string(keep) == "1") {
    std::fprintf(stderr, "kept %s\n", path_.c_str());
    return;
  }
  std::error_code ec;
  fs::remove_all(path_, ec);
}

std::string TempDir::write(const std::string& name, const std::string& text) const {
  const std::string p = path_ + "/" + name;
  std::ofstream(p) << text;
  return p;
}

std::string substitute(std::string text,
                       const std::vector<std::pair<std::string, std::string>>& values) {
  for (const auto& [k, v] : values) {
    const std::string key = "{" + k + "}";
    for (auto pos = text.find(key); pos != std::string::npos; pos = text.find(key, pos + v.size())) {
      text.replace(pos, key.size(), v);
    }
  }
  return text;
}

std::string arm_graph_xml(double duration, const std::string& sim_extra,
                          const std::string& wbo_extra) {
  return substitute(R"(<graph name="arm_pd_test">
  <component name="sim" executable="skinwbc_sim">
    <input topic="torque_command" type="TorqueCommand"/>
    <output topic="joint_state" type="JointState"/>
    <param name="mode" value="lockstep"/>
    <param name="dt" value="0.001"/>
    <param name="duration" value="{duration}"/>
    <param name="seed" value="7"/>
    <param name="expect_readers" value="2"/>
    <param name="status_period" value="0.02"/>
    {sim_extra}
  </component>
  <component name="trajectory" executable="skinwbc_trajectory_source">
    <input topic="joint_state" type="JointState"/>
    <output topic="reference" type="ReferenceSample"/>
    <param name="center" value="-0.5235988 0.5235988 0.0 0.7853982"/>
    <param name="amplitude" value="0.35 0.35 0.45 0.45"/>
    <param name="frequency" value="0.4 0.3 0.5 0.4"/>
    <param name="phase" value="0 0 0 0"/>
    <param name="ramp_time" value="1.0"/>
  </component>
  <component name="wbo" executable="skinwbc_wbo">
    <input topic="joint_state" type="JointState"/>
    <input topic="reference" type="ReferenceSample"/>
    <output topic="torque_command" type="TorqueCommand"/>
    <output topic="tracking" type="TrackingReport"/>
    <output topic="control_terms" type="ControlTerms"/>
    <param name="kp" value="40 40 20 20"/>
    <param name="kd" value="1.0 1.0 0.3 0.4"/>
    <param name="tau_max" value="84 84 34 20"/>
    <param name="report_every" value="500"/>
    {wbo_extra}
  </component>
</graph>
)",
                    {{"duration", std::to_string(duration)},
                     {"sim_extra", sim_extra},
                     {"wbo_extra", wbo_extra}});
}

GraphFixture::GraphFixture(const std::string& graph_path, int domain,
                           std::vector<std::string> only) {
  launcher::RunnerOptions opt;
  opt.graph_path = graph_path;
  opt.domain = domain;
  opt.only = std::move(only);
  runner_ = std::make_unique<launcher::GraphRunner>(opt);
  runner_->start();
}

GraphFixture::~GraphFixture() {
  runner_->stop();
  runner_.reset();  // our own participant goes too
  launcher::clean_stale_shm();
}

::testing::AssertionResult GraphFixture::wait_state(const std::string& component,
                                                     runtime::LifecycleState state,
                                                     std::chrono::milliseconds timeout) {
  std::string why;
  const bool ok = runner_->wait_until(
      [&](const launcher::StatusMap& st) {
        auto it = st.find(component);
        return it != st.end() && static_cast<runtime::LifecycleState>(it->second.state()) == state;
      },
      timeout, &why);
  if (ok) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << component << " never reached state "
                                       << runtime::to_string(state) << ": " << why;
}

int run_capture(const std::string& command, std::string& output) {
  output.clear();
  FILE* f = popen((command + " 2>&1").c_str(), "r");
  if (f == nullptr) return -1;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = fread(buf.data(), 1, buf.size(), f)) > 0) output.append(buf.data(), n);
  const int st = pclose(f);
  if (WIFEXITED(st)) return WEXITSTATUS(st);
  if (WIFSIGNALED(st)) return 128 + WTERMSIG(st);
  return -1;
}

std::string bin_dir() { return SKINWBC_BIN_DIR; }

}  // namespace skinwbc::test
