/// skinwbc_humanoid_id: the humanoid's ID model process — root pose
/// estimation and the dynamics terms of the floating-base equation of
/// motion, cycle by cycle (Yamane et al. III-B, IV-A, IV-B).
///
/// Reads:  joint_state (JointState) — encoders q, q̇ and joint torques τ_J
///         foot_ft (FootWrenches) — the ankle F/T sensors
///         reference (ReferenceSample, optional: `reference_topic`) — the
///         reference pose, for the reference COM
///         all joined by cycle
/// Writes: dynamics (DynamicsTerms) — for the state's cycle
///
/// Each cycle:
///  1. Root pose from the contact points (eqs. 10-13, estimation/root_pose.h):
///     the 8 sole corners in the pelvis frame p_iʳ (forward kinematics of
///     the encoders) against their world positions p̂_i, which are fixed at
///     the first cycle — the feet flat on the ground z = 0, the pelvis above
///     (`initial_base_xy`) with no yaw: the reference stance, as the paper's
///     reference motion gives it.
///  2. Root velocity from the contact constraint J_c u = 0 (the feet do not
///     move): J_b u_b = −J_q q̇ in the least-squares sense.
///  3. M, c + g, g, J_c, J̇_c u, the COM and its velocity at that state
///     (sim/humanoid/humanoid_dynamics.h, a model whose masses are
///     `mass_scale` times the URDF's: a CAD that is off), with Yamane's
///     model-uncertainty handling (IV-B): the diagonal of M scaled by
///     `mass_matrix_scale` (1.3 in the paper), a constant COM offset so that
///     the COM is above the measured COP, and the external-force estimate
///     h = S τ_J⁰ + J_cᵀ f_c⁰ − g(q⁰) (eq. 14), both from the means over
///     the cycles of [estimate_time − estimate_window, estimate_time]
///     (2.5–2.8 s by default) while the optimizer holds the robot at rest;
///     0 and flagged (bit 1) until then. "At rest" is checked: if fewer
///     than 90 % of the window's cycles had a centre of pressure (both
///     feet loaded enough to define one), the robot was not standing still
///     and both estimates are refused, with a message: the model's COM and
///     h = 0 are kept (seen in real time on a 2-core VM, where the stance
///     shook: 11-67 COPs of 120, offsets of 0.8-2 m, |h| of 1500 N).
///  4. The measured contact wrenches: each ankle sample moved to its foot's
///     contact point (humanoid/foot_wrench.h).
///  5. The reference COM: the model's COM at the reference pose on the
///     first cycle's root pose, plus the offset; without a reference topic,
///     the COM when the estimates are made (the robot holds its pose).
///
/// Supervision (runtime/peer_health.h, docs/SUPERVISION.md): when the
/// supervisor reports the reference's producer dead, the last reference is
/// held (status flag kDegraded meanwhile) instead of waiting for it.
/// A restarted instance joins a running loop: its first cycle re-anchors
/// the root pose on the stance of that moment (feet flat on z = 0, pelvis
/// above `initial_base_xy` without yaw, as at the start: what drifted before
/// is forgotten), and if that first cycle comes after the start of the
/// IV-B window, the estimates are taken over a window of the same length
/// that starts `rejoin_settle` s (0.2) after it — h = 0 and flagged until
/// then, as during the first seconds of a run, which the optimizer stands
/// through.
///
/// A state or sensor sample with the wrong size or a non-finite value is
/// rejected and counted; nothing is published for it. If the contact
/// points are degenerate the previous root pose is kept (flag bit 0).
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include <Eigen/Dense>

#include "components/control/joint_pd.h"
#include "components/estimation/root_pose.h"
#include "components/humanoid/foot_wrench.h"
#include "components/runtime/async_writer.h"
#include "components/runtime/clock.h"
#include "components/runtime/cycle_buffer.h"
#include "components/runtime/node.h"
#include "components/runtime/peer_health.h"
#include "sim/humanoid/humanoid_dynamics.h"

using namespace skinwbc;
using runtime::monotonic_ns;
using sim::Foot;

namespace {

humanoid::FootProperties foot_properties(const sim::HumanoidDynamics& dyn, const std::string& link,
                                         double mass_scale) {
  const auto& l = dyn.robot().require_link(link, "foot");
  humanoid::FootProperties f;
  f.mass = l.mass * mass_scale;
  f.com = l.com;
  f.contact_point = dyn.options().feet.sole_center;
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  return runtime::run_component(argc, argv, "humanoid_id", [](runtime::Node& node) {
    auto& p = node.params();
    sim::HumanoidDynamicsOptions dopt;
    dopt.urdf_path = p.get_string("urdf", sim::kDefaultAtlasUrdf);
    dopt.mass_scale = p.get_double("mass_scale", 1.0, 0.1, 10.0);
    const double m_scale = p.get_double("mass_matrix_scale", 1.0, 0.1, 10.0);
    const bool com_from_cop = p.get_bool("com_offset_from_cop", true);
    const auto com_extra = p.get_vector("com_offset", {0.0, 0.0, 0.0}, 3, -1.0, 1.0);
    const bool estimate_h = p.get_bool("estimate_h", true);
    const double estimate_time = p.get_double("estimate_time", 2.8, 0.0, 60.0);
    const double estimate_window = p.get_double("estimate_window", 0.3, 0.0, 60.0);
    const auto base_xy = p.get_vector("initial_base_xy", {0.0, 0.0}, 2, -100.0, 100.0);
    const double rejoin_settle = p.get_double("rejoin_settle", 0.2, 0.0, 60.0);
    const bool lockstep = p.get_choice("sync", "lockstep", {"lockstep", "latest"}) == "lockstep";
    const std::string ref_topic = p.get_string("reference_topic", "reference");
    auto state_in = node.reader<msg::JointState>(p.get_string("state_topic", "joint_state"),
                                                 runtime::qos::kControl);
    auto ft_in = node.reader<msg::FootWrenches>(p.get_string("ft_topic", "foot_ft"),
                                                runtime::qos::kControl);
    std::unique_ptr<runtime::Reader<msg::ReferenceSample>> ref_in;
    if (!ref_topic.empty()) {
      ref_in = node.reader<msg::ReferenceSample>(ref_topic, runtime::qos::kControl);
    }
    auto out = std::make_unique<runtime::AsyncWriter<msg::DynamicsTerms>>(
        node.participant(), p.get_string("dynamics_topic", "dynamics"), runtime::qos::kControl);
    const int expect_readers = static_cast<int>(p.get_int("expect_readers", 2, 0, 64));
    std::unique_ptr<sim::HumanoidDynamics> dyn_ptr;
    try {
      dyn_ptr = std::make_unique<sim::HumanoidDynamics>(dopt);
    } catch (const std::exception& e) {
      p.reject("urdf", std::string("a humanoid URDF with feet 'l_foot' and 'r_foot' (") + e.what() + ")");
    }
    p.finish();
    runtime::PeerHealth health(node);
    const int h_ref = health.watch(ref_topic);
    sim::HumanoidDynamics& dyn = *dyn_ptr;
    const int nj = dyn.n_joints();
    const int nu = dyn.nu();
    if (nu > static_cast<int>(msg::kMaxDof) || nj > static_cast<int>(msg::kMaxJoints)) {
      p.reject_component("the robot has " + std::to_string(nu) + " DoF; DynamicsTerms holds " +
                         std::to_string(msg::kMaxDof));
    }
    const double g = dopt.gravity;
    const humanoid::FootProperties feet[2] = {
        foot_properties(dyn, dopt.feet.left_link, dopt.mass_scale),
        foot_properties(dyn, dopt.feet.right_link, dopt.mass_scale)};
    const std::string foot_link[2] = {dopt.feet.left_link, dopt.feet.right_link};

    node.require(*state_in, 1, "reader");
    node.require(*ft_in, 1, "reader");
    if (ref_in) node.require(*ref_in, 1, "reader");
    node.require(*out, expect_readers, "writer");
    if (!node.wait_for_peers()) return;
    node.set_state(runtime::LifecycleState::kActive);

    runtime::InputWait wait(node.shutdown_guard());
    wait.attach(*state_in);
    wait.attach(*ft_in);
    if (ref_in) wait.attach(*ref_in);
    wait.attach(*health.events());  // the reference's producer dying wakes a waiting cycle
    runtime::HeldInput<msg::ReferenceSample> held_ref;
    runtime::DegradedServing degraded(node);
    // The IV-B window; moved if the first cycle comes after its start.
    double est_start = estimate_time - estimate_window, est_end = estimate_time;
    runtime::CycleBuffer<msg::FootWrenches> fts;
    runtime::CycleBuffer<msg::ReferenceSample> refs;
    msg::FootWrenches ft_sample{};
    msg::ReferenceSample ref_sample{};
    runtime::PendingSample<msg::JointState> state;
    msg::DynamicsTerms d{};
    d.nu(static_cast<std::uint32_t>(nu));
    d.n_contacts(2);

    Eigen::VectorXd q(nj), qd(nj), qref(nj), zero_j = Eigen::VectorXd::Zero(nj);
    Eigen::Matrix<double, 3, 8> ref_points, root_points;
    estimation::RootPose pose;
    Eigen::Vector3d base_pos(base_xy[0], base_xy[1], 0.8);
    Eigen::Quaterniond base_quat = Eigen::Quaterniond::Identity();
    Eigen::Vector3d first_pos = base_pos;
    Eigen::Quaterniond first_quat = base_quat;
    Eigen::Matrix<double, 12, 6> Jb;
    Eigen::Matrix<double, 12, 1> rhs;
    Eigen::Matrix<double, 6, 1> ub;
    Eigen::ColPivHouseholderQR<Eigen::Matrix<double, 12, 6>> qr(12, 6);
    Eigen::VectorXd h = Eigen::VectorXd::Zero(nu), Stau(nu);
    Eigen::Vector3d com_offset(com_extra[0], com_extra[1], com_extra[2]);
    Eigen::Vector3d com_ref_fixed = Eigen::Vector3d::Zero();
    humanoid::Vector6 sensor, wrench[2];
    Eigen::Vector3d cpoint[2];
    bool first = true, estimated = false, published = false;
    Eigen::VectorXd h_sum = Eigen::VectorXd::Zero(nu);
    Eigen::Vector2d cop_sum = Eigen::Vector2d::Zero();
    int h_count = 0, cop_count = 0;

    auto corners_in_root = [&] {
      int k = 0;
      for (Foot f : {Foot::kLeft, Foot::kRight}) {
        for (const auto& c : dyn.sole_corners_base(f)) root_points.col(k++) = c;
      }
    };

    while (node.ok()) {
      if (!wait.wait(std::chrono::milliseconds(100))) {
        node.tick();
        continue;
      }
      health.update();
      while (ft_in->take(ft_sample)) fts.store(ft_sample);
      if (ref_in) {
        while (ref_in->take(ref_sample)) {
          refs.store(ref_sample);
          health.saw(h_ref, ref_sample.cycle());
        }
      }
      node.count_missed(state.drain(*state_in));
      if (!state.pending()) continue;
      const msg::JointState& st = state.get();
      const msg::FootWrenches* ft = fts.match(st.cycle(), lockstep);
      if (ft == nullptr) continue;
      const msg::ReferenceSample* ref = nullptr;
      if (ref_in) {
        // Its producer dead, the last one is held; alive, it is waited for.
        ref = held_ref.pick(refs.match(st.cycle(), lockstep), health.live(h_ref));
        if (ref == nullptr) continue;
      }
      state.clear();
      if (published && st.cycle() == d.cycle()) {
        // The sim re-sent a state nobody answered in time: answer it again,
        // unchanged, so the estimates' averages and the first-cycle set-up
        // see each cycle once (and lock-step runs stay bit-identical).
        d.stamp_ns(monotonic_ns());
        out->write(d);
        continue;
      }
      const auto t0 = monotonic_ns();
      const auto n = static_cast<std::size_t>(nj);
      if (st.n_joints() != n || !control::all_finite(st.position().data(), n) ||
          !control::all_finite(st.velocity().data(), n) || !control::all_finite(st.torque().data(), n) ||
          ft->n_feet() != 2 || !control::all_finite(ft->force().data(), 6) ||
          !control::all_finite(ft->torque().data(), 6) ||
          (ref != nullptr && (ref->n_joints() != n || !control::all_finite(ref->position().data(), n)))) {
        node.count_rejected();
        continue;
      }
      for (int j = 0; j < nj; ++j) {
        q[j] = st.position()[j];
        qd[j] = st.velocity()[j];
      }
      // 1. Root pose (eqs. 10-13).
      dyn.set_state(base_pos, base_quat, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), q, zero_j);
      corners_in_root();
      std::uint32_t flags = 0;
      if (first && st.sim_time() > est_start + 1e-9) {
        // Joining a running loop (a restart) after the window began.
        est_start = st.sim_time() + rejoin_settle;
        est_end = est_start + estimate_window;
        std::printf("humanoid_id: first cycle %llu at t = %.3f s: estimates over [%.3f, %.3f] s\n",
                    static_cast<unsigned long long>(st.cycle()), st.sim_time(), est_start, est_end);
        std::fflush(stdout);
      }
      if (first) {
        // The reference stance: soles flat on z = 0, pelvis at (x0, y0)
        // without yaw. The rotation takes the soles' mean normal (pelvis
        // frame) to world z by the shortest arc.
        Eigen::Vector3d n_root = Eigen::Vector3d::Zero();
        for (const auto& link : foot_link) {
          n_root += (base_quat.conjugate() * Eigen::Quaterniond(dyn.link_pose(link).linear())) *
                    Eigen::Vector3d::UnitZ();
        }
        const Eigen::Quaterniond R0 = Eigen::Quaterniond::FromTwoVectors(n_root.normalized(),
                                                                          Eigen::Vector3d::UnitZ());
        ref_points = R0.toRotationMatrix() * root_points;
        const double z = ref_points.row(2).mean();
        ref_points.row(2).array() -= z;
        ref_points.row(0).array() += base_xy[0];
        ref_points.row(1).array() += base_xy[1];
      }
      try {
        estimation::estimate_root_pose(ref_points, root_points, pose);
        base_quat = Eigen::Quaterniond(pose.R).normalized();
        base_pos = pose.r;
      } catch (const std::exception&) {
        flags |= msg::kEstimateDegenerate;  // keep the previous pose
      }
      // 2. Root velocity from J_c u = 0.
      dyn.set_state(base_pos, base_quat, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), q, zero_j);
      rhs.setZero();
      for (int f = 0; f < 2; ++f) {
        const auto& J = dyn.contact_jacobian(f == 0 ? Foot::kLeft : Foot::kRight);
        Jb.middleRows<6>(6 * f) = J.leftCols<6>();
        rhs.segment<6>(6 * f) = -J.rightCols(nj) * qd;
      }
      qr.compute(Jb);
      ub = qr.solve(rhs);
      const Eigen::Vector3d w = ub.head<3>(), v = ub.tail<3>();
      // 5 (first part). The reference COM, before the state is set.
      if (ref != nullptr) {
        for (int j = 0; j < nj; ++j) qref[j] = ref->position()[j];
        dyn.set_state(first ? base_pos : first_pos, first ? base_quat : first_quat,
                      Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), qref, zero_j);
        const Eigen::Vector3d c = dyn.com_position();
        for (int k = 0; k < 3; ++k) d.com_reference()[static_cast<std::size_t>(k)] = c[k];
      }
      // 3. The dynamics terms at the estimated state.
      dyn.set_state(base_pos, base_quat, w, v, q, qd);
      const auto& M = dyn.mass_matrix();
      const auto& bias = dyn.bias();
      const auto& grav = dyn.gravity();
      for (int f = 0; f < 2; ++f) {
        const Foot foot = f == 0 ? Foot::kLeft : Foot::kRight;
        const auto& J = dyn.contact_jacobian(foot);
        const auto& Jdu = dyn.contact_jacobian_bias(foot);
        for (int r = 0; r < 6; ++r) {
          for (int c = 0; c < nu; ++c) {
            d.contact_jacobian()[static_cast<std::size_t>((6 * f + r) * nu + c)] = J(r, c);
          }
          d.contact_bias()[static_cast<std::size_t>(6 * f + r)] = Jdu[r];
        }
        cpoint[f] = dyn.contact_point(foot);
        const Eigen::Isometry3d X = dyn.link_pose(foot_link[f]);
        for (int k = 0; k < 3; ++k) {
          d.contact_point()[static_cast<std::size_t>(3 * f + k)] = cpoint[f][k];
          for (int l = 0; l < 3; ++l) {
            d.contact_rotation()[static_cast<std::size_t>(9 * f + 3 * k + l)] = X.linear()(k, l);
          }
        }
        // 4. The measured contact wrench of this foot.
        for (int k = 0; k < 3; ++k) {
          sensor[k] = ft->force()[static_cast<std::size_t>(3 * f + k)];
          sensor[3 + k] = ft->torque()[static_cast<std::size_t>(3 * f + k)];
        }
        wrench[f] = humanoid::contact_wrench_from_ankle(X, sensor, feet[f], g);
        for (int k = 0; k < 6; ++k) d.measured_wrench()[static_cast<std::size_t>(6 * f + k)] = wrench[f][k];
      }
      Eigen::Vector3d com = dyn.com_position();  // includes the fixed `com_offset` option (0 here)
      if (first) {
        first_pos = base_pos;
        first_quat = base_quat;
      }
      // Yamane IV-B: the robot stands at rest under the posture controller
      // first; over [estimate_time − estimate_window, estimate_time] the
      // mean COP (its COM is above it; the model's COM height is taken as
      // right) and the mean of eq. (14)'s h are taken. Cycle 0 will not do:
      // no torque has been applied yet, so the joints are not in static
      // equilibrium and the ankle sensors read something else.
      if (!estimated) {
        const double t = st.sim_time();
        if (t >= est_start - 1e-9) {
          Eigen::Vector2d cop;
          if (humanoid::center_of_pressure(wrench, cpoint, 2, cop)) {
            cop_sum += cop - com.head<2>();
            ++cop_count;
          }
          Stau.setZero();
          for (int j = 0; j < nj; ++j) Stau[6 + j] = st.torque()[static_cast<std::size_t>(j)];
          Stau -= grav;
          h_sum += Stau;
          for (int f = 0; f < 2; ++f) {
            h_sum.noalias() += dyn.contact_jacobian(f == 0 ? Foot::kLeft : Foot::kRight).transpose() * wrench[f];
          }
          ++h_count;
        }
        if (t >= est_end - 1e-9) {
          estimated = true;
          if (cop_count < 0.9 * h_count) {
            std::printf("humanoid_id: at t = %.3f s: estimates refused: only %d of %d cycles of the window had "
                        "a centre of pressure (expected >= 90 %%: the robot at rest on both feet); keeping the "
                        "model's COM and h = 0\n",
                        t, cop_count, h_count);
          } else {
            if (com_from_cop && cop_count > 0) com_offset.head<2>() += cop_sum / static_cast<double>(cop_count);
            if (estimate_h) h = h_sum / static_cast<double>(h_count);  // eq. (14)
            std::printf("humanoid_id: at t = %.3f s: COM offset (%.4f, %.4f, %.4f) m from %d COPs in %d cycles; "
                        "h %s (|h| base %.2f, joints %.2f)\n",
                        t, com_offset.x(), com_offset.y(), com_offset.z(), cop_count, h_count,
                        estimate_h ? "estimated" : "not estimated", h.head<6>().norm(), h.tail(nj).norm());
          }
          std::fflush(stdout);
        }
        com_ref_fixed = com + com_offset;  // held from here on
        flags |= msg::kModelEstimating;
      }
      com += com_offset;
      const Eigen::Vector3d vcom = dyn.com_velocity();
      if (ref != nullptr) {
        for (int k = 0; k < 3; ++k) d.com_reference()[static_cast<std::size_t>(k)] += com_offset[k];
      } else {
        for (int k = 0; k < 3; ++k) d.com_reference()[static_cast<std::size_t>(k)] = com_ref_fixed[k];
      }
      for (int r = 0; r < nu; ++r) {
        for (int c = 0; c < nu; ++c) {
          d.mass_matrix()[static_cast<std::size_t>(r * nu + c)] = M(r, c) * (r == c ? m_scale : 1.0);
        }
        d.bias()[static_cast<std::size_t>(r)] = bias[r];
        d.gravity()[static_cast<std::size_t>(r)] = grav[r];
        d.external_force()[static_cast<std::size_t>(r)] = h[r];
      }
      for (int k = 0; k < 3; ++k) {
        d.velocity()[static_cast<std::size_t>(k)] = w[k];
        d.velocity()[static_cast<std::size_t>(3 + k)] = v[k];
        d.base_position()[static_cast<std::size_t>(k)] = base_pos[k];
        d.com()[static_cast<std::size_t>(k)] = com[k];
        d.com_velocity()[static_cast<std::size_t>(k)] = vcom[k];
      }
      for (int j = 0; j < nj; ++j) {
        d.velocity()[static_cast<std::size_t>(6 + j)] = qd[j];
        d.joint_position()[static_cast<std::size_t>(j)] = q[j];
        d.joint_torque()[static_cast<std::size_t>(j)] = st.torque()[static_cast<std::size_t>(j)];
      }
      d.base_orientation({base_quat.w(), base_quat.x(), base_quat.y(), base_quat.z()});
      d.total_mass(dyn.total_mass());
      d.estimate_rms(pose.rms_residual);
      d.flags(flags);
      first = false;
      if (!control::all_finite(d.mass_matrix().data(), static_cast<std::size_t>(nu * nu)) ||
          !control::all_finite(d.bias().data(), static_cast<std::size_t>(nu)) ||
          !control::all_finite(d.contact_jacobian().data(), static_cast<std::size_t>(12 * nu))) {
        node.count_rejected();
        continue;
      }
      d.cycle(st.cycle());
      d.sim_time(st.sim_time());
      d.source_stamp_ns(st.stamp_ns());
      d.stamp_ns(monotonic_ns());
      out->write(d);
      published = true;
      if (ref != nullptr && !held_ref.held()) held_ref.keep(*ref);
      degraded.note(held_ref.held());
      const auto t1 = monotonic_ns();
      node.cycle_done(st.cycle(), st.sim_time(), t1 - t0, t1 - st.stamp_ns());
    }
    std::printf("humanoid_id '%s': %llu cycles with the reference held\n", node.name().c_str(),
                static_cast<unsigned long long>(degraded.cycles()));
    std::fflush(stdout);
  });
}
