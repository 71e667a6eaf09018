#pragma once
/// @file
/// From an ankle 6-axis F/T sample to Yamane's contact wrench f_c of that
/// foot, and centres of pressure. Plain C++ (Eigen), no DDS.
///
/// The ankle sensor (sim/humanoid/humanoid_model.h) reads the wrench the
/// foot exerts on the talus, [f_s; n_s], about the ankle (the foot frame's
/// origin a) in the foot frame. The foot, between the sensor and the
/// ground, is taken as static (its acceleration neglected), so the ground's
/// wrench on it balances the sensor's and the foot's weight:
///
///   F_g = R f_s + m_f g ẑ
///   N_g(p) = R n_s + (a − p) × R f_s + (c_f − p) × m_f g ẑ
///
/// about a point p (world), with R the foot's orientation, c_f the foot's
/// centre of mass in the world. Yamane's f_c for the foot is [F_g; N_g(p_c)]
/// with p_c the contact point (sole centre), the point J_c refers to.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace skinwbc::humanoid {

using Vector6 = Eigen::Matrix<double, 6, 1>;

/// A foot's mass properties and contact point, in the foot frame.
struct FootProperties {
  double mass = 0.0;                                        ///< kg
  Eigen::Vector3d com = Eigen::Vector3d::Zero();            ///< m
  Eigen::Vector3d contact_point = Eigen::Vector3d::Zero();  ///< sole centre, m
};

/// The ground's wrench on the foot, [force; moment about the contact
/// point], world, from the ankle sensor's [f_s; n_s] (foot frame) and the
/// foot's pose (foot frame → world). g > 0, along −z.
Vector6 contact_wrench_from_ankle(const Eigen::Isometry3d& foot_pose, const Vector6& sensor,
                                  const FootProperties& foot, double g);

/// Centre of pressure on the ground plane z = `ground_z` of wrenches
/// [F; N about p_i] at points p_i (world): the point on the plane about
/// which the total moment has no horizontal part. Returns false (and leaves
/// `cop` alone) when the total normal force is below `min_normal` N.
bool center_of_pressure(const Vector6* wrenches, const Eigen::Vector3d* points, int n,
                        Eigen::Vector2d& cop, double ground_z = 0.0, double min_normal = 1.0);

}  // namespace skinwbc::humanoid
