/// skinwbc_gp_expert: one contact expert of the mixture of contacts.
///
/// Reads:  joint_state (JointState), ft (Wrench), experts (ExpertActivation)
///         — joined by cycle
/// Writes: tau_cm (ContactTorque) — for every cycle: τ_CM,j = f_j(q, F) with
///         its predictive variance when the gating selects expert j
///         (Calandra eqs. 6, 9-10), zero with `active = 0` when it does not,
///         so the optimizer can join every cycle
///
/// f_j is an exact GP (components/gp) loaded from `model`: inputs [q, F]
/// (`input = q_force`: 4 joint angles and the 3 force components) or
/// [q, F, T] (`input = q_wrench`), outputs the 4 joint torques. A model of
/// another dimension is refused at start-up naming the file and what
/// differs; inputs with NaN/Inf are rejected and counted, never predicted.
#include <cmath>

#include "components/control/joint_pd.h"
#include "components/gp/gp_model_file.h"
#include "components/gp/gp_regression.h"
#include "components/runtime/async_writer.h"
#include "components/runtime/clock.h"
#include "components/runtime/cycle_buffer.h"
#include "components/runtime/node.h"
#include "components/runtime/swap.h"

using namespace skinwbc;
using runtime::monotonic_ns;

int main(int argc, char** argv) {
  return runtime::run_component(argc, argv, "gp_expert", [](runtime::Node& node) {
    auto& p = node.params();
    constexpr int kJoints = 4;
    const auto expert = static_cast<std::uint32_t>(p.get_int("expert_id", 0, 0, 31));
    const bool with_torque = p.get_choice("input", "q_force", {"q_force", "q_wrench"}) == "q_wrench";
    const int n_inputs = kJoints + (with_torque ? 6 : 3);
    const bool lockstep = p.get_choice("sync", "lockstep", {"lockstep", "latest"}) == "lockstep";
    const std::string model_path = p.get_string("model", "");
    if (model_path.empty()) p.reject_component("missing required parameter 'model' (a GP model file)");
    std::unique_ptr<gp::GpModel> model;
    try {
      model = std::make_unique<gp::GpModel>(gp::load_model(model_path, n_inputs, kJoints));
    } catch (const std::runtime_error& e) {
      p.reject("model", "a GP model file with " + std::to_string(n_inputs) + " inputs and " +
                            std::to_string(kJoints) + " outputs (" + e.what() + ")");
    }
    gp::GpWorkspace ws(*model);
    auto state_in = node.reader<msg::JointState>(p.get_string("state_topic", "joint_state"),
                                                 runtime::qos::kControl);
    auto ft_in = node.reader<msg::Wrench>(p.get_string("ft_topic", "ft"), runtime::qos::kControl);
    auto gate_in = node.reader<msg::ExpertActivation>(p.get_string("experts_topic", "experts"),
                                                      runtime::qos::kControl);
    auto out = std::make_unique<runtime::SlotOutput<msg::ContactTorque>>(node, p.get_string("tau_cm_topic", "tau_cm"));
    p.finish();

    node.require(*state_in, 1, "reader");
    node.require(*ft_in, 1, "reader");
    node.require(*gate_in, 1, "reader");
    node.require(*out, 1, "writer");
    if (!node.wait_for_peers()) return;
    node.set_state(runtime::LifecycleState::kActive);

    runtime::InputWait wait(node.shutdown_guard());
    wait.attach(*state_in);
    wait.attach(*ft_in);
    wait.attach(*gate_in);
    runtime::CycleBuffer<msg::Wrench, 16> wrenches;
    runtime::CycleBuffer<msg::ExpertActivation, 16> gates;
    msg::Wrench w{};
    msg::ExpertActivation g{};
    runtime::PendingSample<msg::JointState> state;
    msg::ContactTorque tcm{};
    tcm.n_joints(kJoints);
    tcm.expert_id(expert);
    double x[10] = {};
    double mean[kJoints] = {}, var[kJoints] = {};
    while (node.ok()) {
      if (!wait.wait(std::chrono::milliseconds(100))) {
        node.tick();
        continue;
      }
      while (ft_in->take(w)) wrenches.store(w);
      while (gate_in->take(g)) gates.store(g);
      node.count_missed(state.drain(*state_in));
      if (!state.pending()) continue;
      const msg::JointState& st = state.get();
      const msg::Wrench* wr = wrenches.match(st.cycle(), lockstep);
      const msg::ExpertActivation* ga = gates.match(st.cycle(), lockstep);
      if (wr == nullptr || ga == nullptr) continue;  // wait for them
      state.clear();
      const auto t0 = monotonic_ns();
      for (int j = 0; j < kJoints; ++j) x[j] = st.position()[j];
      for (int i = 0; i < 3; ++i) {
        x[kJoints + i] = wr->force()[i];
        if (with_torque) x[kJoints + 3 + i] = wr->torque()[i];
      }
      if (st.n_joints() != kJoints || !control::all_finite(x, static_cast<std::size_t>(n_inputs))) {
        node.count_rejected();
        continue;
      }
      const bool active = (ga->mask() >> expert) & 1u;
      if (active) {
        model->predict(x, mean, var, ws);  // Calandra eqs. (9)-(10)
      } else {
        for (int j = 0; j < kJoints; ++j) mean[j] = var[j] = 0.0;
      }
      if (!control::all_finite(mean, kJoints)) {
        node.count_rejected();
        continue;
      }
      for (int j = 0; j < kJoints; ++j) {
        tcm.torque()[j] = mean[j];
        tcm.variance()[j] = var[j];
      }
      tcm.active(active ? 1u : 0u);
      tcm.cycle(st.cycle());
      tcm.sim_time(st.sim_time());
      tcm.stamp_ns(monotonic_ns());
      out->write(tcm);
      const auto t1 = monotonic_ns();
      node.cycle_done(st.cycle(), st.sim_time(), t1 - t0, t1 - st.stamp_ns());
    }
  });
}
