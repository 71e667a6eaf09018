// Graph files checked as a whole before anything starts (launcher/graph_check.h,
// docs/GRAPHS.md): the malformed-graph suite in tests/data/graphs/bad/, each
// file one fault with its own file:line and message, through the library,
// `skinwbc validate`, `skinwbc graph` and the launchers (which must start
// nothing); the shipped graphs, their start order, DOT and SVG; and the
// wiring policy every component process runs under.
#include "components/launcher/graph_check.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <ostream>
#include <set>
#include <sstream>
#include <string>

#include "components/launcher/graph_runner.h"
#include "components/launcher/process_group.h"
#include "components/runtime/node.h"

#ifndef SKINWBC_TEST_GRAPHS_DIR
#error "SKINWBC_TEST_GRAPHS_DIR must be defined by the build"
#endif
#ifndef SKINWBC_DEPLOY_DIR_FOR_TESTS
#error "SKINWBC_DEPLOY_DIR_FOR_TESTS must be defined by the build"
#endif
#ifndef SKINWBC_BIN_DIR
#error "SKINWBC_BIN_DIR must be defined by the build"
#endif

namespace fs = std::filesystem;
using namespace skinwbc;
using runtime::ConfigError;

namespace {

const std::string kBad = std::string(SKINWBC_TEST_GRAPHS_DIR) + "/bad";
const std::string kDeploy = SKINWBC_DEPLOY_DIR_FOR_TESTS;
const std::string kSkinwbc = std::string(SKINWBC_BIN_DIR) + "/skinwbc";

struct Bad {
  const char* file;      // in tests/data/graphs/bad/
  const char* where;     // the file the error names ("" = `file`), relative to bad/
  int line;              // the line it names
  const char* phrase;    // distinctive part of the message
};

// gtest names a case by this, not by a dump of the struct's bytes.
void PrintTo(const Bad& b, std::ostream* os) { *os << b.file << " -> line " << b.line << ": " << b.phrase; }

// One fault per file. Checked in the order parse -> check_graph, so each
// file holds exactly its own fault and is otherwise a valid arm graph.
const Bad kBadGraphs[] = {
    {"malformed_xml.xml", "", 12, "malformed XML"},
    {"unknown_element.xml", "", 16, "component 'wbo': unknown element <wire> (expected <input>, <output> or <param>)"},
    {"unknown_attribute.xml", "", 12, "<component name='wbo'>: unknown attribute 'priority' (expected one of: config, executable,"},
    {"missing_executable.xml", "", 12, "<component name='wbo'>: missing executable: executable 'skinwbc_no_such_optimizer' not found"},
    {"duplicate_name.xml", "", 18, "component name 'trajectory' is used twice (first at line 8)"},
    {"unwired_input.xml", "", 15, "component 'wbo': unwired input <input topic='tau_id' type='JointTorques'>: no component of the graph produces it"},
    {"type_mismatch.xml", "", 14, "type mismatch on topic 'reference': component 'wbo' reads 'JointState' (line 14), component 'trajectory' writes 'ReferenceSample' (line 10)"},
    {"unknown_type.xml", "", 10, "<output topic='reference'>: unknown type 'ReferenceSamples' (expected one of: JointState,"},
    {"bad_restart.xml", "", 12, "attribute 'restart': expected a restart policy: never | on-failure | always, got 'sometimes'"},
    {"undeclared_host.xml", "", 14, "<component name='wbo'>: attribute 'host': expected a declared host (h1, h2), got 'h3'"},
    {"two_producers.xml", "", 14, "two producers of topic 'reference': component 'trajectory2' (line 14, no slot) and component 'trajectory' (line 10, no slot)"},
    {"slot_outputs_differ.xml", "", 12, "slot 'reference': component 'trajectory2' writes {reference:ReferenceSample, reference_debug:ReferenceSample} but component 'trajectory' (line 8) of the same slot writes {reference:ReferenceSample}"},
    {"no_ports.xml", "", 18, "<component name='spare'>: no <input> and no <output>"},
    {"duplicate_host.xml", "", 5, "<host name='h1'>: duplicate host (first declared at line 4)"},
    {"duplicate_port.xml", "", 15, "component 'wbo': <input topic='reference'> duplicates the <input> at line 14"},
    {"bad_number.xml", "", 12, "attribute 'rate': expected a rate in Hz in (0, 1e6], got 'fast'"},
    {"bad_boolean.xml", "", 14, "<input topic='reference'>: attribute 'optional': expected true or false, got 'maybe'"},
    {"missing_attribute.xml", "", 14, "<input>: missing attribute 'type'"},
    {"missing_config.xml", "", 12, "<component name='wbo'>: attribute 'config': cannot open config file"},
    {"bad_config.xml", "configs/bad_config_wbo.xml", 5, "<config>: unknown element <gain> (expected <param>)"},
    {"duplicate_param_config.xml", "configs/wbo_gains.xml", 5, "component 'wbo': parameter 'kp' is given both here and in the graph at "},
};

std::string location(const std::string& dir, const Bad& b) {
  const std::string file = *b.where != '\0' ? dir + "/" + b.where : dir + "/" + b.file;
  return file + ":" + std::to_string(b.line) + ":";
}

std::string error_of(const std::string& path) {
  try {
    launcher::check_graph(runtime::load_graph(path));
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

int run(const std::string& command, std::string& output) {
  output.clear();
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) return -1;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) output.append(buf.data(), n);
  const int status = pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::string read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class TempDir {
 public:
  TempDir() {
    char tmpl[] = "/tmp/skinwbc_graph_check_XXXXXX";
    path_ = mkdtemp(tmpl);
  }
  ~TempDir() { fs::remove_all(path_); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

class BadGraphs : public ::testing::TestWithParam<Bad> {};

TEST_P(BadGraphs, CheckGraphNamesFileLineAndFault) {
  const Bad& b = GetParam();
  const std::string msg = error_of(kBad + "/" + b.file);
  EXPECT_EQ(msg.rfind(location(kBad, b), 0), 0u) << msg;  // the message starts with file:line:
  EXPECT_NE(msg.find(b.phrase), std::string::npos) << msg;
}

TEST_P(BadGraphs, ValidateAndGraphExitTwoWithTheError) {
  const Bad& b = GetParam();
  for (const char* cmd : {"validate", "graph"}) {
    std::string out;
    const int rc = run(kSkinwbc + " " + cmd + " " + kBad + "/" + b.file, out);
    EXPECT_EQ(rc, 2) << cmd << ": " << out;
    EXPECT_NE(out.find(location(kBad, b)), std::string::npos) << cmd << ": " << out;
    EXPECT_NE(out.find(b.phrase), std::string::npos) << cmd << ": " << out;
    EXPECT_EQ(out.find("ok:"), std::string::npos) << cmd << ": " << out;
  }
}

INSTANTIATE_TEST_SUITE_P(Suite, BadGraphs, ::testing::ValuesIn(kBadGraphs),
                         [](const ::testing::TestParamInfo<Bad>& p) {
                           std::string n = p.param.file;
                           n = n.substr(0, n.find('.'));
                           return n;
                         });

// Every file of the suite has its expected error here (a file added
// without one would test nothing).
TEST(BadGraphsSuite, EveryFileHasItsCase) {
  std::set<std::string> listed;
  for (const auto& b : kBadGraphs) listed.insert(b.file);
  std::set<std::string> present;
  for (const auto& e : fs::directory_iterator(kBad)) {
    if (e.is_regular_file() && e.path().extension() == ".xml") present.insert(e.path().filename());
  }
  EXPECT_EQ(listed, present);
  EXPECT_GE(present.size(), 13u);
}

// -- nothing is started -------------------------------------------------------

// A copy of a bad graph whose real executables are replaced by a probe
// script that leaves a file in `started/` when run: whatever rejects the
// graph must do so before any process exists.
struct ProbeGraph {
  TempDir dir;
  std::string graph;
  std::string started;

  ProbeGraph(const std::string& source_dir, const std::string& file) {
    started = dir.path() + "/started";
    fs::create_directory(started);
    const std::string probe = dir.path() + "/probe.sh";
    {
      std::ofstream s(probe);
      s << "#!/bin/sh\ntouch \"" << started << "/$$\"\nexec sleep 30\n";
    }
    chmod(probe.c_str(), 0755);
    std::string xml = read(source_dir + "/" + file);
    for (const char* exe : {"skinwbc_sim", "skinwbc_trajectory_source", "skinwbc_wbo"}) {
      const std::string from = std::string("executable=\"") + exe + "\"";
      for (auto pos = xml.find(from); pos != std::string::npos; pos = xml.find(from, pos)) {
        xml.replace(pos, from.size(), "executable=\"" + probe + "\"");
      }
    }
    graph = dir.path() + "/" + file;
    std::ofstream(graph) << xml;
    if (fs::exists(source_dir + "/configs")) {
      fs::copy(source_dir + "/configs", dir.path() + "/configs");
    }
  }
  std::size_t started_count() const {
    return static_cast<std::size_t>(
        std::distance(fs::directory_iterator(started), fs::directory_iterator{}));
  }
};

// The probe works: a good graph run by the launcher library does start it.
TEST(NothingStarted, ProbeSeesAStartedComponent) {
  TempDir src;
  std::string good = read(kBad + "/unwired_input.xml");
  const std::string fault = "    <input topic=\"tau_id\" type=\"JointTorques\"/>\n";
  ASSERT_NE(good.find(fault), std::string::npos);
  good.erase(good.find(fault), fault.size());
  std::ofstream(src.path() + "/good.xml") << good;
  ProbeGraph g(src.path(), "good.xml");
  {
    launcher::RunnerOptions ro;
    ro.graph_path = g.graph;
    ro.domain = 100;
    launcher::GraphRunner runner(ro);
    runner.start();
    for (int i = 0; i < 200 && g.started_count() < 3; ++i) usleep(20'000);
    runner.stop();
  }
  EXPECT_EQ(g.started_count(), 3u);
  launcher::clean_stale_shm();
}

TEST(NothingStarted, LaunchersRefuseEveryBadGraphBeforeStarting) {
  std::string help;
  const bool have_up = run(kSkinwbc + " up --help", help) == 0;
  for (const auto& b : kBadGraphs) {
    SCOPED_TRACE(b.file);
    ProbeGraph g(kBad, b.file);
    // In process: the runner's constructor checks the graph.
    launcher::RunnerOptions ro;
    ro.graph_path = g.graph;
    ro.domain = 101;
    EXPECT_THROW(launcher::GraphRunner runner(ro), ConfigError);
    std::string out;
    EXPECT_EQ(run(std::string(SKINWBC_BIN_DIR) + "/skinwbc_launch --graph " + g.graph +
                      " --domain 102 --start-timeout 10",
                  out),
              2)
        << out;
    EXPECT_NE(out.find(b.phrase), std::string::npos) << out;
    if (have_up) {
      const int rc = run("timeout 60 " + kSkinwbc + " up " + g.graph +
                             " --domain 103 --foreground --timeout 5",
                         out);
      EXPECT_NE(rc, 0) << out;
      EXPECT_NE(out.find(b.phrase), std::string::npos) << out;
    }
    EXPECT_EQ(g.started_count(), 0u) << "a component was started for a bad graph";
  }
  launcher::clean_stale_shm();
}

// -- the shipped graphs ---------------------------------------------------------

std::vector<std::string> shipped_graphs() {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(kDeploy)) {
    if (e.path().extension() == ".xml" && e.path().filename() != "fastdds_profile.xml") {
      out.push_back(e.path());
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(ShippedGraphs, EveryOneValidates) {
  const auto graphs = shipped_graphs();
  ASSERT_GE(graphs.size(), 7u);
  for (const auto& path : graphs) {
    SCOPED_TRACE(path);
    EXPECT_NO_THROW(launcher::check_graph(runtime::load_graph(path)));
    std::string out;
    EXPECT_EQ(run(kSkinwbc + " validate " + path, out), 0) << out;
    EXPECT_EQ(out.rfind("ok: " + path, 0), 0u) << out;
  }
}

// Every XML file in deploy/ (the graphs and the Fast DDS profile) is
// well-formed for strict parsers too. tinyxml2 and Fast DDS accept a double
// hyphen inside a comment; the XML specification does not, and xmllint and
// editors reject such a file. Usage lines with options ("--graph") had
// crept into five graphs' comments and the profile's that way.
TEST(ShippedGraphs, NoCommentHoldsADoubleHyphen) {
  int files = 0;
  for (const auto& e : fs::directory_iterator(kDeploy)) {
    if (e.path().extension() != ".xml") continue;
    ++files;
    std::ifstream in(e.path());
    std::stringstream text;
    text << in.rdbuf();
    const std::string s = text.str();
    const auto line_of = [&](std::size_t at) { return 1 + std::count(s.begin(), s.begin() + at, '\n'); };
    for (std::size_t open = s.find("<!--"); open != std::string::npos; open = s.find("<!--", open + 4)) {
      const std::size_t body = open + 4, close = s.find("-->", body);
      ASSERT_NE(close, std::string::npos) << e.path().string() << ":" << line_of(open) << ": a comment never closed";
      // The search stops at the closing "-->" at the latest.
      const std::size_t dd = s.find("--", body);
      EXPECT_EQ(dd, close) << e.path().string() << ":" << line_of(dd) << ": '--' inside a comment (XML forbids it)";
      EXPECT_FALSE(close > body && s[close - 1] == '-')
          << e.path().string() << ":" << line_of(close) << ": a comment ends in '--->'";
      open = close;
    }
  }
  EXPECT_GE(files, 9) << "the graphs and the profile in " << kDeploy;
}

// Producers before consumers; the loop broken at the sim (one unmet input,
// the command; first in the file among the components with one).
TEST(ShippedGraphs, HumanoidStandStartOrder) {
  const auto g = runtime::load_graph(kDeploy + "/humanoid_stand.xml");
  const std::vector<std::string> expected = {"sim", "trajectory", "humanoid_id", "balance", "wbo"};
  EXPECT_EQ(launcher::start_order(g), expected);
}

// Only the loop is a cycle: every other component starts after a producer
// of each of its required inputs.
TEST(ShippedGraphs, StartOrderPutsProducersFirstExceptTheLoopBreak) {
  for (const auto& path : shipped_graphs()) {
    SCOPED_TRACE(path);
    const auto g = runtime::load_graph(path);
    const auto order = launcher::start_order(g);
    ASSERT_EQ(order.size(), g.components.size());
    EXPECT_EQ(order.front(), "sim");
    std::set<std::string> up_topics;
    for (std::size_t i = 0; i < order.size(); ++i) {
      const auto& c = g.component(order[i]);
      if (i > 0) {
        for (const auto& in : c.inputs) {
          if (in.optional) continue;
          EXPECT_EQ(up_topics.count(in.topic), 1u) << c.name << " before a producer of " << in.topic;
        }
      }
      for (const auto& o : c.outputs) up_topics.insert(o.topic);
    }
  }
}

TEST(StartOrder, CycleBrokenAtFewestUnmetTiesInFileOrder) {
  // b and c form a cycle with a; a has one unmet input, b two, c one: a
  // first (file order among the ones), then what a unlocks.
  const auto g = runtime::parse_graph(R"(<graph name="cycle">
  <component name="c" executable="x"><input topic="tb" type="Wrench"/><output topic="tc" type="Wrench"/></component>
  <component name="b" executable="x"><input topic="ta" type="Wrench"/><input topic="tc" type="Wrench"/><output topic="tb" type="Wrench"/></component>
  <component name="a" executable="x"><input topic="tc" type="Wrench"/><output topic="ta" type="Wrench"/></component>
  <component name="free" executable="x"><input topic="nobody" type="Wrench" optional="true"/><output topic="tf" type="Wrench"/></component>
</graph>)",
                                       "cycle.xml");
  const std::vector<std::string> expected = {"free", "c", "a", "b"};
  EXPECT_EQ(launcher::start_order(g), expected);
}

TEST(ShippedGraphs, DotHasEveryEdgeAndHostClusters) {
  for (const auto& path : shipped_graphs()) {
    SCOPED_TRACE(path);
    const auto g = runtime::load_graph(path);
    const std::string dot = launcher::to_dot(g);
    int edges = 0;
    for (const auto& c : g.components) {
      EXPECT_NE(dot.find("\"" + c.name + "\" [label=\"" + c.name + "\\n" + c.executable), std::string::npos)
          << c.name;
      for (const auto& in : c.inputs) {
        for (const auto& p : g.components) {
          for (const auto& o : p.outputs) {
            if (o.topic != in.topic) continue;
            const std::string edge = "\"" + p.name + "\" -> \"" + c.name + "\" [label=\"" +
                                     in.topic + "\\n" + in.type + "\"";
            EXPECT_NE(dot.find(edge), std::string::npos) << edge;
            ++edges;
          }
        }
      }
    }
    EXPECT_GT(edges, 0);
  }
  const auto g = runtime::parse_graph(R"(<graph name="two_hosts">
  <host name="h1" address="10.213.0.1"/><host name="h2" address="10.213.0.2"/>
  <component name="p" executable="x" host="h1"><output topic="t" type="Wrench"/></component>
  <component name="q" executable="x" host="h2" rate="500"><input topic="t" type="Wrench"/></component>
</graph>)",
                                       "hosts.xml");
  const std::string dot = launcher::to_dot(g);
  EXPECT_NE(dot.find("subgraph \"cluster_h1\""), std::string::npos) << dot;
  EXPECT_NE(dot.find("subgraph \"cluster_h2\""), std::string::npos) << dot;
  EXPECT_NE(dot.find("\"q\" [label=\"q\\nx\\nhost h2\\n500 Hz\"]"), std::string::npos) << dot;
}

TEST(GraphCommand, PrintsTheGraphAndWritesDotAndSvg) {
  std::string out;
  if (run("dot -V", out) != 0) GTEST_SKIP() << "graphviz not installed (scripts/install_deps.sh)";
  TempDir dir;
  const std::string dot = dir.path() + "/g.dot";
  const std::string svg = dir.path() + "/g.svg";
  ASSERT_EQ(run(kSkinwbc + " graph " + kDeploy + "/arm_calandra.xml --dot " + dot + " --svg " + svg, out), 0)
      << out;
  EXPECT_NE(out.find("id_model       skinwbc_id_model             id_model"), std::string::npos) << out;
  EXPECT_NE(out.find("tau_cm  ContactTorque: expert0 -> wbo"), std::string::npos) << out;
  EXPECT_EQ(read(dot), launcher::to_dot(runtime::load_graph(kDeploy + "/arm_calandra.xml")));
  const std::string s = read(svg);
  EXPECT_NE(s.find("<svg"), std::string::npos) << s.substr(0, 200);
  EXPECT_NE(s.find("expert0"), std::string::npos);
  EXPECT_NE(s.find("tau_cm"), std::string::npos);
}

// -- the wiring every component process runs under ----------------------------

TEST(Wiring, UndeclaredTopicsAreRefusedAndSlotTopicsExclusive) {
  const auto g = runtime::parse_graph(R"(<graph name="w">
  <component name="id_a" executable="x" slot="id_model" strength="10">
    <input topic="joint_state" type="JointState"/>
    <output topic="tau_id" type="JointTorques"/>
  </component>
  <component name="wbo" executable="x">
    <input topic="tau_id" type="JointTorques"/>
    <output topic="joint_state" type="JointState"/>
  </component>
</graph>)",
                                       "w.xml");
  using runtime::PortDirection;
  const auto id = runtime::wiring_for(g, &g.component("id_a"));
  const auto wbo = runtime::wiring_for(g, &g.component("wbo"));
  const auto any = runtime::wiring_for(g, nullptr);
  // A slot's topic: exclusive for every reader and writer, the slot's
  // writers with their strength.
  auto c = id("tau_id", "JointTorques", PortDirection::kWrite, runtime::qos::kControl);
  EXPECT_EQ(c.profile, runtime::qos::kControlExclusive);
  EXPECT_EQ(c.strength, 10);
  c = wbo("tau_id", "JointTorques", PortDirection::kRead, runtime::qos::kControl);
  EXPECT_EQ(c.profile, runtime::qos::kControlExclusive);
  c = any("tau_id", "JointTorques", PortDirection::kRead, runtime::qos::kControl);
  EXPECT_EQ(c.profile, runtime::qos::kControlExclusive);
  // The shadow of a slot may read its own output, to compare (as
  // runtime::SlotOutput asks: kControl, made exclusive by the policy).
  c = id("tau_id", "JointTorques", PortDirection::kRead, runtime::qos::kControl);
  EXPECT_EQ(c.profile, runtime::qos::kControlExclusive);
  // Other topics and profiles are left alone.
  c = wbo("joint_state", "JointState", PortDirection::kWrite, runtime::qos::kControl);
  EXPECT_EQ(c.profile, runtime::qos::kControl);
  EXPECT_LT(c.strength, 0);
  c = wbo("status", "ComponentStatus", PortDirection::kWrite, runtime::qos::kStatus);
  EXPECT_EQ(c.profile, runtime::qos::kStatus);
  // Refused: undeclared, or declared with another type.
  auto refusal = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  std::string msg = refusal([&] { wbo("reference", "ReferenceSample", PortDirection::kRead, runtime::qos::kControl); });
  EXPECT_NE(msg.find("w.xml:6: component 'wbo' reads topic 'reference' (ReferenceSample) but its graph "
                     "entry declares no such <input>: add <input topic=\"reference\" type=\"ReferenceSample\"/>"),
            std::string::npos)
      << msg;
  msg = refusal([&] { wbo("tau_id", "JointState", PortDirection::kRead, runtime::qos::kControl); });
  EXPECT_NE(msg.find("w.xml:7: component 'wbo': <input topic='tau_id'> declares type 'JointTorques'"),
            std::string::npos)
      << msg;
  msg = refusal([&] { wbo("tau_id", "JointTorques", PortDirection::kWrite, runtime::qos::kControl); });
  EXPECT_NE(msg.find("writes topic 'tau_id'"), std::string::npos) << msg;
  // The infrastructure topics need no declaration.
  for (const char* t : {"status", "graph_events", "graph_command", "swap"}) {
    EXPECT_TRUE(refusal([&] { wbo(t, "GraphEvent", PortDirection::kRead, runtime::qos::kEvents); }).empty()) << t;
  }
}

TEST(Wiring, SharedOutputsStayShared) {
  const auto g = runtime::parse_graph(R"(<graph name="s">
  <component name="e0" executable="x" slot="expert0"><output topic="tau_cm" type="ContactTorque" shared="true"/></component>
  <component name="e1" executable="x" slot="expert1"><output topic="tau_cm" type="ContactTorque" shared="true"/></component>
  <component name="wbo" executable="x"><input topic="tau_cm" type="ContactTorque"/></component>
</graph>)",
                                       "s.xml");
  EXPECT_FALSE(runtime::is_exclusive_topic(g, "tau_cm"));
  const auto c = runtime::wiring_for(g, &g.component("wbo"))("tau_cm", "ContactTorque",
                                                               runtime::PortDirection::kRead,
                                                               runtime::qos::kControl);
  EXPECT_EQ(c.profile, runtime::qos::kControl);
}

}  // namespace
