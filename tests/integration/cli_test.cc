// The observing commands of `skinwbc` (docs/CLI.md, "Observe") against a
// real graph: the shipped arm graph (deploy/arm_pd.xml: sim, trajectory,
// PD optimizer in lock-step), shortened and on this test's domain. `skinwbc
// record`, `echo` and `hz` are started as subprocesses before the sim runs
// (it waits for their joint_state readers too, so they see cycle 0 on);
// `topics` lists the graph meanwhile. Then the recording is replayed into a
// fresh domain with `--speed 0` while a second `record` records it, and the
// two recordings must be the same sample for sample, byte for byte. Each
// subcommand's --help exits 0, and bad arguments exit non-zero with a
// message that says what is wrong. The deploy verbs (`up`, `status`,
// `swap`, `stop`, `start`, `down`) run end to end on the ID-model arm graph,
// and `down` must leave no process and no shared-memory file behind.
#include <gtest/gtest.h>

#include <algorithm>

#include <signal.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <regex>
#include <sstream>
#include <thread>

#include "components/launcher/process_group.h"
#include "components/recorder/recording.h"
#include "tests/integration/harness.h"
#include "tests/support/scoped_env.h"

using namespace skinwbc;
using runtime::LifecycleState;

#ifndef SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS
#error "SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS must be defined by the build"
#endif

namespace {

constexpr int kDomain = 120;        // the graph
constexpr int kReplayDomain = 121;  // the replay and its recorder
constexpr int kEmptyDomain = 122;   // nothing runs there
constexpr int kExclusiveDomain = 123;  // a replay with EXCLUSIVE ownership
constexpr int kDeployDomain = 124;     // up, status, swap, stop, start, down
constexpr int kDurationS = 3;       // sim time
constexpr long kHzCount = 2000;     // of the 3001 joint_state samples

std::string skinwbc_bin() { return test::bin_dir() + "/skinwbc"; }

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The shipped arm graph on `domain`, `duration` s of sim time, the sim
// waiting for `readers` joint_state readers before cycle 0.
std::string arm_graph(int domain, int duration, int readers) {
  std::string xml = read_text(std::string(SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS) + "/arm_pd.xml");
  auto replace = [&](const std::string& from, const std::string& to) {
    const auto at = xml.find(from);
    EXPECT_NE(at, std::string::npos) << "deploy/arm_pd.xml no longer has " << from;
    if (at != std::string::npos) xml.replace(at, from.size(), to);
  };
  replace("domain=\"17\"", "domain=\"" + std::to_string(domain) + "\"");
  replace("<param name=\"duration\" value=\"10\"/>", "<param name=\"duration\" value=\"" + std::to_string(duration) + "\"/>");
  replace("<param name=\"expect_readers\" value=\"2\"/>",
          "<param name=\"expect_readers\" value=\"" + std::to_string(readers) + "\"/>");
  return xml;
}

// `skinwbc ARGS...` as a child process whose output goes to a file.
class Cli {
 public:
  explicit Cli(const std::string& dir) : dir_(dir) {}
  void start(const std::string& name, std::vector<std::string> args) {
    launcher::ProcessSpec s;
    s.name = name;
    s.executable = skinwbc_bin();
    s.args = std::move(args);
    s.output_file = dir_ + "/" + name + ".out";
    procs_.start(s);
  }
  void signal(const std::string& name, int sig) { procs_.signal(name, sig); }
  // Wait for `name` to exit; its exit code (or -1 on timeout, 128+signal).
  int wait(const std::string& name, std::chrono::seconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      for (const auto& e : procs_.reap()) exits_[e.name] = e;
      auto it = exits_.find(name);
      if (it != exits_.end()) return it->second.signal ? 128 + it->second.signal : it->second.exit_code;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return -1;
  }
  std::string output(const std::string& name) const { return read_text(dir_ + "/" + name + ".out"); }

 private:
  std::string dir_;
  launcher::ProcessGroup procs_;  // kills what is left at the end
  std::map<std::string, launcher::ProcessExit> exits_;
};

// Wait until `text` appears in `name`'s output.
bool wait_output(const Cli& cli, const std::string& name, const std::string& text, std::chrono::seconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    if (cli.output(name).find(text) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

std::vector<std::uint64_t> echoed_cycles(const std::string& out) {
  std::vector<std::uint64_t> v;
  const std::regex re("\n  cycle: ([0-9]+)\n");
  for (auto it = std::sregex_iterator(out.begin(), out.end(), re); it != std::sregex_iterator(); ++it) {
    v.push_back(std::stoull((*it)[1].str()));
  }
  return v;
}

// Two recordings of `topic` hold the same samples, byte for byte.
void expect_same_recording(const std::string& a_dir, const std::string& b_dir, const std::string& topic) {
  SCOPED_TRACE(topic);
  recording::RecordingReader a(recording::topic_file(a_dir, topic));
  recording::RecordingReader b(recording::topic_file(b_dir, topic));
  ASSERT_EQ(a.layout().name, b.layout().name);
  EXPECT_TRUE(a.complete());
  EXPECT_TRUE(b.complete());
  ASSERT_EQ(a.count(), b.count()) << "the replay's recording has another number of samples";
  const std::size_t size = a.layout().size;
  std::vector<unsigned char> sa(size), sb(size);
  std::uint64_t differ = 0, first_differ = 0;
  for (std::uint64_t i = 0; i < a.count(); ++i) {
    ASSERT_TRUE(a.next_raw(sa.data()));
    ASSERT_TRUE(b.next_raw(sb.data()));
    if (std::memcmp(sa.data(), sb.data(), size) != 0 && differ++ == 0) first_differ = i;
  }
  EXPECT_EQ(differ, 0u) << "first differing sample #" << first_differ;
  std::printf("%s: %llu samples, identical after replay\n", topic.c_str(), static_cast<unsigned long long>(a.count()));
}

}  // namespace

TEST(Cli, ObserveRecordAndReplayTheArmGraph) {
  test::TempDir dir;
  const std::string graph = dir.write("arm.xml", arm_graph(kDomain, kDurationS, 5));  // + record, echo, hz
  const std::string run1 = dir.path() + "/run1", run2 = dir.path() + "/run2";
  const std::string domain = std::to_string(kDomain);
  Cli cli(dir.path());
  {
    test::GraphFixture fx(graph, kDomain);
    cli.start("record", {"record", run1, "--topics", "joint_state,torque_command", "--domain", domain, "--wait", "30"});
    // 200: until the loop starts the sim re-sends cycle 0 every 50 ms, and
    // echo prints what it gets, re-sends included.
    cli.start("echo", {"echo", "joint_state", "--count", "200", "--graph", graph, "--wait", "30"});
    cli.start("hz", {"hz", "joint_state", "--count", std::to_string(kHzCount), "--domain", domain, "--wait", "30"});

    // -- topics: the graph's topics with their types and participants ---------
    std::string out;
    ASSERT_EQ(test::run_capture(skinwbc_bin() + " topics --graph " + graph + " --wait 2", out), 0) << out;
    std::printf("%s", out.c_str());
    for (const auto& [topic, type] : std::vector<std::pair<std::string, std::string>>{
             {"joint_state", "JointState"}, {"torque_command", "TorqueCommand"}, {"reference", "ReferenceSample"},
             {"status", "ComponentStatus"}}) {
      EXPECT_TRUE(std::regex_search(out, std::regex("\n" + topic + " +" + type + " +[1-9]")))
          << topic << " of type " << type << " with a writer not listed:\n" << out;
    }
    EXPECT_TRUE(std::regex_search(out, std::regex("\njoint_state .*sim -> .*trajectory.*wbo")))
        << "joint_state's writer (sim) and readers (trajectory, wbo) not named:\n" << out;
    EXPECT_TRUE(std::regex_search(out, std::regex("\ntorque_command .*wbo -> .*sim")))
        << "torque_command's writer and reader not named:\n" << out;

    ASSERT_TRUE(fx.wait_state("sim", LifecycleState::kFinished, std::chrono::seconds(120)));
    // -- echo ------------------------------------------------------------------
    ASSERT_EQ(cli.wait("echo", std::chrono::seconds(30)), 0) << cli.output("echo");
    const std::string echo = cli.output("echo");
    std::printf("%s", echo.substr(0, 1500).c_str());
    EXPECT_NE(echo.find("topic joint_state: type JointState"), std::string::npos) << echo;
    const auto cycles = echoed_cycles(echo);
    ASSERT_EQ(cycles.size(), 200u) << echo;
    EXPECT_TRUE(std::is_sorted(cycles.begin(), cycles.end())) << "cycles in order (re-sends repeat one)";
    EXPECT_LT(cycles.front(), cycles.back()) << "the loop ran while echo printed";
    // cycle and sim_time come first, the arrays cut to n_joints = 4
    EXPECT_NE(echo.find("(JointState)\n  cycle: "), std::string::npos) << echo;
    EXPECT_TRUE(std::regex_search(echo, std::regex("  cycle: [0-9]+\n  sim_time: [-0-9.e]+\n  stamp_ns: ")));
    EXPECT_TRUE(std::regex_search(echo, std::regex("\n  position\\[4 of 40\\]:( [-0-9.e]+){4}\n"))) << echo;
    EXPECT_NE(echo.find("  n_joints: 4\n"), std::string::npos) << echo;

    // -- hz --------------------------------------------------------------------
    ASSERT_EQ(cli.wait("hz", std::chrono::seconds(30)), 0) << cli.output("hz");
    const std::string hz = cli.output("hz");
    std::printf("%s", hz.c_str());
    std::smatch m;
    ASSERT_TRUE(std::regex_search(
        hz, m,
        std::regex("total joint_state: rate ([0-9.]+) Hz over ([0-9]+) msgs in ([0-9.]+) s; interval mean ([0-9.]+) ms "
                   "min ([0-9.]+) ms max ([0-9.]+) ms std dev ([0-9.]+) ms; cycles ([0-9]+)\\.\\.([0-9]+), cycle gaps "
                   "([0-9]+), re-sent ([0-9]+)")))
        << hz;
    const double rate = std::stod(m[1]), span = std::stod(m[3]), mean_ms = std::stod(m[4]);
    const double min_ms = std::stod(m[5]), max_ms = std::stod(m[6]);
    const long n = std::stol(m[2]);
    const std::uint64_t first = std::stoull(m[8]), last = std::stoull(m[9]), gaps = std::stoull(m[10]),
                        resent = std::stoull(m[11]);
    EXPECT_EQ(n, kHzCount);
    EXPECT_GT(rate, 0.0);
    // The rate is the count over the span, the mean interval its inverse.
    EXPECT_NEAR(rate, (n - 1) / span, 1e-3 * rate + 0.1);
    EXPECT_NEAR(mean_ms, 1e3 / rate, 1e-3 * mean_ms + 1e-4);
    EXPECT_LE(min_ms, mean_ms);
    EXPECT_GE(max_ms, mean_ms);
    // Every message is a cycle that arrived, a re-send, or after a gap.
    EXPECT_EQ(last - first + 1 + resent, static_cast<std::uint64_t>(n) + gaps);

    // -- record: stop it once the last cycle is in ------------------------------
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    cli.signal("record", SIGINT);
    ASSERT_EQ(cli.wait("record", std::chrono::seconds(20)), 0) << cli.output("record");
    std::printf("%s", cli.output("record").c_str());
  }
  const recording::RunManifest m1 = recording::read_manifest(run1);
  ASSERT_NE(m1.topic("joint_state"), nullptr);
  ASSERT_NE(m1.topic("torque_command"), nullptr);
  const std::uint64_t last_cycle = kDurationS * 1000;
  EXPECT_EQ(m1.topic("joint_state")->type, "JointState");
  // The sim waited for the recorder's reader: from cycle 0 to the last.
  EXPECT_EQ(m1.topic("joint_state")->first_cycle, 0u);
  EXPECT_EQ(m1.topic("joint_state")->last_cycle, last_cycle);
  EXPECT_EQ(m1.topic("joint_state")->samples + m1.topic("joint_state")->gaps, last_cycle + 1);
  EXPECT_GT(m1.topic("torque_command")->samples, last_cycle * 9 / 10);

  // -- replay into an empty domain while a second record records it ------------
  cli.start("record2", {"record", run2, "--topics", "joint_state,torque_command", "--domain",
                        std::to_string(kReplayDomain), "--wait", "60"});
  std::string out;
  const int replay_rc = test::run_capture(skinwbc_bin() + " replay " + run1 + " --speed 0 --domain " +
                                              std::to_string(kReplayDomain) + " --wait 60",
                                          out);
  std::printf("%s", out.c_str());
  EXPECT_EQ(replay_rc, 0) << out;
  ASSERT_TRUE(wait_output(cli, "record2", "recording 2 topic(s)", std::chrono::seconds(5))) << cli.output("record2");
  cli.signal("record2", SIGINT);
  ASSERT_EQ(cli.wait("record2", std::chrono::seconds(20)), 0) << cli.output("record2");
  std::printf("%s", cli.output("record2").c_str());
  expect_same_recording(run1, run2, "joint_state");
  expect_same_recording(run1, run2, "torque_command");

  // -- the recorded timing, scaled: twice as fast, nobody listening -----------
  ASSERT_EQ(test::run_capture(skinwbc_bin() + " replay " + run1 + " --speed 2 --topics joint_state --readers 0 --domain " +
                                  std::to_string(kEmptyDomain),
                              out),
            0)
      << out;
  std::printf("%s", out.c_str());
  std::smatch m;
  ASSERT_TRUE(std::regex_search(out, m, std::regex("replayed [0-9]+ sample\\(s\\) of 1 topic\\(s\\) in ([0-9.]+) s \\(recorded over ([0-9.]+) s, speed 2\\)")))
      << out;
  const double took = std::stod(m[1]), recorded = std::stod(m[2]);
  EXPECT_GT(recorded, 0.5);  // 3 s of sim time at the lock-step pace
  EXPECT_NEAR(took, recorded / 2, 0.05 * recorded + 0.05);

  // -- a slot's output (EXCLUSIVE ownership): echo follows the writer's QoS ----
  // A SHARED reader would not match this writer, and would print nothing.
  cli.start("echo_exclusive", {"echo", "joint_state", "--count", "3", "--domain", std::to_string(kExclusiveDomain),
                               "--wait", "60"});
  ASSERT_EQ(test::run_capture(skinwbc_bin() + " replay " + run1 + " --speed 0 --topics joint_state --exclusive " +
                                  "joint_state --domain " + std::to_string(kExclusiveDomain) + " --wait 60",
                              out),
            0)
      << out;
  EXPECT_NE(out.find("QoS skinwbc_control_exclusive, 1 reader(s) matched"), std::string::npos) << out;
  ASSERT_EQ(cli.wait("echo_exclusive", std::chrono::seconds(20)), 0) << cli.output("echo_exclusive");
  const std::string echo_x = cli.output("echo_exclusive");
  EXPECT_NE(echo_x.find("reader QoS skinwbc_control_exclusive (writer of 'skinwbc replay' has EXCLUSIVE ownership)"),
            std::string::npos)
      << echo_x;
  EXPECT_EQ(echoed_cycles(echo_x), (std::vector<std::uint64_t>{0, 1, 2})) << echo_x;
  launcher::clean_stale_shm();
}

// One status table row, as `skinwbc status` prints it: state, swap role
// and cycle of `component`; state "" if it has no row.
struct Row {
  std::string state, role;
  std::uint64_t cycle = 0;
};
Row row_of(const std::string& table, const std::string& component) {
  std::istringstream in(table);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream f(line);
    std::string name, pid;
    Row r;
    if (!(f >> name) || name != component) continue;
    if (!(f >> pid >> r.state)) return {};
    if (pid == "-") return r;  // ended: the state column says how
    f >> r.role >> r.cycle;
    return r;
  }
  return {};
}

// The Fast DDS files in /dev/shm now.
std::set<std::string> fastdds_shm_files() {
  std::set<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator("/dev/shm")) {
    const std::string n = e.path().filename().string();
    if (launcher::is_fastdds_shm_name(n)) out.insert(n);
  }
  return out;
}

// Live processes whose command line names this DDS domain.
std::vector<std::string> processes_on_domain(int domain) {
  std::vector<std::string> out;
  const std::string needle = std::string("--domain") + '\0' + std::to_string(domain) + '\0';
  for (const auto& e : std::filesystem::directory_iterator("/proc")) {
    const std::string pid = e.path().filename().string();
    if (pid.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream in(e.path() / "cmdline");
    std::string cmd((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (cmd.find(needle) != std::string::npos) out.push_back(pid + " " + cmd.substr(0, cmd.find('\0')));
  }
  return out;
}

// The deploy verbs end to end, as a user types them (docs/CLI.md, "Deploy"):
// `up` brings the ID-model arm graph up in the background and prints every
// component active; `status` shows the loop advancing; `swap` replaces the
// ID model live (the replacement live, the incumbent gone); `stop` and
// `start` take the trajectory out and back; `down` stops everything. After
// `down` no process of the domain is left, the supervisor is gone, and no
// shared-memory file the graph made is left in /dev/shm. The graph runs on
// the opt-in shared-memory transport (`--transport shm`; UDP is the
// default), so that there are such files for `down` to clean, and so that
// the shared-memory path runs end to end in the suite.
TEST(Cli, UpStatusSwapStopStartDown) {
  test::TempDir dir;
  const test::ScopedEnv run_dir("SKINWBC_RUN_DIR", dir.path() + "/run");
  std::string xml = read_text(std::string(SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS) + "/arm_pd_id.xml");
  for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
           {"domain=\"20\"", "domain=\"" + std::to_string(kDeployDomain) + "\""},
           {"<param name=\"duration\" value=\"10\"/>", "<param name=\"duration\" value=\"3600\"/>"}}) {
    const auto at = xml.find(from);
    ASSERT_NE(at, std::string::npos) << "deploy/arm_pd_id.xml no longer has " << from;
    xml.replace(at, from.size(), to);
  }
  const std::string graph = dir.write("arm_pd_id.xml", xml);
  const std::string domain = " --domain " + std::to_string(kDeployDomain);
  const std::set<std::string> shm_before = fastdds_shm_files();
  ASSERT_TRUE(processes_on_domain(kDeployDomain).empty()) << "something already runs on the test's domain";
  const std::vector<std::string> all = {"sim", "trajectory", "wbo", "id_model"};
  std::string out;
  // Whatever fails below, the graph goes down.
  struct Down {
    std::string cmd;
    bool done = false;
    ~Down() {
      std::string o;
      if (!done) test::run_capture(cmd, o);
    }
  } down{skinwbc_bin() + " down" + domain};

  ASSERT_EQ(test::run_capture(skinwbc_bin() + " up --transport shm " + graph, out), 0) << out;
  EXPECT_NE(out.find("graph 'arm_pd_id' up"), std::string::npos) << out;
  for (const auto& c : all) EXPECT_EQ(row_of(out, c).state, "active") << c << " after up:\n" << out;
  int made = 0;
  for (const auto& f : fastdds_shm_files()) made += shm_before.count(f) == 0 ? 1 : 0;
  EXPECT_GT(made, 0) << "`up --transport shm` made no Fast DDS file in /dev/shm";
  std::string pid_line;
  std::ifstream(dir.path() + "/run/domain-" + std::to_string(kDeployDomain) + "/supervisor.pid") >> pid_line;
  const pid_t supervisor = static_cast<pid_t>(std::atol(pid_line.c_str()));
  ASSERT_GT(supervisor, 0) << "no supervisor.pid in the run folder";

  ASSERT_EQ(test::run_capture(skinwbc_bin() + " status" + domain, out), 0) << out;
  const std::uint64_t cycle0 = row_of(out, "sim").cycle;
  for (const auto& c : all) EXPECT_EQ(row_of(out, c).state, "active") << c << ":\n" << out;

  ASSERT_EQ(test::run_capture(skinwbc_bin() + " swap id_model --set mass_scale=1.0" + domain, out), 0) << out;
  ASSERT_EQ(test::run_capture(skinwbc_bin() + " status" + domain, out), 0) << out;
  EXPECT_EQ(row_of(out, "id_model~1").state, "active") << out;
  EXPECT_EQ(row_of(out, "id_model~1").role, "live") << out;
  EXPECT_NE(row_of(out, "id_model").state, "active") << "the incumbent still runs after the swap:\n" << out;

  ASSERT_EQ(test::run_capture(skinwbc_bin() + " stop trajectory" + domain, out), 0) << out;
  ASSERT_EQ(test::run_capture(skinwbc_bin() + " status" + domain, out), 0) << out;
  EXPECT_NE(row_of(out, "trajectory").state, "active") << out;
  ASSERT_EQ(test::run_capture(skinwbc_bin() + " start trajectory" + domain, out), 0) << out;
  ASSERT_EQ(test::run_capture(skinwbc_bin() + " status" + domain, out), 0) << out;
  EXPECT_EQ(row_of(out, "trajectory").state, "active") << out;
  const std::uint64_t cycle1 = row_of(out, "sim").cycle;
  EXPECT_GT(cycle1, cycle0) << "the loop did not advance through the swap, stop and start:\n" << out;
  EXPECT_EQ(row_of(out, "sim").state, "active") << out;

  ASSERT_EQ(test::run_capture(skinwbc_bin() + " down" + domain, out), 0) << out;
  down.done = true;
  EXPECT_FALSE(launcher::process_running(supervisor)) << "the supervisor (pid " << supervisor << ") outlived `down`";
  const auto left = processes_on_domain(kDeployDomain);
  EXPECT_TRUE(left.empty()) << "left running after `down`: " << left.front();
  std::string new_files;
  for (const auto& f : fastdds_shm_files()) {
    if (shm_before.count(f) == 0) new_files += " " + f;
  }
  EXPECT_TRUE(new_files.empty()) << "left in /dev/shm after `down`:" << new_files;
  std::printf("up, status, swap, stop, start, down: the sim ran cycles %llu..%llu in between\n",
              static_cast<unsigned long long>(cycle0), static_cast<unsigned long long>(cycle1));
}

TEST(Cli, HelpAndBadArguments) {
  std::string out;
  for (const char* cmd : {"topics", "echo", "hz", "record", "replay"}) {
    SCOPED_TRACE(cmd);
    EXPECT_EQ(test::run_capture(skinwbc_bin() + " " + cmd + " --help", out), 0) << out;
    EXPECT_NE(out.find("Examples:"), std::string::npos) << out;
    EXPECT_NE(out.find(std::string("skinwbc ") + cmd), std::string::npos) << out;
  }
  // No domain anywhere.
  EXPECT_EQ(test::run_capture("env -u SKINWBC_DOMAIN " + skinwbc_bin() + " topics", out), 2) << out;
  EXPECT_NE(out.find("no DDS domain: give --domain N, or --graph FILE"), std::string::npos) << out;
  EXPECT_EQ(test::run_capture("SKINWBC_DOMAIN=banana " + skinwbc_bin() + " topics", out), 2) << out;
  EXPECT_NE(out.find("SKINWBC_DOMAIN: expected a DDS domain id 0..232, got 'banana'"), std::string::npos) << out;
  // A topic nobody writes, after --wait.
  const std::string empty = std::to_string(kEmptyDomain);
  EXPECT_EQ(test::run_capture(skinwbc_bin() + " echo no_such_topic --wait 0.5 --domain " + empty, out), 2) << out;
  EXPECT_NE(out.find("no writer of topic 'no_such_topic' seen on domain " + empty + " within 0.5 s (--wait)"),
            std::string::npos)
      << out;
  EXPECT_EQ(test::run_capture(skinwbc_bin() + " hz no_such_topic --wait 0.5 --domain " + empty, out), 2) << out;
  EXPECT_NE(out.find("no writer of topic 'no_such_topic'"), std::string::npos) << out;
  EXPECT_EQ(test::run_capture(skinwbc_bin() + " topics --wait 0.5 --domain " + empty, out), 1) << out;
  EXPECT_NE(out.find("no topic seen on domain " + empty), std::string::npos) << out;
  // record: a missing --topics, a topic that cannot name a file, an unknown type.
  test::TempDir dir;
  EXPECT_NE(test::run_capture(skinwbc_bin() + " record " + dir.path() + "/r --domain " + empty, out), 0) << out;
  EXPECT_NE(out.find("--topics is required"), std::string::npos) << out;
  EXPECT_EQ(test::run_capture(skinwbc_bin() + " record " + dir.path() + "/r --topics ../x --domain " + empty, out), 2);
  EXPECT_NE(out.find("'../x': expected topic names of letters"), std::string::npos) << out;
  EXPECT_EQ(test::run_capture(skinwbc_bin() + " record " + dir.path() + "/r --topics js:Banana --domain " + empty, out),
            2);
  EXPECT_NE(out.find("unknown type 'Banana' (known: JointState"), std::string::npos) << out;
  // replay: a directory without a recording, a topic it does not hold.
  EXPECT_NE(test::run_capture(skinwbc_bin() + " replay " + dir.path() + " --domain " + empty, out), 0) << out;
  EXPECT_NE(out.find("run.txt"), std::string::npos) << out;
  {
    recording::RunManifest m;
    m.graph = "test";
    recording::TopicSummary t;
    t.topic = "joint_state";
    t.type = "JointState";
    t.file = "joint_state.skrec";
    m.topics.push_back(t);
    recording::write_manifest(dir.path(), m);
    recording::RecordingWriter(recording::topic_file(dir.path(), "joint_state"),
                               recording::layout_of<msg::JointState>(), "joint_state")
        .close();
  }
  EXPECT_EQ(test::run_capture(skinwbc_bin() + " replay " + dir.path() + " --topics status --domain " + empty, out), 2);
  EXPECT_NE(out.find("'status' is not in the recording " + dir.path() + " (it has: joint_state)"), std::string::npos)
      << out;
  // Bad numbers are refused by the parser.
  // The parser's refusal names the option (a later check would give another message).
  EXPECT_NE(test::run_capture(skinwbc_bin() + " hz joint_state --window -1 --domain " + empty, out), 0) << out;
  EXPECT_NE(out.find("--window"), std::string::npos) << out;
  EXPECT_NE(test::run_capture(skinwbc_bin() + " echo joint_state --domain 999", out), 0) << out;
  EXPECT_NE(out.find("--domain"), std::string::npos) << out;
}
