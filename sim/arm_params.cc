#include "sim/arm_params.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include <SimTKcommon.h>

namespace skinwbc::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// One iDyn link as written in iCubArmNoTorsoDyn::allocate("left"):
// mass, COM in DH frame i, central inertia (matrix entries) in frame i, DH row.
struct IdynLink {
  const char* name;
  double m;
  double cx, cy, cz;
  double ixx, ixy, ixz, iyy, iyz, izz;
  DhParams dh;
};

// iCub v1 left arm, icub-main src/libraries/iDyn/src/iDyn.cpp,
// iCubArmNoTorsoDyn::allocate("left"). The DH rows agree with iKin's
// iCubArm("left") v1 and the iCub docs' DH table except joint 0's d, which is
// 0 in iDyn (whose base is placed on the shoulder by iDynBody) and 0.10774 in
// iKin (whose base is the torso end): we take iKin's 0.10774 and the torso
// chain below so the base sits on the chest. That offset runs along joint 0's
// axis, so it moves frame 0 to the same place either way and the iDyn COMs
// expressed in frame 0 (and beyond) carry over unchanged.
constexpr IdynLink kLeftArm[] = {
    {"shoulder_1", 0.13, -0.004e-3, 14.915e-3, -0.019e-3,  //
     54.421e-6, 0.009e-6, 0.0e-6, 9.331e-6, -0.017e-6, 54.862e-6,  //
     {0.0, 0.10774, -kPi / 2, kPi / 2}},
    {"shoulder_2", 0.178, 0.097e-3, -6.271e-3, 16.622e-3,  //
     137.2e-6, 0.466e-6, 0.365e-6, 82.927e-6, -20.524e-6, 99.274e-6,  //
     {0.0, 0.0, kPi / 2, -kPi / 2}},
    {"upper_arm", 0.894, -1.769e-3, 63.302e-3, -0.084e-3,  //
     748.531e-6, 63.340e-6, -0.903e-6, 338.109e-6, -4.031e-6, 741.022e-6,  //
     {0.015, 0.15228, -kPi / 2, 75.0 * kDeg}},
    {"elbow_1", 0.074, 13.718e-3, 3.712e-3, -1.046e-3,  //
     28.389e-6, -0.515e-6, -0.408e-6, 9.244e-6, -0.371e-6, 29.968e-6,  //
     {-0.015, 0.0, kPi / 2, 0.0}},
    // Links 4..6 hang off the frozen wrist (prosup, pitch, yaw at q = 0).
    {"forearm", 0.525, 0.264e-3, -71.327e-3, 4.672e-3,  //
     765.393e-6, 4.337e-6, 0.239e-6, 164.578e-6, 19.381e-6, 698.060e-6,  //
     {0.0, 0.1373, kPi / 2, -kPi / 2}},
    {"wrist_1", 0.0, 0, 0, 0, 0, 0, 0, 0, 0, 0,  //
     {0.0, 0.0, kPi / 2, kPi / 2}},
    {"hand", 0.214, 7.851e-3, -8.319e-3, 9.284e-3,  //
     157.143e-6, 12.780e-6, 4.823e-6, 247.995e-6, -18.188e-6, 380.535e-6,  //
     {0.0625, -0.016, 0.0, 0.0}},
};

// Torso part of iKin's iCubArm("left") v1 (root -> arm base), all joints at 0.
constexpr DhParams kTorso[] = {
    {0.032, 0.0, kPi / 2, 0.0},
    {0.0, -0.0055, kPi / 2, -kPi / 2},
    {0.0233647, -0.1433, -kPi / 2, 105.0 * kDeg},
};

SimTK::Transform dh_transform(const DhParams& dh, double q) {
  return SimTK::Transform(SimTK::Rotation(q + dh.offset, SimTK::ZAxis)) *
         SimTK::Transform(SimTK::Vec3(dh.a, 0, dh.d)) *
         SimTK::Transform(SimTK::Rotation(dh.alpha, SimTK::XAxis));
}

Pose to_pose(const SimTK::Transform& X) {
  Pose pose;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) pose.R[3 * r + c] = X.R().asMat33()(r, c);
    pose.p[r] = X.p()[r];
  }
  return pose;
}

LinkParams link_params(const IdynLink& l) {
  LinkParams p;
  p.name = l.name;
  p.mass = l.m;
  p.com = {l.cx, l.cy, l.cz};
  p.inertia = {l.ixx, l.iyy, l.izz, l.ixy, l.ixz, l.iyz};
  return p;
}

using Mat3 = std::array<std::array<double, 3>, 3>;

// Rigidly merges links 3..6 (elbow_1, forearm, wrist_1, hand) into one body
// expressed in DH frame 3: the wrist is not actuated in this model, so the
// hand is carried at the wrist's zero posture. (Plain arrays: GCC 12 reports
// a false -Warray-bounds inside SimTK's scalar Mat33 constructor.)
LinkParams lumped_forearm() {
  struct Part {
    double m;
    std::array<double, 3> c;  // COM in frame 3
    Mat3 I;                   // central inertia in frame-3 axes
  };
  std::array<Part, 4> parts{};
  SimTK::Transform X_3i;  // frame i in frame 3; identity for i = 3
  for (int i = 3; i < 7; ++i) {
    const IdynLink& l = kLeftArm[i];
    if (i > 3) X_3i = X_3i * dh_transform(l.dh, 0.0);
    const SimTK::Vec3 c = X_3i * SimTK::Vec3(l.cx, l.cy, l.cz);
    const SimTK::Mat33 R = X_3i.R().asMat33();
    const Mat3 Ic = {{{l.ixx, l.ixy, l.ixz}, {l.ixy, l.iyy, l.iyz}, {l.ixz, l.iyz, l.izz}}};
    Part& part = parts[i - 3];
    part.m = l.m;
    part.c = {c[0], c[1], c[2]};
    for (int r = 0; r < 3; ++r) {  // R Ic R^T
      for (int s = 0; s < 3; ++s) {
        double v = 0;
        for (int a = 0; a < 3; ++a) {
          for (int b = 0; b < 3; ++b) v += R(r, a) * Ic[a][b] * R(s, b);
        }
        part.I[r][s] = v;
      }
    }
  }
  double mass = 0;
  std::array<double, 3> com{0, 0, 0};
  for (const Part& part : parts) {
    mass += part.m;
    for (int k = 0; k < 3; ++k) com[k] += part.m * part.c[k];
  }
  for (double& v : com) v /= mass;
  // Parallel-axis shift of every part to the composite COM.
  Mat3 I{};
  for (const Part& part : parts) {
    const std::array<double, 3> d = {part.c[0] - com[0], part.c[1] - com[1], part.c[2] - com[2]};
    const double d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    for (int r = 0; r < 3; ++r) {
      for (int s = 0; s < 3; ++s) {
        I[r][s] += part.I[r][s] + part.m * ((r == s ? d2 : 0.0) - d[r] * d[s]);
      }
    }
  }
  LinkParams p;
  p.name = "forearm_hand";
  p.mass = mass;
  p.com = com;
  p.inertia = {I[0][0], I[1][1], I[2][2], I[0][1], I[0][2], I[1][2]};
  return p;
}

[[noreturn]] void bad(const std::string& field, const std::string& expected, double got) {
  std::ostringstream os;
  os.precision(17);
  os << "ArmParams: " << field << " must be " << expected << ", got " << got;
  throw std::invalid_argument(os.str());
}

void check_finite(const std::string& field, double v) {
  if (!std::isfinite(v)) bad(field, "finite", v);
}

std::string idx(const char* array, int i, const char* member) {
  return std::string(array) + "[" + std::to_string(i) + "]." + member;
}

void validate_pose(const std::string& field, const Pose& pose) {
  for (int k = 0; k < 9; ++k) check_finite(field + ".R[" + std::to_string(k) + "]", pose.R[k]);
  for (int k = 0; k < 3; ++k) check_finite(field + ".p[" + std::to_string(k) + "]", pose.p[k]);
  // R R^T = I within rounding of hand-typed or computed matrices.
  double worst = 0;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      double dot = 0;
      for (int k = 0; k < 3; ++k) dot += pose.R[3 * r + k] * pose.R[3 * c + k];
      worst = std::max(worst, std::abs(dot - (r == c ? 1.0 : 0.0)));
    }
  }
  if (worst > 1e-9) bad(field + ".R", "orthonormal (max |R R^T - I| <= 1e-9)", worst);
  const auto& R = pose.R;
  const double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
                     R[2] * (R[3] * R[7] - R[4] * R[6]);
  if (det < 0) bad(field + ".R", "a proper rotation (det = +1)", det);
}

}  // namespace

ArmParams icub_left_arm() {
  ArmParams p;

  SimTK::Transform X_root_base(SimTK::Rotation(SimTK::Mat33(0, -1, 0,  //
                                                            0, 0, -1,  //
                                                            1, 0, 0),
                                               true));  // iKin H0 of iCubArm v1
  for (const DhParams& dh : kTorso) X_root_base = X_root_base * dh_transform(dh, 0.0);
  p.base = to_pose(X_root_base);

  for (int i = 0; i < kArmDof; ++i) p.dh[i] = kLeftArm[i].dh;
  for (int i = 0; i < 3; ++i) p.links[i] = link_params(kLeftArm[i]);
  p.links[3] = lumped_forearm();

  SimTK::Transform X_3_hand;
  for (int i = 4; i < 7; ++i) X_3_hand = X_3_hand * dh_transform(kLeftArm[i].dh, 0.0);
  p.hand_in_forearm = to_pose(X_3_hand);

  // Limits: iKin iCubArm("left") v1 = iCub wiki DH table = icub-models URDF.
  // tau_max: icub-models URDF <limit effort>. Friction: URDF <dynamics
  // damping="1">, the only public iCub figure found (a uniform default of the
  // model generator, not an identified value). See docs/ICUB_ARM.md.
  constexpr double kStopPenetration = 0.02;  // rad pushed past a limit at tau_max
  constexpr double kStopDissipation = 1.0;   // s/rad: ~critically damps a 1 rad/s hit
  // ASSUMPTION (no public iCub figure found): a ~1e-6 kg m^2 rotor plus wave
  // generator behind a 100:1 harmonic drive reflects 1e-2..5e-2 kg m^2; take
  // the low end for every joint.
  constexpr double kRotorInertia = 0.01;
  const double q_min[kArmDof] = {-95.5 * kDeg, 0.0 * kDeg, -37.0 * kDeg, 5.5 * kDeg};
  const double q_max[kArmDof] = {5.0 * kDeg, 160.8 * kDeg, 100.0 * kDeg, 106.0 * kDeg};
  const double tau_max[kArmDof] = {84.0, 84.0, 34.0, 20.0};
  for (int i = 0; i < kArmDof; ++i) {
    JointParams& j = p.joints[i];
    j.q_min = q_min[i];
    j.q_max = q_max[i];
    j.tau_max = tau_max[i];
    j.viscous_friction = 1.0;
    j.rotor_inertia = kRotorInertia;
    j.limit_stiffness = tau_max[i] / kStopPenetration;
    j.limit_dissipation = kStopDissipation;
  }

  p.gravity = {0.0, 0.0, -9.81};
  // iCub's usual "home" arm posture (arm forward-down, elbow bent), well
  // inside every limit.
  p.q0 = {-30.0 * kDeg, 30.0 * kDeg, 0.0 * kDeg, 45.0 * kDeg};
  return p;
}

void validate(const ArmParams& params) {
  validate_pose("base", params.base);
  validate_pose("hand_in_forearm", params.hand_in_forearm);
  for (int i = 0; i < kArmDof; ++i) {
    const DhParams& dh = params.dh[i];
    check_finite(idx("dh", i, "a"), dh.a);
    check_finite(idx("dh", i, "d"), dh.d);
    check_finite(idx("dh", i, "alpha"), dh.alpha);
    check_finite(idx("dh", i, "offset"), dh.offset);

    const LinkParams& l = params.links[i];
    check_finite(idx("links", i, "mass"), l.mass);
    if (!(l.mass > 0)) bad(idx("links", i, "mass"), "> 0 kg", l.mass);
    for (int k = 0; k < 3; ++k) {
      check_finite(idx("links", i, "com[") + std::to_string(k) + "]", l.com[k]);
    }
    const Inertia& I = l.inertia;
    const double entries[6] = {I.xx, I.yy, I.zz, I.xy, I.xz, I.yz};
    const char* names[6] = {"xx", "yy", "zz", "xy", "xz", "yz"};
    for (int k = 0; k < 6; ++k) {
      check_finite(idx("links", i, "inertia.") + names[k], entries[k]);
    }
    // Symmetric positive definite, by Sylvester's criterion on the leading
    // principal minors.
    const double m1 = I.xx;
    const double m2 = I.xx * I.yy - I.xy * I.xy;
    const double m3 = I.xx * (I.yy * I.zz - I.yz * I.yz) - I.xy * (I.xy * I.zz - I.yz * I.xz) +
                      I.xz * (I.xy * I.yz - I.yy * I.xz);
    const std::string inertia = idx("links", i, "inertia");
    if (!(m1 > 0)) bad(inertia, "positive definite (leading minor 1 > 0)", m1);
    if (!(m2 > 0)) bad(inertia, "positive definite (leading minor 2 > 0)", m2);
    if (!(m3 > 0)) bad(inertia, "positive definite (det > 0)", m3);
    // A physical body also satisfies the triangle inequality in any frame
    // (Ixx + Iyy - Izz = 2 int z^2 dm >= 0); Simbody rejects inertias that
    // don't, so say it here with the field name.
    const double tol = 1e-12 * (I.xx + I.yy + I.zz);
    if (I.xx + I.yy < I.zz - tol) bad(inertia, "physical (xx + yy >= zz)", I.xx + I.yy - I.zz);
    if (I.yy + I.zz < I.xx - tol) bad(inertia, "physical (yy + zz >= xx)", I.yy + I.zz - I.xx);
    if (I.xx + I.zz < I.yy - tol) bad(inertia, "physical (xx + zz >= yy)", I.xx + I.zz - I.yy);

    const JointParams& j = params.joints[i];
    check_finite(idx("joints", i, "q_min"), j.q_min);
    check_finite(idx("joints", i, "q_max"), j.q_max);
    if (!(j.q_max > j.q_min)) {
      bad(idx("joints", i, "q_max"), "> q_min (" + std::to_string(j.q_min) + " rad)", j.q_max);
    }
    if (!(j.tau_max > 0) || !std::isfinite(j.tau_max)) {
      bad(idx("joints", i, "tau_max"), "finite and > 0 N m", j.tau_max);
    }
    if (!(j.viscous_friction >= 0) || !std::isfinite(j.viscous_friction)) {
      bad(idx("joints", i, "viscous_friction"), "finite and >= 0 N m s/rad", j.viscous_friction);
    }
    if (!(j.rotor_inertia >= 0) || !std::isfinite(j.rotor_inertia)) {
      bad(idx("joints", i, "rotor_inertia"), "finite and >= 0 kg m^2", j.rotor_inertia);
    }
    if (!(j.limit_stiffness > 0) || !std::isfinite(j.limit_stiffness)) {
      bad(idx("joints", i, "limit_stiffness"), "finite and > 0 N m/rad", j.limit_stiffness);
    }
    if (!(j.limit_dissipation >= 0) || !std::isfinite(j.limit_dissipation)) {
      bad(idx("joints", i, "limit_dissipation"), "finite and >= 0 s/rad", j.limit_dissipation);
    }
    check_finite("q0[" + std::to_string(i) + "]", params.q0[i]);
    if (params.q0[i] < j.q_min || params.q0[i] > j.q_max) {
      bad("q0[" + std::to_string(i) + "] (" + ArmParams::kJointNames[i] + ")",
          "within [" + std::to_string(j.q_min) + ", " + std::to_string(j.q_max) + "] rad",
          params.q0[i]);
    }
  }
  for (int k = 0; k < 3; ++k) check_finite("gravity[" + std::to_string(k) + "]", params.gravity[k]);
}

void scale_link_masses(ArmParams& arm, double s) {
  for (auto& link : arm.links) {
    link.mass *= s;
    link.inertia.xx *= s;
    link.inertia.yy *= s;
    link.inertia.zz *= s;
    link.inertia.xy *= s;
    link.inertia.xz *= s;
    link.inertia.yz *= s;
  }
}

}  // namespace skinwbc::sim
