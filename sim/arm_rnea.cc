#include "sim/arm_rnea.h"

#include <Eigen/Geometry>  // cross()

#include <cmath>

namespace skinwbc::sim {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

Matrix3d rot_x(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Matrix3d R;
  R << 1, 0, 0,  //
      0, c, -s,  //
      0, s, c;
  return R;
}

Matrix3d rot_z(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Matrix3d R;
  R << c, -s, 0,  //
      s, c, 0,    //
      0, 0, 1;
  return R;
}

Matrix3d inertia_matrix(const Inertia& I) {
  Matrix3d m;
  m << I.xx, I.xy, I.xz,  //
      I.xy, I.yy, I.yz,   //
      I.xz, I.yz, I.zz;
  return m;
}

}  // namespace

ArmRnea::ArmRnea(const ArmParams& params) {
  validate(params);
  gravity_ = Vector3d(params.gravity[0], params.gravity[1], params.gravity[2]);
  for (int i = 0; i < kArmDof; ++i) {
    const DhParams& dh = params.dh[i];
    Link& L = links_[i];
    // Joint i turns about z of DH frame i−1, Rz(q + offset): the offset goes
    // into the fixed part, as in ArmModel (X_PF = X_parent_dh · Rz(offset)).
    if (i == 0) {
      const Pose& b = params.base;
      Matrix3d R_base;
      R_base << b.R[0], b.R[1], b.R[2], b.R[3], b.R[4], b.R[5], b.R[6], b.R[7], b.R[8];
      L.R_fixed = R_base * rot_z(dh.offset);
      L.p = Vector3d(b.p[0], b.p[1], b.p[2]);
    } else {
      // M_{i−1} → DH frame i−1 is the previous row's tail Tz(d) Tx(a) Rx(α).
      const DhParams& prev = params.dh[i - 1];
      L.R_fixed = rot_x(prev.alpha) * rot_z(dh.offset);
      L.p = Vector3d(prev.a, 0.0, prev.d);
    }
    // Link i's mass properties are given in DH frame i = M_i · Tz(d) Tx(a) Rx(α).
    const Matrix3d R_MB = rot_x(dh.alpha);
    const Vector3d p_MB(dh.a, 0.0, dh.d);
    const LinkParams& lp = params.links[i];
    L.mass = lp.mass;
    L.com = R_MB * Vector3d(lp.com[0], lp.com[1], lp.com[2]) + p_MB;
    // The rotor: a massless disk about z_M, so its inertia adds to the
    // central inertia about any point (arm_model.cc, mass_properties()).
    const double j = params.joints[i].rotor_inertia;
    L.inertia = R_MB * inertia_matrix(lp.inertia) * R_MB.transpose() +
                Vector3d(j / 2, j / 2, j).asDiagonal().toDenseMatrix();
  }
}

void ArmRnea::compute(const double* q, const double* qd, const double* qdd, double* tau) const {
  // Recursive Newton–Euler (Featherstone & Orin), every vector of link i in
  // its frame M_i. Gravity enters as an upward acceleration of the ground,
  // so the forward pass yields the inertial-plus-gravity wrench directly.
  std::array<Matrix3d, kArmDof> R;  // M_i → parent rotation, R_fixed Rz(q_i)
  std::array<Vector3d, kArmDof> f;  // force link i−1 exerts on link i, N
  std::array<Vector3d, kArmDof> n;  // moment about M_i's origin, N m
  Vector3d w = Vector3d::Zero();    // angular velocity of the parent
  Vector3d wd = Vector3d::Zero();   // angular acceleration of the parent
  Vector3d a = -gravity_;           // linear acceleration of the parent's origin
  const Vector3d z = Vector3d::UnitZ();
  for (int i = 0; i < kArmDof; ++i) {
    const Link& L = links_[i];
    const double c = std::cos(q[i]), s = std::sin(q[i]);
    Matrix3d Rz;
    Rz << c, -s, 0, s, c, 0, 0, 0, 1;
    R[i].noalias() = L.R_fixed * Rz;
    const Matrix3d E = R[i].transpose();  // parent → M_i
    // Origin of M_i is fixed in the parent: a_i = E (a_p + ẇ_p × p + w_p × (w_p × p)).
    const Vector3d a_i = E * (a + wd.cross(L.p) + w.cross(w.cross(L.p)));
    const Vector3d w_in = E * w;
    const Vector3d w_i = w_in + z * qd[i];
    const Vector3d wd_i = E * wd + z * qdd[i] + w_in.cross(z * qd[i]);
    const Vector3d a_c = a_i + wd_i.cross(L.com) + w_i.cross(w_i.cross(L.com));
    const Vector3d F = L.mass * a_c;                                   // Newton
    const Vector3d N = L.inertia * wd_i + w_i.cross(L.inertia * w_i);  // Euler, about the COM
    f[i] = F;
    n[i] = N + L.com.cross(F);
    w = w_i;
    wd = wd_i;
    a = a_i;
  }
  // Backward pass: each link also carries what its child needs.
  for (int i = kArmDof - 1; i >= 0; --i) {
    if (i + 1 < kArmDof) {
      const Vector3d f_child = R[i + 1] * f[i + 1];
      f[i] += f_child;
      n[i] += R[i + 1] * n[i + 1] + links_[i + 1].p.cross(f_child);
    }
    tau[i] = n[i].z();  // projection on the joint axis z_M
  }
}

void ArmRnea::compute(const Vector& q, const Vector& qd, const Vector& qdd, Vector& tau) const {
  compute(q.data(), qd.data(), qdd.data(), tau.data());
}

void ArmRnea::gravity_torque(const Vector& q, Vector& tau) const {
  const Vector zero = Vector::Zero();
  compute(q.data(), zero.data(), zero.data(), tau.data());
}

}  // namespace skinwbc::sim
