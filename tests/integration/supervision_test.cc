// Supervision end to end (issue 5, item 4): kill -9 of a component
// mid-run, on real processes and real DDS, with the launcher's restart
// policy and the consumers' degraded modes (runtime/peer_health.h). The
// test plays the supervisor's part of publishing the runner's events on
// "graph_events". Each test its own DDS domain (110-119).
//
//   HumanoidSurvivesEachKill   the humanoid stand graph in lock-step,
//                              restart="always" on every non-sim component;
//                              trajectory, humanoid_id, balance and wbo
//                              killed one after the other: each is noticed
//                              (kDied), its consumer degrades, it restarts
//                              and its new instance serves; the sim reaches
//                              its duration and the pelvis stays up
//   ArmSurvivesEachKill        the Calandra arm graph with two GP experts on
//                              one tau_cm topic, restart="on-failure" on
//                              every non-sim component; each of the eight
//                              killed in turn: the optimizer holds the
//                              reference, runs PD, or PD+ID (without one
//                              expert's term, or both) until it is back;
//                              the optimizer's own kill freezes the
//                              lock-step sim without tripping its watchdog
//   PeerHealthIsTransitive     the liveness rules on a graph spec, no DDS
//   PeerHealthTellsApartTheWritersOfOneTopic
//                              the same per expert_id on a shared topic
//
// The times printed (kill -> kDied, -> restarted instance active, degraded
// cycles) are the figures of docs/SUPERVISION.md.
#include <gtest/gtest.h>

#include <signal.h>
#include <tinyxml2.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "components/gp/gp_model_file.h"
#include "components/gp/gp_regression.h"
#include "components/launcher/events.h"
#include "components/launcher/graph_edit.h"
#include "components/launcher/graph_runner.h"
#include "components/runtime/peer_health.h"
#include "components/runtime/types.h"
#include "tests/integration/harness.h"
#include "tests/support/scoped_env.h"

#ifndef SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS
#error "SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS must be defined by the build"
#endif

namespace skinwbc {
namespace {

using launcher::Event;
using launcher::EventKind;
using runtime::LifecycleState;

// The kill tests run on the shipped default transport, UDP on 127.0.0.1
// (deploy/fastdds_profile.xml), whatever SKINWBC_DDS_TRANSPORT the caller
// set (the components inherit it): they prove that the default survives
// kills. Over the opt-in shared memory a SIGKILLed process can leave a
// port's mutex locked, and its peers' writes then block 1 s each
// (docs/SUPERVISION.md).
test::ScopedEnv default_transport() { return {"SKINWBC_DDS_TRANSPORT", std::nullopt}; }
using Clock = std::chrono::steady_clock;

const std::string kDeploy = SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS;

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

tinyxml2::XMLElement* component(tinyxml2::XMLElement* graph, const char* name) {
  auto* c = launcher::find_component(graph, name);
  if (c == nullptr) ADD_FAILURE() << "no component " << name;
  return c;
}

// A GraphRunner whose events go out on "graph_events" as the supervisor's
// do, so the consumers' PeerHealth hears of deaths and restarts.
class Supervised {
 public:
  Supervised(const std::string& graph, int domain, const std::string& log_dir) {
    launcher::RunnerOptions o;
    o.graph_path = graph;
    o.domain = domain;
    // SKINWBC_TEST_LOG_DIR keeps the components' logs past the test.
    const char* keep = std::getenv("SKINWBC_TEST_LOG_DIR");
    o.log_dir = keep != nullptr ? keep : log_dir;
    o.on_event = [this](const Event& e) {
      if (!events_out_) return;
      launcher::to_message(e, ++serial_, msg_);
      events_out_->write(msg_);
    };
    runner_ = std::make_unique<launcher::GraphRunner>(o);
    events_out_ = std::make_unique<runtime::Writer<msg::GraphEvent>>(runner_->participant(), "graph_events",
                                                                    runtime::qos::kEvents);
  }
  ~Supervised() {
    runner_->stop();
    events_out_.reset();
  }
  launcher::GraphRunner& runner() { return *runner_; }

  const Event* find(EventKind kind, const std::string& who, std::size_t from = 0,
                    pid_t pid = 0) const {
    const auto& ev = runner_->events();
    for (std::size_t i = from; i < ev.size(); ++i) {
      if (ev[i].kind == kind && ev[i].component == who && (pid == 0 || ev[i].pid == pid)) return &ev[i];
    }
    return nullptr;
  }

 private:
  std::unique_ptr<launcher::GraphRunner> runner_;
  std::unique_ptr<runtime::Writer<msg::GraphEvent>> events_out_;
  msg::GraphEvent msg_{};
  std::uint32_t serial_ = 0;
};

struct KillResult {
  std::string who;
  double sim_time = 0.0;       // when killed
  double to_died_ms = -1;      // kill -> kDied logged
  double to_restarted_ms = -1;  // kill -> kRestarted (spawned again)
  double to_active_ms = -1;    // kill -> the new instance reported active
  double to_serving_ms = -1;   // kill -> the new instance's cycles advanced
  std::uint64_t degraded = 0;  // the consumer's degraded cycles, kill to next kill
  double min_z = 0.0;          // lowest pelvis, kill to next kill (humanoid)
  bool ok = false;
};

void print(const std::vector<KillResult>& rs) {
  std::printf("%-12s %8s %10s %13s %10s %11s %9s %9s\n", "killed", "t sim s", "->died ms", "->restarted ms",
              "->active ms", "->serving ms", "degraded", "min z m");
  for (const auto& r : rs) {
    std::printf("%-12s %8.3f %10.1f %13.1f %10.1f %11.1f %9llu %9.4f\n", r.who.c_str(), r.sim_time, r.to_died_ms,
                r.to_restarted_ms, r.to_active_ms, r.to_serving_ms, static_cast<unsigned long long>(r.degraded),
                r.min_z);
  }
  std::fflush(stdout);
}

// A slot's restarted instance writes at its strength + its instance number
// (runtime/node.h), above its dead predecessor: Fast DDS 2.9.1 kept a dead
// writer of equal strength the owner for 1-2 s, once for good. The arm
// test still drops its slots, to show the same kills without ownership.
void drop_slot(tinyxml2::XMLElement* c) {
  c->DeleteAttribute("slot");
  c->DeleteAttribute("strength");
}

// Kill `who` with SIGKILL and wait until its restarted instance serves
// (active, cycles advancing by `serve_cycles`); `drain` runs meanwhile.
KillResult kill_and_recover(Supervised& s, const std::string& who, const std::function<void()>& drain,
                            std::uint64_t serve_cycles) {
  auto& r = s.runner();
  KillResult k;
  k.who = who;
  if (const auto* st = r.status("sim")) k.sim_time = st->sim_time();
  const pid_t old_pid = r.pid(who);
  const std::size_t from = r.events().size();
  const auto t_kill = Clock::now();
  EXPECT_EQ(::kill(old_pid, SIGKILL), 0) << who;
  std::uint64_t first_cycle = 0;
  bool have_first = false;
  std::string why;
  k.ok = r.wait_until(
      [&](const launcher::StatusMap& st) {
        drain();
        const pid_t now_pid = r.pid(who);
        if (now_pid == old_pid || s.find(EventKind::kActive, who, from, now_pid) == nullptr) return false;
        auto it = st.find(who);
        if (it == st.end() || it->second.pid() != now_pid) return false;
        if (!have_first) {
          first_cycle = it->second.cycle();
          have_first = true;
        }
        if (it->second.cycle() < first_cycle + serve_cycles) return false;
        k.to_serving_ms = ms_between(t_kill, Clock::now());
        return true;
      },
      std::chrono::seconds(90), &why);
  EXPECT_TRUE(k.ok) << who << ": " << why;
  if (const auto* e = s.find(EventKind::kDied, who, from, old_pid)) {
    k.to_died_ms = ms_between(t_kill, e->steady);
    EXPECT_EQ(e->detail, -SIGKILL) << "kDied's detail is -signal";
  }
  if (const auto* e = s.find(EventKind::kRestarted, who, from)) {
    k.to_restarted_ms = ms_between(t_kill, e->steady);
    EXPECT_EQ(e->pid, r.pid(who));
  }
  if (const auto* e = s.find(EventKind::kActive, who, from, r.pid(who))) k.to_active_ms = ms_between(t_kill, e->steady);
  return k;
}

// --------------------------------------------------------------------------
// The humanoid

constexpr double kHumanoidDt = 0.002;

std::string humanoid_graph(double duration) {
  tinyxml2::XMLDocument doc;
  EXPECT_EQ(doc.LoadFile((kDeploy + "/humanoid_stand.xml").c_str()), tinyxml2::XML_SUCCESS);
  auto* g = doc.FirstChildElement("graph");
  auto* sim = component(g, "sim");
  launcher::set_param(sim, "duration", std::to_string(duration));
  launcher::set_param(sim, "expect_truth_readers", "1");
  // In lock-step the sim is frozen while it waits: waiting costs nothing
  // physical, so it waits longer than a restarted optimizer takes to join
  // (measured below, ~1-2 s on this loaded machine) before damping.
  launcher::set_param(sim, "lockstep_wait_timeout", "10");
  launcher::anchor_relative_paths(g, kDeploy);
  auto* wbo = component(g, "wbo");
  launcher::set_param(wbo, "expect_forces_readers", "1");
  for (const char* name : {"trajectory", "humanoid_id", "balance", "wbo"}) {
    component(g, name)->SetAttribute("restart", "always");
  }
  // "No ID model -> a standby": a second ID model in the slot, weaker, that
  // computes and writes every cycle. Readers take only the strongest live
  // writer's samples (exclusive ownership); when the primary dies, its
  // deadline passes and the standby's samples come through, so the
  // optimizer never runs without dynamics. The primary's restarted
  // instance (strength 11) takes the slot back.
  auto* id = component(g, "humanoid_id");
  id->SetAttribute("slot", "humanoid_id");
  id->SetAttribute("strength", 10);
  auto* standby = id->DeepClone(&doc)->ToElement();
  standby->SetAttribute("name", "humanoid_id_standby");
  standby->SetAttribute("strength", 5);
  g->InsertAfterChild(id, standby);
  tinyxml2::XMLPrinter pr;
  doc.Print(&pr);
  return pr.CStr();
}

TEST(Supervision, HumanoidSurvivesEachKill) {
  const test::ScopedEnv transport = default_transport();
  test::TempDir dir;
  // Kills after the IV-B estimates (2.8 s), one at a time: each at least
  // 1 s of sim time after the previous one's new instance served (what is
  // tested is each recovery, not a pile-up of them), the last one's
  // successor with 3.5 s to show it stands (the restarted optimizer runs
  // the posture PD and the 2 s blend again).
  const std::vector<std::pair<std::string, double>> plan = {
      {"trajectory", 3.2}, {"humanoid_id", 4.4}, {"balance", 5.6}, {"wbo", 6.8}};
  const double spacing = 1.0, after_last = 3.5, duration = 16.0;
  Supervised s(dir.write("humanoid.xml", humanoid_graph(duration)), 110, dir.path());
  auto& r = s.runner();
  runtime::Reader<msg::HumanoidTruth> truth(r.participant(), "humanoid_truth", runtime::qos::kControl);
  runtime::Reader<msg::ContactForces> forces(r.participant(), "contact_forces", runtime::qos::kControl);
  r.start();
  r.wait_active(std::chrono::seconds(90));

  msg::HumanoidTruth t{};
  msg::ContactForces cf{};
  double z0 = -1, min_z = 1e9, window_min_z = 1e9;
  std::uint64_t truth_samples = 0, off_ground = 0, degraded = 0;
  bool damped = false;
  auto drain = [&] {
    while (truth.take(t)) {
      if (z0 < 0) z0 = t.base_position()[2];
      min_z = std::min(min_z, t.base_position()[2]);
      window_min_z = std::min(window_min_z, t.base_position()[2]);
      if (t.sim_time() > 0.1 && t.contact_mask() != 3u) ++off_ground;
      ++truth_samples;
    }
    while (forces.take(cf)) {
      if ((cf.flags() & runtime::kCycleDegraded) != 0) ++degraded;
    }
    if (const auto* st = r.status("sim")) damped = damped || (st->flags() & runtime::status_flags::kDamping) != 0;
  };
  std::vector<KillResult> results;
  std::string why;
  double earliest = 0.0;
  for (const auto& [who, planned] : plan) {
    const double at = std::max(planned, earliest);
    ASSERT_LT(at + after_last, duration) << "the run is too short for the kills";
    const auto cycle = static_cast<std::uint64_t>(std::llround(at / kHumanoidDt));
    ASSERT_TRUE(r.wait_until(
        [&](const launcher::StatusMap& st) {
          drain();
          auto it = st.find("sim");
          return it != st.end() && it->second.cycle() >= cycle;
        },
        std::chrono::seconds(120), &why))
        << why;
    if (!results.empty()) results.back().min_z = window_min_z;
    window_min_z = 1e9;
    const std::uint64_t before = degraded;
    // Serving: 0.1 s of cycles by the new instance.
    results.push_back(kill_and_recover(s, who, drain, 50));
    results.back().degraded = degraded - before;
    if (const auto* st = r.status("sim")) earliest = st->sim_time() + spacing;
  }
  EXPECT_TRUE(r.wait_until(
      [&](const launcher::StatusMap& st) {
        drain();
        auto it = st.find("sim");
        return it != st.end() && static_cast<LifecycleState>(it->second.state()) == LifecycleState::kFinished;
      },
      std::chrono::seconds(120), &why))
      << "the loop must run to the sim's duration: " << why;
  // Drain what is still in flight, then note the degraded cycles of the
  // last kill window (the wbo itself: none of its consumers degrade — the
  // sim waits for it, frozen, in lock-step).
  r.wait_until([&](const launcher::StatusMap&) { drain(); return false; }, std::chrono::milliseconds(300), &why);
  if (!results.empty()) results.back().min_z = window_min_z;
  print(results);
  std::printf("pelvis height: start %.4f m, lowest %.4f m; %llu of %llu truth cycles not on both feet; sim damped: %s\n",
              z0, min_z, static_cast<unsigned long long>(off_ground),
              static_cast<unsigned long long>(truth_samples), damped ? "yes" : "no");
  for (const auto& e : r.events()) {
    std::printf("  event %-16s %-12s pid %6d detail %4ld cycle %6llu  %s\n", launcher::to_string(e.kind),
                e.component.c_str(), static_cast<int>(e.pid), e.detail,
                static_cast<unsigned long long>(e.cycle), e.text.c_str());
  }
  for (const auto& k : results) {
    EXPECT_TRUE(k.ok) << k.who;
    EXPECT_GE(k.to_died_ms, 0.0) << k.who << ": no kDied";
    // poll() runs at least every 20 ms while waiting; a loaded machine
    // gets 10x that.
    EXPECT_LT(k.to_died_ms, 200.0) << k.who;
    EXPECT_GE(k.to_restarted_ms, k.to_died_ms) << k.who;
    EXPECT_GT(k.to_active_ms, 0.0) << k.who;
  }
  // Each producer's consumer (the optimizer) served cycles degraded: hold
  // the reference, hold the posture, the COP at the feet's centre.
  ASSERT_EQ(results.size(), 4u);
  // The ID model has its standby: the optimizer does not degrade at all.
  for (int i : {0, 2}) EXPECT_GT(results[static_cast<std::size_t>(i)].degraded, 0u) << results[static_cast<std::size_t>(i)].who;
  EXPECT_EQ(results[1].degraded, 0u) << "the standby ID model took over";
  EXPECT_EQ(results[3].degraded, 0u) << "a restarted optimizer serves normally";
  EXPECT_EQ(r.restarts("trajectory"), 1);
  EXPECT_EQ(r.restarts("wbo"), 1);
  EXPECT_TRUE(r.fatal_exits().empty());
  EXPECT_EQ(r.unexpected_exits().size(), 4u);
  // Standing, the pelvis bobs by millimetres (docs/YAMANE.md); a fall
  // takes it down by tens of centimetres. 5 cm is a crouch no stand makes.
  // The test's reader keeps 64 samples; a busy moment of its own may lose some.
  EXPECT_GT(truth_samples, static_cast<std::uint64_t>(0.8 * duration / kHumanoidDt));
  EXPECT_GT(min_z, z0 - 0.05) << "the humanoid sagged or fell";
  // A foot's contact may flicker for a few cycles under the hold (the
  // posture PD on stale holding torques); a fall loses it for good.
  EXPECT_LT(off_ground, 50u) << "a foot left the ground for more than 0.1 s";
  EXPECT_FALSE(damped) << "the sim's watchdog tripped: a restart took longer than lockstep_wait_timeout";
}

// --------------------------------------------------------------------------
// The arm, mixture of contacts

const char* const kArmKilled[] = {"trajectory", "skin_reader", "ft_reader", "gating",
                                  "expert0",    "expert1",     "id_model",  "wbo"};

gp::GpModel small_contact_model() {
  // A smooth, small correction on [q, F] (7 inputs, 4 joint torques): the
  // test is about who computes tau_CM, not how well.
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int n = 40;
  Eigen::MatrixXd X(n, 7), Y(n, 4);
  for (int i = 0; i < n; ++i) {
    for (int d = 0; d < 7; ++d) X(i, d) = u(rng);
    for (int p = 0; p < 4; ++p) Y(i, p) = 0.2 * std::sin(2 * X(i, p));
  }
  gp::TrainOptions opt;
  opt.restarts = 1;
  opt.max_iterations = 30;
  return gp::GpModel::train(X, Y, opt);
}

// The shipped arm graph with two contact experts on one tau_cm topic (both
// watching the skin, expert_id 0 and 1), every non-sim component restarted
// on failure.
std::string arm_graph(double duration, const std::string& model) {
  tinyxml2::XMLDocument doc;
  EXPECT_EQ(doc.LoadFile((kDeploy + "/arm_calandra.xml").c_str()), tinyxml2::XML_SUCCESS);
  auto* g = doc.FirstChildElement("graph");
  auto* sim = component(g, "sim");
  launcher::set_param(sim, "duration", std::to_string(duration));
  launcher::set_param(sim, "lockstep_wait_timeout", "10");
  launcher::set_param(sim, "expect_readers", "5");  // trajectory, wbo, id_model, two experts
  auto* e0 = component(g, "expert0");
  launcher::set_param(e0, "model", model);
  // Two writers of tau_cm, told apart by expert_id (the key).
  for (auto* o = e0->FirstChildElement("output"); o != nullptr; o = o->NextSiblingElement("output")) {
    if (std::string(o->Attribute("topic")) == "tau_cm") o->SetAttribute("shared", "true");
  }
  auto* e1 = e0->DeepClone(&doc)->ToElement();
  e1->SetAttribute("name", "expert1");
  e1->SetAttribute("slot", "expert1");
  launcher::set_param(e1, "expert_id", "1");
  g->InsertAfterChild(e0, e1);
  auto* gating = component(g, "gating");
  launcher::set_param(gating, "n_experts", "2");
  launcher::set_param(gating, "expert_region", "0 0");
  launcher::set_param(gating, "on_threshold", "1.0 1.0");
  launcher::set_param(gating, "off_threshold", "0.5 0.5");
  launcher::set_param(gating, "expect_readers", "2");
  launcher::set_param(component(g, "ft_reader"), "expect_readers", "3");  // gating, two experts
  auto* wbo = component(g, "wbo");
  launcher::set_param(wbo, "expect_terms_readers", "1");
  launcher::set_param(wbo, "n_experts", "2");
  for (const char* name : kArmKilled) {
    component(g, name)->SetAttribute("restart", "on-failure");
    drop_slot(component(g, name));
  }
  tinyxml2::XMLPrinter pr;
  doc.Print(&pr);
  return pr.CStr();
}

// Each non-sim component of the mixture-of-contacts graph killed in turn,
// in lock-step: the optimizer degrades while a producer it depends on is
// dead (no reference: the last one held; no tau_ID: PD; no tau_CM from an
// expert, or from both through the gating or a sensor reader: PD+ID),
// the restarted instance rejoins, and the loop runs to its end. Killing the
// optimizer itself freezes the lock-step sim until it is back (nothing
// degrades; the sim's watchdog must not trip). The second expert's kill is
// the case of a topic with several writers: tau_cm stays live through
// expert0, and only expert1's term may go.
TEST(Supervision, ArmSurvivesEachKill) {
  const test::ScopedEnv transport = default_transport();
  test::TempDir dir;
  const std::string model = dir.path() + "/expert.gp";
  gp::save_model(small_contact_model(), model);
  const double dt = 0.001, spacing = 0.3, duration = 8.0;
  Supervised s(dir.write("arm.xml", arm_graph(duration, model)), 111, dir.path());
  auto& r = s.runner();
  runtime::Reader<msg::ControlTerms> terms(r.participant(), "control_terms", runtime::qos::kControl);
  r.start();
  r.wait_active(std::chrono::seconds(90));

  // Per window (before the first kill, after each kill): degraded cycles,
  // and the cycles without tau_ID.
  struct Window {
    std::uint64_t cycles = 0, degraded = 0, no_id = 0;
  };
  std::vector<Window> windows(1);
  std::uint64_t last_cycle = 0, degraded_after_recovery = 0;
  bool counting_recovery = false, damped = false;
  msg::ControlTerms ct{};
  auto drain = [&] {
    while (terms.take(ct)) {
      auto& w = windows.back();
      ++w.cycles;
      const bool deg = (ct.flags() & runtime::kCycleDegraded) != 0;
      if (deg) ++w.degraded;
      if (counting_recovery && deg) ++degraded_after_recovery;
      bool id_zero = true;
      for (std::size_t j = 0; j < 4; ++j) id_zero = id_zero && ct.tau_id()[j] == 0.0;
      if (id_zero) ++w.no_id;
      last_cycle = ct.cycle();
    }
    if (const auto* st = r.status("sim")) damped = damped || (st->flags() & runtime::status_flags::kDamping) != 0;
  };
  std::vector<KillResult> results;
  std::string why;
  double at = 0.5;
  for (const char* who : kArmKilled) {
    ASSERT_LT(at + 0.5, duration) << "the run is too short for the kills";
    const auto cycle = static_cast<std::uint64_t>(std::llround(at / dt));
    ASSERT_TRUE(r.wait_until(
        [&](const launcher::StatusMap& st) {
          drain();
          auto it = st.find("sim");
          return it != st.end() && it->second.cycle() >= cycle;
        },
        std::chrono::seconds(120), &why))
        << why;
    counting_recovery = false;
    windows.emplace_back();
    results.push_back(kill_and_recover(s, who, drain, 100));
    // From here the restarted instance serves: no more degraded cycles
    // once what it missed has passed. Its first cycles may still be
    // degraded (a reader restarted mid-run has missed the cycles in
    // between; the consumers downstream catch up within a few cycles).
    const std::uint64_t settle = last_cycle + 50;
    ASSERT_TRUE(r.wait_until([&](const launcher::StatusMap&) { drain(); return last_cycle >= settle; },
                             std::chrono::seconds(60), &why))
        << why;
    results.back().degraded = windows.back().degraded;
    counting_recovery = true;
    // Let it serve 0.2 s more, so "back" is seen over a stretch, not a cycle.
    const std::uint64_t until = last_cycle + 200;
    ASSERT_TRUE(r.wait_until([&](const launcher::StatusMap&) { drain(); return last_cycle >= until; },
                             std::chrono::seconds(60), &why))
        << why;
    if (const auto* st = r.status("sim")) at = st->sim_time() + spacing;
  }
  msg::ComponentStatus sim{};
  EXPECT_TRUE(r.wait_until(
      [&](const launcher::StatusMap& st) {
        drain();
        auto it = st.find("sim");
        if (it == st.end()) return false;
        sim = it->second;
        return static_cast<LifecycleState>(it->second.state()) == LifecycleState::kFinished;
      },
      std::chrono::seconds(120), &why))
      << why;
  print(results);
  std::printf("windows: before kills %llu cycles, %llu degraded; degraded after each restarted instance served: %llu; "
              "sim at %llu cycles, damped: %s\n",
              static_cast<unsigned long long>(windows[0].cycles), static_cast<unsigned long long>(windows[0].degraded),
              static_cast<unsigned long long>(degraded_after_recovery), static_cast<unsigned long long>(sim.cycle()),
              damped ? "yes" : "no");
  for (const auto& e : r.events()) {
    if (e.kind == EventKind::kStarted || e.kind == EventKind::kActive) continue;
    std::printf("  event %-16s %-12s pid %6d detail %4ld cycle %6llu  %s\n", launcher::to_string(e.kind),
                e.component.c_str(), static_cast<int>(e.pid), e.detail,
                static_cast<unsigned long long>(e.cycle), e.text.c_str());
  }
  EXPECT_EQ(windows[0].degraded, 0u) << "nothing degrades while every producer lives";
  ASSERT_EQ(results.size(), std::size(kArmKilled));
  for (std::size_t i = 0; i < results.size(); ++i) {
    const auto& k = results[i];
    EXPECT_TRUE(k.ok) << k.who;
    EXPECT_GE(k.to_died_ms, 0.0) << k.who << ": no kDied";
    EXPECT_LT(k.to_died_ms, 200.0) << k.who;
    EXPECT_GE(k.to_restarted_ms, k.to_died_ms) << k.who;
    EXPECT_EQ(r.restarts(k.who), 1) << k.who;
    if (k.who == "wbo") {
      EXPECT_EQ(k.degraded, 0u) << "a restarted optimizer serves normally";
    } else {
      EXPECT_GT(k.degraded, 0u) << k.who << ": the optimizer served without what it gives";
    }
    if (k.who == "id_model") {
      EXPECT_GT(windows[i + 1].no_id, 0u) << "PD only while the ID model was dead";
    }
  }
  EXPECT_EQ(degraded_after_recovery, 0u) << "every term back after the restarts";
  EXPECT_EQ(sim.cycle(), static_cast<std::uint64_t>(std::llround(duration / dt))) << "the loop ran to its end";
  EXPECT_FALSE(damped) << "the sim's watchdog tripped";
  EXPECT_TRUE(r.fatal_exits().empty());
}

// --------------------------------------------------------------------------
// The liveness rules alone

msg::GraphEvent event(EventKind kind, const std::string& who, std::int32_t pid = 0) {
  msg::GraphEvent e{};
  e.kind(static_cast<std::uint32_t>(kind));
  e.pid(pid);
  std::copy(who.begin(), who.end(), e.subject().begin());
  return e;
}

TEST(Supervision, PeerHealthIsTransitive) {
  // The shipped arm graph's wiring: wbo <- tau_cm <- expert0 <- experts <- gating.
  const auto graph = runtime::load_graph(kDeploy + "/arm_calandra.xml");
  runtime::PeerHealth h(graph, nullptr);
  const int cm = h.watch("tau_cm"), id = h.watch("tau_id"), ref = h.watch("reference");
  const int outside = h.watch("no_such_topic");
  EXPECT_TRUE(h.live(cm) && h.live(id) && h.live(ref) && h.live(outside)) << "alive until told otherwise";
  h.apply(event(EventKind::kStarted, "gating"));
  EXPECT_FALSE(h.update()) << "a first start changes nothing";
  h.apply(event(EventKind::kDied, "gating"));
  EXPECT_TRUE(h.update());
  EXPECT_FALSE(h.live(cm)) << "the expert waits for the gating: tau_cm is dead through it";
  EXPECT_TRUE(h.live(id));
  h.apply(event(EventKind::kRestarted, "gating"));
  h.update();
  EXPECT_FALSE(h.live(cm)) << "dead until the new instance is active";
  h.apply(event(EventKind::kActive, "gating"));
  h.update();
  EXPECT_TRUE(h.live(cm));
  // The trajectory feeds the ID model, which waits for it; the sim reads the
  // optimizer's command but never waits for it, so the loop does not make
  // everything dead with one component.
  h.apply(event(EventKind::kDied, "trajectory"));
  h.update();
  EXPECT_FALSE(h.live(ref));
  EXPECT_FALSE(h.live(id));
  EXPECT_TRUE(h.live(cm));
  EXPECT_TRUE(h.alive("sim"));
  h.apply(event(EventKind::kRestarted, "trajectory"));
  h.apply(event(EventKind::kActive, "trajectory"));
  h.update();
  h.saw(id, 8);
  h.saw(ref, 8);
  EXPECT_TRUE(h.live(id));
  // Late is not dead: a missed deadline leaves the input live (lock-step
  // waits for it; real time has staleness).
  h.apply(event(EventKind::kDeadlineMissed, "id_model"));
  EXPECT_FALSE(h.update());
  EXPECT_TRUE(h.live(id));
  // A live swap: the replacement id_model~1 becomes active, the incumbent
  // is stopped; tau_id stays live throughout. Once the replacement dies
  // too, it is dead.
  h.apply(event(EventKind::kActive, "id_model~1"));
  h.apply(event(EventKind::kStopped, "id_model"));
  EXPECT_FALSE(h.update());
  EXPECT_TRUE(h.live(id));
  // Names that are not instances of id_model change nothing while
  // id_model~1 keeps the input live.
  h.apply(event(EventKind::kDied, "id_model~"));
  h.apply(event(EventKind::kDied, "id_model~1x"));
  h.apply(event(EventKind::kDied, "id_model_b"));
  EXPECT_FALSE(h.update());
  EXPECT_TRUE(h.live(id));
  h.apply(event(EventKind::kDied, "id_model~1"));
  EXPECT_TRUE(h.update());
  EXPECT_FALSE(h.live(id));
  // Staleness (real time).
  runtime::PeerHealth rt(graph, nullptr);
  const int rcm = rt.watch("tau_cm", 5);
  EXPECT_TRUE(rt.fresh(rcm, 100)) << "nothing seen yet";
  rt.saw(rcm, 100);
  EXPECT_TRUE(rt.usable(rcm, 105));
  EXPECT_FALSE(rt.usable(rcm, 106));
}

TEST(Supervision, PeerHealthCountsTheLogFromItsOwnActive) {
  // A restarted optimizer takes the log's history in parts: a prefix ending
  // in an expert's "restarted" without its "active" must not make tau_cm
  // dead. The history counts once it holds this instance's own kActive.
  const auto graph = runtime::load_graph(kDeploy + "/arm_calandra.xml");
  runtime::PeerHealth h(graph, nullptr, "wbo", 4242);
  const int cm = h.watch("tau_cm");
  EXPECT_FALSE(h.synced());
  h.apply(event(EventKind::kActive, "expert0", 100));
  h.apply(event(EventKind::kDied, "expert0", 100));
  h.apply(event(EventKind::kRestarted, "expert0", 101));
  EXPECT_FALSE(h.update()) << "a part of the history changes nothing";
  EXPECT_TRUE(h.live(cm));
  EXPECT_TRUE(h.alive("expert0"));
  // Not ours: the dead instance's kActive, another component's, a replacement's.
  h.apply(event(EventKind::kActive, "wbo", 4000));
  h.apply(event(EventKind::kActive, "gating", 4242));
  h.apply(event(EventKind::kActive, "wbo~1", 4242));
  EXPECT_FALSE(h.update());
  EXPECT_FALSE(h.synced());
  EXPECT_TRUE(h.live(cm));
  // Ours: everything before it is here, and the expert is still restarting.
  h.apply(event(EventKind::kActive, "wbo", 4242));
  EXPECT_TRUE(h.synced());
  EXPECT_TRUE(h.update());
  EXPECT_FALSE(h.live(cm)) << "expert0 is dead until its new instance is active";
  h.apply(event(EventKind::kActive, "expert0", 101));
  EXPECT_TRUE(h.update());
  EXPECT_TRUE(h.live(cm));
  // A replacement counts from its own kActive, by its own name.
  runtime::PeerHealth r(graph, nullptr, "wbo~1", 5000);
  const int rcm = r.watch("tau_cm");
  r.apply(event(EventKind::kDied, "gating", 90));
  r.apply(event(EventKind::kActive, "wbo~1", 5000));
  EXPECT_TRUE(r.update());
  EXPECT_FALSE(r.live(rcm)) << "tau_cm waits on the dead gating, through the expert";
}

TEST(Supervision, PeerHealthTellsApartTheWritersOfOneTopic) {
  // Two experts on tau_cm (arm_graph above): the topic stays live while one
  // is dead, each expert's input does not.
  test::TempDir dir;
  const auto graph = runtime::load_graph(dir.write("arm.xml", arm_graph(1.0, dir.path() + "/none.gp")));
  runtime::PeerHealth h(graph, nullptr);
  const int any = h.watch("tau_cm", 5);
  const int e0 = h.watch_keyed("tau_cm", "expert_id", "0", "0", 5);
  const int e1 = h.watch_keyed("tau_cm", "expert_id", "1", "0", 5);
  const int e2 = h.watch_keyed("tau_cm", "expert_id", "2", "0", 5);
  h.apply(event(EventKind::kDied, "expert1"));
  EXPECT_TRUE(h.update());
  EXPECT_TRUE(h.live(any)) << "expert0 still writes tau_cm";
  EXPECT_TRUE(h.live(e0));
  EXPECT_FALSE(h.live(e1)) << "expert1's own input is dead";
  EXPECT_TRUE(h.live(e2)) << "no such expert in the graph: from outside, live";
  h.apply(event(EventKind::kRestarted, "expert1"));
  h.apply(event(EventKind::kActive, "expert1"));
  h.update();
  EXPECT_TRUE(h.live(e1));
  // Staleness is per writer too: expert0's samples do not refresh expert1.
  h.saw(e0, 100);
  h.saw(e1, 90);
  EXPECT_TRUE(h.fresh(e0, 105));
  EXPECT_FALSE(h.fresh(e1, 105)) << "expert1's newest is 15 cycles old";
  // Transitive through each: a dead gating kills both.
  h.apply(event(EventKind::kDied, "gating"));
  h.update();
  EXPECT_FALSE(h.live(e0));
  EXPECT_FALSE(h.live(e1));
}

}  // namespace
}  // namespace skinwbc
