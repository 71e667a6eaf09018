#pragma once
/// @file
/// Root (floating-base) position and orientation from the contact points,
/// Yamane et al. sec. IV-A, eqs. (10)–(13).
///
/// @verbatim
///                         ┌─────────────────────────┐
///   p̂_i  (3 × n, world) ─▶│   estimate_root_pose    │──▶ R (3 × 3), r (3)
///   p_iʳ (3 × n, root)  ─▶│  min Σ |R p_iʳ + r − p̂_i|² │──▶ RMS residual, m
///                         └─────────────────────────┘
/// @endverbatim
///
/// p̂_i: the i-th contact point from the reference motion's forward
/// kinematics (world frame); p_iʳ: the same point from the measured joint
/// angles, in the root link's frame; p_i = R p_iʳ + r. Yamane uses the four
/// corners of each foot (n = 8, coplanar when both feet are flat).
///
/// Yamane's eqs. (10)–(13) match the centroids and the principal axes:
///   p̄ʳ = Σ p_iʳ / n,  p̂̄ = Σ p̂_i / n,  p_i′ʳ = p_iʳ − p̄ʳ,  p̂_i′ = p̂_i − p̂̄
///   p̂̄ = R p̄ʳ + r                                    (10)
///   ŝ_k = R s_kʳ   (k = 1, 2, 3; PCA axes of each set)  (11)
///   R = (ŝ_1 ŝ_2 ŝ_3)(s_1ʳ s_2ʳ s_3ʳ)ᵀ                (12)
///   r = p̂̄ − R p̄ʳ                                     (13)
/// Eq. (12) as written is fragile: each principal axis is defined only up to
/// sign (2³ combinations, half of them reflections), the axes of two noisy
/// sets must be matched by sign and order, and when two principal values are
/// (nearly) equal — e.g. a square support polygon — the axes themselves are
/// arbitrary within their plane, so R jumps. The paper says it uses "an
/// algorithm equivalent to Arun et al."; that is what this implements:
///   H = Σ p_i′ʳ p̂_i′ᵀ = U Σ Vᵀ      (SVD of the 3 × 3 cross-covariance)
///   R = V diag(1, 1, det(V Uᵀ)) Uᵀ   (Arun 1987, with Umeyama's 1991 fix)
///   r = p̂̄ − R p̄ʳ                    (eq. 13)
/// which is the exact least-squares minimiser over rotations. The SVD of the
/// cross-covariance couples the two sets, so there is no per-axis sign to
/// choose; R = V Uᵀ is unique whenever rank H ≥ 2, even with repeated
/// singular values. When the points are coplanar (flat feet) H has rank 2
/// and the third singular vectors' signs are arbitrary, so V Uᵀ may be a
/// reflection (det = −1); flipping the sign of the last singular direction
/// gives the proper rotation, which then fits exactly. For noise-free data
/// with distinct principal values and the signs matched, eqs. (11)–(12) and
/// this give the same R.
///
/// Needs n ≥ 3 points that are not collinear (in both sets) and a
/// cross-covariance of rank ≥ 2; otherwise, or on a size mismatch or a
/// non-finite value, std::invalid_argument with the field and expected vs
/// got. Allocation-free for any n (fixed-size 3 × 3 work, JacobiSVD on a
/// Matrix3d); ContactPoints offers stack storage for up to 16 points.

#include <Eigen/Core>

namespace skinwbc::estimation {

constexpr int kMaxContactPoints = 16;

/// 3 × n stack storage, n ≤ kMaxContactPoints (binds to the Refs below without a copy).
using ContactPoints = Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::ColMajor, 3, kMaxContactPoints>;

struct RootPose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  ///< root orientation in the world
  Eigen::Vector3d r = Eigen::Vector3d::Zero();      ///< root position in the world, m
  double rms_residual = 0.0;  ///< sqrt(Σ |R p_iʳ + r − p̂_i|² / n), m
  /// V Uᵀ was a reflection and the last singular direction was flipped
  /// (always possible for coplanar points; for non-coplanar points it means
  /// the data are closer to a mirror image than to a rotation).
  bool reflection_corrected = false;
};

/// Arun's method as above. `world` = p̂_i, `in_root` = p_iʳ, both 3 × n,
/// column i the same contact point. No allocation.
void estimate_root_pose(const Eigen::Ref<const Eigen::Matrix3Xd>& world,
                        const Eigen::Ref<const Eigen::Matrix3Xd>& in_root, RootPose& out);

/// Convenience overload returning the pose.
RootPose estimate_root_pose(const Eigen::Ref<const Eigen::Matrix3Xd>& world,
                            const Eigen::Ref<const Eigen::Matrix3Xd>& in_root);

}  // namespace skinwbc::estimation
