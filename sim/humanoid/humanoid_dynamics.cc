#include "sim/humanoid/humanoid_dynamics.h"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include <Simbody.h>

namespace skinwbc::sim {
namespace {

SimTK::Transform to_simtk(const Eigen::Isometry3d& X) {
  // Through a (normalized) quaternion, so Simbody gets an exact rotation.
  const Eigen::Quaterniond q(X.linear());
  const SimTK::Rotation R(SimTK::Quaternion(q.w(), q.x(), q.y(), q.z()));
  return SimTK::Transform(R, SimTK::Vec3(X.translation().x(), X.translation().y(), X.translation().z()));
}

SimTK::Vec3 to_simtk(const Eigen::Vector3d& v) { return SimTK::Vec3(v.x(), v.y(), v.z()); }
Eigen::Vector3d to_eigen(const SimTK::Vec3& v) { return Eigen::Vector3d(v[0], v[1], v[2]); }

Eigen::Isometry3d to_eigen(const SimTK::Transform& X) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.linear()(r, c) = X.R()[r][c];
  }
  out.translation() = to_eigen(X.p());
  return out;
}

// Lumped mass properties of one Simbody body, about the body origin.
struct Lump {
  double mass = 0;
  Eigen::Vector3d first_moment = Eigen::Vector3d::Zero();   // sum m c, body frame
  Eigen::Matrix3d inertia_origin = Eigen::Matrix3d::Zero();  // about the body origin
};

// Adds a link (mass m, COM c and central inertia Ic in the link frame L) at
// X_BL: rotate Ic into B, then the parallel-axis theorem to the origin.
void add_link(Lump& lump, const UrdfLink& link, const Eigen::Isometry3d& X_BL, double scale) {
  const double m = link.mass * scale;
  const Eigen::Vector3d c = X_BL * link.com;
  const Eigen::Matrix3d Ic = X_BL.linear() * (link.inertia * scale) * X_BL.linear().transpose();
  lump.mass += m;
  lump.first_moment += m * c;
  lump.inertia_origin += Ic + m * (c.squaredNorm() * Eigen::Matrix3d::Identity() - c * c.transpose());
}

SimTK::MassProperties to_mass_properties(const Lump& lump) {
  const Eigen::Vector3d com =
      lump.mass > 0 ? Eigen::Vector3d(lump.first_moment / lump.mass) : Eigen::Vector3d::Zero();
  const Eigen::Matrix3d& I = lump.inertia_origin;
  const SimTK::Inertia inertia(SimTK::Vec3(I(0, 0), I(1, 1), I(2, 2)),
                               SimTK::Vec3(0.5 * (I(0, 1) + I(1, 0)), 0.5 * (I(0, 2) + I(2, 0)),
                                           0.5 * (I(1, 2) + I(2, 1))));
  return SimTK::MassProperties(lump.mass, to_simtk(com), inertia);
}

// A rotation whose z axis is `axis` (Simbody's Pin turns about z).
SimTK::Rotation z_onto(const Eigen::Vector3d& axis) {
  return SimTK::Rotation(SimTK::UnitVec3(to_simtk(axis)), SimTK::ZAxis);
}

[[noreturn]] void bad(const std::string& what) { throw std::invalid_argument("HumanoidDynamics: " + what); }

}  // namespace

HumanoidTree build_humanoid_tree(const RobotDescription& robot, double mass_scale, double armature,
                                 SimTK::SimbodyMatterSubsystem& matter) {
  if (!(mass_scale > 0) || !std::isfinite(mass_scale)) {
    std::ostringstream os;
    os << "build_humanoid_tree: mass_scale must be finite and > 0, got " << mass_scale;
    throw std::invalid_argument(os.str());
  }
  if (!(armature >= 0) || !std::isfinite(armature)) {
    std::ostringstream os;
    os << "build_humanoid_tree: armature must be finite and >= 0 kg m^2, got " << armature;
    throw std::invalid_argument(os.str());
  }
  if (!robot.base_floating) {
    throw UrdfError(robot.source + ": the humanoid models need a floating base, but '" +
                    robot.base_link + "' is fixed to the world");
  }
  const int n_links = static_cast<int>(robot.links.size());
  HumanoidTree tree;
  tree.link_mobod.assign(n_links, -1);
  tree.link_in_body.assign(n_links, Eigen::Isometry3d::Identity());

  // Pass 1: which link is the master (body frame) of each link; lump masses.
  std::vector<int> master(n_links, -1);
  master[robot.base] = robot.base;
  std::vector<int> mobilized;  // joint indices that become Pins, tree order
  for (int j = 0; j < static_cast<int>(robot.joints.size()); ++j) {
    const UrdfJoint& joint = robot.joints[j];
    if (joint.actuated_rotary()) {
      master[joint.child_link] = joint.child_link;
      mobilized.push_back(j);
      continue;
    }
    if (joint.type == UrdfJointType::kFloating ||
        (joint.effort > 0 && joint.type != UrdfJointType::kFixed)) {
      throw UrdfError(robot.source + ": joint '" + joint.name + "' of type " + to_string(joint.type) +
                      " is not supported by the humanoid models (only actuated revolute/continuous"
                      " joints are mobilized; fixed and unactuated joints are welded)");
    }
    // Fixed, or unactuated and locked at q = 0: weld into the parent's body.
    master[joint.child_link] = master[joint.parent_link];
    tree.link_in_body[joint.child_link] = tree.link_in_body[joint.parent_link] * joint.origin;
  }
  std::vector<Lump> lumps(n_links);
  for (int l = 0; l < n_links; ++l) {
    if (master[l] < 0) {
      throw UrdfError(robot.source + ": link '" + robot.links[l].name + "' is not connected to the base '" +
                      robot.base_link + "'");
    }
    add_link(lumps[master[l]], robot.links[l], tree.link_in_body[l], mass_scale);
    tree.total_mass += robot.links[l].mass * mass_scale;
  }
  // Rotor disks: massless, so the same inertia about any point; the joint
  // axis is expressed in the child link frame = the child body frame.
  for (int j : mobilized) {
    const Eigen::Vector3d& a = robot.joints[j].axis;
    lumps[robot.joints[j].child_link].inertia_origin +=
        0.5 * mass_scale * armature * (Eigen::Matrix3d::Identity() + a * a.transpose());
  }

  // Pass 2: the mobilized bodies, parents before children.
  std::vector<int> body_of_master(n_links, -1);
  SimTK::MobilizedBody::Free base(matter.Ground(), SimTK::Transform(), to_mass_properties(lumps[robot.base]),
                                  SimTK::Transform());
  base.setDefaultTransform(to_simtk(robot.initial_base_pose));
  body_of_master[robot.base] = static_cast<int>(base.getMobilizedBodyIndex());
  tree.base_mobod = body_of_master[robot.base];
  for (int j : mobilized) {
    const UrdfJoint& joint = robot.joints[j];
    const int parent_master = master[joint.parent_link];
    const SimTK::MobilizedBody& parent =
        matter.getMobilizedBody(SimTK::MobilizedBodyIndex(body_of_master[parent_master]));
    const SimTK::Rotation R_JZ = z_onto(joint.axis);
    const SimTK::Transform X_PJ = to_simtk(tree.link_in_body[joint.parent_link] * joint.origin);
    const SimTK::Transform X_PF(X_PJ.R() * R_JZ, X_PJ.p());
    const SimTK::Transform X_BM(R_JZ, SimTK::Vec3(0));
    SimTK::MobilizedBody::Pin pin(const_cast<SimTK::MobilizedBody&>(parent), X_PF,
                                  to_mass_properties(lumps[joint.child_link]), X_BM);
    body_of_master[joint.child_link] = static_cast<int>(pin.getMobilizedBodyIndex());
    tree.joint_names.push_back(joint.name);
    tree.joint_urdf.push_back(j);
    tree.joint_mobod.push_back(body_of_master[joint.child_link]);
  }
  for (int l = 0; l < n_links; ++l) tree.link_mobod[l] = body_of_master[master[l]];
  return tree;
}

struct HumanoidDynamics::Impl {
  RobotDescription robot;
  HumanoidDynamicsOptions options;
  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter{system};
  SimTK::GeneralForceSubsystem forces{system};
  SimTK::Force::Gravity gravity_force;
  HumanoidTree tree;
  SimTK::State state;
  int n = 0;
  int nu = 0;
  std::array<int, 2> foot_link{};  // link indices
  std::array<SimTK::Vec3, 2> sole_in_body{};

  // Simbody workspaces, sized once.
  SimTK::Matrix m_sim;
  SimTK::Vector zero_mobility, zero_udot, udot_sim, residual;
  SimTK::Vector_<SimTK::SpatialVec> zero_body_forces, gravity_body_forces;
  SimTK::Vector_<SimTK::SpatialVec> com_body_forces;
  SimTK::Matrix jf_sim;
  std::vector<SimTK::Vec3> com_stations;
  std::vector<double> com_masses;

  // Outputs.
  Matrix m;
  Vector bias, grav, id;
  std::array<Matrix6N, 2> jc;
  std::array<Vector6, 2> jc_bias;
  Matrix3N jcom;

  Impl(const RobotDescription& r, const HumanoidDynamicsOptions& o)
      : robot(r), options(o),
        gravity_force(forces, matter, -SimTK::ZAxis, o.gravity) {
    if (!std::isfinite(o.gravity) || o.gravity < 0) {
      std::ostringstream os;
      os << "gravity must be finite and >= 0 m/s^2, got " << o.gravity;
      bad(os.str());
    }
    if (!o.com_offset.allFinite()) bad("com_offset must be finite");
    if (!(o.mass_scale > 0) || !std::isfinite(o.mass_scale)) {
      std::ostringstream os;
      os << "mass_scale must be finite and > 0, got " << o.mass_scale;
      bad(os.str());
    }
    tree = build_humanoid_tree(robot, o.mass_scale, o.joint_armature, matter);
    foot_link[0] = robot.find_link(robot.require_link(o.feet.left_link, "HumanoidDynamicsOptions.feet.left_link").name);
    foot_link[1] = robot.find_link(robot.require_link(o.feet.right_link, "HumanoidDynamicsOptions.feet.right_link").name);
    for (int f = 0; f < 2; ++f) {
      sole_in_body[f] = to_simtk(tree.link_in_body[foot_link[f]] * o.feet.sole_center);
    }
    state = system.realizeTopology();
    system.realizeModel(state);
    n = static_cast<int>(tree.joint_names.size());
    nu = state.getNU();
    // The layout promised in the header: base u first, then joints in order.
    const auto& base = matter.getMobilizedBody(SimTK::MobilizedBodyIndex(tree.base_mobod));
    bool layout_ok = nu == kBaseDofs + n && static_cast<int>(base.getFirstUIndex(state)) == 0;
    for (int i = 0; layout_ok && i < n; ++i) {
      const auto& mb = matter.getMobilizedBody(SimTK::MobilizedBodyIndex(tree.joint_mobod[i]));
      layout_ok = static_cast<int>(mb.getFirstUIndex(state)) == kBaseDofs + i;
    }
    if (!layout_ok) throw std::logic_error("HumanoidDynamics: unexpected Simbody u layout");

    const int nb = matter.getNumBodies();
    m_sim.resize(nu, nu);
    zero_mobility = SimTK::Vector(nu, 0.0);
    zero_udot = SimTK::Vector(nu, 0.0);
    udot_sim = SimTK::Vector(nu, 0.0);
    residual = SimTK::Vector(nu, 0.0);
    zero_body_forces = SimTK::Vector_<SimTK::SpatialVec>(nb, SimTK::SpatialVec(SimTK::Vec3(0), SimTK::Vec3(0)));
    gravity_body_forces = zero_body_forces;
    jf_sim.resize(6, nu);
    for (SimTK::MobilizedBodyIndex b(1); b < nb; ++b) {
      const SimTK::MobilizedBody& mb = matter.getMobilizedBody(b);
      com_stations.push_back(mb.getDefaultMassProperties().getMassCenter());
      com_masses.push_back(mb.getDefaultMassProperties().getMass());
    }
    com_body_forces = zero_body_forces;
    m.resize(nu, nu);
    bias.resize(nu);
    grav.resize(nu);
    id.resize(nu);
    for (int f = 0; f < 2; ++f) {
      jc[f].resize(6, nu);
      jc_bias[f].setZero();
    }
    jcom.resize(3, nu);
    system.realize(state, SimTK::Stage::Velocity);
  }

  const SimTK::MobilizedBody& mobod(int index) const {
    return matter.getMobilizedBody(SimTK::MobilizedBodyIndex(index));
  }

  void copy(const SimTK::Vector& from, Vector& to) const {
    for (int i = 0; i < nu; ++i) to[i] = from[i];
  }

  void require_finite(const char* what, const Eigen::Ref<const Eigen::MatrixXd>& v) const {
    if (!v.allFinite()) throw std::runtime_error(std::string("HumanoidDynamics: ") + what + " is not finite");
  }
};

HumanoidDynamics::HumanoidDynamics(const HumanoidDynamicsOptions& options)
    : HumanoidDynamics(load_urdf(options.urdf_path), options) {}

HumanoidDynamics::HumanoidDynamics(const RobotDescription& robot, const HumanoidDynamicsOptions& options)
    : impl_(std::make_unique<Impl>(robot, options)) {}

HumanoidDynamics::~HumanoidDynamics() = default;
HumanoidDynamics::HumanoidDynamics(HumanoidDynamics&&) noexcept = default;
HumanoidDynamics& HumanoidDynamics::operator=(HumanoidDynamics&&) noexcept = default;

int HumanoidDynamics::n_joints() const { return impl_->n; }
const std::vector<std::string>& HumanoidDynamics::joint_names() const { return impl_->tree.joint_names; }
const RobotDescription& HumanoidDynamics::robot() const { return impl_->robot; }
const HumanoidDynamicsOptions& HumanoidDynamics::options() const { return impl_->options; }
const HumanoidTree& HumanoidDynamics::tree() const { return impl_->tree; }
double HumanoidDynamics::total_mass() const { return impl_->tree.total_mass; }

int HumanoidDynamics::joint_index(const std::string& name) const {
  const auto& names = impl_->tree.joint_names;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return static_cast<int>(i);
  }
  std::string list;
  for (const auto& s : names) list += (list.empty() ? "" : ", ") + s;
  throw UrdfError(impl_->robot.source + ": joint '" + name + "' is not an actuated joint (joints: " + list + ")");
}

void HumanoidDynamics::set_state(const Eigen::Vector3d& base_pos, const Eigen::Quaterniond& base_quat,
                                 const Eigen::Vector3d& base_angvel_world,
                                 const Eigen::Vector3d& base_linvel_world, const Eigen::Ref<const Vector>& q,
                                 const Eigen::Ref<const Vector>& qd) {
  Impl& m = *impl_;
  auto check_size = [&](const char* what, Eigen::Index got) {
    if (got != m.n) {
      std::ostringstream os;
      os << "set_state " << what << " must have " << m.n << " entries, got " << got;
      bad(os.str());
    }
  };
  check_size("q", q.size());
  check_size("qd", qd.size());
  auto check_finite = [&](const char* what, const Eigen::Ref<const Vector>& v) {
    for (Eigen::Index i = 0; i < v.size(); ++i) {
      if (!std::isfinite(v[i])) {
        std::ostringstream os;
        os << "set_state " << what << "[" << i << "]";
        if (v.size() == m.n) os << " (" << m.tree.joint_names[i] << ")";
        os << " must be finite, got " << v[i];
        bad(os.str());
      }
    }
  };
  check_finite("base_pos", base_pos);
  check_finite("base_quat", base_quat.coeffs());
  check_finite("base_angvel_world", base_angvel_world);
  check_finite("base_linvel_world", base_linvel_world);
  check_finite("q", q);
  check_finite("qd", qd);
  const double qn = base_quat.norm();
  if (std::abs(qn - 1.0) > 1e-2) {
    std::ostringstream os;
    os << "set_state base_quat must be a unit quaternion (|norm - 1| < 1e-2), got norm " << qn;
    bad(os.str());
  }
  const SimTK::Quaternion quat(base_quat.w(), base_quat.x(), base_quat.y(), base_quat.z());  // normalizes
  const SimTK::MobilizedBody& base = m.mobod(m.tree.base_mobod);
  base.setQToFitTransform(m.state, SimTK::Transform(SimTK::Rotation(quat), to_simtk(base_pos)));
  base.setUToFitVelocity(m.state, SimTK::SpatialVec(to_simtk(base_angvel_world), to_simtk(base_linvel_world)));
  for (int i = 0; i < m.n; ++i) {
    const SimTK::MobilizedBody& mb = m.mobod(m.tree.joint_mobod[i]);
    mb.setOneQ(m.state, 0, q[i]);
    mb.setOneU(m.state, 0, qd[i]);
  }
  m.system.realize(m.state, SimTK::Stage::Velocity);
}

const HumanoidDynamics::Matrix& HumanoidDynamics::mass_matrix() {
  Impl& m = *impl_;
  m.matter.calcM(m.state, m.m_sim);
  for (int c = 0; c < m.nu; ++c) {
    for (int r = 0; r < m.nu; ++r) m.m(r, c) = m.m_sim(r, c);
  }
  m.require_finite("mass matrix", m.m);
  return m.m;
}

const HumanoidDynamics::Vector& HumanoidDynamics::inverse_dynamics(const Eigen::Ref<const Vector>& udot) {
  Impl& m = *impl_;
  if (udot.size() != m.nu) {
    std::ostringstream os;
    os << "inverse_dynamics udot must have " << m.nu << " entries, got " << udot.size();
    bad(os.str());
  }
  if (!udot.allFinite()) bad("inverse_dynamics udot must be finite");
  for (int i = 0; i < m.nu; ++i) m.udot_sim[i] = udot[i];
  // Residual = M u̇ + c − (applied): with gravity as the only applied force
  // this is M u̇ + c + g (Yamane eq. (3), left-hand side).
  const auto& g_forces = m.gravity_force.getBodyForces(m.state);
  m.matter.calcResidualForceIgnoringConstraints(m.state, m.zero_mobility, g_forces, m.udot_sim, m.residual);
  m.copy(m.residual, m.id);
  m.require_finite("inverse dynamics", m.id);
  return m.id;
}

const HumanoidDynamics::Vector& HumanoidDynamics::bias() {
  Impl& m = *impl_;
  const auto& g_forces = m.gravity_force.getBodyForces(m.state);
  m.matter.calcResidualForceIgnoringConstraints(m.state, m.zero_mobility, g_forces, m.zero_udot, m.residual);
  m.copy(m.residual, m.bias);
  m.require_finite("bias", m.bias);
  return m.bias;
}

const HumanoidDynamics::Vector& HumanoidDynamics::gravity() {
  Impl& m = *impl_;
  const auto& g_forces = m.gravity_force.getBodyForces(m.state);
  m.matter.multiplyBySystemJacobianTranspose(m.state, g_forces, m.residual);
  for (int i = 0; i < m.nu; ++i) m.grav[i] = -m.residual[i];
  m.require_finite("gravity", m.grav);
  return m.grav;
}

const HumanoidDynamics::Matrix6N& HumanoidDynamics::contact_jacobian(Foot foot) {
  Impl& m = *impl_;
  const int f = static_cast<int>(foot);
  const SimTK::MobilizedBodyIndex body(m.tree.link_mobod[m.foot_link[f]]);
  m.matter.calcFrameJacobian(m.state, body, m.sole_in_body[f], m.jf_sim);
  // Simbody's rows are [angular; linear]; ours [linear; angular].
  for (int c = 0; c < m.nu; ++c) {
    for (int r = 0; r < 3; ++r) {
      m.jc[f](r, c) = m.jf_sim(3 + r, c);
      m.jc[f](3 + r, c) = m.jf_sim(r, c);
    }
  }
  m.require_finite("contact Jacobian", m.jc[f]);
  return m.jc[f];
}

const HumanoidDynamics::Vector6& HumanoidDynamics::contact_jacobian_bias(Foot foot) {
  Impl& m = *impl_;
  const int f = static_cast<int>(foot);
  const SimTK::MobilizedBodyIndex body(m.tree.link_mobod[m.foot_link[f]]);
  const SimTK::SpatialVec b = m.matter.calcBiasForFrameJacobian(m.state, body, m.sole_in_body[f]);
  m.jc_bias[f] << b[1][0], b[1][1], b[1][2], b[0][0], b[0][1], b[0][2];
  m.require_finite("contact Jacobian bias", m.jc_bias[f]);
  return m.jc_bias[f];
}

Eigen::Vector3d HumanoidDynamics::contact_point(Foot foot) const {
  const Impl& m = *impl_;
  const int f = static_cast<int>(foot);
  return to_eigen(m.mobod(m.tree.link_mobod[m.foot_link[f]]).findStationLocationInGround(m.state, m.sole_in_body[f]));
}

Eigen::Vector3d HumanoidDynamics::com_position() const {
  const Impl& m = *impl_;
  return to_eigen(m.matter.calcSystemMassCenterLocationInGround(m.state)) + m.options.com_offset;
}

Eigen::Vector3d HumanoidDynamics::com_velocity() const {
  const Impl& m = *impl_;
  return to_eigen(m.matter.calcSystemMassCenterVelocityInGround(m.state));
}

const HumanoidDynamics::Matrix3N& HumanoidDynamics::com_jacobian() {
  Impl& m = *impl_;
  // Row k of J_com is J_comᵀ e_k = Σ_b (m_b / m) J_bᵀ e_k: the generalized
  // force of the body forces (m_b / m) e_k at each body's mass centre, i.e.
  // one Jᵀ product per row instead of a 3·nb x nu station Jacobian.
  const double total = m.tree.total_mass;
  const int nb = m.matter.getNumBodies();
  for (int k = 0; k < 3; ++k) {
    for (SimTK::MobilizedBodyIndex b(1); b < nb; ++b) {
      const SimTK::MobilizedBody& mb = m.matter.getMobilizedBody(b);
      SimTK::Vec3 f(0);
      f[k] = m.com_masses[b - 1] / total;
      const SimTK::Vec3 r = mb.getBodyRotation(m.state) * m.com_stations[b - 1];  // origin -> COM, in G
      m.com_body_forces[b] = SimTK::SpatialVec(r % f, f);
    }
    m.matter.multiplyBySystemJacobianTranspose(m.state, m.com_body_forces, m.residual);
    for (int c = 0; c < m.nu; ++c) m.jcom(k, c) = m.residual[c];
  }
  m.require_finite("COM Jacobian", m.jcom);
  return m.jcom;
}

HumanoidDynamics::Corners HumanoidDynamics::sole_corners_world(Foot foot) const {
  const Impl& m = *impl_;
  const int f = static_cast<int>(foot);
  const Eigen::Isometry3d X_WF = link_pose(f == 0 ? m.options.feet.left_link : m.options.feet.right_link);
  const double hx = 0.5 * m.options.feet.sole_length, hy = 0.5 * m.options.feet.sole_width;
  const Eigen::Vector3d& c = m.options.feet.sole_center;
  return Corners{X_WF * (c + Eigen::Vector3d(hx, hy, 0)), X_WF * (c + Eigen::Vector3d(hx, -hy, 0)),
                 X_WF * (c + Eigen::Vector3d(-hx, -hy, 0)), X_WF * (c + Eigen::Vector3d(-hx, hy, 0))};
}

HumanoidDynamics::Corners HumanoidDynamics::sole_corners_base(Foot foot) const {
  const Eigen::Isometry3d X_BW = link_pose(impl_->robot.base_link).inverse();
  Corners corners = sole_corners_world(foot);
  for (auto& p : corners) p = X_BW * p;
  return corners;
}

Eigen::Isometry3d HumanoidDynamics::link_pose(const std::string& link) const {
  const Impl& m = *impl_;
  const int l = m.robot.find_link(m.robot.require_link(link, "HumanoidDynamics::link_pose").name);
  const SimTK::Transform& X_GB = m.mobod(m.tree.link_mobod[l]).getBodyTransform(m.state);
  return to_eigen(X_GB) * m.tree.link_in_body[l];
}

}  // namespace skinwbc::sim
