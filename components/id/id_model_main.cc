/// skinwbc_id_model: the contact-free inverse dynamics τ_ID, cycle by cycle.
///
/// Reads:  joint_state (JointState), reference (ReferenceSample) — joined by cycle
/// Writes: tau_id (JointTorques) — τ_ID = M(q) q̈_des + C(q, q̇) q̇ + g(q), the
///         rigid-body term of Calandra eq. (12), with the state's cycle
///
/// `model = rigid_body`: a Simbody model of the iCub arm whose link masses
/// and inertias are scaled by `mass_scale` — 1 is the sim's own model, any
/// other value a robot whose CAD is wrong, as real robots' are. (The
/// learned GP variant of Calandra IV-B comes with the training tools.)
/// A state or reference with NaN/Inf or the wrong size is rejected and
/// counted; nothing is published for it.
#include <cmath>

#include "components/control/joint_pd.h"
#include "components/runtime/async_writer.h"
#include "components/runtime/clock.h"
#include "components/runtime/cycle_buffer.h"
#include "components/runtime/node.h"
#include "sim/arm_model.h"
#include "sim/arm_params.h"

using namespace skinwbc;
using runtime::monotonic_ns;

int main(int argc, char** argv) {
  return runtime::run_component(argc, argv, "id_model", [](runtime::Node& node) {
    auto& p = node.params();
    p.get_choice("model", "rigid_body", {"rigid_body"});
    const double mass_scale = p.get_double("mass_scale", 1.0, 0.1, 10.0);
    const bool lockstep = p.get_choice("sync", "lockstep", {"lockstep", "latest"}) == "lockstep";
    auto state_in = node.reader<msg::JointState>(p.get_string("state_topic", "joint_state"),
                                                 runtime::qos::kControl);
    auto ref_in = node.reader<msg::ReferenceSample>(p.get_string("reference_topic", "reference"),
                                                    runtime::qos::kControl);
    auto out = std::make_unique<runtime::AsyncWriter<msg::JointTorques>>(
        node.participant(), p.get_string("tau_id_topic", "tau_id"), runtime::qos::kControl);
    p.finish();
    sim::ArmParams arm = sim::icub_left_arm();
    for (auto& link : arm.links) {
      link.mass *= mass_scale;
      link.inertia.xx *= mass_scale;
      link.inertia.yy *= mass_scale;
      link.inertia.zz *= mass_scale;
      link.inertia.xy *= mass_scale;
      link.inertia.xz *= mass_scale;
      link.inertia.yz *= mass_scale;
    }
    const sim::ArmModel model(arm);
    constexpr std::size_t n = sim::kArmDof;

    node.require(*state_in, 1, "reader");
    node.require(*ref_in, 1, "reader");
    node.require(*out, 1, "writer");
    if (!node.wait_for_peers()) return;
    node.set_state(runtime::LifecycleState::kActive);

    runtime::InputWait wait(node.shutdown_guard());
    wait.attach(*state_in);
    wait.attach(*ref_in);
    runtime::CycleBuffer<msg::ReferenceSample> refs;
    msg::ReferenceSample ref_sample{};
    runtime::PendingSample<msg::JointState> state;
    msg::JointTorques tau{};
    tau.n_joints(n);
    while (node.ok()) {
      if (!wait.wait(std::chrono::milliseconds(100))) {
        node.tick();
        continue;
      }
      while (ref_in->take(ref_sample)) refs.store(ref_sample);
      node.count_missed(state.drain(*state_in));
      if (!state.pending()) continue;
      const msg::JointState& st = state.get();
      const msg::ReferenceSample* ref = refs.match(st.cycle(), lockstep);
      if (ref == nullptr) continue;
      state.clear();
      const auto t0 = monotonic_ns();
      if (st.n_joints() != n || ref->n_joints() != n || !control::all_finite(st.position().data(), n) ||
          !control::all_finite(st.velocity().data(), n) ||
          !control::all_finite(ref->acceleration().data(), n)) {
        node.count_rejected();
        continue;
      }
      sim::ArmModel::Vec q{}, qd{}, qdd{};
      for (std::size_t j = 0; j < n; ++j) {
        q[j] = st.position()[j];
        qd[j] = st.velocity()[j];
        qdd[j] = ref->acceleration()[j];
      }
      const auto t = model.inverse_dynamics(q, qd, qdd);
      for (std::size_t j = 0; j < n; ++j) tau.torque()[j] = t[j];
      if (!control::all_finite(tau.torque().data(), n)) {
        node.count_rejected();
        continue;
      }
      tau.cycle(st.cycle());
      tau.sim_time(st.sim_time());
      tau.stamp_ns(monotonic_ns());
      out->write(tau);
      const auto t1 = monotonic_ns();
      node.cycle_done(st.cycle(), st.sim_time(), t1 - t0, t1 - st.stamp_ns());
    }
  });
}
