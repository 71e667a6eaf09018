// The humanoid graph end to end (Yamane et al.): the Simbody Atlas, the
// humanoid ID model, the balance controller and the floating-base
// optimizer as separate processes in lock-step on DDS, with a recorder;
// the assertions are on the recorded ground truth. Each test its own DDS
// domain (50-53).
//
//   Stands60s            60 s of sim time standing: up, both feet down,
//                        optimised and measured contact forces agree after
//                        the blend (the error printed)
//   SurvivesPushes       three 20 N s pushes (forward, left, back)
//   TracksTheTeapot      the teapot motion, QP solver: up, the arms track
//   EstimatesTheRootPose eqs. (10)-(13) against the sim's pelvis
//   PushFromTheTopic     a push sent on `push` is applied in full; one on
//                        a link the robot lacks is refused and counted
//   SpoutMeetsTheBottle  the teapot's right forearm hits the 1 L bottle:
//                        contact_truth, the forearm skin and the arm F/T
//                        all see it, over DDS
#include <gtest/gtest.h>

#include <tinyxml2.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "components/launcher/graph_edit.h"
#include "components/recorder/recording.h"
#include "components/runtime/dds.h"
#include "tests/integration/harness.h"

#ifndef SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS
#error "SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS must be defined by the build"
#endif

namespace skinwbc {
namespace {

using runtime::LifecycleState;

const std::string kDeploy = SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS;
constexpr double kDt = 0.002;

tinyxml2::XMLElement* component(tinyxml2::XMLElement* graph, const char* name) {
  auto* c = launcher::find_component(graph, name);
  if (c == nullptr) ADD_FAILURE() << "no component " << name;
  return c;
}

using launcher::set_param;

struct RunSpec {
  std::string graph = "humanoid_stand.xml";
  double duration = 10.0;
  std::string pushes;
  bool with_dynamics = false;  // record DynamicsTerms too (16 kB a cycle)
  bool with_joints = false;    // record joint_state and reference
  bool with_skin = false;      // the 1 L bottle beside the right arm; record skin_raw, ft_raw, contact_truth
  bool with_commands = false;  // record torque_command
  std::vector<std::pair<std::string, std::string>> wbo_params;  // set on the optimizer
};

// The shipped graph, made to run `spec` and record into `out`: the
// optimizer and (with_dynamics) the ID model wait for the recorder.
std::string graph_xml(const RunSpec& spec, const std::string& out) {
  tinyxml2::XMLDocument doc;
  EXPECT_EQ(doc.LoadFile((kDeploy + "/" + spec.graph).c_str()), tinyxml2::XML_SUCCESS);
  auto* g = doc.FirstChildElement("graph");
  auto* sim = component(g, "sim");
  char dur[32];
  std::snprintf(dur, sizeof dur, "%g", spec.duration);
  set_param(sim, "duration", dur);
  if (!spec.pushes.empty()) set_param(sim, "pushes", spec.pushes);
  // The graph file moves to a temporary folder: its files are named from
  // the deploy folder instead.
  launcher::anchor_relative_paths(g, kDeploy);
  set_param(component(g, "wbo"), "expect_forces_readers", "1");
  set_param(sim, "expect_truth_readers", "1");
  std::string topics = "humanoid_truth:HumanoidTruth,contact_forces:ContactForces,balance:BalanceCommand";
  if (spec.with_dynamics) {
    topics += ",dynamics:DynamicsTerms";
    set_param(component(g, "humanoid_id"), "expect_readers", "3");
  }
  if (spec.with_joints) {
    topics += ",joint_state:JointState,reference:ReferenceSample";
    set_param(sim, "expect_readers", "3");
  }
  if (spec.with_commands) topics += ",torque_command:TorqueCommand";
  for (const auto& [name, value] : spec.wbo_params) set_param(component(g, "wbo"), name.c_str(), value);
  if (spec.with_skin) {
    set_param(sim, "obstacle", "water_bottle_1l");
    set_param(sim, "sensors", "true");
    set_param(sim, "expect_skin_readers", "1");
    launcher::add_output(sim, "skin_raw", "SkinFrame");
    launcher::add_output(sim, "ft_raw", "Wrench");
    launcher::add_output(sim, "contact_truth", "ContactTruth");
    topics += ",skin_raw:SkinFrame,ft_raw:Wrench,contact_truth:ContactTruth";
  }
  launcher::add_recorder(g, "recorder", out, topics);
  tinyxml2::XMLPrinter pr;
  doc.Print(&pr);
  return pr.CStr();
}

template <typename T>
std::map<std::uint64_t, T> by_cycle(const std::string& run, const std::string& topic) {
  std::map<std::uint64_t, T> m;
  for (auto& s : recording::read_all<T>(recording::topic_file(run, topic))) m.emplace(s.cycle(), s);
  return m;
}

// Runs the graph to its end and returns the recording's folder.
std::string run(const RunSpec& spec, int domain, test::TempDir& dir) {
  const std::string out = dir.path() + "/run";
  test::GraphFixture fx(dir.write("humanoid.xml", graph_xml(spec, out)), domain);
  fx.runner().wait_active(std::chrono::seconds(60));
  const auto wall = std::chrono::seconds(static_cast<int>(30 + spec.duration * 4));
  EXPECT_TRUE(fx.wait_state("sim", LifecycleState::kFinished, std::chrono::duration_cast<std::chrono::milliseconds>(wall)));
  const std::uint64_t last = static_cast<std::uint64_t>(std::llround(spec.duration / kDt)) - 1;
  std::string why;
  EXPECT_TRUE(fx.runner().wait_until(
      [last](const launcher::StatusMap& st) {
        auto it = st.find("recorder");
        return it != st.end() && it->second.cycle() >= last;
      },
      std::chrono::seconds(20), &why))
      << why;
  for (const auto& e : fx.runner().stop()) {
    if (e.name == "recorder") {
      EXPECT_EQ(e.exit_code, 0) << e.describe();
    }
  }
  return out;
}

// What every humanoid run must show: it stayed up on both feet.
struct Upright {
  double min_z = 1e9, max_z = -1e9, max_com_shift = 0.0;
  std::uint64_t samples = 0, off_ground = 0;
};
Upright upright(const std::map<std::uint64_t, msg::HumanoidTruth>& truth) {
  Upright u;
  const auto& t0 = truth.begin()->second;
  for (const auto& [c, t] : truth) {
    ++u.samples;
    u.min_z = std::min(u.min_z, t.base_position()[2]);
    u.max_z = std::max(u.max_z, t.base_position()[2]);
    u.max_com_shift = std::max(u.max_com_shift, std::hypot(t.com()[0] - t0.com()[0], t.com()[1] - t0.com()[1]));
    if (t.sim_time() > 0.1 && t.contact_mask() != 3u) ++u.off_ground;
  }
  std::printf("pelvis height %.4f..%.4f m (start %.4f), COM moved up to %.4f m, %llu of %llu cycles not on both feet\n",
              u.min_z, u.max_z, t0.base_position()[2], u.max_com_shift,
              static_cast<unsigned long long>(u.off_ground), static_cast<unsigned long long>(u.samples));
  return u;
}

// |f_opt,z − f_meas,z| per foot over the cycles after the blend.
struct ForceAgreement {
  double mean_abs = 0.0, rms = 0.0, max_abs = 0.0;
  std::uint64_t samples = 0, fallbacks = 0;
};
ForceAgreement force_agreement(const std::map<std::uint64_t, msg::ContactForces>& cf, double after) {
  ForceAgreement a;
  for (const auto& [c, f] : cf) {
    if (f.flags() != 0) ++a.fallbacks;
    if (f.sim_time() < after) continue;
    for (int foot = 0; foot < 2; ++foot) {
      const double e = f.optimized()[static_cast<std::size_t>(6 * foot + 2)] - f.measured()[static_cast<std::size_t>(6 * foot + 2)];
      a.mean_abs += std::abs(e);
      a.rms += e * e;
      a.max_abs = std::max(a.max_abs, std::abs(e));
      ++a.samples;
    }
  }
  if (a.samples > 0) {
    a.mean_abs /= static_cast<double>(a.samples);
    a.rms = std::sqrt(a.rms / static_cast<double>(a.samples));
  }
  std::printf("vertical contact force, optimised - measured, per foot after %.1f s: mean |e| %.2f N, rms %.2f N, "
              "max %.1f N (%llu samples); %llu fallback cycles\n",
              after, a.mean_abs, a.rms, a.max_abs, static_cast<unsigned long long>(a.samples),
              static_cast<unsigned long long>(a.fallbacks));
  return a;
}

TEST(Humanoid, Stands60s) {
  test::TempDir dir;
  RunSpec spec;
  spec.duration = 60.0;
  const std::string r = run(spec, 50, dir);
  const auto truth = by_cycle<msg::HumanoidTruth>(r, "humanoid_truth");
  const auto cf = by_cycle<msg::ContactForces>(r, "contact_forces");
  // Every writer waits until it sees the recorder, but the recorder's reader
  // may see a writer some ms later and drop what came before (matching is
  // known per side, docs/PERFORMANCE.md): measured 0-14 cycles at the start.
  ASSERT_GT(truth.size(), 29900u);
  ASSERT_GT(cf.size(), 29900u);  // the optimizer waits for the recorder
  const Upright u = upright(truth);
  // Measured: 0.9091-0.9111 m over 60 s from 0.9111 m; COM within 1.4 mm
  // (0.8996-0.9120 m and 7.7 mm with the posture gains scaled by M_jj).
  EXPECT_GT(u.min_z, 0.90);
  EXPECT_LT(u.max_z, 0.92);
  EXPECT_LT(u.max_com_shift, 0.01);
  EXPECT_EQ(u.off_ground, 0u);
  // After the blend (2 s) the optimizer's forces are the ones the feet feel
  // (Yamane Fig. 5). The weight on a foot is ~784 N.
  const ForceAgreement a = force_agreement(cf, 2.5);
  EXPECT_EQ(a.fallbacks, 0u);
  EXPECT_LT(a.mean_abs, 10.0);
  EXPECT_LT(a.max_abs, 120.0);
}

// The period-2 content of each joint's commanded torque over the cycles
// from..to: mean |τ_k − 2τ_{k−1} + τ_{k−2}| / 4, the amplitude of a
// component alternating every cycle (a limit cycle at the Nyquist rate);
// the largest over the joints, and which.
struct Chatter {
  double amplitude = 0.0, max_abs = 0.0;
  int joint = -1;
};
Chatter chatter(const std::map<std::uint64_t, msg::TorqueCommand>& cmd, std::uint64_t from, std::uint64_t to) {
  Chatter c;
  const std::size_t nj = cmd.begin()->second.n_joints();
  for (std::size_t j = 0; j < nj; ++j) {
    double sum = 0.0;
    std::size_t n = 0;
    for (std::uint64_t k = from + 2; k <= to; ++k) {
      auto a = cmd.find(k), b = cmd.find(k - 1), e = cmd.find(k - 2);
      if (a == cmd.end() || b == cmd.end() || e == cmd.end()) continue;
      sum += std::abs(a->second.torque()[j] - 2 * b->second.torque()[j] + e->second.torque()[j]) / 4;
      c.max_abs = std::max(c.max_abs, std::abs(a->second.torque()[j]));
      ++n;
    }
    const double amp = n > 0 ? sum / static_cast<double>(n) : 0.0;
    if (amp >= c.amplitude) {
      c.amplitude = amp;
      c.joint = static_cast<int>(j);
    }
  }
  return c;
}

// The start-up: the posture PD alone, then its blend into the optimizer
// (sec. V-A), over the first 2.5 s. Its gains are scaled per joint by the
// inertia the joint's motor meets with the rest of the robot free (1 /
// (M⁻¹)_jj, whole_body::JointEffectiveInertia). Scaled by M_jj instead
// (`posture_inertia = diagonal`, 20-47× larger on the back and the hip
// pitches) the same 4 Hz PD drove those joints into a limit cycle at the
// Nyquist rate for the first second and a half, ±400 N m on the hip
// pitches; the robot bounced 11 mm down at 500 Hz and 23 mm at 400 Hz,
// and in real time a few missed cycles in it threw the robot over
// (docs/YAMANE.md). The second run shows the check sees that.
TEST(Humanoid, StandsUpWithoutChatter) {
  const std::uint64_t last = static_cast<std::uint64_t>(std::llround(2.5 / kDt)) - 1;
  auto start_up = [&](const std::vector<std::pair<std::string, std::string>>& wbo, int domain, Chatter& c,
                      double& sag) {
    test::TempDir dir;
    RunSpec spec;
    spec.duration = 2.5;
    spec.with_commands = true;
    spec.wbo_params = wbo;
    const std::string r = run(spec, domain, dir);
    const auto truth = by_cycle<msg::HumanoidTruth>(r, "humanoid_truth");
    const auto cmd = by_cycle<msg::TorqueCommand>(r, "torque_command");
    ASSERT_GT(cmd.size(), last - 20);
    ASSERT_FALSE(truth.empty());
    c = chatter(cmd, 0, last);
    const Upright u = upright(truth);
    sag = truth.begin()->second.base_position()[2] - u.min_z;
    std::printf("start-up%s: torque alternating every cycle up to %.2f N m (joint %d), |tau| up to %.1f N m; "
                "pelvis %.1f mm down at most\n",
                wbo.empty() ? "" : " with M_jj gains", c.amplitude, c.joint, c.max_abs, 1e3 * sag);
  };
  Chatter ok, bad;
  double sag_ok = 0.0, sag_bad = 0.0;
  start_up({}, 160, ok, sag_ok);
  // Measured: 0.12 N m and 1.3 mm (M_jj gains: 167 N m on r_leg_hpy, |τ| at its 400 N m limit, 11.4 mm).
  EXPECT_LT(ok.amplitude, 5.0) << "joint " << ok.joint;
  EXPECT_LT(sag_ok, 0.005);
  start_up({{"posture_inertia", "diagonal"}}, 161, bad, sag_bad);
  EXPECT_GT(bad.amplitude, 50.0) << "the check did not see the limit cycle of M_jj-scaled gains";
}

TEST(Humanoid, SurvivesPushes) {
  test::TempDir dir;
  RunSpec spec;
  spec.duration = 9.0;
  // 100 N for 0.2 s on the upper torso: forward, to the robot's left, back.
  spec.pushes = "3 utorso 100 0 0 0.2; 5 utorso 0 100 0 0.2; 7 utorso -100 0 0 0.2";
  const std::string r = run(spec, 51, dir);
  const auto truth = by_cycle<msg::HumanoidTruth>(r, "humanoid_truth");
  ASSERT_GT(truth.size(), 4400u);  // as in Stands60s: a few early cycles may be missed
  const Upright u = upright(truth);
  EXPECT_GT(u.min_z, 0.8);
  EXPECT_EQ(u.off_ground, 0u);
  // The pushes were applied (the sim reports them) and moved the robot:
  // the COM's velocity after each is in the push's direction.
  double impulse_x = 0.0, impulse_y = 0.0, vmax_x = 0.0, vmax_y = 0.0, vmin_x = 0.0;
  for (const auto& [c, t] : truth) {
    impulse_x += std::abs(t.push_force()[0]) * kDt;
    impulse_y += std::abs(t.push_force()[1]) * kDt;
    if (t.sim_time() > 3.0 && t.sim_time() < 4.0) vmax_x = std::max(vmax_x, t.com_velocity()[0]);
    if (t.sim_time() > 5.0 && t.sim_time() < 6.0) vmax_y = std::max(vmax_y, t.com_velocity()[1]);
    if (t.sim_time() > 7.0 && t.sim_time() < 8.0) vmin_x = std::min(vmin_x, t.com_velocity()[0]);
  }
  std::printf("impulses applied: x %.1f N s, y %.1f N s; COM velocity peaks %.3f, %.3f, %.3f m/s\n", impulse_x,
              impulse_y, vmax_x, vmax_y, vmin_x);
  EXPECT_NEAR(impulse_x, 40.0, 1.0);
  EXPECT_NEAR(impulse_y, 20.0, 0.5);
  EXPECT_GT(vmax_x, 0.03);  // 20 N s on 160 kg: 0.125 m/s if nothing resisted
  EXPECT_GT(vmax_y, 0.03);
  EXPECT_LT(vmin_x, -0.03);
  // And it came back: the COM ends within 2 cm of where it started.
  const auto& t0 = truth.begin()->second;
  const auto& t1 = truth.rbegin()->second;
  EXPECT_LT(std::hypot(t1.com()[0] - t0.com()[0], t1.com()[1] - t0.com()[1]), 0.02);
}

TEST(Humanoid, TracksTheTeapot) {
  test::TempDir dir;
  RunSpec spec;
  spec.graph = "humanoid_teapot.xml";
  spec.duration = 14.0;
  spec.with_joints = true;
  const std::string r = run(spec, 52, dir);
  const auto truth = by_cycle<msg::HumanoidTruth>(r, "humanoid_truth");
  const auto js = by_cycle<msg::JointState>(r, "joint_state");
  const auto ref = by_cycle<msg::ReferenceSample>(r, "reference");
  const auto cf = by_cycle<msg::ContactForces>(r, "contact_forces");
  const Upright u = upright(truth);
  EXPECT_GT(u.min_z, 0.78);
  // In the pour a foot unloads for a moment (measured: 7 cycles, 14 ms;
  // 2 while the posture PD's gains were scaled by M_jj); it never leaves
  // the ground for longer.
  EXPECT_LE(u.off_ground, 10u);
  force_agreement(cf, 2.5);
  // Tracking of the joints that move most (the right arm's spout, the
  // torso's lean), rms over the run, and that they moved at all.
  const std::map<std::string, int> joints = {{"back_bkx", 2}, {"r_arm_shx", 11}, {"r_arm_elx", 13}, {"l_arm_elx", 6}};
  for (const auto& [name, j] : joints) {
    double sq = 0.0, lo = 1e9, hi = -1e9;
    std::size_t n = 0;
    for (const auto& [c, s] : js) {
      auto it = ref.find(c);
      if (it == ref.end()) continue;
      const double e = s.position()[static_cast<std::size_t>(j)] - it->second.position()[static_cast<std::size_t>(j)];
      sq += e * e;
      lo = std::min(lo, it->second.position()[static_cast<std::size_t>(j)]);
      hi = std::max(hi, it->second.position()[static_cast<std::size_t>(j)]);
      ++n;
    }
    const double rms = std::sqrt(sq / static_cast<double>(std::max<std::size_t>(n, 1)));
    std::printf("%-10s reference range %.3f rad, rms error %.4f rad (%zu cycles)\n", name.c_str(), hi - lo, rms, n);
    EXPECT_GT(n, 6000u);
    EXPECT_GT(hi - lo, 0.15) << name;
    EXPECT_LT(rms, name == "l_arm_elx" ? 0.4 : 0.06) << name;
  }
}

TEST(Humanoid, EstimatesTheRootPose) {
  test::TempDir dir;
  RunSpec spec;
  spec.duration = 4.0;
  spec.with_dynamics = true;
  spec.pushes = "3.2 utorso 100 0 0 0.2";  // after the estimates of h and the COM offset (2.5-2.8 s)
  const std::string r = run(spec, 53, dir);
  const auto truth = by_cycle<msg::HumanoidTruth>(r, "humanoid_truth");
  const auto dyn = by_cycle<msg::DynamicsTerms>(r, "dynamics");
  ASSERT_GT(dyn.size(), 1900u);  // as in Stands60s: a few early cycles may be missed
  ASSERT_GT(truth.size(), 1900u);
  // Eqs. (10)-(13) from the encoders against the sim's pelvis. The
  // estimate's world is the stance's (feet flat on z = 0 under the pelvis
  // at the start), the sim's is the URDF's: they differ by the constant
  // offset of the first cycle, which is taken out (position and
  // orientation alike).
  // The first cycle both recordings hold.
  auto first = dyn.begin();
  while (first != dyn.end() && truth.count(first->first) == 0) ++first;
  ASSERT_NE(first, dyn.end());
  const auto& d0 = first->second;
  const auto& t0 = truth.at(first->first);
  // Two windows: standing still after the blend, before the push (2-3 s),
  // and the whole run. In the blend from the posture controller and in the
  // push the feet rock on their soles for a moment: then neither the
  // contact points' fit (eqs. 10-13) nor J_c u = 0 holds exactly.
  struct Err {
    double pos = 0.0, ang = 0.0, vel = 0.0, t_vel = 0.0;
  } still, all;
  for (const auto& [c, d] : dyn) {
    auto it = truth.find(c);
    if (it == truth.end()) continue;
    const auto& t = it->second;
    double dp = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double e = (d.base_position()[static_cast<std::size_t>(k)] - d0.base_position()[static_cast<std::size_t>(k)]) -
                       (t.base_position()[static_cast<std::size_t>(k)] - t0.base_position()[static_cast<std::size_t>(k)]);
      dp += e * e;
    }
    // The orientations' changes since the first cycle, compared: the angle
    // of (q_est0⁻¹ q_est)⁻¹ (q_true0⁻¹ q_true).
    auto quat = [](const auto& a) { return Eigen::Quaterniond(a[0], a[1], a[2], a[3]); };
    const Eigen::Quaterniond de = quat(d0.base_orientation()).conjugate() * quat(d.base_orientation());
    const Eigen::Quaterniond dt = quat(t0.base_orientation()).conjugate() * quat(t.base_orientation());
    const double dot = std::abs(de.dot(dt));
    double dv = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double e = d.velocity()[static_cast<std::size_t>(3 + k)] - t.base_linear_velocity()[static_cast<std::size_t>(k)];
      dv += e * e;
    }
    for (Err* e : {&all, t.sim_time() >= 2.0 && t.sim_time() < 3.0 ? &still : &all}) {
      e->pos = std::max(e->pos, std::sqrt(dp));
      e->ang = std::max(e->ang, 2.0 * std::acos(std::min(1.0, std::abs(dot))));
      if (std::sqrt(dv) > e->vel) e->t_vel = t.sim_time();
      e->vel = std::max(e->vel, std::sqrt(dv));
    }
  }
  std::printf("root pose estimate vs the sim, max errors: standing (2-3 s) position %.4f m, orientation "
              "%.4f rad, velocity %.3f m/s (at %.3f s); whole run (blend, a 20 N s push at 3.2 s): %.4f m, %.4f rad, "
              "%.3f m/s (at %.3f s)\n",
              still.pos, still.ang, still.vel, still.t_vel, all.pos, all.ang, all.vel, all.t_vel);
  // Measured: standing 0.7 mm, 0.0013 rad, 0.011 m/s; the whole run
  // 4.1 mm, 0.0036 rad, 0.086 m/s. The estimate assumes feet that stay
  // put, as the paper's does. While the posture PD's gains were scaled by
  // M_jj its limit cycle rocked the feet for the first 1.5 s, they crept
  // (the sim's friction has no stiction, sim/humanoid/humanoid_model.h),
  // the robot yawed by up to 0.02 rad, and the errors were 5.0 mm,
  // 0.019 rad standing and 0.62 m/s over the run.
  EXPECT_LT(still.pos, 0.003);
  EXPECT_LT(still.ang, 0.005);
  EXPECT_LT(still.vel, 0.03);
  EXPECT_LT(all.pos, 0.01);
  EXPECT_LT(all.ang, 0.01);
  EXPECT_LT(all.vel, 0.3);
}

TEST(Humanoid, PushFromTheTopic) {
  test::TempDir dir;
  RunSpec spec;
  spec.duration = 6.0;
  const std::string out = dir.path() + "/run";
  std::uint64_t sim_rejected = 0;
  {
    test::GraphFixture fx(dir.write("humanoid.xml", graph_xml(spec, out)), 54);
    runtime::Writer<msg::PushCommand> push(fx.participant(), "push", runtime::qos::kControl);
    fx.runner().wait_active(std::chrono::seconds(60));
    ASSERT_TRUE(push.wait_matched(1, std::chrono::seconds(10)));
    // Once the robot stands on the optimizer (after 3.2 s of sim time): a
    // push on a link the robot lacks, then 60 N forward for 0.25 s (15 N s).
    std::string why;
    ASSERT_TRUE(fx.runner().wait_until(
        [](const launcher::StatusMap& st) {
          auto it = st.find("sim");
          return it != st.end() && it->second.cycle() >= 1600;
        },
        std::chrono::seconds(60), &why))
        << why;
    msg::PushCommand bad{};
    const std::string bad_body = "no_such_link", body = "utorso";
    std::copy(bad_body.begin(), bad_body.end(), bad.body().begin());
    bad.force({60.0, 0.0, 0.0});
    bad.duration(0.25);
    ASSERT_TRUE(push.write(bad));
    msg::PushCommand good = bad;
    good.body().fill(0);
    std::copy(body.begin(), body.end(), good.body().begin());
    ASSERT_TRUE(push.write(good));
    ASSERT_TRUE(fx.wait_state("sim", LifecycleState::kFinished, std::chrono::seconds(60)));
    ASSERT_TRUE(fx.runner().wait_until(
        [](const launcher::StatusMap& st) {
          auto it = st.find("recorder");
          return it != st.end() && it->second.cycle() >= 2999;
        },
        std::chrono::seconds(20), &why))
        << why;
    sim_rejected = fx.runner().status("sim")->rejected_inputs();
    fx.runner().stop();
  }
  const auto truth = by_cycle<msg::HumanoidTruth>(out, "humanoid_truth");
  double impulse = 0.0, first = -1.0;
  for (const auto& [c, t] : truth) {
    impulse += t.push_force()[0] * kDt;
    if (first < 0.0 && t.push_force()[0] != 0.0) first = t.sim_time();
  }
  std::printf("push from the topic: %.2f N s applied from t = %.3f s; sim rejected %llu input(s)\n", impulse, first,
              static_cast<unsigned long long>(sim_rejected));
  EXPECT_NEAR(impulse, 15.0, 0.13);  // 60 N x 0.25 s, to a 2 ms step
  EXPECT_GE(first, 3.2);
  EXPECT_GE(sim_rejected, 1u);  // the push on no_such_link
  const Upright u = upright(truth);
  EXPECT_EQ(u.off_ground, 0u);
}

TEST(Humanoid, SpoutMeetsTheBottle) {
  test::TempDir dir;
  RunSpec spec;
  spec.graph = "humanoid_teapot.xml";
  spec.duration = 6.0;  // the spout move is 3-5 s
  spec.with_skin = true;
  const std::string r = run(spec, 55, dir);
  const auto truth = by_cycle<msg::ContactTruth>(r, "contact_truth");
  const auto skin = by_cycle<msg::SkinFrame>(r, "skin_raw");
  const auto ft = by_cycle<msg::Wrench>(r, "ft_raw");
  ASSERT_GT(truth.size(), 2900u);
  ASSERT_GT(skin.size(), 2900u);
  ASSERT_GT(ft.size(), 2900u);
  // Before the move nothing touches; during it the bottle does.
  std::uint64_t touching = 0, touching_early = 0, first = 0;
  double peak = 0.0;
  for (const auto& [c, t] : truth) {
    if ((t.mask() & 1u) == 0) continue;
    if (t.sim_time() < 3.0) ++touching_early;
    if (touching++ == 0) first = c;
    peak = std::max(peak, t.normal_force());
  }
  // The skin: taxels well above their baseline while touching, against
  // the same count over the second before the move (false positives only).
  auto pressed = [](const msg::SkinFrame& f) {
    int n = 0;
    for (std::size_t i = 0; i < f.n_taxels(); ++i) n += f.taxels()[i] > 120 ? 1 : 0;
    return n;
  };
  // The arm's F/T sensor: its force (sensor axes) against its mean over the
  // 10 cycles before the first touch, when the arm is where it meets the
  // bottle (the move turns gravity in those axes by tens of N, so a
  // baseline from before the move would not do). At the impact most of the
  // 120 N goes into stopping the forearm and hand, not through the sensor:
  // measured 18.7 N of change, against 1.4 N of its own drift and noise
  // over those 10 cycles. (The magnitude's change from before the move,
  // checked until now, was 6-13 N: a contact across the arm's load turns
  // the force more than it lengthens it.)
  constexpr std::uint64_t kFtWindow = 10;
  Eigen::Vector3d ft_base = Eigen::Vector3d::Zero();
  double ft_drift = 0.0, ft_contact = 0.0;
  auto ft_force = [&](std::uint64_t c, Eigen::Vector3d& f) {
    const auto w = ft.find(c);
    if (w == ft.end()) return false;
    f = Eigen::Vector3d(w->second.force()[0], w->second.force()[1], w->second.force()[2]);
    return true;
  };
  std::uint64_t n_base = 0;
  Eigen::Vector3d f;
  for (std::uint64_t c = first - std::min(first, kFtWindow); c < first; ++c) {
    if (ft_force(c, f)) {
      ft_base += f;
      ++n_base;
    }
  }
  if (n_base > 0) ft_base /= static_cast<double>(n_base);
  for (std::uint64_t c = first - std::min(first, kFtWindow); c < first; ++c) {
    if (ft_force(c, f)) ft_drift = std::max(ft_drift, (f - ft_base).norm());
  }
  std::uint64_t pressed_contact = 0, pressed_before = 0;
  std::uint64_t n_before = 0, n_contact = 0;
  for (const auto& [c, frame] : skin) {
    const auto t = truth.find(c);
    if (t == truth.end()) continue;
    if (frame.sim_time() > 2.0 && frame.sim_time() < 3.0) {
      pressed_before += static_cast<std::uint64_t>(pressed(frame));
      ++n_before;
    }
    if ((t->second.mask() & 1u) != 0 && t->second.normal_force() > 20.0) {
      pressed_contact += static_cast<std::uint64_t>(pressed(frame));
      if (n_base > 0 && ft_force(c, f)) ft_contact = std::max(ft_contact, (f - ft_base).norm());
      ++n_contact;
    }
  }
  std::printf("spout meets the bottle: %llu contact cycles from t = %.3f s, peak normal force %.1f N; pressed "
              "taxels %.2f per contact cycle (> 20 N) against %.3f before the move; arm F/T change up to %.1f N "
              "(%.1f N in the %llu cycles before the touch)\n",
              static_cast<unsigned long long>(touching), static_cast<double>(first) * kDt, peak,
              static_cast<double>(pressed_contact) / static_cast<double>(std::max<std::uint64_t>(n_contact, 1)),
              static_cast<double>(pressed_before) / static_cast<double>(std::max<std::uint64_t>(n_before, 1)), ft_contact,
              ft_drift, static_cast<unsigned long long>(kFtWindow));
  EXPECT_EQ(touching_early, 0u);
  EXPECT_GT(touching, 50u);
  EXPECT_GT(peak, 20.0);
  ASSERT_GT(n_contact, 0u);
  EXPECT_GT(static_cast<double>(pressed_contact) / static_cast<double>(n_contact),
            10.0 * (static_cast<double>(pressed_before) / static_cast<double>(std::max<std::uint64_t>(n_before, 1))) + 0.5);
  ASSERT_EQ(n_base, kFtWindow);
  EXPECT_GT(ft_contact, 5.0);
  EXPECT_GT(ft_contact, 4.0 * ft_drift);
}

}  // namespace
}  // namespace skinwbc
