#include "sim/humanoid/humanoid_model.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>

#include <Simbody.h>

#include "sim/ft_sensor.h"

namespace skinwbc::sim {
namespace {

SimTK::Vec3 to_simtk(const Eigen::Vector3d& v) { return SimTK::Vec3(v.x(), v.y(), v.z()); }
Eigen::Vector3d to_eigen(const SimTK::Vec3& v) { return Eigen::Vector3d(v[0], v[1], v[2]); }

SimTK::Transform to_simtk(const Eigen::Isometry3d& X) {
  const Eigen::Quaterniond q(X.linear());
  return SimTK::Transform(SimTK::Rotation(SimTK::Quaternion(q.w(), q.x(), q.y(), q.z())), to_simtk(X.translation()));
}

Eigen::Isometry3d to_eigen(const SimTK::Transform& X) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.linear()(r, c) = X.R()[r][c];
  }
  out.translation() = to_eigen(X.p());
  return out;
}

[[noreturn]] void bad(const std::string& what) { throw std::invalid_argument("HumanoidModel: " + what); }

void require(bool ok, const char* field, const char* expected, double got) {
  if (!ok) {
    std::ostringstream os;
    os << "HumanoidParams." << field << " must be " << expected << ", got " << got;
    throw std::invalid_argument(os.str());
  }
}

void validate(const HumanoidParams& p) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  auto non_negative = [](double v) { return std::isfinite(v) && v >= 0; };
  require(positive(p.contact_stiffness), "contact_stiffness", "finite and > 0 Pa", p.contact_stiffness);
  require(non_negative(p.contact_dissipation), "contact_dissipation", "finite and >= 0 s/m", p.contact_dissipation);
  require(non_negative(p.static_friction), "static_friction", "finite and >= 0", p.static_friction);
  require(non_negative(p.dynamic_friction) && p.dynamic_friction <= p.static_friction, "dynamic_friction",
          "finite, >= 0 and <= static_friction", p.dynamic_friction);
  require(non_negative(p.viscous_friction), "viscous_friction", "finite and >= 0 s/m", p.viscous_friction);
  require(positive(p.transition_velocity), "transition_velocity", "finite and > 0 m/s", p.transition_velocity);
  require(positive(p.contact_sphere_radius), "contact_sphere_radius", "finite and > 0 m", p.contact_sphere_radius);
  if (p.joint_damping) require(non_negative(*p.joint_damping), "joint_damping", "finite and >= 0 N m s/rad", *p.joint_damping);
  require(non_negative(p.limit_stiffness), "limit_stiffness", "finite and >= 0 N m/rad", p.limit_stiffness);
  require(non_negative(p.limit_dissipation), "limit_dissipation", "finite and >= 0 s/rad", p.limit_dissipation);
  require(positive(p.torque_limit_scale), "torque_limit_scale", "finite and > 0", p.torque_limit_scale);
  require(non_negative(p.joint_armature), "joint_armature", "finite and >= 0 kg m^2", p.joint_armature);
  require(non_negative(p.gravity), "gravity", "finite and >= 0 m/s^2", p.gravity);
  require(non_negative(p.encoder_noise_std), "encoder_noise_std", "finite and >= 0 rad", p.encoder_noise_std);
  require(non_negative(p.torque_noise_std), "torque_noise_std", "finite and >= 0 N m", p.torque_noise_std);
  require(non_negative(p.ankle_ft_force_noise_std), "ankle_ft_force_noise_std", "finite and >= 0 N",
          p.ankle_ft_force_noise_std);
  require(non_negative(p.ankle_ft_moment_noise_std), "ankle_ft_moment_noise_std", "finite and >= 0 N m",
          p.ankle_ft_moment_noise_std);
  for (int f = 0; f < 2; ++f) {
    for (int i = 0; i < 6; ++i) {
      require(std::isfinite(p.ankle_ft_bias[f][i]), "ankle_ft_bias", "finite", p.ankle_ft_bias[f][i]);
    }
  }
  require(std::isfinite(p.initial_height_offset), "initial_height_offset", "finite (m)", p.initial_height_offset);
  require(positive(p.max_step) && p.max_step <= 1e-2, "max_step", "in (0, 0.01] s", p.max_step);
  require(positive(p.feet.sole_length), "feet.sole_length", "finite and > 0 m", p.feet.sole_length);
  require(positive(p.feet.sole_width), "feet.sole_width", "finite and > 0 m", p.feet.sole_width);
  require(std::isfinite(p.obstacle_stand_height), "obstacle_stand_height", "finite (m)", p.obstacle_stand_height);
  require(positive(p.forearm_radius), "forearm_radius", "finite and > 0 m", p.forearm_radius);
  require(positive(p.forearm_length), "forearm_length", "finite and > 0 m", p.forearm_length);
  for (int k = 0; k < 3; ++k) {
    require(std::isfinite(p.arm_ft_position[k]), "arm_ft_position", "finite (m)", p.arm_ft_position[k]);
  }
  if (p.obstacle) validate(*p.obstacle);  // names the ObstacleParams field
}

// The forearm skin frame S in the forearm link frame L: z_S = −y_L (towards
// the hand), x_S = x_L, y_S = z_L, i.e. a rotation of +π/2 about x_L.
Eigen::Isometry3d skin_in_link() {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  return X;
}

// Placement beside the right arm. Forward kinematics of the plant's own
// bodies (link_pose of r_farm at the crouched stance with r_arm_shx and
// r_arm_elx interpolated linearly from (1.3, −0.3) to (0.25, −1.4), the
// teapot's "spout" move; a minimum-jerk profile visits the same poses):
// the forearm stays at x ≈ 0.15…0.22 and sweeps in the frontal plane from
// hanging (wrist at y = −0.50, z = 0.90; hand end y = −0.57, z = 0.79)
// through horizontal, pointing outwards, halfway (y = −0.72…−0.84,
// z ≈ 1.16), to pointing up at the end (y = −0.69…−0.74, z = 1.46…1.57).
// Between 60 % and 80 % of the move the forearm reaches furthest out
// (end at y ≈ −0.84…−0.85, z ≈ 1.25…1.42). So the obstacle stands on a
// stand whose top is at z = 1.30 with its inner face at y = −0.74: the
// rising forearm meets its lower inner edge mid-forearm, where the skin is
// (z ≈ 0.09–0.10 m along the forearm, inside the rings of 0.01–0.115 m),
// and knocks it over. Measured with the 2 s minimum-jerk spout move under
// joint PD while standing (humanoid_skin_test's controller): 254 ms of
// contact, the nearest taxel fired on 249 of them, peak normal force
// 132 N; the bottle is knocked in towards the robot (centre y −0.78 →
// −0.45) and the final spout pose is clear of it. With the inner face at
// −0.82 the wrist end met the obstacle at z ≈ 0.14–0.15 m, beyond the skin,
// which then answered with the weak tails of its kernels only (measured in
// humanoid_test's SpoutMeetsTheBottle through DDS).
constexpr double kAtlasObstacleX = 0.20;
constexpr double kAtlasObstacleInnerY = -0.74;

// Integrator choice. Measured on this model: 5 s standing under joint PD
// with a 20 N s push, 1 kHz control, wall time per 1 ms step on the shared
// 2-core dev box (load ~5, so ~2-3x the unloaded cost):
//
//   integrator           max_step  v_t (m/s)  result                     us/step
//   RungeKutta3          0.5 ms    0.1        stable, feet still   <- default  860
//   RungeKutta3          1 ms      0.1        stable                       480
//   RungeKutta3          1 ms      0.05       unstable: feet skid 4.5 cm    350
//   RungeKutta3          0.5 ms    0.03       marginal (friction chatter)   890
//   RungeKutta2          0.5 ms    0.1        stable                       620
//   SemiExplicitEuler2   0.5 ms    0.1        stable                       570
//
// What limits the step: the friction model has no stiction; near zero slip
// it is a viscous damper c ≈ (2 μ_s − μ_d) F_n / v_t per sphere (≈ 8e3 N s/m
// per loaded foot at v_t = 0.1), acting on the foot's roll/pitch inertia
// about the ankle through the 0.08 m ankle height (c r² / I ≈ 9e2 1/s with
// the 0.05 kg m² armature). Explicit RK3 needs c r² h / I < 2.5 (real axis)
// and ω h < 1.7 for the sole's Hertz rocking mode (ω ≈ 5e2 rad/s): 0.5 ms
// keeps both at about half their bound, so uneven loading (all weight on
// one foot's toe) stays stable; 1 ms works only at the edge (see the v_t =
// 0.05 row). Without armature the foot's own 0.011 kg m² roll inertia made
// even 0.5 ms unstable at v_t = 0.02. Fixed steps (every step accepted, none
// retried) make the run bitwise reproducible.
std::unique_ptr<SimTK::Integrator> make_integrator(PlantIntegrator which, const SimTK::MultibodySystem& system) {
  switch (which) {
    case PlantIntegrator::kRungeKutta3: return std::make_unique<SimTK::RungeKutta3Integrator>(system);
    case PlantIntegrator::kRungeKutta2: return std::make_unique<SimTK::RungeKutta2Integrator>(system);
    case PlantIntegrator::kSemiExplicitEuler2: return std::make_unique<SimTK::SemiExplicitEuler2Integrator>(system);
    case PlantIntegrator::kRungeKuttaMerson: return std::make_unique<SimTK::RungeKuttaMersonIntegrator>(system);
  }
  return std::make_unique<SimTK::RungeKutta3Integrator>(system);
}

struct Push {
  SimTK::MobilizedBodyIndex body;
  SimTK::Vec3 point_in_body;  // body (not link) frame
  SimTK::Vec3 force;          // world
  double t_end = 0;
};

}  // namespace

ObstacleParams place_beside_atlas_right_arm(ObstacleParams p) {
  const double inner_half_width = p.shape == ObstacleShape::kCylinder ? p.radius : p.half_sizes[1];
  p.position_xy = {kAtlasObstacleX, kAtlasObstacleInnerY - inner_half_width};
  p.yaw = 0;
  return p;
}

std::optional<ObstacleParams> atlas_obstacle(const std::string& name) {
  if (name == "none") return std::nullopt;
  if (name == "water_bottle_1l") return place_beside_atlas_right_arm(water_bottle_1l());
  if (name == "bin_2l") return place_beside_atlas_right_arm(bin_2l());
  if (name == "bin_1_3l") return place_beside_atlas_right_arm(bin_1_3l());
  throw std::invalid_argument("atlas_obstacle: name must be one of none, water_bottle_1l, bin_2l, bin_1_3l, got '" +
                              name + "'");
}

std::map<std::string, double> atlas_crouched_stance() {
  // Hip pitch + knee + ankle pitch = 0 keeps each foot parallel to the
  // pelvis; the arms hang (shoulder roll ±1.3 rad), elbows and wrists a
  // little inside their [0, π]-type ranges.
  return {{"l_leg_hpy", -0.35}, {"l_leg_kny", 0.70}, {"l_leg_aky", -0.35},
          {"r_leg_hpy", -0.35}, {"r_leg_kny", 0.70}, {"r_leg_aky", -0.35},
          {"l_arm_shx", -1.30}, {"r_arm_shx", 1.30},
          {"l_arm_ely", 0.30},  {"r_arm_ely", 0.30},
          {"l_arm_elx", 0.30},  {"r_arm_elx", -0.30},
          {"l_arm_wry", 0.30},  {"r_arm_wry", 0.30}};
}

struct HumanoidModel::Impl {
  HumanoidParams params;
  RobotDescription robot;
  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter{system};
  SimTK::GeneralForceSubsystem forces{system};
  SimTK::Force::Gravity gravity;
  SimTK::Force::DiscreteForces discrete{forces, matter};
  HumanoidTree tree;
  std::vector<SimTK::MobilizedBody> joints;  // child body of each joint
  SimTK::MobilizedBody base;
  std::vector<double> damping;               // per joint
  std::array<int, 2> foot_link{};
  std::array<SimTK::MobilizedBodyIndex, 2> foot_body;
  std::array<SimTK::MobilizedBody, 2> ankle;  // the mobod whose mobilizer is the ankle joint = foot body
  std::array<std::vector<SimTK::SmoothSphereHalfSpaceForce>, 2> spheres;
  std::unique_ptr<SimTK::Integrator> integrator;
  SimTK::State default_state;
  int n = 0;
  int nu = 0;
  double static_penetration = 0;

  // Right forearm, obstacle, arm F/T (see the header).
  int forearm_l = -1, ft_l = -1;            // link indices, −1: not in the URDF
  SimTK::MobilizedBody forearm_body, ft_body;
  SimTK::Transform X_BS;                    // skin frame in the forearm body
  Capsule capsule;                          // in the forearm body frame
  bool has_obstacle = false;
  SimTK::MobilizedBody obstacle_body;
  std::vector<const SimTK::MobilizedBody*> distal;  // bodies distal to the F/T cut
  double distal_mass = 0;
  Vec3 ft_position_in_body{0, 0, 0};
  SimTK::Rotation R_BL_ft;                  // arm_ft_link frame in its body

  // Inputs and workspaces.
  Vector tau_limit, q0, tau;
  SimTK::Vector tau_sim;
  SimTK::Vector_<SimTK::SpatialVec> body_forces, scratch_body;
  SimTK::Vector_<SimTK::Vec3> scratch_particle;
  SimTK::Vector scratch_mobility;
  std::vector<Push> pushes;
  bool has_external = false;
  Push external;
  bool forces_dirty = false;
  double fixed_step = 0;

  // Outputs, refreshed after every step.
  Vector q, qd, tau_j, q_meas, tau_meas;
  std::array<FootContact, 2> contact;
  std::array<Vector6, 2> ft_truth, ft_meas;
  std::mt19937_64 rng;
  std::normal_distribution<double> normal{0.0, 1.0};

  explicit Impl(const HumanoidParams& p)
      : params(p), robot(load_urdf(p.urdf_path)), gravity(forces, matter, -SimTK::ZAxis, p.gravity) {
    tree = build_humanoid_tree(robot, 1.0, p.joint_armature, matter);
    n = static_cast<int>(tree.joint_names.size());
    base = matter.updMobilizedBody(SimTK::MobilizedBodyIndex(tree.base_mobod));
    tau_limit.resize(n);
    damping.resize(n);
    for (int i = 0; i < n; ++i) {
      const UrdfJoint& j = robot.joints[tree.joint_urdf[i]];
      SimTK::MobilizedBody& mb = matter.updMobilizedBody(SimTK::MobilizedBodyIndex(tree.joint_mobod[i]));
      joints.push_back(mb);
      tau_limit[i] = p.torque_limit_scale * j.effort;
      damping[i] = p.joint_damping ? *p.joint_damping : j.damping;
      if (damping[i] > 0) SimTK::Force::MobilityLinearDamper(forces, mb, SimTK::MobilizerUIndex(0), damping[i]);
      if (j.type == UrdfJointType::kRevolute && j.has_limits && p.limit_stiffness > 0) {
        SimTK::Force::MobilityLinearStop(forces, mb, SimTK::MobilizerQIndex(0), p.limit_stiffness,
                                         p.limit_dissipation, j.lower, j.upper);
      }
    }
    // Feet: spheres at the sole's 4 corners and 4 edge midpoints, resting on
    // the sole plane from above (their lowest point is on the sole).
    const char* field[2] = {"HumanoidParams.feet.left_link", "HumanoidParams.feet.right_link"};
    const std::string* names[2] = {&p.feet.left_link, &p.feet.right_link};
    const SimTK::Transform half_space(SimTK::Rotation(SimTK::Pi / 2, SimTK::YAxis), SimTK::Vec3(0));  // x -> −z
    for (int f = 0; f < 2; ++f) {
      foot_link[f] = robot.find_link(robot.require_link(*names[f], field[f]).name);
      foot_body[f] = SimTK::MobilizedBodyIndex(tree.link_mobod[foot_link[f]]);
      ankle[f] = matter.updMobilizedBody(foot_body[f]);
      const Eigen::Isometry3d& X_BL = tree.link_in_body[foot_link[f]];
      const double hx = 0.5 * p.feet.sole_length, hy = 0.5 * p.feet.sole_width;
      for (int ix = -1; ix <= 1; ++ix) {
        for (int iy = -1; iy <= 1; ++iy) {
          if (ix == 0 && iy == 0) continue;
          const Eigen::Vector3d at = p.feet.sole_center + Eigen::Vector3d(ix * hx, iy * hy, p.contact_sphere_radius);
          SimTK::SmoothSphereHalfSpaceForce s(forces);
          s.setContactSphereBody(ankle[f]);
          s.setContactSphereLocationInBody(to_simtk(X_BL * at));
          s.setContactSphereRadius(p.contact_sphere_radius);
          s.setContactHalfSpaceBody(matter.updGround());
          s.setContactHalfSpaceFrame(half_space);
          // cf = 1e-12 (m^2, (m/s)^2): the default 1e-5 would add ~3 mm to
          // every penetration; bd = 1e4 1/m: the Hertz force is fully on at
          // 0.3 mm (the default 300 would soften the first millimetres).
          s.setParameters(p.contact_stiffness, p.contact_dissipation, p.static_friction, p.dynamic_friction,
                          p.viscous_friction, p.transition_velocity, 1e-12, 1e4, 50);
          spheres[f].push_back(s);
        }
      }
    }
    // Right forearm capsule, obstacle (only when asked for: without one the
    // system is exactly the plant without this feature), F/T cut.
    forearm_l = robot.find_link(p.forearm_link);
    ft_l = robot.find_link(p.arm_ft_link);
    if (p.obstacle) forearm_l = robot.find_link(robot.require_link(p.forearm_link, "HumanoidParams.forearm_link").name);
    if (forearm_l >= 0) {
      forearm_body = matter.updMobilizedBody(SimTK::MobilizedBodyIndex(tree.link_mobod[forearm_l]));
      const Eigen::Isometry3d X_BS_e = tree.link_in_body[forearm_l] * skin_in_link();
      X_BS = to_simtk(X_BS_e);
      const Eigen::Vector3d a = X_BS_e * Eigen::Vector3d::Zero();
      const Eigen::Vector3d b = X_BS_e * Eigen::Vector3d(0, 0, p.forearm_length);
      capsule.a = {a.x(), a.y(), a.z()};
      capsule.b = {b.x(), b.y(), b.z()};
      capsule.radius = p.forearm_radius;
    }
    if (p.obstacle) {
      obstacle_body = add_obstacle_body(matter, *p.obstacle, p.obstacle_stand_height);
      add_obstacle_contact_force(forces, forearm_body, capsule, obstacle_body, *p.obstacle, p.obstacle_stand_height);
      has_obstacle = true;
    }
    if (ft_l >= 0) {
      ft_body = matter.updMobilizedBody(SimTK::MobilizedBodyIndex(tree.link_mobod[ft_l]));
      const Eigen::Vector3d at = tree.link_in_body[ft_l] * p.arm_ft_position;
      ft_position_in_body = {at.x(), at.y(), at.z()};
      R_BL_ft = to_simtk(tree.link_in_body[ft_l]).R();
    }
    default_state = system.realizeTopology();
    if (ft_l >= 0) {
      for (int b = 0; b < matter.getNumBodies(); ++b) {
        const SimTK::MobilizedBody& mb = matter.getMobilizedBody(SimTK::MobilizedBodyIndex(b));
        for (const SimTK::MobilizedBody* a = &mb; !a->isGround(); a = &a->getParentMobilizedBody()) {
          if (a->getMobilizedBodyIndex() == ft_body.getMobilizedBodyIndex()) {
            distal.push_back(&mb);
            distal_mass += mb.getDefaultMassProperties().getMass();
            break;
          }
        }
      }
    }
    system.realizeModel(default_state);
    nu = default_state.getNU();

    // Static penetration of one sphere carrying its share of the weight:
    // Hertz, F = (4/3) k (R k)^½ x^(3/2) with k = ½ E^(2/3).
    const int n_spheres = static_cast<int>(spheres[0].size() + spheres[1].size());
    const double k = 0.5 * std::pow(p.contact_stiffness, 2.0 / 3.0);
    const double share = tree.total_mass * p.gravity / n_spheres;
    static_penetration =
        std::pow(share / ((4.0 / 3.0) * k * std::sqrt(p.contact_sphere_radius * k)), 2.0 / 3.0);

    q0 = Vector::Zero(n);
    for (const auto& [name, angle] : p.initial_joint_angles) {
      int i = -1;
      for (int k2 = 0; k2 < n; ++k2) {
        if (tree.joint_names[k2] == name) i = k2;
      }
      if (i < 0) {
        std::string list;
        for (const auto& s : tree.joint_names) list += (list.empty() ? "" : ", ") + s;
        throw UrdfError(robot.source + ": joint '" + name +
                        "' named in HumanoidParams.initial_joint_angles is not an actuated joint (joints: " + list + ")");
      }
      const UrdfJoint& joint = robot.joints[tree.joint_urdf[i]];
      const bool bounded = joint.type == UrdfJointType::kRevolute && joint.has_limits;
      if (!std::isfinite(angle) || (bounded && (angle < joint.lower || angle > joint.upper))) {
        std::ostringstream os;
        os << "HumanoidParams.initial_joint_angles[" << name << "] must be finite";
        if (bounded) os << " and in the URDF range [" << joint.lower << ", " << joint.upper << "] rad";
        os << ", got " << angle;
        throw std::invalid_argument(os.str());
      }
      q0[i] = angle;
    }
    tau = Vector::Zero(n);
    tau_sim = SimTK::Vector(nu, 0.0);
    const int nb = matter.getNumBodies();
    body_forces = SimTK::Vector_<SimTK::SpatialVec>(nb, SimTK::SpatialVec(SimTK::Vec3(0), SimTK::Vec3(0)));
    scratch_body = body_forces;
    scratch_particle = SimTK::Vector_<SimTK::Vec3>(0);
    scratch_mobility = SimTK::Vector(nu, 0.0);
    pushes.reserve(kMaxPushes);
    q.resize(n);
    qd.resize(n);
    tau_j.resize(n);
    q_meas.resize(n);
    tau_meas.resize(n);
  }

  const SimTK::State& state() const { return integrator->getState(); }

  // Pelvis height that puts the lowest sole point at −static_penetration.
  SimTK::State initial_state() {
    SimTK::State s = default_state;
    s.setTime(0);
    Eigen::Isometry3d X = robot.initial_base_pose;
    X.translation().z() = 0;
    base.setQToFitTransform(s, to_simtk(X));
    for (int i = 0; i < n; ++i) joints[i].setOneQ(s, 0, q0[i]);
    s.updU() = 0;
    system.realize(s, SimTK::Stage::Position);
    double lowest = SimTK::Infinity;
    for (int f = 0; f < 2; ++f) {
      for (auto& sphere : spheres[f]) {
        const SimTK::Vec3 c = ankle[f].findStationLocationInGround(s, sphere.getContactSphereLocationInBody());
        lowest = std::min(lowest, c[2] - sphere.getContactSphereRadius());
      }
    }
    X.translation().z() = -lowest - static_penetration + params.initial_height_offset;
    base.setQToFitTransform(s, to_simtk(X));
    system.realize(s, SimTK::Stage::Position);
    return s;
  }

  void start(SimTK::State& s) {
    discrete.setAllMobilityForces(s, tau_sim);
    discrete.setAllBodyForces(s, body_forces);
    integrator = make_integrator(params.integrator, system);
    integrator->setAllowInterpolation(false);  // getState() is a real step end
    fixed_step = params.max_step;
    integrator->setFixedStepSize(fixed_step);
    integrator->initialize(s);
    forces_dirty = false;
  }

  // Body forces of the active pushes (t < t_end) and the external force.
  void refresh_body_forces(double t) {
    for (auto& f : body_forces) f = SimTK::SpatialVec(SimTK::Vec3(0), SimTK::Vec3(0));
    const SimTK::State& s = integrator->getState();
    auto apply = [&](const Push& p) {
      matter.getMobilizedBody(p.body).applyForceToBodyPoint(s, p.point_in_body, p.force, body_forces);
    };
    pushes.erase(std::remove_if(pushes.begin(), pushes.end(), [&](const Push& p) { return p.t_end <= t; }),
                 pushes.end());
    for (const Push& p : pushes) apply(p);
    if (has_external) apply(external);
    discrete.setAllBodyForces(integrator->updAdvancedState(), body_forces);
    forces_dirty = true;
  }

  void advance_to(double t) {
    if (forces_dirty) {
      integrator->reinitialize(SimTK::Stage::Dynamics, false);
      forces_dirty = false;
    }
    for (int attempt = 0;; ++attempt) {
      const auto status = integrator->stepTo(t);
      if (status == SimTK::Integrator::ReachedReportTime) break;
      if (status != SimTK::Integrator::StartOfContinuousInterval || attempt > 0) {
        throw std::runtime_error(std::string("HumanoidModel: integrator stopped early: ") +
                                 SimTK::Integrator::getSuccessfulStepStatusString(status).c_str());
      }
    }
  }

  double next_push_end(double after) const {
    double t = SimTK::Infinity;
    for (const Push& p : pushes) {
      if (p.t_end > after) t = std::min(t, p.t_end);
    }
    return t;
  }

  // Truth and sensors at the current step end.
  void update_outputs() {
    const SimTK::State& s = integrator->getState();
    system.realize(s, SimTK::Stage::Acceleration);
    for (int i = 0; i < n; ++i) {
      q[i] = joints[i].getOneQ(s, 0);
      qd[i] = joints[i].getOneU(s, 0);
      tau_j[i] = tau[i] - damping[i] * qd[i];
    }
    bool finite = q.allFinite() && qd.allFinite();
    for (int i = 0; finite && i < s.getNQ(); ++i) finite = std::isfinite(s.getQ()[i]);
    for (int i = 0; finite && i < nu; ++i) finite = std::isfinite(s.getU()[i]);
    if (!finite) {
      throw std::runtime_error("HumanoidModel: the state became non-finite at t = " + std::to_string(s.getTime()) +
                               " s (unstable: lower max_step or the contact stiffness)");
    }
    for (int f = 0; f < 2; ++f) {
      // Ground on foot, as a wrench about the foot body origin (world).
      SimTK::SpatialVec w(SimTK::Vec3(0), SimTK::Vec3(0));
      for (const auto& sp : spheres[f]) {
        sp.calcForceContribution(s, scratch_body, scratch_particle, scratch_mobility);
        w += scratch_body[foot_body[f]];
      }
      const SimTK::Vec3 o = ankle[f].getBodyOriginLocation(s);
      FootContact& c = contact[f];
      c.force = to_eigen(w[1]);
      c.in_contact = c.force.z() > 1.0;
      if (c.in_contact) {
        // COP on z = 0: where the moment's horizontal part vanishes.
        const Eigen::Vector3d M = to_eigen(w[0]);
        const double fz = c.force.z();
        c.cop = Eigen::Vector3d(o[0] - (M.y() + o[2] * c.force.x()) / fz,
                                o[1] + (M.x() - o[2] * c.force.y()) / fz, 0.0);
        c.moment_at_cop = M + (to_eigen(o) - c.cop).cross(c.force);
      } else {
        const SimTK::Vec3 sole = ankle[f].findStationLocationInGround(
            s, to_simtk(tree.link_in_body[foot_link[f]] * params.feet.sole_center));
        c.cop = Eigen::Vector3d(sole[0], sole[1], 0.0);
        c.moment_at_cop.setZero();
      }
      // Ankle F/T: the reaction on the foot at its mobilizer frame M (the
      // ankle joint centre), negated = foot on talus, in the foot frame.
      const SimTK::SpatialVec r = ankle[f].findMobilizerReactionOnBodyAtMInGround(s);
      const SimTK::Rotation R_GF = ankle[f].getBodyRotation(s) *
                                   to_simtk(tree.link_in_body[foot_link[f]]).R();
      const SimTK::Vec3 F = ~R_GF * (-r[1]);
      const SimTK::Vec3 Mo = ~R_GF * (-r[0]);
      ft_truth[f] << F[0], F[1], F[2], Mo[0], Mo[1], Mo[2];
    }
    // Noise, in a fixed order.
    for (int i = 0; i < n; ++i) q_meas[i] = q[i] + params.encoder_noise_std * normal(rng);
    for (int i = 0; i < n; ++i) tau_meas[i] = tau_j[i] + params.torque_noise_std * normal(rng);
    for (int f = 0; f < 2; ++f) {
      for (int i = 0; i < 6; ++i) {
        const double sd = i < 3 ? params.ankle_ft_force_noise_std : params.ankle_ft_moment_noise_std;
        ft_meas[f][i] = ft_truth[f][i] + params.ankle_ft_bias[f][i] + sd * normal(rng);
      }
    }
  }

  SimTK::MobilizedBodyIndex body_of(const std::string& link, const char* context, SimTK::Vec3* point,
                                    const Eigen::Vector3d& point_in_link) const {
    const int l = robot.find_link(robot.require_link(link, context).name);
    *point = to_simtk(tree.link_in_body[l] * point_in_link);
    return SimTK::MobilizedBodyIndex(tree.link_mobod[l]);
  }
};

HumanoidModel::HumanoidModel(const HumanoidParams& params) {
  validate(params);
  impl_ = std::make_unique<Impl>(params);
  reset();
}

HumanoidModel::~HumanoidModel() = default;
HumanoidModel::HumanoidModel(HumanoidModel&&) noexcept = default;
HumanoidModel& HumanoidModel::operator=(HumanoidModel&&) noexcept = default;

int HumanoidModel::n_joints() const { return impl_->n; }
const std::vector<std::string>& HumanoidModel::joint_names() const { return impl_->tree.joint_names; }
const HumanoidParams& HumanoidModel::params() const { return impl_->params; }
const RobotDescription& HumanoidModel::robot() const { return impl_->robot; }
const HumanoidModel::Vector& HumanoidModel::torque_limits() const { return impl_->tau_limit; }
const HumanoidModel::Vector& HumanoidModel::initial_joint_positions() const { return impl_->q0; }

int HumanoidModel::joint_index(const std::string& name) const {
  const auto& names = impl_->tree.joint_names;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return static_cast<int>(i);
  }
  std::string list;
  for (const auto& s : names) list += (list.empty() ? "" : ", ") + s;
  throw UrdfError(impl_->robot.source + ": joint '" + name + "' is not an actuated joint (joints: " + list + ")");
}

void HumanoidModel::reset() {
  Impl& m = *impl_;
  m.tau.setZero();
  m.tau_sim = 0.0;
  m.pushes.clear();
  m.has_external = false;
  for (auto& f : m.body_forces) f = SimTK::SpatialVec(SimTK::Vec3(0), SimTK::Vec3(0));
  m.rng.seed(m.params.seed);
  m.normal.reset();
  SimTK::State s = m.initial_state();
  m.start(s);
  m.update_outputs();
}

void HumanoidModel::step(const Eigen::Ref<const Vector>& tau, double dt) {
  if (tau.size() != impl_->n) {
    std::ostringstream os;
    os << "step tau must have " << impl_->n << " entries, got " << tau.size();
    bad(os.str());
  }
  step(tau.data(), dt);
}

void HumanoidModel::step(const double* tau, double dt) {
  Impl& m = *impl_;
  if (tau == nullptr) bad("step tau is null");
  if (!(dt > 0) || !std::isfinite(dt)) {
    std::ostringstream os;
    os << "step dt must be finite and > 0 s, got " << dt;
    bad(os.str());
  }
  for (int i = 0; i < m.n; ++i) {
    if (!std::isfinite(tau[i])) {
      std::ostringstream os;
      os << "step tau[" << i << "] (" << m.tree.joint_names[i] << ") must be finite, got " << tau[i];
      bad(os.str());
    }
  }
  // Clamp and write the torque into the integrator's advanced state: a
  // discrete change, so the integrator restarts from it (Stage::Dynamics).
  bool changed = false;
  for (int i = 0; i < m.n; ++i) {
    const double t = std::clamp(tau[i], -m.tau_limit[i], m.tau_limit[i]);
    changed |= t != m.tau[i];
    m.tau[i] = t;
    m.tau_sim[HumanoidDynamics::kBaseDofs + i] = t;
  }
  if (changed) {
    m.discrete.setAllMobilityForces(m.integrator->updAdvancedState(), m.tau_sim);
    m.forces_dirty = true;
  }
  const int steps = std::max(1, static_cast<int>(std::ceil(dt / m.params.max_step - 1e-9)));
  const double h = dt / steps;
  if (h != m.fixed_step) {
    m.fixed_step = h;
    m.integrator->setFixedStepSize(h);
  }
  const double t0 = m.integrator->getTime();
  // Pushes' moments follow the body's rotation once per step() call.
  if (!m.pushes.empty() || m.has_external) m.refresh_body_forces(t0);
  for (int k = 1; k <= steps; ++k) {
    const double t_next = (k == steps) ? t0 + dt : t0 + k * h;
    // A push that ends inside this substep: integrate to its end exactly,
    // drop it, and continue; the impulse is then force · duration.
    for (double t_end = m.next_push_end(m.integrator->getTime()); t_end < t_next - 1e-12;
         t_end = m.next_push_end(m.integrator->getTime())) {
      m.advance_to(t_end);
      m.refresh_body_forces(t_end);
    }
    m.advance_to(t_next);
  }
  // A push ending exactly at the step end is over now.
  const double t1 = m.integrator->getTime();
  if (std::any_of(m.pushes.begin(), m.pushes.end(), [&](const Push& p) { return p.t_end <= t1 + 1e-12; })) {
    m.refresh_body_forces(t1 + 1e-12);
  }
  m.update_outputs();
}

double HumanoidModel::time() const { return impl_->state().getTime(); }
const HumanoidModel::Vector& HumanoidModel::applied_torque() const { return impl_->tau; }

Eigen::Vector3d HumanoidModel::base_position() const {
  return to_eigen(impl_->base.getBodyOriginLocation(impl_->state()));
}

Eigen::Quaterniond HumanoidModel::base_orientation() const {
  const SimTK::Quaternion q = impl_->base.getBodyRotation(impl_->state()).convertRotationToQuaternion();
  return Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
}

Eigen::Vector3d HumanoidModel::base_angular_velocity() const {
  return to_eigen(impl_->base.getBodyAngularVelocity(impl_->state()));
}

Eigen::Vector3d HumanoidModel::base_linear_velocity() const {
  return to_eigen(impl_->base.getBodyOriginVelocity(impl_->state()));
}

const HumanoidModel::Vector& HumanoidModel::joint_positions() const { return impl_->q; }
const HumanoidModel::Vector& HumanoidModel::joint_velocities() const { return impl_->qd; }
const HumanoidModel::Vector& HumanoidModel::joint_torques() const { return impl_->tau_j; }

// With an obstacle the system's mass centre is not the robot's: leave the
// obstacle body out. Without one, Simbody's (the plant as before).
namespace {
// Mass-weighted mean over the robot's bodies (all but Ground and
// `obstacle`) of each body's mass-centre location or velocity.
template <typename Of>
SimTK::Vec3 robot_mass_weighted(const SimTK::SimbodyMatterSubsystem& matter, const SimTK::State& s,
                                SimTK::MobilizedBodyIndex obstacle, Of of) {
  SimTK::Vec3 sum(0);
  double mass = 0;
  for (int b = 1; b < matter.getNumBodies(); ++b) {
    const SimTK::MobilizedBody& mb = matter.getMobilizedBody(SimTK::MobilizedBodyIndex(b));
    if (mb.getMobilizedBodyIndex() == obstacle) continue;
    const double mb_mass = mb.getBodyMass(s);
    sum += mb_mass * of(mb);
    mass += mb_mass;
  }
  return sum / mass;
}
}  // namespace

Eigen::Vector3d HumanoidModel::com_position() const {
  const Impl& m = *impl_;
  if (!m.has_obstacle) return to_eigen(m.matter.calcSystemMassCenterLocationInGround(m.state()));
  const SimTK::State& s = m.state();
  return to_eigen(robot_mass_weighted(m.matter, s, m.obstacle_body.getMobilizedBodyIndex(),
                                      [&s](const SimTK::MobilizedBody& mb) { return mb.findMassCenterLocationInGround(s); }));
}

Eigen::Vector3d HumanoidModel::com_velocity() const {
  const Impl& m = *impl_;
  if (!m.has_obstacle) return to_eigen(m.matter.calcSystemMassCenterVelocityInGround(m.state()));
  const SimTK::State& s = m.state();
  return to_eigen(robot_mass_weighted(m.matter, s, m.obstacle_body.getMobilizedBodyIndex(),
                                      [&s](const SimTK::MobilizedBody& mb) {
                                        return mb.findStationVelocityInGround(s, mb.getBodyMassCenterStation(s));
                                      }));
}

bool HumanoidModel::has_obstacle() const { return impl_->has_obstacle; }

Eigen::Isometry3d HumanoidModel::obstacle_pose() const {
  if (!impl_->has_obstacle) throw std::logic_error("HumanoidModel::obstacle_pose: no obstacle (HumanoidParams.obstacle is none)");
  return to_eigen(impl_->obstacle_body.getBodyTransform(impl_->state()));
}

Eigen::Isometry3d HumanoidModel::forearm_skin_pose() const {
  const Impl& m = *impl_;
  if (m.forearm_l < 0) {
    m.robot.require_link(m.params.forearm_link, "HumanoidParams.forearm_link");  // throws UrdfError
  }
  return to_eigen(m.forearm_body.getBodyTransform(m.state()) * m.X_BS);
}

ContactInfo HumanoidModel::forearm_contact() const {
  const Impl& m = *impl_;
  if (!m.has_obstacle) return ContactInfo{};
  ContactInfo c = capsule_contact(m.state(), m.forearm_body, m.capsule, m.obstacle_body, *m.params.obstacle);
  if (!c.in_contact) return c;
  // Body frame -> skin frame S.
  const SimTK::Vec3 p = ~m.X_BS * SimTK::Vec3(c.point_in_forearm_frame[0], c.point_in_forearm_frame[1],
                                              c.point_in_forearm_frame[2]);
  const SimTK::Vec3 nrm = ~m.X_BS.R() * SimTK::Vec3(c.normal_in_forearm_frame[0], c.normal_in_forearm_frame[1],
                                                    c.normal_in_forearm_frame[2]);
  c.point_in_forearm_frame = {p[0], p[1], p[2]};
  c.normal_in_forearm_frame = {nrm[0], nrm[1], nrm[2]};
  return c;
}

HumanoidModel::Vector6 HumanoidModel::arm_ft_truth() const {
  const Impl& m = *impl_;
  if (m.ft_l < 0) m.robot.require_link(m.params.arm_ft_link, "HumanoidParams.arm_ft_link");  // throws UrdfError
  const SimTK::State& s = m.state();
  m.system.realize(s, SimTK::Stage::Acceleration);  // done by update_outputs(); a no-op here
  const Wrench w = cut_wrench(m.system, s, m.distal.data(), static_cast<int>(m.distal.size()), m.ft_body,
                              m.ft_position_in_body);
  // Body axes -> arm_ft_link axes.
  const SimTK::Vec3 f = ~m.R_BL_ft * SimTK::Vec3(w[0], w[1], w[2]);
  const SimTK::Vec3 t = ~m.R_BL_ft * SimTK::Vec3(w[3], w[4], w[5]);
  Vector6 out;
  out << f[0], f[1], f[2], t[0], t[1], t[2];
  return out;
}

double HumanoidModel::arm_ft_distal_mass() const { return impl_->distal_mass; }

double HumanoidModel::total_mass() const { return impl_->tree.total_mass; }

const HumanoidModel::FootContact& HumanoidModel::foot_contact(Foot foot) const {
  return impl_->contact[static_cast<int>(foot)];
}

const HumanoidModel::Vector6& HumanoidModel::ankle_ft_truth(Foot foot) const {
  return impl_->ft_truth[static_cast<int>(foot)];
}

Eigen::Isometry3d HumanoidModel::link_pose(const std::string& link) const {
  const Impl& m = *impl_;
  const int l = m.robot.find_link(m.robot.require_link(link, "HumanoidModel::link_pose").name);
  const SimTK::MobilizedBody& mb = m.matter.getMobilizedBody(SimTK::MobilizedBodyIndex(m.tree.link_mobod[l]));
  return to_eigen(mb.getBodyTransform(m.state())) * m.tree.link_in_body[l];
}

const HumanoidModel::Vector& HumanoidModel::encoder_positions() const { return impl_->q_meas; }
const HumanoidModel::Vector& HumanoidModel::joint_torque_sensors() const { return impl_->tau_meas; }
const HumanoidModel::Vector6& HumanoidModel::ankle_ft(Foot foot) const {
  return impl_->ft_meas[static_cast<int>(foot)];
}

void HumanoidModel::push(const std::string& body, const Eigen::Vector3d& force_world,
                         const Eigen::Vector3d& point_in_body, double duration) {
  Impl& m = *impl_;
  if (!force_world.allFinite()) bad("push force_world must be finite");
  if (!point_in_body.allFinite()) bad("push point_in_body must be finite");
  if (!(duration > 0) || !std::isfinite(duration)) {
    std::ostringstream os;
    os << "push duration must be finite and > 0 s, got " << duration;
    bad(os.str());
  }
  Push p;
  p.body = m.body_of(body, "HumanoidModel::push body", &p.point_in_body, point_in_body);
  if (static_cast<int>(m.pushes.size()) >= kMaxPushes) {
    throw std::length_error("HumanoidModel: push: already " + std::to_string(kMaxPushes) + " pushes active");
  }
  p.force = to_simtk(force_world);
  p.t_end = m.integrator->getTime() + duration;
  m.pushes.push_back(p);
  m.refresh_body_forces(m.integrator->getTime());
}

void HumanoidModel::set_external_force(const std::string& body, const Eigen::Vector3d& force_world,
                                       const Eigen::Vector3d& point_in_body) {
  Impl& m = *impl_;
  if (!force_world.allFinite()) bad("set_external_force force_world must be finite");
  if (!point_in_body.allFinite()) bad("set_external_force point_in_body must be finite");
  Push p;
  p.body = m.body_of(body, "HumanoidModel::set_external_force body", &p.point_in_body, point_in_body);
  p.force = to_simtk(force_world);
  p.t_end = SimTK::Infinity;
  m.external = p;
  m.has_external = true;
  m.refresh_body_forces(m.integrator->getTime());
}

void HumanoidModel::clear_external_force() {
  impl_->has_external = false;
  impl_->refresh_body_forces(impl_->integrator->getTime());
}

int HumanoidModel::active_pushes() const { return static_cast<int>(impl_->pushes.size()); }

const SimTK::MultibodySystem& HumanoidModel::system() const { return impl_->system; }
const SimTK::State& HumanoidModel::state() const { return impl_->state(); }

}  // namespace skinwbc::sim
