/// skinwbc_wbo, mode = floating_base: the whole-body optimizer of Yamane et
/// al. (III-B, IV-C, IV-D) on the humanoid.
///
/// Reads:  dynamics (DynamicsTerms) — M, c + g, h, J_c, J̇_c u, the estimated
///         state and the measured contact wrenches of the cycle
///         balance (BalanceCommand) — the desired COP of the cycle
///         reference (ReferenceSample) — the joints' reference of the cycle
///         all joined by cycle (`sync = lockstep`) or, in real time
///         (`latest`), the balance command and reference of the dynamics'
///         cycle if they come by `join_deadline` (0.5) of the sim's period
///         into its cycle (runtime::JoinDeadline), else the newest older ones
///         (counted late): the optimizer may then sit above the balance
///         controller on its CPU and still join its own cycle's balance
///         command
/// Writes: torque_command (TorqueCommand) — τ_J for the cycle
///         contact_forces (ContactForces) — optimised and measured contact
///         wrenches and COPs (Figs. 4, 5)
///
/// Per cycle:
///   eq. (1)  desired accelerations of every DoF; the base's reference is
///            its first estimated pose, held (the reference motions move the
///            joints only); gains `kp_root`/`kd_root` for the root position,
///            `kp`/`kd` for every other DoF: the paper's k_p (3, 7), damping
///            2 √k_p (the paper's hardware k_d 0.5, 0.2 on request);
///   eq. (2)  made contact-consistent with the pseudo-inverse of J_c;
///   eqs. (3)-(9), (15)-(19)  τ_J and f_c minimising Z_b + Z_q + Z_p
///            subject to the equation of motion with h and J_cᵀΔf, solved
///            analytically (`solver = analytic`), or as the QP with
///            unilateral normal forces, friction pyramids, COP in the sole
///            and torque limits (`solver = qp`, beyond the paper);
///   blend    over `blend_time` s (2 in the paper) from a PD
///            posture controller, τ_PD = g_q − J_qᵀ f̄ + K_P (q⁰ − q) − K_D q̇
///            (K_P, K_D per joint from the inertia its motor meets with
///            the rest of the robot free, 1 / (M⁻¹)_jj: `posture_frequency`,
///            `posture_damping`; `posture_inertia = diagonal` scales them
///            by M_jj instead, which chatters)
///            (q⁰ the first cycle's pose; f̄ the least-norm contact wrenches
///            that carry the robot's weight: the static holding torque), to
///            the optimizer's τ_J.
/// The blend starts `blend_start` s (0 by default) after the first cycle;
/// eq. (16)'s initial foot COPs are the ones measured then, and eq. (17)'s
/// integral starts there. (The ID model's h and COM offset come later, at
/// rest under the optimizer: humanoid_id_main.cc.)
///
/// Supervision (runtime/peer_health.h, docs/SUPERVISION.md): an input whose
/// producers the supervisor reports dead is not waited for —
///   no dynamics  -> hold: the posture PD about q⁰ with its last gains and
///                   the last static holding torque, on the sim's joint
///                   state (`state_topic`), τ = τ_hold + K_P (q⁰ − q) − K_D q̇;
///   no balance   -> the desired COP at the centre of the feet;
///   no reference -> the last one held.
/// Such cycles are counted (printed at exit; ContactForces flags bit 1) and
/// the status flag kDegraded is set while they last. In `sync = latest` an
/// input more than `stale_cycles` older than the cycle is treated alike.
/// An instance whose first cycle comes after `rejoin_time` s of sim time
/// joins a running loop (a restart). Everything keyed on sim time is keyed
/// on its own first cycle: q⁰ and the posture gains are taken there, eq.
/// (16)'s initial COPs are measured there, eq. (17)'s integral starts from
/// zero there, and `rejoin = blend` (default) runs the posture PD and the
/// 2 s blend from there, as at a start — the posture PD about the pose of
/// that moment is what stood the robot up at t = 0. `rejoin = direct`
/// commands the optimizer's τ_J from the first cycle instead (closer to
/// what the dead instance sent; it made the stand fall once in four runs,
/// docs/SUPERVISION.md).
///
/// A failed solve (singular J_c, non-finite input, infeasible QP) sends the
/// PD posture command instead, counted as rejected and flagged in
/// contact_forces; nothing non-finite is ever sent. Commands are clamped to
/// ±tau_max.
#include "components/wbo/floating_base_node.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include <Eigen/Dense>

#include "components/control/joint_pd.h"
#include "components/humanoid/foot_wrench.h"
#include "components/runtime/async_writer.h"
#include "components/runtime/clock.h"
#include "components/runtime/cycle_buffer.h"
#include "components/runtime/peer_health.h"
#include "components/whole_body/contact_qp.h"
#include "components/whole_body/floating_base_wbo.h"
#include "components/whole_body/tracking.h"

namespace skinwbc::wbo {

using runtime::monotonic_ns;

void run_floating_base(runtime::Node& node) {
  auto& p = node.params();
  const int nj = static_cast<int>(p.get_int("n_joints", 28, 1, msg::kMaxDof - 6));
  const int nu = nj + 6;
  const auto n = static_cast<std::size_t>(nj);
  const bool lockstep = p.get_choice("sync", "lockstep", {"lockstep", "latest"}) == "lockstep";
  const bool use_qp = p.get_choice("solver", "analytic", {"analytic", "qp"}) == "qp";
  whole_body::TrackingGains gains = whole_body::TrackingGains::yamane(nj);
  // Stiffness: the paper's (V-A). Damping: critical, 2 √k_p. The paper's
  // hardware values, k_d = 0.5 and 0.2, were cut for noisy velocities (its
  // simulation study [1] used "significantly" larger ones); at ζ = 0.04 the
  // simulated Atlas bobs 1.7 cm and falls after a 20 N s push (measured,
  // docs/YAMANE.md). kd_root / kd give the paper's back.
  const double kp_root = p.get_double("kp_root", 3.0, 0.0, 1e4);
  const double kd_root = p.get_double("kd_root", 2.0 * std::sqrt(kp_root), 0.0, 1e3);
  const double kp_all = p.get_double("kp", 7.0, 0.0, 1e4);
  const double kd_all = p.get_double("kd", 2.0 * std::sqrt(kp_all), 0.0, 1e3);
  gains.kp.setConstant(kp_all);
  gains.kd.setConstant(kd_all);
  gains.kp.segment<3>(3).setConstant(kp_root);  // u = [ω; v; q̇]: v is the root position's
  gains.kd.segment<3>(3).setConstant(kd_root);
  whole_body::WboOptions wo;
  wo.w_b = Eigen::Vector2d::Constant(p.get_double("w_b", 1.0, 0.0, 1e9));
  wo.w_q = p.get_double("w_q", 1.0, 1e-12, 1e9);
  wo.w_p = p.get_double("w_p", 0.001, 0.0, 1e9);
  wo.k_i = p.get_double("k_i", 10.0, 0.0, 1e6);
  wo.mass_diagonal_scale = 1.0;  // the ID model process scales M (IV-B)
  const double blend_time = p.get_double("blend_time", 2.0, 1e-3, 60.0);
  // The posture controller alone until then.
  const double blend_start = p.get_double("blend_start", 0.0, 0.0, 60.0);
  // The posture PD per joint from the inertia I_j its motor meets with
  // the rest of the robot free, 1 / (M⁻¹)_jj at the first cycle
  // (whole_body::JointEffectiveInertia): K_P = I_j ω², K_D = 2 ζ ω I_j —
  // one bandwidth for every joint, and K_D dt / I_j = 2 ζ ω dt (0.1 at 4 Hz
  // and 500 Hz), well inside the sampled damper's bound of 2 in any
  // contact state. (One stiffness for all chattered at the Nyquist rate on
  // the hip yaws and the back at 500 Hz. Scaled by M_jj, the inertia with
  // every other DoF locked, `posture_inertia = diagonal`, the back and the
  // hip pitches did: their I_j is 1/20-1/47 of M_jj, and the PD held them
  // in a ±400 N m limit cycle for the first 1.5 s of every stand,
  // docs/YAMANE.md.)
  const double posture_w = 2.0 * M_PI * p.get_double("posture_frequency", 4.0, 0.01, 100.0);
  const double posture_zeta = p.get_double("posture_damping", 1.0, 0.0, 10.0);
  const bool posture_diagonal =
      p.get_choice("posture_inertia", "effective", {"effective", "diagonal"}) == "diagonal";
  whole_body::JointEffectiveInertia joint_inertia(nu);
  Eigen::VectorXd posture_inertia = Eigen::VectorXd::Zero(nj);
  std::vector<double> kp_pd(n, 0.0), kd_pd(n, 0.0);
  const auto tau_max = p.require_vector("tau_max", n, 0.0, 1e5);
  whole_body::ContactQpOptions qo;
  qo.mu = p.get_double("mu", 0.5, 1e-3, 10.0);
  qo.min_normal_force = p.get_double("min_normal_force", 10.0, 0.0, 1e4);
  qo.torque_limit = Eigen::Map<const Eigen::VectorXd>(tau_max.data(), nj);
  const int expect_forces_readers = static_cast<int>(p.get_int("expect_forces_readers", 0, 0, 64));
  const auto stale_cycles = static_cast<std::uint64_t>(p.get_int("stale_cycles", 20, 1, 1'000'000));
  // Real-time: until what fraction of the period into the sim's cycle
  // (runtime::JoinDeadline) to wait for the balance command and the
  // reference of the dynamics' own cycle before joining older ones (late).
  const double join_deadline = p.get_double("join_deadline", 0.5, 0.0, 0.95);
  const double rejoin_time = p.get_double("rejoin_time", 0.1, 0.0, 1e6);
  const bool rejoin_direct = p.get_choice("rejoin", "blend", {"blend", "direct"}) == "direct";
  const std::string dyn_topic = p.get_string("dynamics_topic", "dynamics");
  const std::string bal_topic = p.get_string("balance_topic", "balance");
  const std::string ref_topic = p.get_string("reference_topic", "reference");
  auto dyn_in = node.reader<msg::DynamicsTerms>(dyn_topic, runtime::qos::kControl);
  auto bal_in = node.reader<msg::BalanceCommand>(bal_topic, runtime::qos::kControl);
  auto ref_in = node.reader<msg::ReferenceSample>(ref_topic, runtime::qos::kControl);
  // The sim's state, served only while the dynamics are missing (hold) —
  // if the graph wires it: <input topic="joint_state" type="JointState"
  // optional="true"/>. Without it there is no hold: the optimizer waits.
  const std::string state_topic = p.get_string("state_topic", "joint_state");
  std::unique_ptr<runtime::Reader<msg::JointState>> state_in;
  {
    const auto& self = node.graph().component(node.name());
    const bool wired = std::any_of(self.inputs.begin(), self.inputs.end(),
                                   [&](const runtime::PortSpec& in) { return in.topic == state_topic; });
    if (wired) state_in = node.reader<msg::JointState>(state_topic, runtime::qos::kControl);
  }
  auto cmd_out = std::make_unique<runtime::AsyncWriter<msg::TorqueCommand>>(
      node.participant(), p.get_string("command_topic", "torque_command"), runtime::qos::kControl);
  auto forces_out = std::make_unique<runtime::AsyncWriter<msg::ContactForces>>(
      node.participant(), p.get_string("forces_topic", "contact_forces"), runtime::qos::kControl);
  std::unique_ptr<whole_body::FloatingBaseWbo> wbo;
  std::unique_ptr<whole_body::ContactQp> qp;
  try {
    if (use_qp) {
      qp = std::make_unique<whole_body::ContactQp>(nj, 2, wo, qo);
    } else {
      wbo = std::make_unique<whole_body::FloatingBaseWbo>(nj, 2, wo);
    }
  } catch (const std::invalid_argument& e) {
    p.reject_component(std::string("floating_base: ") + e.what());
  }
  p.finish();
  runtime::PeerHealth health(node);
  const std::uint64_t stale = lockstep ? 0 : stale_cycles;
  const int h_dyn = health.watch(dyn_topic, stale);
  const int h_bal = health.watch(bal_topic, stale);
  const int h_ref = health.watch(ref_topic, stale);

  node.require(*dyn_in, 1, "reader");
  node.require(*bal_in, 1, "reader");
  node.require(*ref_in, 1, "reader");
  node.require(*cmd_out, 1, "writer");
  node.require(*forces_out, expect_forces_readers, "writer");
  if (!node.wait_for_peers()) return;
  node.set_state(runtime::LifecycleState::kActive);

  whole_body::WboInput in = use_qp ? qp->make_input() : wbo->make_input();
  whole_body::WboOutput out = use_qp ? qp->make_output() : wbo->make_output();
  whole_body::ContactConsistency consistency(nu, 12);
  whole_body::FloatingBaseReference ref;
  ref.state.joint_positions = Eigen::VectorXd::Zero(nj);
  ref.state.velocity = Eigen::VectorXd::Zero(nu);
  ref.acceleration = Eigen::VectorXd::Zero(nu);
  whole_body::FloatingBaseState cur;
  cur.joint_positions = Eigen::VectorXd::Zero(nj);
  cur.velocity = Eigen::VectorXd::Zero(nu);
  Eigen::VectorXd qdd_hat = Eigen::VectorXd::Zero(nu);
  Eigen::VectorXd jdot_u = Eigen::VectorXd::Zero(12);
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(nj);
  Eigen::VectorXd tau_pd = Eigen::VectorXd::Zero(nj), tau = Eigen::VectorXd::Zero(nj);
  Eigen::VectorXd tau_hold = Eigen::VectorXd::Zero(nj);  // the last static holding torque
  const whole_body::PostureBlend blend(blend_time);
  runtime::InputWait wait(node.shutdown_guard());
  wait.attach(*dyn_in);
  wait.attach(*bal_in);
  wait.attach(*ref_in);
  if (state_in) wait.attach(*state_in);
  wait.attach(*health.events());  // a producer's death wakes a waiting cycle
  runtime::PendingSample<msg::JointState> state;
  runtime::HeldInput<msg::ReferenceSample> held_ref;
  bool rejoined = false;
  std::uint64_t held_cycles = 0;
  runtime::DegradedServing serving(node);
  runtime::CycleBuffer<msg::BalanceCommand> bals;
  runtime::CycleBuffer<msg::ReferenceSample> refs;
  msg::BalanceCommand bal_sample{};
  msg::ReferenceSample ref_sample{};
  runtime::PendingSample<msg::DynamicsTerms> dyn;
  msg::TorqueCommand cmd{};
  cmd.n_joints(static_cast<std::uint32_t>(nj));
  msg::ContactForces cf{};
  cf.n_contacts(2);
  bool first = true, started = false;
  std::uint64_t failures = 0;
  double t_first = 0.0, t_prev = 0.0;
  // The posture controller's torque: a PD about the first cycle's pose on
  // top of the static holding torque of the current pose, g_q − J_qᵀ f̄,
  // with f̄ the least-norm contact wrenches that carry the weight (J_bᵀ f̄ =
  // g_b, the base rows of eq. (3) at rest).
  Eigen::Matrix<double, 6, 12> jbt;
  Eigen::Matrix<double, 6, 1> gb;
  Eigen::Matrix<double, 12, 1> fbar;
  Eigen::CompleteOrthogonalDecomposition<Eigen::Matrix<double, 6, 12>> cod(6, 12);
  auto posture = [&](const msg::DynamicsTerms& d) {
    for (int row = 0; row < 12; ++row) {
      for (int c = 0; c < 6; ++c) jbt(c, row) = d.contact_jacobian()[static_cast<std::size_t>(row * nu + c)];
    }
    for (int c = 0; c < 6; ++c) gb[c] = d.gravity()[static_cast<std::size_t>(c)];
    cod.compute(jbt);
    fbar = cod.solve(gb);
    for (int j = 0; j < nj; ++j) {
      const auto u = static_cast<std::size_t>(j);
      double jtf = 0.0;
      for (int row = 0; row < 12; ++row) {
        jtf += d.contact_jacobian()[static_cast<std::size_t>(row * nu + 6 + j)] * fbar[row];
      }
      const double hold = d.gravity()[u + 6] - jtf;
      tau_hold[j] = hold;
      tau_pd[j] = hold + kp_pd[u] * (q0[j] - d.joint_position()[u]) - kd_pd[u] * d.velocity()[u + 6];
    }
  };

  // What a whole-dynamics cycle was served without.
  constexpr unsigned kNoBal = 2u, kNoRef = 4u;
  // No dynamics: the posture PD about q⁰ with the last gains and the last
  // holding torque, on the sim's own joint state.
  auto serve_hold = [&](const msg::JointState& st) {
    const auto t0 = monotonic_ns();
    if (st.n_joints() != n || !control::all_finite(st.position().data(), n) ||
        !control::all_finite(st.velocity().data(), n)) {
      node.count_rejected();
      return;
    }
    for (int j = 0; j < nj; ++j) {
      const auto u = static_cast<std::size_t>(j);
      const double v = tau_hold[j] + kp_pd[u] * (q0[j] - st.position()[u]) - kd_pd[u] * st.velocity()[u];
      cmd.torque()[u] = std::clamp(std::isfinite(v) ? v : 0.0, -tau_max[u], tau_max[u]);
    }
    cmd.cycle(st.cycle());
    cmd.sim_time(st.sim_time());
    cmd.source_stamp_ns(st.stamp_ns());
    cmd.stamp_ns(monotonic_ns());
    cmd_out->write(cmd);
    cf.flags(runtime::kCycleDegraded);
    cf.blend(0.0);
    cf.cycle(st.cycle());
    cf.sim_time(st.sim_time());
    cf.stamp_ns(monotonic_ns());
    forces_out->write(cf);
    t_prev = st.sim_time();
    ++held_cycles;
    serving.note(true);  // without dynamics: degraded by definition
    const auto t1 = monotonic_ns();
    node.cycle_done(st.cycle(), st.sim_time(), t1 - t0, t1 - st.stamp_ns());
  };

  runtime::JoinDeadline join(join_deadline);
  constexpr std::int64_t kIdleWaitUs = 100'000;
  while (node.ok()) {
    if (!wait.wait(std::chrono::microseconds(join.timeout_us(monotonic_ns(), kIdleWaitUs)))) {
      node.tick();
      if (!join.started()) continue;  // else the join deadline passed: serve with what there is
    }
    health.update();
    while (bal_in->take(bal_sample)) {
      bals.store(bal_sample);
      health.saw(h_bal, bal_sample.cycle());
    }
    while (ref_in->take(ref_sample)) {
      refs.store(ref_sample);
      health.saw(h_ref, ref_sample.cycle());
    }
    node.count_missed(dyn.drain(*dyn_in));
    if (state_in) state.drain(*state_in);  // only served while the dynamics are missing
    if (dyn.pending()) health.saw(h_dyn, dyn.get().cycle());
    if (!dyn.pending()) {
      if (state.pending() && !first &&
          (!health.live(h_dyn) || !health.fresh(h_dyn, state.get().cycle()))) {
        if (state.get().cycle() == cmd.cycle()) {
          cmd.stamp_ns(monotonic_ns());  // a re-sent state: the same command
          cmd_out->write(cmd);
        } else {
          serve_hold(state.get());
        }
        state.clear();
      }
      continue;
    }
    const msg::DynamicsTerms& d = dyn.get();
    if (!first && d.cycle() < cmd.cycle()) {
      // Older than a cycle already served (held): the sim is past it.
      node.count_late();
      dyn.clear();
      continue;
    }
    if (!lockstep) {
      join.start(d.cycle(), d.source_stamp_ns(), runtime::period_of_state(d.cycle(), d.sim_time()), monotonic_ns());
    }
    // This cycle's samples only, in lock-step or while the join wait lasts.
    const bool exact = lockstep || join.open(monotonic_ns());
    unsigned degraded = 0;
    const msg::BalanceCommand* bal = bals.match(d.cycle(), exact);
    if (bal == nullptr || !health.fresh(h_bal, d.cycle())) {
      if (bal == nullptr && health.live(h_bal)) continue;  // wait for it
      bal = nullptr;  // the COP at the centre of the feet
      degraded |= kNoBal;
    }
    const msg::ReferenceSample* r = held_ref.pick(refs.match(d.cycle(), exact), health.live(h_ref));
    if (r == nullptr) continue;  // wait for it
    if (held_ref.held()) {
      degraded |= kNoRef;  // its producer is dead: the last one is held
    } else if (!health.fresh(h_ref, d.cycle())) {
      degraded |= kNoRef;  // stale (real time): the newest is held
    }
    if (!lockstep && degraded == 0 && (bal->cycle() != d.cycle() || r->cycle() != d.cycle())) {
      node.count_late();
    }
    dyn.clear();
    join.stop();
    if (!first && d.cycle() == cmd.cycle()) {
      // A re-sent cycle: the same command again (the integral of eq. (17)
      // and the QP's warm start advance once per cycle).
      cmd.stamp_ns(monotonic_ns());
      cmd_out->write(cmd);
      continue;
    }
    const auto t0 = monotonic_ns();
    if (d.nu() != static_cast<std::uint32_t>(nu) || d.n_contacts() != 2 || r->n_joints() != n ||
        !control::all_finite(d.joint_position().data(), n) ||
        !control::all_finite(d.velocity().data(), static_cast<std::size_t>(nu)) ||
        !control::all_finite(r->position().data(), n) || !control::all_finite(r->velocity().data(), n) ||
        !control::all_finite(r->acceleration().data(), n) ||
        (bal != nullptr && !control::all_finite(bal->cop().data(), 2))) {
      node.count_rejected();  // no command: the sim's watchdog decides
      continue;
    }
    // The state, as the ID model estimated it.
    for (int k = 0; k < 3; ++k) cur.base_position[k] = d.base_position()[static_cast<std::size_t>(k)];
    cur.base_orientation = Eigen::Quaterniond(d.base_orientation()[0], d.base_orientation()[1],
                                              d.base_orientation()[2], d.base_orientation()[3]);
    for (int j = 0; j < nj; ++j) cur.joint_positions[j] = d.joint_position()[static_cast<std::size_t>(j)];
    for (int i = 0; i < nu; ++i) cur.velocity[i] = d.velocity()[static_cast<std::size_t>(i)];
    if (first) {
      t_first = t_prev = d.sim_time();
      if (t_first > rejoin_time) {
        rejoined = rejoin_direct;
        std::printf("wbo '%s': first cycle %llu at t = %.3f s: joining a running loop (%s)\n",
                    node.name().c_str(), static_cast<unsigned long long>(d.cycle()), t_first,
                    rejoin_direct ? "the optimizer at once" : "posture PD, then the blend");
        std::fflush(stdout);
      }
      q0 = cur.joint_positions;
      // M is symmetric: its row-major layout read column-major is M itself.
      const Eigen::Map<const Eigen::MatrixXd> m(d.mass_matrix().data(), nu, nu);
      if (posture_diagonal || !joint_inertia.compute(m, posture_inertia)) {
        if (!posture_diagonal) {
          std::fprintf(stderr, "wbo '%s': cycle %llu: M is not positive definite: posture gains from M_jj\n",
                       node.name().c_str(), static_cast<unsigned long long>(d.cycle()));
        }
        posture_inertia = m.diagonal().tail(nj);
      }
      for (int j = 0; j < nj; ++j) {
        const double inertia = posture_inertia[j];
        kp_pd[static_cast<std::size_t>(j)] = inertia * posture_w * posture_w;
        kd_pd[static_cast<std::size_t>(j)] = 2.0 * posture_zeta * posture_w * inertia;
      }
      ref.state.base_position = cur.base_position;
      ref.state.base_orientation = cur.base_orientation;
      if (qp) {
        Eigen::Vector2d yaw;
        for (int f = 0; f < 2; ++f) {
          const double* R = d.contact_rotation().data() + 9 * f;
          yaw[f] = std::atan2(R[3], R[0]);  // R(1,0), R(0,0)
        }
        qp->set_foot_yaw(yaw);
      }
    }
    if (!started && (rejoined || d.sim_time() - t_first >= blend_start - 1e-9)) {
      // The optimizer takes over from here: eq. (16)'s initial foot COPs
      // are the measured ones of this moment, at rest under the posture
      // controller, and eq. (17)'s integral starts from zero.
      started = true;
      for (int f = 0; f < 2; ++f) {
        humanoid::Vector6 w;
        Eigen::Vector3d pt;
        for (int k = 0; k < 6; ++k) w[k] = d.measured_wrench()[static_cast<std::size_t>(6 * f + k)];
        for (int k = 0; k < 3; ++k) pt[k] = d.contact_point()[static_cast<std::size_t>(3 * f + k)];
        Eigen::Vector2d c(pt.x(), pt.y());
        humanoid::center_of_pressure(&w, &pt, 1, c);
        in.initial_cops.col(f) = c;
      }
      if (qp) {
        qp->wbo().reset_force_feedback();
      } else {
        wbo->reset_force_feedback();
      }
    }
    // The reference: joints from the reference topic, the base held.
    for (int j = 0; j < nj; ++j) {
      const auto u = static_cast<std::size_t>(j);
      ref.state.joint_positions[j] = r->position()[u];
      ref.state.velocity[6 + j] = r->velocity()[u];
      ref.acceleration[6 + j] = r->acceleration()[u];
    }
    whole_body::desired_accelerations(gains, ref, cur, qdd_hat);  // eq. (1)
    in.contact_jacobian = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        d.contact_jacobian().data(), 12, nu);
    for (int i = 0; i < 12; ++i) jdot_u[i] = d.contact_bias()[static_cast<std::size_t>(i)];
    consistency.apply(in.contact_jacobian, jdot_u, qdd_hat, in.desired_acceleration);  // eq. (2)
    in.mass_matrix = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        d.mass_matrix().data(), nu, nu);
    for (int i = 0; i < nu; ++i) {
      in.bias[i] = d.bias()[static_cast<std::size_t>(i)];
      in.external_force[i] = d.external_force()[static_cast<std::size_t>(i)];
    }
    for (int f = 0; f < 2; ++f) {
      for (int k = 0; k < 3; ++k) in.contact_points(k, f) = d.contact_point()[static_cast<std::size_t>(3 * f + k)];
    }
    for (int i = 0; i < 12; ++i) in.measured_wrenches[i] = d.measured_wrench()[static_cast<std::size_t>(i)];
    if (bal != nullptr) {
      in.desired_cop = Eigen::Vector2d(bal->cop()[0], bal->cop()[1]);
    } else {
      in.desired_cop = 0.5 * (in.contact_points.col(0) + in.contact_points.col(1)).head<2>();
    }
    in.dt = first || !started ? 0.0 : std::max(0.0, d.sim_time() - t_prev);
    posture(d);
    in.fallback_torque = tau_pd;
    const whole_body::WboStatus status = use_qp ? qp->solve(in, out) : wbo->solve(in, out);
    const bool failed = status != whole_body::WboStatus::kOk;
    if (failed) {
      node.count_rejected();
      if (++failures == 1 || failures % 1000 == 0) {
        std::fprintf(stderr, "wbo: cycle %llu: solve failed (%s; %llu so far): PD posture command sent\n",
                     static_cast<unsigned long long>(d.cycle()), whole_body::to_string(status),
                     static_cast<unsigned long long>(failures));
      }
    }
    // A rejoining instance is past the blend from its first cycle.
    const double tb = rejoined ? blend_time + 1.0 : d.sim_time() - t_first - blend_start;
    const double s = blend.weight(tb);
    blend.blend(tb, tau_pd, failed ? tau_pd : out.joint_torque, tau);
    for (int j = 0; j < nj; ++j) {
      const auto u = static_cast<std::size_t>(j);
      const double v = std::isfinite(tau[j]) ? tau[j] : tau_pd[j];
      cmd.torque()[u] = std::clamp(std::isfinite(v) ? v : 0.0, -tau_max[u], tau_max[u]);
    }
    t_prev = d.sim_time();
    first = false;
    cmd.cycle(d.cycle());
    cmd.sim_time(d.sim_time());
    cmd.source_stamp_ns(d.source_stamp_ns());
    cmd.stamp_ns(monotonic_ns());
    cmd_out->write(cmd);
    // What the optimizer chose against what the feet measure.
    Eigen::Vector2d cop_opt = in.desired_cop, cop_meas = in.desired_cop;
    {
      humanoid::Vector6 w[2], m[2];
      Eigen::Vector3d pt[2];
      for (int f = 0; f < 2; ++f) {
        for (int k = 0; k < 6; ++k) {
          w[f][k] = out.contact_wrenches[6 * f + k];
          m[f][k] = in.measured_wrenches[6 * f + k];
        }
        pt[f] = in.contact_points.col(f);
      }
      humanoid::center_of_pressure(w, pt, 2, cop_opt);
      humanoid::center_of_pressure(m, pt, 2, cop_meas);
    }
    for (int i = 0; i < 12; ++i) {
      cf.optimized()[static_cast<std::size_t>(i)] = std::isfinite(out.contact_wrenches[i]) ? out.contact_wrenches[i] : 0.0;
      cf.measured()[static_cast<std::size_t>(i)] = in.measured_wrenches[i];
    }
    cf.cop_desired({in.desired_cop.x(), in.desired_cop.y()});
    cf.cop_optimized({cop_opt.x(), cop_opt.y()});
    cf.cop_measured({cop_meas.x(), cop_meas.y()});
    cf.blend(s);
    cf.cost(std::isfinite(out.objective) ? out.objective : 0.0);
    cf.flags((failed ? msg::kWboFallback : 0u) | (degraded != 0 ? runtime::kCycleDegraded : 0u));
    cf.cycle(d.cycle());
    cf.sim_time(d.sim_time());
    cf.stamp_ns(monotonic_ns());
    forces_out->write(cf);
    if ((degraded & kNoRef) == 0) held_ref.keep(*r);
    serving.note(degraded != 0);
    const auto t1 = monotonic_ns();
    node.cycle_done(d.cycle(), d.sim_time(), t1 - t0, t1 - d.source_stamp_ns());
  }
  std::printf("wbo '%s': %llu cycles degraded in %llu episodes (%llu held without dynamics)\n",
              node.name().c_str(), static_cast<unsigned long long>(serving.cycles()),
              static_cast<unsigned long long>(serving.episodes()),
              static_cast<unsigned long long>(held_cycles));
  std::fflush(stdout);
}

}  // namespace skinwbc::wbo
