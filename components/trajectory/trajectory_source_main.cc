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
///
/// Parameters:
///   source       periodic | motion                              (periodic)
///   dt           s, must equal the sim's dt                      (0.001)
///   state_topic, reference_topic                   (joint_state, reference)
/// source = periodic (PeriodicTrajectory):
///   n_joints (4), center, amplitude, frequency, phase (n_joints each), ramp_time (1)
/// source = motion (MotionTrajectory, docs/MOTION.md):
///   motion_file  a motion file; a relative path is taken relative to the
///                graph file's directory (e.g. "motions/teapot.motion" in deploy/)
///   joint_names  the robot's joints in the order of the state and the
///                reference, comma or space separated; n_joints = their count
///   start_time   s, sim time at which the motion's t = 0 plays; before it
///                the reference holds the initial pose                   (0)
///   The offsets (Yamane Sec. V-A) come from the FIRST joint_state received:
///   its positions are the actual initial pose; joints the file does not
///   list are held there.
#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "components/runtime/async_writer.h"
#include "components/runtime/clock.h"
#include "components/runtime/node.h"
#include "components/trajectory/motion_file.h"
#include "components/trajectory/periodic_trajectory.h"

using namespace skinwbc;
using runtime::monotonic_ns;

namespace {

std::vector<std::string> split_names(std::string s) {
  std::replace(s.begin(), s.end(), ',', ' ');
  std::istringstream in(s);
  std::vector<std::string> out;
  std::string tok;
  while (in >> tok) out.push_back(tok);
  return out;
}

/// A relative path is relative to the directory of the graph file.
std::string resolve_against_graph(const std::string& path, const std::string& graph_file) {
  if (path.empty() || path.front() == '/') return path;
  const auto slash = graph_file.find_last_of('/');
  return slash == std::string::npos ? path : graph_file.substr(0, slash + 1) + path;
}

}  // namespace

int main(int argc, char** argv) {
  return runtime::run_component(argc, argv, "trajectory_source", [](runtime::Node& node) {
    auto& p = node.params();
    const bool motion_mode = p.get_choice("source", "periodic", {"periodic", "motion"}) == "motion";
    std::size_t n = 0;
    std::optional<trajectory::PeriodicTrajectory> periodic;
    std::optional<trajectory::MotionTrajectory> motion;
    double start_time = 0.0;
    if (!motion_mode) {
      n = static_cast<std::size_t>(p.get_int("n_joints", 4, 1, msg::kMaxJoints));
      trajectory::PeriodicTrajectoryParams tp;
      tp.center = p.require_vector("center", n, -2 * M_PI, 2 * M_PI);
      tp.amplitude = p.require_vector("amplitude", n, 0.0, M_PI);
      tp.frequency = p.require_vector("frequency", n, 0.0, 20.0);
      tp.phase = p.require_vector("phase", n, -2 * M_PI, 2 * M_PI);
      tp.ramp_time = p.get_double("ramp_time", 1.0, 0.0, 60.0);
      periodic.emplace(tp);
    } else {
      const std::string names_text = p.get_string("joint_names", "");
      if (names_text.empty()) {
        p.reject_component(
            "source = motion needs parameter 'joint_names' (the robot's joints, "
            "comma separated, in the order of the joint state)");
      }
      const std::vector<std::string> names = split_names(names_text);
      if (names.empty() || names.size() > msg::kMaxJoints) {
        p.reject("joint_names", "1 to " + std::to_string(msg::kMaxJoints) + " joint names, got " +
                                    std::to_string(names.size()));
      }
      for (std::size_t a = 0; a < names.size(); ++a) {
        if (std::count(names.begin(), names.end(), names[a]) > 1) {
          p.reject("joint_names",
                   "distinct joint names ('" + names[a] + "' appears more than once)");
        }
      }
      n = names.size();
      const std::string file = p.get_string("motion_file", "");
      if (file.empty()) {
        p.reject_component(
            "source = motion needs parameter 'motion_file' (a motion file, "
            "docs/MOTION.md; relative to the graph file's directory)");
      }
      start_time = p.get_double("start_time", 0.0, 0.0, 1e6);
      const std::string path = resolve_against_graph(file, node.graph().file);
      try {
        const trajectory::Motion m = trajectory::load_motion(path);
        motion.emplace(m, trajectory::bind(m, names));
      } catch (const std::invalid_argument& e) {
        p.reject("motion_file", "a motion file (docs/MOTION.md) that fits joint_names; " +
                                    std::string(e.what()) + ";");
      }
    }
    const double dt = p.get_double("dt", 0.001, 1e-5, 0.1);  // must equal the sim's dt
    auto state_in = node.reader<msg::JointState>(p.get_string("state_topic", "joint_state"),
                                                 runtime::qos::kControl);
    // Fast DDS's write allocates; the loop thread hands the sample over.
    auto ref_out = std::make_unique<runtime::AsyncWriter<msg::ReferenceSample>>(
        node.participant(), p.get_string("reference_topic", "reference"), runtime::qos::kControl);
    p.finish();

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
      if (periodic) {
        periodic->sample(t, ref.position().data(), ref.velocity().data(),
                         ref.acceleration().data());
      } else {
        // Before start_time the motion's start pose (= the initial pose) holds.
        motion->sample(t - start_time, ref.position().data(), ref.velocity().data(),
                       ref.acceleration().data());
      }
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
        if (motion && !any) {
          // Yamane Sec. V-A: offset the reference so it starts at the actual pose.
          if (st.n_joints() != n) {
            throw std::runtime_error("trajectory_source: joint_state has " +
                                     std::to_string(st.n_joints()) + " joints, joint_names lists " +
                                     std::to_string(n));
          }
          motion->set_offsets(Eigen::Map<const Eigen::VectorXd>(st.position().data(),
                                                                static_cast<Eigen::Index>(n)));
        }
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
