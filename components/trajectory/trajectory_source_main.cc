/// skinwbc_trajectory_source: publishes the reference for every cycle.
///
/// Reads:  joint_state (JointState) — the sim's clock
/// Writes: reference (ReferenceSample) — q_des, q̇_des, q̈_des for a cycle
///
/// On the state of cycle k it publishes the reference of cycle k + 1 (at
/// sim time t_k + dt), one cycle ahead, so the optimizer already holds it
/// when state k + 1 arrives: the loop's critical path stays sim → optimizer
/// → sim. A state that does not directly follow the previous one — the
/// first, a re-send (the sim repeats a state until it is answered), or a
/// jump — also gets its own cycle's reference again, so a reference lost to
/// a reader that matched late or overflowed is always recovered.
#include <cmath>

#include "components/runtime/async_writer.h"
#include "components/runtime/clock.h"
#include "components/runtime/node.h"
#include "components/trajectory/periodic_trajectory.h"

using namespace skinwbc;
using runtime::monotonic_ns;

int main(int argc, char** argv) {
  return runtime::run_component(argc, argv, "trajectory_source", [](runtime::Node& node) {
    auto& p = node.params();
    const auto n = static_cast<std::size_t>(p.get_int("n_joints", 4, 1, msg::kMaxJoints));
    trajectory::PeriodicTrajectoryParams tp;
    tp.center = p.require_vector("center", n, -2 * M_PI, 2 * M_PI);
    tp.amplitude = p.require_vector("amplitude", n, 0.0, M_PI);
    tp.frequency = p.require_vector("frequency", n, 0.0, 20.0);
    tp.phase = p.require_vector("phase", n, -2 * M_PI, 2 * M_PI);
    tp.ramp_time = p.get_double("ramp_time", 1.0, 0.0, 60.0);
    const double dt = p.get_double("dt", 0.001, 1e-5, 0.1);  // must equal the sim's dt
    auto state_in = node.reader<msg::JointState>(p.get_string("state_topic", "joint_state"),
                                                 runtime::qos::kControl);
    // Fast DDS's write allocates; the loop thread hands the sample over.
    auto ref_out = std::make_unique<runtime::AsyncWriter<msg::ReferenceSample>>(
        node.participant(), p.get_string("reference_topic", "reference"), runtime::qos::kControl);
    p.finish();
    const trajectory::PeriodicTrajectory traj(tp);

    node.require(*state_in, 1, "reader");
    node.require(*ref_out, 1, "writer");
    if (!node.wait_for_peers()) return;
    node.set_state(runtime::LifecycleState::kActive);

    runtime::InputWait wait(node.shutdown_guard());
    wait.attach(*state_in);
    msg::JointState st{};
    msg::ReferenceSample ref{};
    ref.n_joints(static_cast<uint32_t>(n));
    auto publish = [&](std::uint64_t cycle, double t) {
      traj.sample(t, ref.position().data(), ref.velocity().data(), ref.acceleration().data());
      ref.cycle(cycle);
      ref.sim_time(t);
      ref.stamp_ns(monotonic_ns());
      ref_out->write(ref);
    };
    bool any = false;
    std::uint64_t last_state = 0;  // cycle of the previous state
    while (node.ok()) {
      if (!wait.wait(std::chrono::milliseconds(100))) {
        node.tick();
        continue;
      }
      while (state_in->take(st)) {
        const auto t0 = monotonic_ns();
        const std::uint64_t k = st.cycle();
        // The reference of cycle c is always sampled at c * dt, whichever
        // state triggered it, so a re-published cycle is bit-identical.
        if (!any || k != last_state + 1) publish(k, static_cast<double>(k) * dt);
        publish(k + 1, static_cast<double>(k + 1) * dt);
        any = true;
        last_state = k;
        const auto t1 = monotonic_ns();
        node.cycle_done(k, st.sim_time(), t1 - t0, t1 - st.stamp_ns());
      }
    }
  });
}
