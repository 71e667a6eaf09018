#include "sim/arm_model.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include <Simbody.h>

namespace skinwbc::sim {
namespace {

SimTK::Transform to_transform(const Pose& pose) {
  const auto& R = pose.R;
  const SimTK::Mat33 m(R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8]);
  // validate() has checked orthonormality to 1e-9; re-orthonormalize so
  // Simbody gets an exact rotation.
  return SimTK::Transform(SimTK::Rotation(m), SimTK::Vec3(pose.p[0], pose.p[1], pose.p[2]));
}

// Tz(d) Tx(a) Rx(alpha): the part of a DH row that follows the joint rotation.
SimTK::Transform dh_tail(const DhParams& dh) {
  return SimTK::Transform(SimTK::Rotation(dh.alpha, SimTK::XAxis), SimTK::Vec3(dh.a, 0, dh.d));
}

// Link mass properties plus the joint's rotor: a massless thin disk (axial
// inertia J, transverse J/2) whose axis is the joint axis z_M. Being
// massless, its inertia is the same about any point, so it simply adds to
// the central inertia and leaves the mass and COM alone.
SimTK::MassProperties mass_properties(const LinkParams& l, const SimTK::Rotation& R_BM,
                                      double rotor_inertia) {
  const SimTK::Vec3 com(l.com[0], l.com[1], l.com[2]);
  const SimTK::Inertia link(SimTK::Vec3(l.inertia.xx, l.inertia.yy, l.inertia.zz),
                            SimTK::Vec3(l.inertia.xy, l.inertia.xz, l.inertia.yz));
  const double j = rotor_inertia;
  const SimTK::Inertia rotor_M(SimTK::Vec3(j / 2, j / 2, j));
  const SimTK::Inertia central = link + rotor_M.reexpress(~R_BM);
  // Simbody wants the inertia about the body origin, not the COM.
  return SimTK::MassProperties(l.mass, com, central.shiftFromMassCenter(com, l.mass));
}

void require_finite(const char* what, const ArmModel::Vec& v) {
  for (int i = 0; i < kArmDof; ++i) {
    if (!std::isfinite(v[i])) {
      std::ostringstream os;
      os << "ArmModel: " << what << "[" << i << "] (" << ArmParams::kJointNames[i]
         << ") must be finite, got " << v[i];
      throw std::invalid_argument(os.str());
    }
  }
}

}  // namespace

// Integrator choice. Measured on this model at h = 1 ms, fixed steps (1 s of
// free swing under gravity, no friction; Release, one core of the dev box):
//
//   method               derivative evals/step  us/step   max |dE| / E
//   ExplicitEuler                 1                12        1.6e-2
//   Verlet                        2                20        3.6e-6
//   RungeKutta2                   2                24        9.3e-7
//   SemiExplicitEuler2            2                30        1.2e-3
//   RungeKutta3                   3                33        5.2e-8   <- used
//   RungeKuttaMerson              5                52        7.4e-12
//   RungeKuttaFeldberg            6                67        1.1e-12
//
// RK3 buys 20-70x the accuracy of RK2/Verlet for ~1.4x the cost and keeps
// the plant well under 5% of a 1 kHz real-time budget; Merson's extra digits
// are far below anything the controller or the sensor noise can see. With
// the rotor inertia in the links the fastest mode is an end stop hit at the
// shoulder's gimbal posture, <= 9e2 rad/s (omega h <= 0.9, inside RK3's
// stability bound sqrt(3) on the imaginary axis). Fixed steps (min = max =
// h; every step is accepted, none retried) make every run take the same
// arithmetic: bitwise reproducible.
using PlantIntegrator = SimTK::RungeKutta3Integrator;

struct ArmModel::Impl {
  ArmParams params;
  ArmSimOptions options;

  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter{system};
  SimTK::GeneralForceSubsystem forces{system};
  SimTK::Force::Gravity gravity;
  SimTK::Force::DiscreteForces motor;
  std::array<SimTK::MobilizedBody::Pin, kArmDof> joints;
  std::array<SimTK::Force::MobilityLinearDamper, kArmDof> friction;
  std::array<SimTK::Force::MobilityLinearStop, kArmDof> stops;

  // State right after realizeTopology() with q0; reset() starts from a copy.
  SimTK::State initial_state;
  std::unique_ptr<SimTK::Integrator> integrator;
  double fixed_step = 0;      // h currently set on the integrator
  bool torque_dirty = false;  // motor torque changed in the advanced state

  ArmModel::Vec tau{};
  SimTK::Vector tau_vec{kArmDof, 0.0};

  // Scratch for the const rigid-body queries, sized once.
  mutable SimTK::State scratch;
  mutable SimTK::Vector scratch_udot{kArmDof, 0.0};
  mutable SimTK::Vector scratch_residual{kArmDof, 0.0};
  mutable SimTK::Matrix scratch_m{kArmDof, kArmDof, 0.0};
  SimTK::Vector zero_mobility{kArmDof, 0.0};

  Impl(const ArmParams& p, const ArmSimOptions& o) : params(p), options(o) {
    validate(params);
    if (!(options.max_step > 0) || !std::isfinite(options.max_step)) {
      std::ostringstream os;
      os << "ArmSimOptions: max_step must be finite and > 0 s, got " << options.max_step;
      throw std::invalid_argument(os.str());
    }
    build();
    realize_topology();
    SimTK::State s = initial_state;
    start(s);
  }

  void build() {
    system.setUpDirection(SimTK::ZAxis);  // iCub root frame: z up
    const auto& g = params.gravity;
    gravity = SimTK::Force::Gravity(forces, matter, SimTK::Vec3(g[0], g[1], g[2]));
    motor = SimTK::Force::DiscreteForces(forces, matter);

    // Joint i turns link i about z of DH frame i−1 (the parent's body frame,
    // or the base pose for joint 0). The DH offset goes into the fixed
    // inboard frame F, so the Pin coordinate is the iCub joint angle:
    // X_{i-1,i} = [X_P,i-1 Rz(offset)] Rz(q) [Tz(d) Tx(a) Rx(alpha)].
    SimTK::MobilizedBody parent = matter.updGround();
    SimTK::Transform X_parent_dh = to_transform(params.base);
    for (int i = 0; i < kArmDof; ++i) {
      const DhParams& dh = params.dh[i];
      const SimTK::Transform X_PF =
          X_parent_dh * SimTK::Transform(SimTK::Rotation(dh.offset, SimTK::ZAxis));
      const SimTK::Transform X_BM = ~dh_tail(dh);
      SimTK::Body::Rigid body(
          mass_properties(params.links[i], X_BM.R(), params.joints[i].rotor_inertia));
      joints[i] = SimTK::MobilizedBody::Pin(parent, X_PF, body, X_BM);

      const JointParams& j = params.joints[i];
      friction[i] = SimTK::Force::MobilityLinearDamper(forces, joints[i], SimTK::MobilizerUIndex(0),
                                                       j.viscous_friction);
      stops[i] = SimTK::Force::MobilityLinearStop(forces, joints[i], SimTK::MobilizerQIndex(0),
                                                  j.limit_stiffness, j.limit_dissipation, j.q_min,
                                                  j.q_max);
      parent = joints[i];
      X_parent_dh = SimTK::Transform();  // the body frame is DH frame i
    }
  }

  void realize_topology() {
    system.realizeTopology();
    initial_state = system.getDefaultState();
    // Bodies added through the seams (e.g. free obstacles) add mobilities
    // after the arm's: the arm joints keep u indices 0..3, and every
    // mobility-sized vector grows to the system's nu.
    const int nu = initial_state.getNU();
    tau_vec = SimTK::Vector(nu, 0.0);
    for (int i = 0; i < kArmDof; ++i) tau_vec[i] = tau[i];
    scratch_udot = SimTK::Vector(nu, 0.0);
    scratch_residual = SimTK::Vector(nu, 0.0);
    zero_mobility = SimTK::Vector(nu, 0.0);
    scratch_m = SimTK::Matrix(nu, nu, 0.0);
    set_qu(initial_state, params.q0, ArmModel::Vec{});
    system.realize(initial_state, SimTK::Stage::Position);
    scratch = initial_state;
  }

  // (Re)starts integration from s, with the current torque applied.
  void start(SimTK::State& s) {
    motor.setAllMobilityForces(s, tau_vec);
    integrator = std::make_unique<PlantIntegrator>(system);
    integrator->setAllowInterpolation(false);  // getState() is a real step end
    fixed_step = options.max_step;
    integrator->setFixedStepSize(fixed_step);
    integrator->initialize(s);
    torque_dirty = false;
  }

  void set_qu(SimTK::State& s, const ArmModel::Vec& q, const ArmModel::Vec& qd) const {
    for (int i = 0; i < kArmDof; ++i) {
      joints[i].setOneQ(s, 0, q[i]);
      joints[i].setOneU(s, 0, qd[i]);
    }
  }

  const SimTK::State& state() const { return integrator->getState(); }

  ArmModel::Vec read_q(const SimTK::State& s) const {
    ArmModel::Vec q;
    for (int i = 0; i < kArmDof; ++i) q[i] = joints[i].getOneQ(s, 0);
    return q;
  }
  ArmModel::Vec read_u(const SimTK::State& s) const {
    ArmModel::Vec u;
    for (int i = 0; i < kArmDof; ++i) u[i] = joints[i].getOneU(s, 0);
    return u;
  }

  // Residual M qdd + C qd − f_gravity at (q, qd) on the scratch state: only
  // gravity is passed as applied force, so friction, end stops and the motor
  // never enter.
  ArmModel::Vec rigid_body_torque(const ArmModel::Vec& q, const ArmModel::Vec& qd,
                                  const ArmModel::Vec& qdd) const {
    set_qu(scratch, q, qd);
    for (int i = 0; i < kArmDof; ++i) scratch_udot[i] = qdd[i];
    system.realize(scratch, SimTK::Stage::Velocity);
    matter.calcResidualForceIgnoringConstraints(scratch, zero_mobility,
                                                gravity.getBodyForces(scratch), scratch_udot,
                                                scratch_residual);
    ArmModel::Vec tau_out;
    for (int i = 0; i < kArmDof; ++i) tau_out[i] = scratch_residual[i];
    return tau_out;
  }
};

ArmModel::ArmModel(const ArmParams& params, const ArmSimOptions& options)
    : impl_(std::make_unique<Impl>(params, options)) {}
ArmModel::~ArmModel() = default;
ArmModel::ArmModel(ArmModel&&) noexcept = default;
ArmModel& ArmModel::operator=(ArmModel&&) noexcept = default;

const ArmParams& ArmModel::params() const { return impl_->params; }
const ArmSimOptions& ArmModel::options() const { return impl_->options; }

void ArmModel::reset(const Vec& q0, const Vec& qd0) {
  require_finite("reset q0", q0);
  require_finite("reset qd0", qd0);
  for (int i = 0; i < kArmDof; ++i) {
    const JointParams& j = impl_->params.joints[i];
    if (q0[i] < j.q_min || q0[i] > j.q_max) {
      std::ostringstream os;
      os << "ArmModel: reset q0[" << i << "] (" << ArmParams::kJointNames[i] << ") must be within ["
         << j.q_min << ", " << j.q_max << "] rad, got " << q0[i];
      throw std::invalid_argument(os.str());
    }
  }
  impl_->tau = Vec{};
  impl_->tau_vec = 0.0;
  SimTK::State s = impl_->initial_state;
  s.setTime(0.0);
  impl_->set_qu(s, q0, qd0);
  impl_->start(s);
}

void ArmModel::set_torque(const Vec& tau) {
  require_finite("set_torque tau", tau);
  Impl& m = *impl_;
  if (tau == m.tau) return;  // keeps a constant command free of reinitialization
  m.tau = tau;
  for (int i = 0; i < kArmDof; ++i) m.tau_vec[i] = tau[i];
  // The torque is a discrete state variable: write it into the integrator's
  // advanced state now (so acceleration() sees it) and tell the integrator
  // before the next step that its state changed discontinuously.
  m.motor.setAllMobilityForces(m.integrator->updAdvancedState(), m.tau_vec);
  m.torque_dirty = true;
}

const ArmModel::Vec& ArmModel::torque() const { return impl_->tau; }

void ArmModel::step(double dt) {
  if (!(dt > 0) || !std::isfinite(dt)) {
    std::ostringstream os;
    os << "ArmModel: step dt must be finite and > 0 s, got " << dt;
    throw std::invalid_argument(os.str());
  }
  Impl& m = *impl_;
  // Equal substeps no longer than max_step; the tolerance keeps dt = k *
  // max_step (up to rounding) at k substeps instead of k + 1.
  const int n = std::max(1, static_cast<int>(std::ceil(dt / m.options.max_step - 1e-9)));
  const double h = dt / n;
  if (h != m.fixed_step) {
    m.fixed_step = h;
    m.integrator->setFixedStepSize(h);
  }
  if (m.torque_dirty) {
    m.integrator->reinitialize(SimTK::Stage::Dynamics, false);
    m.torque_dirty = false;
  }
  const double t0 = m.integrator->getTime();
  for (int k = 1; k <= n; ++k) {
    const double t_next = (k == n) ? t0 + dt : t0 + k * h;
    // After reinitialize() the first call only reports the start of the new
    // continuous interval and does not advance; anything else is a bug.
    for (int attempt = 0;; ++attempt) {
      const auto status = m.integrator->stepTo(t_next);
      if (status == SimTK::Integrator::ReachedReportTime) break;
      if (status != SimTK::Integrator::StartOfContinuousInterval || attempt > 0) {
        throw std::runtime_error(std::string("ArmModel: integrator stopped early: ") +
                                 SimTK::Integrator::getSuccessfulStepStatusString(status).c_str());
      }
    }
  }
}

double ArmModel::time() const { return impl_->state().getTime(); }

ArmModel::Vec ArmModel::position() const { return impl_->read_q(impl_->state()); }

ArmModel::Vec ArmModel::velocity() const { return impl_->read_u(impl_->state()); }

ArmModel::Vec ArmModel::acceleration() const {
  const SimTK::State& s = impl_->integrator->getAdvancedState();
  impl_->system.realize(s, SimTK::Stage::Acceleration);
  Vec qdd;
  for (int i = 0; i < kArmDof; ++i) qdd[i] = impl_->joints[i].getOneUDot(s, 0);
  return qdd;
}

ArmModel::Vec ArmModel::joint_torque() const {
  const Vec qd = velocity();
  Vec tau_j;
  for (int i = 0; i < kArmDof; ++i) {
    tau_j[i] = impl_->tau[i] - impl_->params.joints[i].viscous_friction * qd[i];
  }
  return tau_j;
}

double ArmModel::kinetic_energy() const {
  const SimTK::State& s = impl_->state();
  impl_->system.realize(s, SimTK::Stage::Velocity);
  return impl_->matter.calcKineticEnergy(s);
}

double ArmModel::potential_energy() const {
  const SimTK::State& s = impl_->state();
  impl_->system.realize(s, SimTK::Stage::Dynamics);
  return impl_->system.calcPotentialEnergy(s);
}

ArmModel::Vec ArmModel::gravity_torque(const Vec& q) const {
  return impl_->rigid_body_torque(q, Vec{}, Vec{});
}

ArmModel::Vec ArmModel::inverse_dynamics(const Vec& q, const Vec& qd, const Vec& qdd) const {
  return impl_->rigid_body_torque(q, qd, qdd);
}

std::array<double, kArmDof * kArmDof> ArmModel::mass_matrix(const Vec& q) const {
  Impl& m = *impl_;
  m.set_qu(m.scratch, q, Vec{});
  m.system.realize(m.scratch, SimTK::Stage::Position);
  m.matter.calcM(m.scratch, m.scratch_m);
  std::array<double, kArmDof * kArmDof> out;
  for (int r = 0; r < kArmDof; ++r) {
    for (int c = 0; c < kArmDof; ++c) out[kArmDof * r + c] = m.scratch_m(r, c);
  }
  return out;
}

const SimTK::MultibodySystem& ArmModel::system() const { return impl_->system; }
SimTK::MultibodySystem& ArmModel::upd_system() { return impl_->system; }
const SimTK::SimbodyMatterSubsystem& ArmModel::matter() const { return impl_->matter; }
SimTK::SimbodyMatterSubsystem& ArmModel::upd_matter() { return impl_->matter; }
const SimTK::GeneralForceSubsystem& ArmModel::forces() const { return impl_->forces; }
SimTK::GeneralForceSubsystem& ArmModel::upd_forces() { return impl_->forces; }

const SimTK::MobilizedBody& ArmModel::link(int i) const {
  if (i < 0 || i >= kArmDof) {
    throw std::out_of_range("ArmModel: link index must be in [0, 3], got " + std::to_string(i));
  }
  return impl_->joints[i];
}

const SimTK::State& ArmModel::state() const {
  impl_->system.realize(impl_->state(), SimTK::Stage::Velocity);
  return impl_->state();
}

void ArmModel::finalize_topology() {
  Impl& m = *impl_;
  const Vec q = position();
  const Vec qd = velocity();
  const double t = time();
  m.realize_topology();
  SimTK::State s = m.initial_state;
  s.setTime(t);
  m.set_qu(s, q, qd);
  m.start(s);
}

}  // namespace skinwbc::sim
