#include "components/humanoid/foot_wrench.h"

namespace skinwbc::humanoid {

Vector6 contact_wrench_from_ankle(const Eigen::Isometry3d& foot_pose, const Vector6& sensor,
                                  const FootProperties& foot, double g) {
  const Eigen::Matrix3d& R = foot_pose.linear();
  const Eigen::Vector3d a = foot_pose.translation();
  const Eigen::Vector3d p = foot_pose * foot.contact_point;
  const Eigen::Vector3d c = foot_pose * foot.com;
  const Eigen::Vector3d weight_up(0.0, 0.0, foot.mass * g);
  const Eigen::Vector3d f = R * sensor.head<3>();
  Vector6 w;
  w.head<3>() = f + weight_up;
  w.tail<3>() = R * sensor.tail<3>() + (a - p).cross(f) + (c - p).cross(weight_up);
  return w;
}

bool center_of_pressure(const Vector6* wrenches, const Eigen::Vector3d* points, int n,
                        Eigen::Vector2d& cop, double ground_z, double min_normal) {
  // Total force and moment about the origin of the plane's frame (0, 0, z0).
  Eigen::Vector3d F = Eigen::Vector3d::Zero(), N = Eigen::Vector3d::Zero();
  const Eigen::Vector3d o(0.0, 0.0, ground_z);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d f = wrenches[i].head<3>();
    F += f;
    N += wrenches[i].tail<3>() + (points[i] - o).cross(f);
  }
  if (!(F.z() >= min_normal)) return false;
  // Moment about (x, y, z0): N − (x, y, 0) × F; its x and y parts vanish at
  // x = −N_y / F_z, y = N_x / F_z.
  cop.x() = -N.y() / F.z();
  cop.y() = N.x() / F.z();
  return true;
}

}  // namespace skinwbc::humanoid
