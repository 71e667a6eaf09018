/// skinwbc_id_model: the contact-free inverse dynamics τ_ID, cycle by cycle.
///
/// Reads:  joint_state (JointState), reference (ReferenceSample) — joined by cycle
/// Writes: tau_id (JointTorques) — τ_ID(q, q̇, q̈_des), the inverse-dynamics
///         term of Calandra eq. (12), with the state's cycle
///
/// Both models are queried at the state's measured q, q̇ and the
/// reference's q̈_des:
///
/// `model = rigid_body`: τ_ID = M(q) q̈_des + C(q, q̇) q̇ + g(q) (Calandra
///   eq. (1)'s τ_RBD) by the allocation-free recursive Newton–Euler of
///   sim/arm_rnea.h over the iCub arm, whose link masses and inertias are
///   scaled by `mass_scale` — 1 is the sim's own model (no friction, no end
///   stops: exactly sim::ArmModel::inverse_dynamics), any other value a
///   robot whose CAD is wrong, as real robots' are.
/// `model = gp`: the ID "learned from scratch with GPs" of Calandra IV-B —
///   the GP posterior mean of `model_file` (components/gp, Calandra eqs.
///   (8)-(10)), inputs [q(4), q̇(4), q̈(4)] in that order, outputs the 4
///   torques; such a file comes from components/id/id_dataset.h and
///   `skinwbc_train gp`. A file of other dimensions is refused at start-up,
///   naming it and what differs. `mass_scale` must stay 1 then.
///
/// A state or reference with NaN/Inf or the wrong size is rejected and
/// counted; nothing is published for it. The loop allocates nothing.
#include <cmath>
#include <exception>
#include <memory>
#include <string>

#include "components/control/joint_pd.h"
#include "components/gp/gp_model_file.h"
#include "components/gp/gp_regression.h"
#include "components/id/id_dataset.h"
#include "components/runtime/async_writer.h"
#include "components/runtime/clock.h"
#include "components/runtime/cycle_buffer.h"
#include "components/runtime/node.h"
#include "components/runtime/swap.h"
#include "sim/arm_params.h"
#include "sim/arm_rnea.h"

using namespace skinwbc;
using runtime::monotonic_ns;

int main(int argc, char** argv) {
  return runtime::run_component(argc, argv, "id_model", [](runtime::Node& node) {
    static_assert(id::kIdJoints == sim::kArmDof, "the ID data set and the arm disagree");
    constexpr std::size_t n = sim::kArmDof;
    auto& p = node.params();
    const bool use_gp = p.get_choice("model", "rigid_body", {"rigid_body", "gp"}) == "gp";
    const double mass_scale = p.get_double("mass_scale", 1.0, 0.1, 10.0);
    const std::string model_file = p.get_string("model_file", "");
    std::unique_ptr<gp::GpModel> gp_model;
    std::unique_ptr<sim::ArmRnea> rnea;
    if (use_gp) {
      if (model_file.empty()) {
        p.reject_component("model = gp needs parameter 'model_file' (a GP model file with " +
                           std::to_string(id::kIdInputs) + " inputs [q, qd, qdd] and " +
                           std::to_string(id::kIdOutputs) + " outputs, from skinwbc_train gp)");
      }
      if (mass_scale != 1.0) {
        p.reject("mass_scale", "1 with model = gp (mass_scale scales the rigid_body model only)");
      }
      try {
        gp_model = std::make_unique<gp::GpModel>(
            gp::load_model(model_file, id::kIdInputs, id::kIdOutputs));
      } catch (const std::exception& e) {
        p.reject("model_file", "a GP model file with " + std::to_string(id::kIdInputs) +
                                   " inputs [q(4), qd(4), qdd(4)] and " +
                                   std::to_string(id::kIdOutputs) + " outputs (" + e.what() + ")");
      }
    } else {
      if (!model_file.empty()) {
        p.reject("model_file", "no model_file with model = rigid_body (only model = gp reads one)");
      }
      sim::ArmParams arm = sim::icub_left_arm();
      sim::scale_link_masses(arm, mass_scale);  // a wrong CAD: links only
      rnea = std::make_unique<sim::ArmRnea>(arm);
    }
    std::unique_ptr<gp::GpWorkspace> ws;
    if (gp_model) ws = std::make_unique<gp::GpWorkspace>(*gp_model);
    const bool lockstep = p.get_choice("sync", "lockstep", {"lockstep", "latest"}) == "lockstep";
    auto state_in = node.reader<msg::JointState>(p.get_string("state_topic", "joint_state"),
                                                 runtime::qos::kControl);
    auto ref_in = node.reader<msg::ReferenceSample>(p.get_string("reference_topic", "reference"),
                                                    runtime::qos::kControl);
    auto out = std::make_unique<runtime::SlotOutput<msg::JointTorques>>(node, p.get_string("tau_id_topic", "tau_id"));
    p.finish();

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
    double x[id::kIdInputs] = {};  // [q, qd, qdd]: the GP's input order
    double* q = x;
    double* qd = x + n;
    double* qdd = x + 2 * n;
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
      for (std::size_t j = 0; j < n; ++j) {
        q[j] = st.position()[j];
        qd[j] = st.velocity()[j];
        qdd[j] = ref->acceleration()[j];
      }
      if (gp_model) {
        gp_model->predict(x, tau.torque().data(), nullptr, *ws);  // Calandra eqs. (9)-(10), mean
      } else {
        rnea->compute(q, qd, qdd, tau.torque().data());  // Calandra eqs. (1), (12)
      }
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
