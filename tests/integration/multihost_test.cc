// One graph across hosts (issue 5, item 5; docs/MULTIHOST.md).
//
// 1. The per-host DDS profile and the placement, from hand-filled specs.
// 2. The agent on a namespace host: active line, exit 0 on SIGTERM, exit 1
//    when one of its components dies.
// 3. The arm experiment (deploy/arm_calandra.xml: sim with skin, F/T and the
//    1 L bottle; readers; threshold gating; one GP contact expert; the
//    rigid-body ID model with the CAD 20 % off; the optimizer running
//    u = τ_ID + τ_PD + τ_CM, Calandra eq. 13) in lock-step, run (a) on one
//    host with the shipped profile and (b) split across three network-
//    namespace hosts, one `skinwbc agent` per host: the same torque command
//    cycle for cycle, the same final tracking report and step count, with
//    the traffic shown to cross hosts.
#include <gtest/gtest.h>

#include <regex>
#include <signal.h>
#include <tinyxml2.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <dirent.h>
#include <sys/stat.h>
#include <functional>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "components/gp/gp_model_file.h"
#include "components/gp/gp_regression.h"
#include "components/launcher/events.h"
#include "components/launcher/graph_edit.h"
#include "components/launcher/multihost.h"
#include "components/launcher/process_group.h"
#include "components/recorder/recording.h"
#include "tests/integration/harness.h"
#include "tests/support/netns.h"

using namespace skinwbc;
using launcher::set_param;
using runtime::LifecycleState;
using Clock = std::chrono::steady_clock;
using Ms = std::chrono::milliseconds;

namespace {

const std::string kDeploy = SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS;
constexpr int kDomainOneHost = 130;
constexpr int kDomainThreeHosts = 131;
constexpr int kDomainAgent = 132;
constexpr double kDuration = 3.0;  // s of sim time: the bottle is touched from ~1 s
constexpr double kDt = 0.001;
const std::uint64_t kSteps = static_cast<std::uint64_t>(std::llround(kDuration / kDt));

// -- 1. profile and placement from hand-filled specs ---------------------------

runtime::GraphSpec three_host_spec() {
  runtime::GraphSpec g;
  g.file = "hand.xml";
  g.name = "hand";
  g.hosts = {{"h1", "10.213.7.1", 2}, {"h2", "10.213.7.2", 3}, {"h3", "10.213.7.3", 4}};
  for (const auto& [name, host] : std::vector<std::pair<std::string, std::string>>{
           {"sim", "h1"}, {"free", ""}, {"wbo", "h3"}, {"gating", "h2"}}) {
    runtime::ComponentSpec c;
    c.name = name;
    c.executable = "x";
    c.host = host;
    c.line = 10 + static_cast<int>(g.components.size());
    g.components.push_back(c);
  }
  return g;
}

std::string print(const tinyxml2::XMLNode* n) {
  tinyxml2::XMLPrinter p;
  n->Accept(&p);
  return p.CStr();
}

TEST(MultihostProfile, PlacementByHostAttributeAndFirstHostForTheRest) {
  const auto g = three_host_spec();
  EXPECT_EQ(launcher::components_on_host(g, "h1"), (std::vector<std::string>{"sim", "free"}));
  EXPECT_EQ(launcher::components_on_host(g, "h2"), (std::vector<std::string>{"gating"}));
  EXPECT_EQ(launcher::components_on_host(g, "h3"), (std::vector<std::string>{"wbo"}));
  try {
    launcher::components_on_host(g, "h4");
    ADD_FAILURE() << "no error for an unknown host";
  } catch (const runtime::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("no host named 'h4'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("(hosts: h1, h2, h3)"), std::string::npos) << e.what();
  }
  auto bad = g;
  bad.components[2].host = "h9";
  try {
    launcher::components_on_host(bad, "h1");
    ADD_FAILURE() << "no error for a component on an unknown host";
  } catch (const runtime::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("hand.xml:12: component 'wbo': attribute 'host'"),
              std::string::npos)
        << e.what();
  }
  auto loop = g;
  loop.hosts[1].address = "127.0.0.1";
  try {
    launcher::host_profile_xml(loop, "h1", kDeploy + "/fastdds_profile.xml");
    ADD_FAILURE() << "no error for a loopback host address";
  } catch (const runtime::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("hand.xml:3: <host name=\"h2\">: attribute 'address'"),
              std::string::npos)
        << e.what();
  }
  auto dup = g;
  dup.hosts[2].address = dup.hosts[0].address;
  EXPECT_THROW(launcher::host_profile_xml(dup, "h1", kDeploy + "/fastdds_profile.xml"),
               runtime::ConfigError);
  auto single = g;
  single.hosts.clear();
  EXPECT_THROW(launcher::find_host(single, "h1"), runtime::ConfigError);
}

TEST(MultihostProfile, ReplacesOnlyTheParticipantsTransportsAndDiscovery) {
  const std::string base_path = kDeploy + "/fastdds_profile.xml";
  const auto g = three_host_spec();
  tinyxml2::XMLDocument out, base;
  const std::string xml = launcher::host_profile_xml(g, "h2", base_path);
  ASSERT_EQ(out.Parse(xml.c_str()), tinyxml2::XML_SUCCESS) << xml;
  ASSERT_EQ(base.LoadFile(base_path.c_str()), tinyxml2::XML_SUCCESS);
  auto* profiles = out.RootElement()->FirstChildElement("profiles");
  auto* base_profiles = base.RootElement()->FirstChildElement("profiles");

  // Every QoS profile of the shipped file, unchanged.
  int qos_profiles = 0;
  for (const char* kind : {"data_writer", "data_reader", "topic"}) {
    std::map<std::string, std::string> want, got;
    for (auto* e = base_profiles->FirstChildElement(kind); e; e = e->NextSiblingElement(kind))
      want[e->Attribute("profile_name")] = print(e);
    for (auto* e = profiles->FirstChildElement(kind); e; e = e->NextSiblingElement(kind))
      got[e->Attribute("profile_name")] = print(e);
    EXPECT_EQ(got, want) << kind;
    qos_profiles += static_cast<int>(want.size());
  }
  EXPECT_GE(qos_profiles, 8) << "control, status, exclusive, events: writer and reader each";

  auto* part = profiles->FirstChildElement("participant");
  ASSERT_NE(part, nullptr);
  EXPECT_STREQ(part->Attribute("profile_name"), "skinwbc_participant");
  auto* rtps = part->FirstChildElement("rtps");
  EXPECT_STREQ(rtps->FirstChildElement("useBuiltinTransports")->GetText(), "false");
  std::vector<std::string> ids;
  for (auto* t = rtps->FirstChildElement("userTransports")->FirstChildElement("transport_id"); t;
       t = t->NextSiblingElement("transport_id"))
    ids.push_back(t->GetText());
  ASSERT_EQ(ids.size(), 1u) << "one UDP transport, no shared memory";
  bool found = false;
  for (auto* d = profiles->FirstChildElement("transport_descriptors")->FirstChildElement(); d;
       d = d->NextSiblingElement()) {
    EXPECT_STRNE(d->FirstChildElement("type")->GetText(), "SHM") << print(d);
    if (ids[0] != d->FirstChildElement("transport_id")->GetText()) continue;
    found = true;
    EXPECT_STREQ(d->FirstChildElement("type")->GetText(), "UDPv4");
    auto* wl = d->FirstChildElement("interfaceWhiteList");
    ASSERT_NE(wl, nullptr);
    EXPECT_STREQ(wl->FirstChildElement("address")->GetText(), "10.213.7.2");
    EXPECT_EQ(wl->FirstChildElement("address")->NextSiblingElement("address"), nullptr);
  }
  EXPECT_TRUE(found);
  auto* builtin = rtps->FirstChildElement("builtin");
  auto addresses = [&](const char* list) {
    std::vector<std::string> v;
    auto* l = builtin->FirstChildElement(list);
    if (l == nullptr) return v;
    for (auto* loc = l->FirstChildElement("locator"); loc; loc = loc->NextSiblingElement("locator"))
      v.push_back(loc->FirstChildElement("udpv4")->FirstChildElement("address")->GetText());
    return v;
  };
  EXPECT_EQ(addresses("metatrafficUnicastLocatorList"), (std::vector<std::string>{"10.213.7.2"}));
  EXPECT_EQ(addresses("initialPeersList"),
            (std::vector<std::string>{"10.213.7.1", "10.213.7.2", "10.213.7.3"}));
  EXPECT_EQ(builtin->FirstChildElement("metatrafficMulticastLocatorList"), nullptr);
  EXPECT_EQ(part->NextSiblingElement("participant"), nullptr)
      << "the other participant profiles name local transports: not in a host's profile";
  // The shipped discovery timing (lease announcements, initial burst) stays.
  EXPECT_EQ(print(builtin->FirstChildElement("discovery_config")),
            print(base_profiles->FirstChildElement("participant")
                      ->FirstChildElement("rtps")
                      ->FirstChildElement("builtin")
                      ->FirstChildElement("discovery_config")));
  // Written to a folder of its own, removed with the object.
  std::string dir;
  {
    launcher::HostProfile hp(g, "h3", base_path);
    dir = hp.dir();
    std::ifstream in(hp.path());
    std::stringstream ss;
    ss << in.rdbuf();
    EXPECT_NE(ss.str().find("10.213.7.3"), std::string::npos);
  }
  EXPECT_FALSE(std::ifstream(dir + "/fastdds_h3.xml").good());
  EXPECT_EQ(access(dir.c_str(), F_OK), -1) << dir << " left behind";
}

// -- helpers for the runs ------------------------------------------------------

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Waits until `path` contains `text`, or `timeout`, or `alive()` turns
/// false. Polls the file every 20 ms (the agents' logs: no DDS reaches the
/// test from inside the namespaces).
bool wait_for_line(const std::string& path, const std::string& text, Ms timeout,
                   const std::function<bool()>& alive) {
  const auto until = Clock::now() + timeout;
  while (Clock::now() < until) {
    if (read_file(path).find(text) != std::string::npos) return true;
    if (!alive()) return read_file(path).find(text) != std::string::npos;
    std::this_thread::sleep_for(Ms(20));
  }
  return false;
}

/// A GP contact expert trained like gp_expert_test's: [q, F] ↦ a small,
/// smooth torque, on points around the reference posture, so τ_CM is a
/// real, bounded contribution when the gating selects the expert.
std::string make_contact_model(const std::string& dir) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int n = 60;
  const double center[4] = {-0.5235988, 0.5235988, 0.0, 0.7853982};
  Eigen::MatrixXd X(n, 7), Y(n, 4);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < 4; ++j) X(i, j) = center[j] + 0.45 * u(rng);
    for (int k = 0; k < 3; ++k) X(i, 4 + k) = 4.0 * u(rng);
    for (int p = 0; p < 4; ++p) Y(i, p) = 0.2 * std::sin(2 * X(i, p)) * X(i, 4 + p % 3) / 4.0;
  }
  gp::TrainOptions opt;
  opt.restarts = 1;
  opt.max_iterations = 50;
  const std::string path = dir + "/contact_model.gp";
  gp::save_model(gp::GpModel::train(X, Y, opt), path);
  return path;
}

/// A shipped arm graph (`file` in deploy/: the one-host graph, or its
/// three-host split), made to run kDuration s with the contact model and a
/// recorder that the sim (joint_state) and the optimizer (control_terms)
/// wait for. With `hosts`, the split graph's host addresses become the
/// namespaces' and the recorder goes on h2 (the readers' host: what it
/// records comes from h1 and h3).
std::string graph_xml(const std::string& file, const std::string& model, const std::string& rec_out,
                      const std::vector<test::NetnsHosts::Host>* hosts) {
  tinyxml2::XMLDocument doc;
  EXPECT_EQ(doc.LoadFile((kDeploy + "/" + file).c_str()), tinyxml2::XML_SUCCESS);
  auto* g = doc.FirstChildElement("graph");
  auto* sim = launcher::find_component(g, "sim");
  set_param(sim, "duration", "3");
  set_param(sim, "seed", "1");
  // joint_state: trajectory, wbo, id_model, expert0 and the recorder
  set_param(sim, "expect_readers", "5");
  set_param(launcher::find_component(g, "wbo"), "expect_terms_readers", "1");
  set_param(launcher::find_component(g, "ft_reader"), "expect_readers", "2");  // gating, expert0
  set_param(launcher::find_component(g, "skin_reader"), "expect_readers", "1");
  set_param(launcher::find_component(g, "gating"), "expect_readers", "1");
  set_param(launcher::find_component(g, "expert0"), "model", model);
  auto* rec = doc.NewElement("component");
  rec->SetAttribute("name", "recorder");
  rec->SetAttribute("executable", "skinwbc_record");
  g->InsertEndChild(rec);
  for (const auto& [topic, type] : std::vector<std::pair<const char*, const char*>>{
           {"joint_state", "JointState"}, {"torque_command", "TorqueCommand"},
           {"control_terms", "ControlTerms"}, {"tracking", "TrackingReport"},
           {"status", "ComponentStatus"}}) {
    auto* in = doc.NewElement("input");
    in->SetAttribute("topic", topic);
    in->SetAttribute("type", type);
    // Every component writes its status; no graph declares it as an output.
    if (std::string(topic) == "status") in->SetAttribute("optional", "true");
    rec->InsertEndChild(in);
  }
  set_param(rec, "out", rec_out);
  set_param(rec, "topics",
            "joint_state:JointState,torque_command:TorqueCommand,control_terms:ControlTerms,"
            "tracking:TrackingReport,status:ComponentStatus");
  if (hosts != nullptr) {
    rec->SetAttribute("host", "h2");
    int seen = 0;
    for (auto* h = g->FirstChildElement("host"); h; h = h->NextSiblingElement("host")) {
      for (const auto& nh : *hosts) {
        if (nh.name == h->Attribute("name")) {
          h->SetAttribute("address", nh.address.c_str());
          ++seen;
        }
      }
    }
    EXPECT_EQ(seen, static_cast<int>(hosts->size())) << file << ": hosts h1..h" << hosts->size();
  }
  tinyxml2::XMLPrinter pr;
  doc.Print(&pr);
  return pr.CStr();
}

TEST(MultihostGraph, ThreeHostArmGraphIsTheOneHostGraphPlaced) {
  const auto one = runtime::load_graph(kDeploy + "/arm_calandra.xml");
  const auto three = runtime::load_graph(kDeploy + "/arm_calandra_3hosts.xml");
  ASSERT_EQ(three.hosts.size(), 3u);
  EXPECT_EQ(three.domain, one.domain);
  ASSERT_EQ(three.components.size(), one.components.size());
  auto ports = [](const std::vector<runtime::PortSpec>& v) {
    std::string s;
    for (const auto& p : v) s += p.topic + ":" + p.type + (p.optional ? "?" : "") + " ";
    return s;
  };
  auto params = [](const std::vector<runtime::ParamEntry>& v) {
    std::string s;
    for (const auto& p : v) s += p.name + "=" + p.value + "; ";
    return s;
  };
  for (std::size_t i = 0; i < one.components.size(); ++i) {
    const auto& a = one.components[i];
    const auto& b = three.components[i];
    EXPECT_EQ(b.name, a.name);
    EXPECT_EQ(b.executable, a.executable) << a.name;
    EXPECT_EQ(params(b.params), params(a.params)) << a.name;
    EXPECT_EQ(ports(b.inputs), ports(a.inputs)) << a.name;
    EXPECT_EQ(ports(b.outputs), ports(a.outputs)) << a.name;
    EXPECT_EQ(b.slot, a.slot) << a.name;
    EXPECT_EQ(b.rate_hz, a.rate_hz) << a.name;
    EXPECT_EQ(b.strength, a.strength) << a.name;
    EXPECT_EQ(b.restart, a.restart) << a.name;
    EXPECT_EQ(b.config, a.config) << a.name;
    EXPECT_FALSE(b.host.empty()) << a.name << " is placed explicitly";
  }
  EXPECT_EQ(launcher::components_on_host(three, "h1"), (std::vector<std::string>{"sim"}));
  EXPECT_EQ(launcher::components_on_host(three, "h2"),
            (std::vector<std::string>{"skin_reader", "ft_reader", "gating", "expert0"}));
  EXPECT_EQ(launcher::components_on_host(three, "h3"),
            (std::vector<std::string>{"trajectory", "wbo", "id_model"}));
}

/// What a run recorded, and what the comparison needs of it.
struct RunRecord {
  std::map<std::uint64_t, msg::ControlTerms> terms;
  std::map<std::uint64_t, msg::TorqueCommand> torque;
  std::map<std::uint64_t, msg::JointState> state;
  msg::TrackingReport final_report{};
  std::uint64_t sim_cycles = 0;  // the sim's steps, from its last status
  bool sim_finished = false;
  double latency_p50_us = 0.0, latency_p99_us = 0.0;  // the sim's state -> command round trip
  double steps_per_s = 0.0;  // lock-step rate, from the sim's own state stamps
};

RunRecord read_run(const std::string& dir) {
  RunRecord r;
  for (auto& s : recording::read_all<msg::ControlTerms>(recording::topic_file(dir, "control_terms")))
    r.terms.emplace(s.cycle(), s);
  for (auto& s : recording::read_all<msg::TorqueCommand>(recording::topic_file(dir, "torque_command")))
    r.torque.emplace(s.cycle(), s);
  for (auto& s : recording::read_all<msg::JointState>(recording::topic_file(dir, "joint_state")))
    r.state.emplace(s.cycle(), s);
  for (auto& s : recording::read_all<msg::TrackingReport>(recording::topic_file(dir, "tracking")))
    if (s.samples() >= r.final_report.samples()) r.final_report = s;
  for (auto& s : recording::read_all<msg::ComponentStatus>(recording::topic_file(dir, "status"))) {
    if (launcher::status_name(s) != "sim") continue;
    r.sim_cycles = std::max<std::uint64_t>(r.sim_cycles, s.cycle());
    r.latency_p50_us = s.latency_us_p50();
    r.latency_p99_us = s.latency_us_p99();
    r.sim_finished = r.sim_finished || s.state() == static_cast<unsigned>(LifecycleState::kFinished);
  }
  // Cycles 1 … N: every state after the first is one step's outcome.
  auto first = r.state.find(1), last = r.state.find(kSteps);
  if (first != r.state.end() && last != r.state.end()) {
    r.steps_per_s = static_cast<double>(kSteps - 1) /
                    (static_cast<double>(last->second.stamp_ns() - first->second.stamp_ns()) * 1e-9);
  }
  return r;
}

/// Stops the optimizer first so its final tracking report (written at
/// exit) reaches the recorder, then the rest.
void stop_wbo_first(launcher::GraphRunner& runner) {
  runner.processes().signal("wbo", SIGTERM);
  const auto until = Clock::now() + std::chrono::seconds(10);
  while (runner.processes().alive("wbo") && Clock::now() < until) {
    runner.poll();
    std::this_thread::sleep_for(Ms(10));
  }
  EXPECT_FALSE(runner.processes().alive("wbo"));
  runner.stop();
}

/// Files Fast DDS's shared-memory transport made for ports of `domain`
/// (fastrtps_port<P>, P in [7400 + 250 d, 7400 + 250 (d + 1))).
std::vector<std::string> shm_files_of_domain(int domain) {
  std::vector<std::string> found;
  DIR* d = opendir("/dev/shm");
  if (d == nullptr) return found;
  const long lo = 7400 + 250L * domain, hi = lo + 250;
  while (auto* e = readdir(d)) {
    const std::string n = e->d_name;
    const auto pos = n.find("fastrtps_port");
    if (pos == std::string::npos) continue;
    const long port = std::strtol(n.c_str() + pos + 13, nullptr, 10);
    if (port >= lo && port < hi) found.push_back(n);
  }
  closedir(d);
  return found;
}

/// Agents started with `ip netns exec`, and how they ended.
struct Agents {
  launcher::ProcessGroup group;
  std::map<std::string, launcher::ProcessExit> exits;
  void reap() {
    for (auto& e : group.reap()) exits[e.name] = e;
  }
  bool alive(const std::string& name) {
    reap();
    return exits.count(name) == 0;
  }
  /// Waits for `name` to end; its exit (exit_code -1 and a note if it did not).
  launcher::ProcessExit wait_exit(const std::string& name, Ms timeout) {
    for (const auto until = Clock::now() + timeout; alive(name) && Clock::now() < until;)
      std::this_thread::sleep_for(Ms(10));
    if (exits.count(name) != 0) return exits[name];
    launcher::ProcessExit none;
    none.name = name + " (still running)";
    return none;
  }
};

// -- 2. the agent on its own -------------------------------------------------------

TEST(MultihostAgent, ReportsActiveStopsOnSigtermOrDownFailsWhenAComponentDied) {
  if (const std::string why = test::NetnsHosts::unavailable_reason(); !why.empty())
    GTEST_SKIP() << why;
  test::NetnsHosts hosts(1);
  test::TempDir dir;
  const auto& h = hosts.host(0);
  // The recorder needs no peer: active as soon as its readers exist.
  auto graph_file = [&](const std::string& name, const std::string& restart) {
    return dir.write(
        name, "<graph name=\"agent_test\">\n  <host name=\"" + h.name + "\" address=\"" +
                  h.address + "\"/>\n  <component name=\"rec\" executable=\"skinwbc_record\"" +
                  restart +
                  ">\n"
                  "    <input topic=\"joint_state\" type=\"JointState\" optional=\"true\"/>\n"
                  "    <param name=\"out\" value=\"" +
                  dir.path() +
                  "/rec\"/>\n    <param name=\"topics\" value=\"joint_state:JointState\"/>\n"
                  "    <param name=\"overwrite\" value=\"true\"/>\n"
                  "  </component>\n</graph>\n");
  };
  const std::string graph = graph_file("g.xml", "");
  const std::string restarting = graph_file("restart.xml", " restart=\"on-failure\"");
  // Rounds: stopped by SIGTERM; by a GraphCommand kDown; by a death; a
  // death the restart policy answers, then SIGTERM.
  for (int round = 0; round < 4; ++round) {
    const std::string log = dir.path() + "/agent" + std::to_string(round) + ".log";
    Agents agents;
    launcher::ProcessSpec ps;
    ps.name = "agent";
    ps.executable = "ip";
    ps.args = {"netns", "exec", h.netns, test::bin_dir() + "/skinwbc", "agent", "--graph",
               round == 3 ? restarting : graph, "--host", h.name, "--domain",
               std::to_string(kDomainAgent)};
    ps.output_file = log;
    const pid_t pid = agents.group.start(ps);
    ASSERT_TRUE(wait_for_line(log, "agent h1: all 1 components active: rec", std::chrono::seconds(60),
                              [&] { return agents.alive("agent"); }))
        << read_file(log);
    EXPECT_NE(test::NetnsHosts::netns_inode(pid), test::NetnsHosts::netns_inode(getpid()))
        << "the agent runs in the host's namespace";
    const auto in_ns = hosts.pids(0);
    ASSERT_EQ(in_ns.size(), 2u) << "the agent and its recorder";
    if (round == 0) {
      agents.group.signal("agent", SIGTERM);
    } else if (round == 1) {
      std::string out;
      const int rc = test::run_capture(
          "SKINWBC_MULTIHOST_DOWN_GRAPH=" + graph + " SKINWBC_MULTIHOST_DOWN_HOST=" + h.name + " " +
              hosts.exec_prefix(0) + "/proc/" + std::to_string(getpid()) +
              "/exe --gtest_filter=MultihostHelper.SendGraphDown",
          out);
      EXPECT_EQ(rc, 0) << out;
    } else {
      for (pid_t p : in_ns)
        if (p != pid) kill(p, SIGKILL);
    }
    if (round == 3) {
      EXPECT_TRUE(wait_for_line(log, "agent h1: event restarted rec", std::chrono::seconds(20),
                                [&] { return agents.alive("agent"); }))
          << read_file(log);
      EXPECT_TRUE(agents.alive("agent")) << "a restarted component does not stop the host";
      // The new instance runs before the stop (2: the agent and it).
      for (auto until = Clock::now() + std::chrono::seconds(20);
           hosts.pids(0).size() < 2 && Clock::now() < until;)
        std::this_thread::sleep_for(Ms(20));
      EXPECT_EQ(hosts.pids(0).size(), 2u);
      agents.group.signal("agent", SIGTERM);
    }
    const auto exit = agents.wait_exit("agent", std::chrono::seconds(20));
    if (round == 0) {
      EXPECT_EQ(exit.exit_code, 0) << exit.describe() << "\n" << read_file(log);
      EXPECT_NE(read_file(log).find("stopping (signal)"), std::string::npos) << read_file(log);
    } else if (round == 1) {
      EXPECT_EQ(exit.exit_code, 0) << exit.describe() << "\n" << read_file(log);
      EXPECT_NE(read_file(log).find("stopping (graph_command down (serial 7))"), std::string::npos)
          << read_file(log);
    } else if (round == 2) {
      EXPECT_EQ(exit.exit_code, 1) << exit.describe() << "\n" << read_file(log);
      EXPECT_NE(read_file(log).find("died: "), std::string::npos) << read_file(log);
    } else {
      EXPECT_EQ(exit.exit_code, 1) << "a component died, though restarted: " << exit.describe()
                                   << "\n" << read_file(log);
      EXPECT_NE(read_file(log).find("stopping (signal)"), std::string::npos) << read_file(log);
    }
    EXPECT_TRUE(hosts.pids(0).empty()) << "nothing left running on the host";
    // The host's profile was written to a folder the agent owned and removed.
    const std::string text = read_file(log);
    const auto at = text.find("(profile ");
    ASSERT_NE(at, std::string::npos) << text;
    const std::string profile = text.substr(at + 9, text.find(')', at) - at - 9);
    EXPECT_EQ(access(profile.c_str(), F_OK), -1) << profile << " left behind";
  }
  // A host the graph lacks: exit 2, naming it, nothing started.
  std::string out;
  EXPECT_EQ(test::run_capture(hosts.exec_prefix(0) + test::bin_dir() + "/skinwbc agent --graph " +
                                  graph + " --host h7",
                              out),
            2)
      << out;
  EXPECT_NE(out.find("no host named 'h7' in graph 'agent_test' (hosts: h1)"), std::string::npos) << out;
  EXPECT_TRUE(hosts.pids(0).empty());
  launcher::clean_stale_shm();
}

// Not a test: the body of the process MultihostAgent starts inside a host's
// namespace (this binary, re-run with `ip netns exec`) to send the graph a
// GraphCommand kDown over DDS on that host's profile — no DDS reaches the
// namespaces from the test process itself.
TEST(MultihostHelper, SendGraphDown) {
  const char* graph_path = std::getenv("SKINWBC_MULTIHOST_DOWN_GRAPH");
  const char* host = std::getenv("SKINWBC_MULTIHOST_DOWN_HOST");
  if (graph_path == nullptr || host == nullptr) GTEST_SKIP() << "helper process of MultihostAgent";
  const auto graph = runtime::load_graph(graph_path);
  launcher::HostProfile profile(graph, host, runtime::default_profile_path());
  runtime::Participant p("down_sender", kDomainAgent, profile.path());
  runtime::Writer<msg::GraphCommand> w(p, launcher::kCommandTopic, runtime::qos::kEvents);
  ASSERT_TRUE(w.wait_matched(1, std::chrono::seconds(30))) << "no agent's command reader";
  msg::GraphCommand cmd{};
  cmd.serial(7);
  cmd.verb(static_cast<unsigned>(launcher::CommandVerb::kDown));
  ASSERT_TRUE(w.write(cmd));
  EXPECT_TRUE(w.flush(Ms(5000)));
}

// -- 3. the arm experiment on one host and on three ----------------------------------

TEST(Multihost, ArmCalandraOnThreeHostsGivesTheOneHostLockStepResult) {
  if (const std::string why = test::NetnsHosts::unavailable_reason(); !why.empty())
    GTEST_SKIP() << why;
  test::TempDir dir;
  const std::string model = make_contact_model(dir.path());

  // (a) One host: plain GraphRunner, the shipped profile.
  RunRecord one;
  {
    const std::string out = dir.path() + "/one";
    launcher::RunnerOptions ro;
    ro.graph_path = dir.write("one.xml", graph_xml("arm_calandra.xml", model, out, nullptr));
    ro.domain = kDomainOneHost;
    ro.log_dir = dir.path();
    launcher::GraphRunner runner(ro);
    runner.start();
    runner.wait_active(std::chrono::seconds(120));
    std::string why;
    ASSERT_TRUE(runner.wait_until(
        [](const launcher::StatusMap& st) {
          auto s = st.find("sim"), w = st.find("wbo"), r = st.find("recorder");
          return s != st.end() && s->second.state() == static_cast<unsigned>(LifecycleState::kFinished) &&
                 w != st.end() && w->second.cycle() >= kSteps && r != st.end() &&
                 r->second.cycle() >= kSteps;
        },
        std::chrono::seconds(300), &why))
        << why;
    stop_wbo_first(runner);
    launcher::clean_stale_shm();
    one = read_run(out);
  }

  // (b) Three namespace hosts, one agent each, started with `ip netns exec`.
  test::NetnsHosts hosts(3);
  const std::string out = dir.path() + "/three";
  const std::string graph =
      dir.write("three.xml", graph_xml("arm_calandra_3hosts.xml", model, out, &hosts.hosts()));
  const auto split = runtime::load_graph(graph);
  Agents agents;
  std::vector<std::string> placed[3];
  for (std::size_t i = 0; i < 3; ++i) placed[i] = launcher::components_on_host(split, hosts.host(i).name);
  ASSERT_EQ(placed[1].back(), "recorder");
  std::vector<std::string> logs(3);
  std::vector<pid_t> pids(3);
  auto start_agent = [&](std::size_t i) {
    const auto& h = hosts.host(i);
    logs[i] = dir.path() + "/agent_" + h.name + ".log";
    launcher::ProcessSpec ps;
    ps.name = h.name;
    ps.executable = "ip";
    ps.args = {"netns", "exec", h.netns, test::bin_dir() + "/skinwbc", "agent", "--graph", graph,
               "--host", h.name, "--domain", std::to_string(kDomainThreeHosts), "--log-dir",
               dir.path() + "/logs_" + h.name};
    ::mkdir((dir.path() + "/logs_" + h.name).c_str(), 0755);
    ps.output_file = logs[i];
    pids[i] = agents.group.start(ps);
  };
  auto wait_active = [&](std::size_t i) {
    const std::string name = hosts.host(i).name;
    return wait_for_line(logs[i],
                         "agent " + name + ": all " + std::to_string(placed[i].size()) +
                             " components active",
                         std::chrono::seconds(120), [&] { return agents.alive(name); });
  };
  // The recorder's host first: the sim and the optimizer wait until they
  // see the recorder's readers, but the recorder sees their writers only
  // when its own side of discovery completes, and drops what they wrote
  // before (matching is known per side). Already up when they start, it
  // learns of them from their first announcements.
  // (Its host's other components wait for the sim: the agent's own log
  // line for the recorder's participant is the signal.)
  const auto t_start = Clock::now();
  start_agent(1);
  ASSERT_TRUE(wait_for_line(logs[1], "agent h2: discovered participant 'recorder'",
                            std::chrono::seconds(60), [&] { return agents.alive("h2"); }))
      << read_file(logs[1]);
  start_agent(2);
  start_agent(0);
  for (std::size_t i : {0, 1, 2}) ASSERT_TRUE(wait_active(i)) << logs[i] << ":\n" << read_file(logs[i]);
  const double up_s = std::chrono::duration<double>(Clock::now() - t_start).count();

  // Every agent, and every component, runs in its own host's namespace.
  std::set<unsigned long> namespaces{test::NetnsHosts::netns_inode(getpid())};
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_TRUE(namespaces.insert(test::NetnsHosts::netns_inode(pids[i])).second)
        << hosts.host(i).name << "'s agent shares a namespace";
    EXPECT_EQ(hosts.pids(i).size(), placed[i].size() + 1) << "agent and components on " << hosts.host(i).name;
  }
  // Nothing used shared memory in this domain: hosts share none.
  EXPECT_EQ(shm_files_of_domain(kDomainThreeHosts), std::vector<std::string>{});

  ASSERT_TRUE(wait_for_line(logs[0], "agent h1: sim finished", std::chrono::seconds(300),
                            [&] { return agents.alive("h1"); }))
      << read_file(logs[0]);
  // Optimizer's host first (its final report), then the recorder's, then the sim's.
  for (const char* name : {"h3", "h2", "h1"}) {
    agents.group.signal(name, SIGTERM);
    const auto exit = agents.wait_exit(name, std::chrono::seconds(20));
    EXPECT_EQ(exit.exit_code, 0) << name << ": " << exit.describe();
  }
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_TRUE(hosts.pids(i).empty()) << hosts.host(i).name;
    std::printf("---- %s\n%s", logs[i].c_str(), read_file(logs[i]).c_str());
  }
  // Discovery crossed hosts: each agent discovered components of the others
  // at their host's address.
  const auto& a = hosts.hosts();
  EXPECT_NE(read_file(logs[1]).find("discovered participant 'sim' at " + a[0].address), std::string::npos);
  EXPECT_NE(read_file(logs[0]).find("discovered participant 'wbo' at " + a[2].address), std::string::npos);
  // h3 against h2: some component of h2 (which one the log names first
  // depends on discovery order; the recorder, started first, was missing
  // from it in one CI run).
  EXPECT_TRUE(std::regex_search(read_file(logs[2]),
                                std::regex("discovered participant '[a-z_0-9]+' at " +
                                           std::regex_replace(a[1].address, std::regex("\\."), "\\.") + "\\b")))
      << "h3's agent saw no participant at h2's address " << a[1].address;
  hosts.remove();
  launcher::clean_stale_shm();
  const RunRecord three = read_run(out);

  // The same lock-step run.
  std::printf("one host: %zu terms, %zu commands, sim %llu steps, %.0f steps/s, state->command p50 %.0f us "
              "p99 %.0f us\n",
              one.terms.size(), one.torque.size(), static_cast<unsigned long long>(one.sim_cycles),
              one.steps_per_s, one.latency_p50_us, one.latency_p99_us);
  std::printf("three hosts: %zu terms, %zu commands, sim %llu steps, %.0f steps/s, state->command p50 %.0f us "
              "p99 %.0f us (agents up in %.2f s)\n",
              three.terms.size(), three.torque.size(), static_cast<unsigned long long>(three.sim_cycles),
              three.steps_per_s, three.latency_p50_us, three.latency_p99_us, up_s);
  EXPECT_TRUE(one.sim_finished);
  EXPECT_TRUE(three.sim_finished);
  EXPECT_EQ(one.sim_cycles, kSteps);
  EXPECT_EQ(three.sim_cycles, one.sim_cycles);
  ASSERT_GT(one.final_report.samples(), kSteps - 50);
  EXPECT_EQ(three.final_report.samples(), one.final_report.samples());
  EXPECT_EQ(three.final_report.cycle(), one.final_report.cycle());
  for (std::size_t j = 0; j < 4; ++j) {
    EXPECT_EQ(three.final_report.rms_error()[j], one.final_report.rms_error()[j]) << "joint " << j;
    EXPECT_EQ(three.final_report.max_abs_error()[j], one.final_report.max_abs_error()[j]) << "joint " << j;
  }
  std::printf("final tracking rms (deg): %.4f %.4f %.4f %.4f over %llu cycles\n",
              one.final_report.rms_error()[0] * 180 / M_PI, one.final_report.rms_error()[1] * 180 / M_PI,
              one.final_report.rms_error()[2] * 180 / M_PI, one.final_report.rms_error()[3] * 180 / M_PI,
              static_cast<unsigned long long>(one.final_report.samples()));

  // Cycle for cycle: the optimizer's terms (it waits for the recorder, so
  // all of them) and the torque command the sim received.
  std::size_t common = 0, with_cm = 0;
  for (const auto& [c, t] : one.terms) {
    auto it = three.terms.find(c);
    if (it == three.terms.end()) continue;
    ++common;
    with_cm += t.expert_mask() != 0 ? 1 : 0;
    for (std::size_t j = 0; j < 4; ++j) {
      ASSERT_EQ(it->second.u()[j], t.u()[j]) << "cycle " << c << " joint " << j;
      ASSERT_EQ(it->second.tau_cm()[j], t.tau_cm()[j]) << "cycle " << c << " joint " << j;
    }
  }
  std::printf("recorded cycles: one host from %llu, three hosts from %llu; %zu in common\n",
              static_cast<unsigned long long>(one.terms.empty() ? 0 : one.terms.begin()->first),
              static_cast<unsigned long long>(three.terms.empty() ? 0 : three.terms.begin()->first),
              common);
  EXPECT_GE(common, kSteps - 20) << "a recorder may miss a writer's first cycles, no more";
  EXPECT_GT(with_cm, 100u) << "the bottle is touched and the contact expert contributes";
  std::size_t common_cmd = 0;
  for (const auto& [c, t] : one.torque) {
    auto it = three.torque.find(c);
    if (it == three.torque.end()) continue;
    ++common_cmd;
    for (std::size_t j = 0; j < 4; ++j) ASSERT_EQ(it->second.torque()[j], t.torque()[j]) << "cycle " << c;
  }
  EXPECT_GE(common_cmd, kSteps - 50);
  std::size_t common_state = 0;
  for (const auto& [c, s] : one.state) {
    auto it = three.state.find(c);
    if (it == three.state.end()) continue;
    ++common_state;
    for (std::size_t j = 0; j < 4; ++j) ASSERT_EQ(it->second.position()[j], s.position()[j]) << "cycle " << c;
  }
  EXPECT_GE(common_state, kSteps - 20);
  EXPECT_GT(three.steps_per_s, 0.0);
}

}  // namespace
