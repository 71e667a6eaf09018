/// skinwbc_sim: the Simbody process that plays the robot hardware.
///
/// Reads:  torque_command (TorqueCommand)
/// Writes: joint_state (JointState) — every cycle, with encoder/torque noise
///         skin_raw (SkinFrame), ft_raw (Wrench) — every cycle when
///         `sensors` is true: the forearm skin (384 taxels) and the F/T
///         sensor in the upper arm, from the Simbody contact with `obstacle`
///         (docs/SIM_SENSORS.md); contact_truth (ContactTruth) — the
///         ground truth of those contacts, for labels and evaluation only
///         (robot = atlas: the same three from the right forearm and upper
///         arm, sim/humanoid/forearm_sensors.h; the arm F/T topic parameter
///         is arm_ft_topic there, ft_topic naming foot_ft)
///         status (ComponentStatus) — damping / waiting flags, rejected,
///         late and missed command counts, sensor-to-command latency
///
/// mode = lockstep: the sim publishes the state of cycle k and advances only
///   when the command for cycle k arrives — deterministic whatever the load.
///   If it waits longer than `lockstep_wait_timeout` (wall clock) after the
///   first command, the watchdog trips: joints are damped and the sim runs on
///   the wall clock until a valid command for the current cycle arrives.
/// mode = realtime: a wall-clock loop at 1/dt; at each tick the newest
///   command wins; a tick with no new command is a missed cycle, one that
///   answers an older state is late. The watchdog trips after
///   `watchdog_timeout` without a valid command.
#include <time.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "components/runtime/async_writer.h"
#include "components/runtime/clock.h"
#include "components/runtime/inbox.h"
#include "components/runtime/node.h"
#include "sim/arm_hardware.h"
#include "sim/humanoid/forearm_sensors.h"
#include "sim/humanoid_hardware.h"
#include "sim/ft_sensor.h"
#include "sim/skin_model.h"

using namespace skinwbc;
using runtime::monotonic_ns;
using runtime::sleep_until_ns;

namespace {

constexpr unsigned kStateDamping = 1u;  // JointState::flags bit

// What the loop needs of every robot, over its hardware type `Hw`
// (ArmHardware, HumanoidHardware): the joint state's writer and the
// command in force. Each robot's Io adds its own publish() and sensors.
template <typename Hw>
struct RobotIo {
  runtime::Node& node;
  Hw& hw;
  runtime::AsyncWriter<msg::JointState>& state_out;
  msg::JointState st{};
  std::uint64_t cycle = 0;
  std::uint64_t command_cycle = msg::kNoCommand;  // of the command in force
  std::int64_t last_publish_ns = 0;               // last write, re-sends included
  std::int64_t cycle_start_ns = 0;                // first write of this cycle's state

  // Same sample again (same noise): a re-send must not change the data.
  void resend() {
    last_publish_ns = monotonic_ns();
    st.stamp_ns(last_publish_ns);
    state_out.write(st);
  }
  // A valid command becomes the one in force (clamped); false if refused.
  bool submit(const msg::TorqueCommand& c) {
    const auto v = hw.submit(c.torque().data(), c.n_joints());
    if (v == sim::CommandVerdict::kRejectedSize || v == sim::CommandVerdict::kRejectedNonFinite) {
      return false;
    }
    command_cycle = c.cycle();
    return true;
  }
  void step() { hw.step(); }
  bool damping() const { return hw.damping(); }
  void trip_watchdog() { hw.trip_watchdog(); }
  double time() const { return hw.time(); }
  std::uint64_t steps() const { return hw.steps(); }
  std::uint64_t clamped() const { return hw.clamped(); }
};

// The arm's side of the loop: ArmHardware and the arm's sensors.
struct ArmIo : RobotIo<sim::ArmHardware> {
  sim::SensorReading rd{};
  sim::SkinModel* skin = nullptr;                 // null: no sensors
  sim::FtSensor* ft = nullptr;
  runtime::AsyncWriter<msg::SkinFrame>* skin_out = nullptr;
  runtime::AsyncWriter<msg::Wrench>* ft_out = nullptr;
  runtime::AsyncWriter<msg::ContactTruth>* truth_out = nullptr;
  msg::ContactTruth truth{};
  double dt = 0.001;
  msg::SkinFrame skin_frame{};
  msg::Wrench wrench{};
  std::array<sim::ContactInfo, 4> contacts{};
  std::uint8_t taxels[sim::SkinModel::kNumTaxels] = {};

  void publish() {
    hw.read(rd);
    st.cycle(cycle);
    st.sim_time(hw.time());
    st.n_joints(sim::kArmDof);
    for (int j = 0; j < sim::kArmDof; ++j) {
      st.position()[j] = rd.q[j];
      st.velocity()[j] = rd.qd[j];
      st.torque()[j] = rd.tau[j];
    }
    st.flags(hw.damping() ? kStateDamping : 0u);
    st.command_cycle(hw.damping() ? msg::kNoCommand : command_cycle);
    resend();
    cycle_start_ns = last_publish_ns;
    if (skin != nullptr) publish_sensors();
  }
  // This cycle's sensor samples again, with the state (lock-step re-send):
  // the chain skin/F-T reader -> gating -> experts is re-driven too, so a
  // sample a late-matching reader lost is not waited for forever.
  void resend_sensors() {
    if (skin == nullptr || !sensors_published) return;
    skin_out->write(skin_frame);
    ft_out->write(wrench);
    if (truth_out != nullptr) truth_out->write(truth);
  }
  bool sensors_published = false;
  // The skin and F/T readings of this cycle, from the scene's contact.
  void publish_sensors() {
    sensors_published = true;
    const auto& scene = hw.scene();
    const int n = std::min<int>(scene.num_obstacles(), static_cast<int>(contacts.size()));
    for (int i = 0; i < n; ++i) contacts[static_cast<std::size_t>(i)] = scene.contact(i);
    skin->update(dt, contacts.data(), n, taxels);
    publish_truth(n);
    skin_frame.cycle(cycle);
    skin_frame.sim_time(hw.time());
    skin_frame.n_taxels(sim::SkinModel::kNumTaxels);
    std::copy(std::begin(taxels), std::end(taxels), skin_frame.taxels().begin());
    skin_frame.stamp_ns(monotonic_ns());
    skin_out->write(skin_frame);
    const auto w = ft->read();
    for (int i = 0; i < 3; ++i) {
      wrench.force()[i] = w[static_cast<std::size_t>(i)];
      wrench.torque()[i] = w[static_cast<std::size_t>(i) + 3];
    }
    wrench.cycle(cycle);
    wrench.sim_time(hw.time());
    wrench.stamp_ns(monotonic_ns());
    ft_out->write(wrench);
  }
  // Which obstacles touch the forearm, with what total force.
  void publish_truth(int n) {
    std::uint32_t mask = 0;
    double fn = 0.0, strongest = 0.0;
    std::array<double, 3> force{0.0, 0.0, 0.0}, point{0.0, 0.0, 0.0};
    for (int i = 0; i < n; ++i) {
      const auto& c = contacts[static_cast<std::size_t>(i)];
      if (!c.in_contact) continue;
      mask |= 1u << i;
      fn += c.normal_force;
      for (std::size_t k = 0; k < 3; ++k) force[k] += c.force_on_forearm_in_world[k];
      if (c.normal_force >= strongest) {
        strongest = c.normal_force;
        point = c.point_in_forearm_frame;
      }
    }
    truth.cycle(cycle);
    truth.sim_time(hw.time());
    truth.force(force);
    truth.point(point);
    truth.normal_force(fn);
    truth.mask(mask);
    truth.n_obstacles(static_cast<std::uint32_t>(n));
    truth.stamp_ns(monotonic_ns());
    truth_out->write(truth);
  }
};

template <typename Io>
void set_flags(runtime::Node& node, const Io& io, bool waiting, bool realtime) {
  unsigned f = 0;
  if (io.damping()) f |= runtime::status_flags::kDamping;
  if (waiting) f |= runtime::status_flags::kWaitingCommand;
  if (realtime) f |= runtime::status_flags::kRealTime;
  node.set_flags(f);
}

// The humanoid's side of the loop: HumanoidHardware and its topics.
struct HumanoidIo : RobotIo<sim::HumanoidHardware> {
  runtime::AsyncWriter<msg::FootWrenches>& ft_out;
  runtime::AsyncWriter<msg::HumanoidTruth>& truth_out;
  runtime::Inbox<msg::PushCommand>* push_in = nullptr;  // null: no push topic
  // Right-forearm skin and arm F/T (`sensors`); null: none.
  sim::ForearmSensors* arm = nullptr;
  runtime::AsyncWriter<msg::SkinFrame>* skin_out = nullptr;
  runtime::AsyncWriter<msg::Wrench>* arm_ft_out = nullptr;
  runtime::AsyncWriter<msg::ContactTruth>* contact_out = nullptr;
  double dt = 0.002;
  msg::SkinFrame skin_frame{};
  msg::Wrench wrench{};
  msg::ContactTruth contact{};
  msg::FootWrenches ft{};
  msg::HumanoidTruth truth{};
  msg::PushCommand push{};
  Eigen::VectorXd q{}, qd{}, tau{};
  std::uint64_t pushes_refused = 0;

  void publish() {
    hw.read(q, qd, tau);
    const auto nj = static_cast<std::size_t>(hw.n_joints());
    st.cycle(cycle);
    st.sim_time(hw.time());
    st.n_joints(static_cast<std::uint32_t>(nj));
    for (std::size_t j = 0; j < nj; ++j) {
      const auto i = static_cast<Eigen::Index>(j);
      st.position()[j] = q[i];
      st.velocity()[j] = qd[i];
      st.torque()[j] = tau[i];
    }
    st.flags(hw.damping() ? kStateDamping : 0u);
    st.command_cycle(hw.damping() ? msg::kNoCommand : command_cycle);
    resend();
    cycle_start_ns = last_publish_ns;
    const auto& m = hw.model();
    ft.cycle(cycle);
    ft.sim_time(hw.time());
    ft.n_feet(2);
    for (int f = 0; f < 2; ++f) {
      const auto& w = m.ankle_ft(f == 0 ? sim::Foot::kLeft : sim::Foot::kRight);
      for (int k = 0; k < 3; ++k) {
        ft.force()[static_cast<std::size_t>(3 * f + k)] = w[k];
        ft.torque()[static_cast<std::size_t>(3 * f + k)] = w[3 + k];
      }
    }
    ft.stamp_ns(monotonic_ns());
    ft_out.write(ft);
    published = true;
    publish_truth();
    if (arm != nullptr) publish_arm_sensors();
  }
  // This cycle's foot F/T (and forearm sensors) again, with the state
  // (lock-step re-send): see ArmIo::resend_sensors().
  void resend_sensors() {
    if (!published) return;
    ft_out.write(ft);
    if (arm != nullptr) {
      skin_out->write(skin_frame);
      arm_ft_out->write(wrench);
      contact_out->write(contact);
    }
  }
  bool published = false;
  // The skin, arm F/T and contact truth of this cycle, as the arm's path
  // publishes them (the contact point is in the forearm skin frame S).
  void publish_arm_sensors() {
    arm->sample(dt);
    const auto& c = arm->contact_truth();
    contact.cycle(cycle);
    contact.sim_time(hw.time());
    contact.force(c.force);
    contact.point(c.point);
    contact.normal_force(c.normal_force);
    contact.mask(c.mask);
    contact.n_obstacles(c.n_obstacles);
    contact.stamp_ns(monotonic_ns());
    contact_out->write(contact);
    skin_frame.cycle(cycle);
    skin_frame.sim_time(hw.time());
    skin_frame.n_taxels(sim::ForearmSensors::kNumTaxels);
    std::copy(std::begin(arm->taxels()), std::end(arm->taxels()), skin_frame.taxels().begin());
    skin_frame.stamp_ns(monotonic_ns());
    skin_out->write(skin_frame);
    const auto& w = arm->ft();
    for (std::size_t i = 0; i < 3; ++i) {
      wrench.force()[i] = w[i];
      wrench.torque()[i] = w[i + 3];
    }
    wrench.cycle(cycle);
    wrench.sim_time(hw.time());
    wrench.stamp_ns(monotonic_ns());
    arm_ft_out->write(wrench);
  }
  void publish_truth() {
    const auto& m = hw.model();
    const Eigen::Vector3d p = m.base_position(), w = m.base_angular_velocity(),
                          v = m.base_linear_velocity(), c = m.com_position(), cv = m.com_velocity();
    const Eigen::Quaterniond o = m.base_orientation();
    truth.cycle(cycle);
    truth.sim_time(hw.time());
    truth.base_orientation({o.w(), o.x(), o.y(), o.z()});
    std::uint32_t mask = 0;
    Eigen::Vector3d F = Eigen::Vector3d::Zero();
    Eigen::Vector2d cop = Eigen::Vector2d::Zero();
    for (int k = 0; k < 3; ++k) {
      const auto u = static_cast<std::size_t>(k);
      truth.base_position()[u] = p[k];
      truth.base_angular_velocity()[u] = w[k];
      truth.base_linear_velocity()[u] = v[k];
      truth.com()[u] = c[k];
      truth.com_velocity()[u] = cv[k];
      truth.push_force()[u] = hw.push_force()[k];
    }
    for (int f = 0; f < 2; ++f) {
      const auto& fc = m.foot_contact(f == 0 ? sim::Foot::kLeft : sim::Foot::kRight);
      if (fc.in_contact) mask |= 1u << f;
      for (int k = 0; k < 3; ++k) truth.contact_force()[static_cast<std::size_t>(3 * f + k)] = fc.force[k];
      for (int k = 0; k < 2; ++k) truth.contact_cop()[static_cast<std::size_t>(2 * f + k)] = fc.cop[k];
      F += fc.force;
      cop += fc.force.z() * fc.cop.head<2>();
    }
    if (F.z() > 1.0) cop /= F.z();
    truth.cop({cop.x(), cop.y()});
    truth.contact_mask(mask);
    truth.stamp_ns(monotonic_ns());
    truth_out.write(truth);
  }
  // Pushes from the topic start at this step; a bad one is refused, counted
  // and reported, never applied.
  void step() {
    std::int64_t arrival = 0;
    while (push_in != nullptr && push_in->take(push, arrival)) {
      const auto* b = push.body().data();
      const std::string body(reinterpret_cast<const char*>(b),
                             strnlen(reinterpret_cast<const char*>(b), push.body().size()));
      try {
        hw.push(body, Eigen::Vector3d(push.force()[0], push.force()[1], push.force()[2]),
                Eigen::Vector3d(push.point()[0], push.point()[1], push.point()[2]), push.duration());
      } catch (const std::exception& e) {
        ++pushes_refused;
        node.count_rejected();
        std::fprintf(stderr, "sim: push refused: %s\n", e.what());
      }
    }
    hw.step();
  }
};

void run_humanoid(runtime::Node& node);

struct LoopConfig {
  bool realtime = false;
  double dt = 0.001;
  double duration = 0.0;      // s of sim time, 0: until stopped
  double wait_timeout = 1.0;  // lock-step watchdog, wall clock s
  double resend_period = 0.05;
};

template <typename Io>
void run_loop(runtime::Node& node, Io& io, const LoopConfig& lc,
              runtime::Inbox<msg::TorqueCommand>& cmd_in);

}  // namespace

int main(int argc, char** argv) {
  return runtime::run_component(argc, argv, "sim", [](runtime::Node& node) {
    auto& p = node.params();
    if (p.get_choice("robot", "icub_arm", {"icub_arm", "atlas"}) == "atlas") {
      run_humanoid(node);
      return;
    }
    const std::string obstacle =
        p.get_choice("obstacle", "none", {"none", "water_bottle_1l", "bin_2l", "bin_1_3l"});
    const bool sensors = p.get_bool("sensors", false);
    // Readers of skin_raw and of ft_raw to wait for before cycle 0.
    const int sensor_readers = static_cast<int>(p.get_int("expect_sensor_readers", 0, 0, 64));
    const bool realtime = p.get_choice("mode", "lockstep", {"lockstep", "realtime"}) == "realtime";
    sim::ArmParams arm = sim::icub_left_arm();
    sim::HardwareConfig hc;
    hc.dt = p.get_double("dt", 0.001, 1e-5, 0.1);
    hc.encoder_noise = p.get_double("encoder_noise", hc.encoder_noise, 0.0, 0.1);
    hc.velocity_noise = p.get_double("velocity_noise", hc.velocity_noise, 0.0, 1.0);
    hc.torque_noise = p.get_double("torque_noise", hc.torque_noise, 0.0, 10.0);
    hc.seed = static_cast<std::uint64_t>(p.get_int("seed", 1, 0, 1L << 62));
    hc.watchdog_timeout = p.get_double("watchdog_timeout", hc.watchdog_timeout, 1e-4, 60.0);
    const auto damping =
        p.get_vector("damping", {hc.damping.begin(), hc.damping.end()}, sim::kArmDof, 0.0, 1e3);
    std::copy(damping.begin(), damping.end(), hc.damping.begin());
    const auto q0 = p.get_vector("initial_position", {arm.q0.begin(), arm.q0.end()}, sim::kArmDof,
                                 -2 * M_PI, 2 * M_PI);
    std::copy(q0.begin(), q0.end(), arm.q0.begin());
    const double duration = p.get_double("duration", 0.0, 0.0, 1e7);
    const double wait_timeout = p.get_double("lockstep_wait_timeout", 1.0, 1e-3, 3600.0);
    const double resend_period = p.get_double("resend_period", 0.05, 1e-3, 10.0);
    const int expect_readers = static_cast<int>(p.get_int("expect_readers", 1, 0, 64));
    // Neither reading commands nor publishing states may stall the
    // hardware's cycle or its watchdog: both go through threads of their
    // own (see inbox.h and async_writer.h).
    auto cmd_in = std::make_unique<runtime::Inbox<msg::TorqueCommand>>(
        node.participant(), p.get_string("command_topic", "torque_command"),
        runtime::qos::kControl);
    auto state_out = std::make_unique<runtime::AsyncWriter<msg::JointState>>(
        node.participant(), p.get_string("state_topic", "joint_state"), runtime::qos::kControl);
    std::unique_ptr<runtime::AsyncWriter<msg::SkinFrame>> skin_out;
    std::unique_ptr<runtime::AsyncWriter<msg::Wrench>> ft_out;
    std::unique_ptr<runtime::AsyncWriter<msg::ContactTruth>> truth_out;
    if (sensors) {
      truth_out = std::make_unique<runtime::AsyncWriter<msg::ContactTruth>>(
          node.participant(), p.get_string("contact_truth_topic", "contact_truth"),
          runtime::qos::kControl);
      skin_out = std::make_unique<runtime::AsyncWriter<msg::SkinFrame>>(
          node.participant(), p.get_string("skin_topic", "skin_raw"), runtime::qos::kControl);
      ft_out = std::make_unique<runtime::AsyncWriter<msg::Wrench>>(
          node.participant(), p.get_string("ft_topic", "ft_raw"), runtime::qos::kControl);
    }
    p.finish();
    std::vector<sim::ObstacleParams> obstacles;
    if (obstacle == "water_bottle_1l") obstacles.push_back(sim::water_bottle_1l());
    if (obstacle == "bin_2l") obstacles.push_back(sim::bin_2l());
    if (obstacle == "bin_1_3l") obstacles.push_back(sim::bin_1_3l());
    sim::ArmHardware hw(arm, hc, obstacles);  // throws on bad parameters before anything runs
    sim::SkinConfig skin_config;
    skin_config.seed = hc.seed + 1;  // independent streams, one seed to set
    sim::FtSensorConfig ft_config = sim::icub_ft_sensor_config();
    ft_config.seed = hc.seed + 2;
    std::unique_ptr<sim::SkinModel> skin;
    std::unique_ptr<sim::FtSensor> ft;
    if (sensors) {
      skin = std::make_unique<sim::SkinModel>(skin_config);
      ft = std::make_unique<sim::FtSensor>(hw.scene(), ft_config);
    }

    node.require(*state_out, expect_readers, "writer");
    if (sensors) {
      // In lock-step a reader that matches after cycle 0's skin or F/T
      // sample went out never gets it, and the graph waits on it forever.
      node.require(*skin_out, sensor_readers, "writer");
      node.require(*ft_out, sensor_readers, "writer");
    }
    if (!node.wait_for_peers()) return;

    ArmIo io{{node, hw, *state_out}};
    io.skin = skin.get();
    io.ft = ft.get();
    io.skin_out = skin_out.get();
    io.ft_out = ft_out.get();
    io.truth_out = truth_out.get();
    io.dt = hc.dt;
    run_loop(node, io, LoopConfig{realtime, hc.dt, duration, wait_timeout, resend_period}, *cmd_in);
  });
}

namespace {

template <typename Io>
void run_loop(runtime::Node& node, Io& io, const LoopConfig& lc,
              runtime::Inbox<msg::TorqueCommand>& cmd_in_ref) {
  auto* cmd_in = &cmd_in_ref;
  const bool realtime = lc.realtime;
  const double wait_timeout = lc.wait_timeout;
  const double resend_period = lc.resend_period;
  const std::uint64_t last_cycle =
      lc.duration > 0.0 ? static_cast<std::uint64_t>(std::llround(lc.duration / lc.dt))
                        : ~std::uint64_t{0};
  const auto dt_ns = static_cast<std::int64_t>(std::llround(lc.dt * 1e9));
  msg::TorqueCommand cmd{}, newest{};
  std::int64_t arrival = 0;
  // A shutdown request wakes the inbox wait at most this late.
  constexpr std::int64_t kMaxWaitNs = 20'000'000;
  bool started = false, have_newest = false, finished = false;
  std::uint64_t watchdog_trips = 0;
  // Real-time mode: how late the sim itself woke for its ticks, and why
  // cycles were missed (no new command at the tick / ticks skipped).
  runtime::DurationHistogram tick_lateness;
  std::uint64_t no_command = 0, overrun = 0;
  std::int64_t wall_start = 0, wall_end = 0;

  set_flags(node, io, true, realtime);
  node.set_state(runtime::LifecycleState::kActive);
  io.publish();

  // Accept `c` as the command for this step; true if it was valid.
  auto submit = [&](const msg::TorqueCommand& c) {
    if (!io.submit(c)) {
      node.count_rejected();
      return false;
    }
    return true;
  };
  auto advance = [&](std::int64_t latency_ns) {
    const auto t0 = monotonic_ns();
    const bool was_damping = io.damping();
    io.step();
    if (io.damping() && !was_damping) ++watchdog_trips;
    ++io.cycle;
    io.publish();
    set_flags(node, io, false, realtime);
    node.cycle_done(io.cycle, io.time(), monotonic_ns() - t0, latency_ns);
    if (io.cycle >= last_cycle) {
      finished = true;
      wall_end = monotonic_ns();
      node.set_state(runtime::LifecycleState::kFinished);
    }
  };

  if (!realtime) {
    std::int64_t next_free_run = 0;
    while (node.ok()) {
      const std::int64_t now = monotonic_ns();
      std::int64_t until =
          finished ? now + 100'000'000
                   : io.last_publish_ns + static_cast<std::int64_t>(resend_period * 1e9);
      if (started && !finished) {
        until = std::min(until, io.cycle_start_ns + static_cast<std::int64_t>(wait_timeout * 1e9));
      }
      if (io.damping() && !finished) until = std::min(until, next_free_run);
      if (until > now) cmd_in->wait_until(std::min(until, now + kMaxWaitNs));
      bool answered = false;
      std::int64_t latency = -1;
      while (cmd_in->take(cmd, arrival)) {
        if (finished || cmd.cycle() != io.cycle) {
          if (cmd.cycle() < io.cycle) node.count_late();
          continue;
        }
        if (answered) continue;  // a duplicate answer to a re-sent state
        latency = arrival - cmd.source_stamp_ns();
        if (submit(cmd) || started) answered = true;
      }
      if (finished) {
        node.tick();
        continue;
      }
      if (answered) {
        if (!started) {
          started = true;
          wall_start = monotonic_ns();
        }
        advance(latency);
        continue;
      }
      const std::int64_t t = monotonic_ns();
      if (io.damping()) {
        if (t >= next_free_run) {  // free-run on the wall clock while damped
          advance(-1);
          next_free_run = t + dt_ns;
        }
      } else if (started && t - io.cycle_start_ns > static_cast<std::int64_t>(wait_timeout * 1e9)) {
        std::fprintf(stderr,
                     "sim: watchdog: no valid command for cycle %llu within %.3f s; damping "
                     "(monotonic %.6f s)\n",
                     static_cast<unsigned long long>(io.cycle), wait_timeout,
                     static_cast<double>(t) * 1e-9);
        io.trip_watchdog();
        ++watchdog_trips;
        set_flags(node, io, false, realtime);
        node.publish_status();
        next_free_run = t;
      } else if (t - io.last_publish_ns >= static_cast<std::int64_t>(resend_period * 1e9)) {
        io.resend();  // covers a peer that matched after the first write
        io.resend_sensors();
        node.tick();
      }
    }
  } else {
    std::int64_t next_tick = monotonic_ns() + dt_ns;
    std::uint64_t last_applied = ~std::uint64_t{0};
    while (node.ok()) {
      // Until the tick, take commands as they arrive to time them; and
      // once more at the tick, for one that came in just before it.
      auto drain = [&] {
        while (cmd_in->take(cmd, arrival)) {
          // Every command, late ones too: the tail is what matters here.
          node.record_latency(arrival - cmd.source_stamp_ns());
          if (!have_newest || cmd.cycle() >= newest.cycle()) {
            newest = cmd;
            have_newest = true;
          }
        }
      };
      for (std::int64_t now = monotonic_ns(); now < next_tick && node.ok(); now = monotonic_ns()) {
        cmd_in->wait_until(std::min(next_tick, now + kMaxWaitNs));
        drain();
      }
      sleep_until_ns(next_tick);
      if (started && !finished) tick_lateness.record_ns(monotonic_ns() - next_tick);
      drain();
      if (finished) {
        next_tick += dt_ns;
        node.tick();
        continue;
      }
      const bool fresh = have_newest && newest.cycle() != last_applied;
      if (fresh) {
        last_applied = newest.cycle();
        if (newest.cycle() < io.cycle) node.count_late();
        if (submit(newest) && !started) {
          started = true;
          wall_start = monotonic_ns();
        }
      } else if (started) {
        node.count_missed();
        ++no_command;
      }
      if (started) {
        advance(-1);
      } else {
        // Until the first command, cycle 0 again, its sensor samples too:
        // a reader matched after their first write (an expert behind the
        // F/T reader) would otherwise wait for them forever.
        io.resend();
        io.resend_sensors();
        node.tick();
      }
      next_tick += dt_ns;
      const std::int64_t now = monotonic_ns();
      if (now > next_tick + dt_ns) {  // we overran: those ticks are missed
        const auto behind = static_cast<std::uint64_t>((now - next_tick) / dt_ns);
        if (started) {
          node.count_missed(behind);
          overrun += behind;
        }
        next_tick += static_cast<std::int64_t>(behind) * dt_ns;
      }
    }
  }

  if (wall_end == 0) wall_end = monotonic_ns();
  const double wall_s = started ? static_cast<double>(wall_end - wall_start) * 1e-9 : 0.0;
  const auto& lat = node.latency_histogram();
  std::printf(
      "sim '%s': %s, %llu steps, sim time %.3f s, wall %.3f s (%.0f steps/s); commands: %llu "
      "rejected, %llu clamped, %llu late, %llu missed cycles; watchdog trips %llu; "
      "sensor-to-command latency p50 %.1f us, p99 %.1f us, max %.1f us\n",
      node.name().c_str(), realtime ? "realtime" : "lockstep",
      static_cast<unsigned long long>(io.steps()), io.time(), wall_s,
      wall_s > 0 ? static_cast<double>(io.steps()) / wall_s : 0.0,
      static_cast<unsigned long long>(node.rejected()),
      static_cast<unsigned long long>(io.clamped()), static_cast<unsigned long long>(node.late()),
      static_cast<unsigned long long>(node.missed()),
      static_cast<unsigned long long>(watchdog_trips), lat.percentile_us(0.5),
      lat.percentile_us(0.99), lat.max_us());
  if (realtime) {
    std::printf(
        "sim '%s': missed cycles: %llu with no new command at the tick, %llu ticks skipped "
        "after an overrun; tick wake-up lateness p50 %.1f us, p99 %.1f us, max %.1f us\n",
        node.name().c_str(), static_cast<unsigned long long>(no_command),
        static_cast<unsigned long long>(overrun), tick_lateness.percentile_us(0.5),
        tick_lateness.percentile_us(0.99), tick_lateness.max_us());
  }
  std::fflush(stdout);
}

}  // namespace

namespace {

// "t body fx fy fz duration [px py pz]; ..." : the experiments' pushes.
std::vector<sim::ScheduledPush> parse_pushes(runtime::ParamSet& p, const std::string& text) {
  std::vector<sim::ScheduledPush> out;
  std::size_t start = 0;
  while (start < text.size()) {
    const auto end = text.find(';', start);
    const std::string item = text.substr(start, end == std::string::npos ? std::string::npos : end - start);
    start = end == std::string::npos ? text.size() : end + 1;
    if (item.find_first_not_of(" \t\n") == std::string::npos) continue;
    std::istringstream in(item);
    sim::ScheduledPush sp;
    std::vector<double> v;
    in >> sp.start >> sp.body;
    for (double x; in >> x;) v.push_back(x);
    if (in.fail() && !in.eof()) v.clear();
    if (!(v.size() == 4 || v.size() == 7) || sp.body.empty()) {
      p.reject("pushes", "items 'start body fx fy fz duration [px py pz]' separated by ';' (got '" + item + "')");
    }
    sp.force = Eigen::Vector3d(v[0], v[1], v[2]);
    sp.duration = v[3];
    if (v.size() == 7) sp.point = Eigen::Vector3d(v[4], v[5], v[6]);
    out.push_back(sp);
  }
  return out;
}

void run_humanoid(runtime::Node& node) {
  auto& p = node.params();
  sim::HumanoidParams hp;
  hp.urdf_path = p.get_string("urdf", sim::kDefaultAtlasUrdf);
  sim::HumanoidHardwareConfig hc;
  hc.dt = p.get_double("dt", 0.002, 1e-5, 0.1);
  hc.seed = static_cast<std::uint64_t>(p.get_int("seed", 1, 0, 1L << 62));
  hp.seed = hc.seed;
  hp.encoder_noise_std = p.get_double("encoder_noise", hp.encoder_noise_std, 0.0, 0.1);
  hc.velocity_noise = p.get_double("velocity_noise", hc.velocity_noise, 0.0, 1.0);
  hp.torque_noise_std = p.get_double("torque_noise", hp.torque_noise_std, 0.0, 100.0);
  hp.ankle_ft_force_noise_std = p.get_double("ft_force_noise", hp.ankle_ft_force_noise_std, 0.0, 100.0);
  hp.ankle_ft_moment_noise_std = p.get_double("ft_moment_noise", hp.ankle_ft_moment_noise_std, 0.0, 10.0);
  hp.static_friction = p.get_double("static_friction", hp.static_friction, 0.0, 5.0);
  hp.dynamic_friction = p.get_double("dynamic_friction", hp.dynamic_friction, 0.0, 5.0);
  hc.watchdog_timeout = p.get_double("watchdog_timeout", hc.watchdog_timeout, 1e-4, 60.0);
  hc.damping = p.get_double("damping", hc.damping, 0.0, 1e4);
  const std::string pushes = p.get_string("pushes", "");
  hc.pushes = parse_pushes(p, pushes);
  const bool realtime = p.get_choice("mode", "lockstep", {"lockstep", "realtime"}) == "realtime";
  const double duration = p.get_double("duration", 0.0, 0.0, 1e7);
  const double wait_timeout = p.get_double("lockstep_wait_timeout", 1.0, 1e-3, 3600.0);
  const double resend_period = p.get_double("resend_period", 0.05, 1e-3, 10.0);
  const int expect_readers = static_cast<int>(p.get_int("expect_readers", 1, 0, 64));
  const int sensor_readers = static_cast<int>(p.get_int("expect_sensor_readers", 1, 0, 64));
  // Readers of humanoid_truth to wait for (a recorder that wants cycle 0).
  const int truth_readers = static_cast<int>(p.get_int("expect_truth_readers", 0, 0, 64));
  const std::string push_topic = p.get_string("push_topic", "push");
  // The right forearm's obstacle and sensors (docs/SIM_SENSORS.md). The arm
  // F/T topic parameter is arm_ft_topic: ft_topic names foot_ft here.
  const std::string obstacle =
      p.get_choice("obstacle", "none", {"none", "water_bottle_1l", "bin_2l", "bin_1_3l"});
  hp.obstacle = sim::atlas_obstacle(obstacle);
  const bool sensors = p.get_bool("sensors", false);
  // Readers of skin_raw and of the arm's ft_raw to wait for before cycle 0.
  const int skin_readers = static_cast<int>(p.get_int("expect_skin_readers", 0, 0, 64));
  auto cmd_in = std::make_unique<runtime::Inbox<msg::TorqueCommand>>(
      node.participant(), p.get_string("command_topic", "torque_command"), runtime::qos::kControl);
  std::unique_ptr<runtime::Inbox<msg::PushCommand>> push_in;
  if (!push_topic.empty()) {
    push_in = std::make_unique<runtime::Inbox<msg::PushCommand>>(node.participant(), push_topic,
                                                                 runtime::qos::kControl);
  }
  auto state_out = std::make_unique<runtime::AsyncWriter<msg::JointState>>(
      node.participant(), p.get_string("state_topic", "joint_state"), runtime::qos::kControl);
  auto ft_out = std::make_unique<runtime::AsyncWriter<msg::FootWrenches>>(
      node.participant(), p.get_string("ft_topic", "foot_ft"), runtime::qos::kControl);
  auto truth_out = std::make_unique<runtime::AsyncWriter<msg::HumanoidTruth>>(
      node.participant(), p.get_string("truth_topic", "humanoid_truth"), runtime::qos::kControl);
  std::unique_ptr<runtime::AsyncWriter<msg::SkinFrame>> skin_out;
  std::unique_ptr<runtime::AsyncWriter<msg::Wrench>> arm_ft_out;
  std::unique_ptr<runtime::AsyncWriter<msg::ContactTruth>> contact_out;
  if (sensors) {
    contact_out = std::make_unique<runtime::AsyncWriter<msg::ContactTruth>>(
        node.participant(), p.get_string("contact_truth_topic", "contact_truth"), runtime::qos::kControl);
    skin_out = std::make_unique<runtime::AsyncWriter<msg::SkinFrame>>(
        node.participant(), p.get_string("skin_topic", "skin_raw"), runtime::qos::kControl);
    arm_ft_out = std::make_unique<runtime::AsyncWriter<msg::Wrench>>(
        node.participant(), p.get_string("arm_ft_topic", "ft_raw"), runtime::qos::kControl);
  }
  std::unique_ptr<sim::HumanoidHardware> hw;
  try {
    hw = std::make_unique<sim::HumanoidHardware>(hp, hc);
  } catch (const sim::UrdfError& e) {
    p.reject("urdf", std::string("a loadable humanoid URDF (") + e.what() + ")");
  } catch (const std::invalid_argument& e) {
    p.reject("pushes", std::string("valid pushes (") + e.what() + ")");
  }
  std::unique_ptr<sim::ForearmSensors> arm;
  if (sensors && hw) {
    sim::ForearmSensorsConfig ac;
    ac.skin.seed = hc.seed + 1;  // independent streams, one seed to set (as the arm's)
    ac.ft.seed = hc.seed + 2;
    try {
      arm = std::make_unique<sim::ForearmSensors>(hw->model(), ac);
    } catch (const sim::UrdfError& e) {
      p.reject("sensors", std::string("a URDF with the forearm and upper-arm links (") + e.what() + ")");
    }
  }
  p.finish();
  if (hw->n_joints() > static_cast<int>(msg::kMaxJoints)) {
    p.reject("urdf", "at most " + std::to_string(msg::kMaxJoints) + " joints");
  }
  node.require(*state_out, expect_readers, "writer");
  node.require(*ft_out, sensor_readers, "writer");
  node.require(*truth_out, truth_readers, "writer");
  if (sensors) {
    // In lock-step a reader that matches after cycle 0's sample never gets it.
    node.require(*skin_out, skin_readers, "writer");
    node.require(*arm_ft_out, skin_readers, "writer");
  }
  if (!node.wait_for_peers()) return;
  HumanoidIo io{{node, *hw, *state_out}, *ft_out, *truth_out};
  io.push_in = push_in.get();
  io.arm = arm.get();
  io.skin_out = skin_out.get();
  io.arm_ft_out = arm_ft_out.get();
  io.contact_out = contact_out.get();
  io.dt = hc.dt;
  io.q.resize(hw->n_joints());
  io.qd.resize(hw->n_joints());
  io.tau.resize(hw->n_joints());
  run_loop(node, io, LoopConfig{realtime, hc.dt, duration, wait_timeout, resend_period}, *cmd_in);
  std::printf("sim '%s': atlas, %zu scheduled pushes, %llu topic pushes refused\n", node.name().c_str(),
              hc.pushes.size(), static_cast<unsigned long long>(io.pushes_refused));
  std::fflush(stdout);
}

}  // namespace
