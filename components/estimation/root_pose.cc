#include "components/estimation/root_pose.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace skinwbc::estimation {
namespace {

// Relative threshold on the second principal spread (and on H's second
// singular value): below it the points are collinear to working precision.
constexpr double kCollinearRtol = 1e-9;

void check_spread(const Eigen::Ref<const Eigen::Matrix3Xd>& P, const Eigen::Vector3d& centroid,
                  const char* field) {
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (Eigen::Index i = 0; i < P.cols(); ++i) {
    const Eigen::Vector3d q = P.col(i) - centroid;
    scatter.noalias() += q * q.transpose();
  }
  // Principal spreads, ascending: sqrt of the scatter's eigenvalues.
  const Eigen::Vector3d ev =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter, Eigen::EigenvaluesOnly).eigenvalues();
  const double s1 = std::sqrt(std::max(ev(2), 0.0)), s2 = std::sqrt(std::max(ev(1), 0.0));
  if (!(s1 > 0.0) || !(s2 > kCollinearRtol * s1)) {
    std::ostringstream os;
    os << "estimate_root_pose: " << field
       << ": expected at least 3 non-collinear contact points, got principal spreads " << s1 << " m and " << s2
       << " m (the points are collinear or coincident)";
    throw std::invalid_argument(os.str());
  }
}

}  // namespace

void estimate_root_pose(const Eigen::Ref<const Eigen::Matrix3Xd>& world,
                        const Eigen::Ref<const Eigen::Matrix3Xd>& in_root, RootPose& out) {
  const Eigen::Index n = world.cols();
  if (in_root.cols() != n) {
    std::ostringstream os;
    os << "estimate_root_pose: in_root: expected as many points as world (" << n << "), got " << in_root.cols();
    throw std::invalid_argument(os.str());
  }
  if (n < 3) {
    std::ostringstream os;
    os << "estimate_root_pose: world/in_root: expected at least 3 contact points, got " << n;
    throw std::invalid_argument(os.str());
  }
  if (!world.allFinite()) throw std::invalid_argument("estimate_root_pose: world: expected finite values, got NaN/Inf");
  if (!in_root.allFinite()) {
    throw std::invalid_argument("estimate_root_pose: in_root: expected finite values, got NaN/Inf");
  }

  // Centroids (Yamane eq. (10)'s p̄ʳ and p̂̄).
  const Eigen::Vector3d c_root = in_root.rowwise().mean();
  const Eigen::Vector3d c_world = world.rowwise().mean();
  check_spread(in_root, c_root, "in_root");
  check_spread(world, c_world, "world");

  // Cross-covariance H = Σ p_i′ʳ p̂_i′ᵀ (Arun et al.).
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (Eigen::Index i = 0; i < n; ++i) {
    H.noalias() += (in_root.col(i) - c_root) * (world.col(i) - c_world).transpose();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d& sv = svd.singularValues();
  if (!(sv(1) > kCollinearRtol * sv(0))) {
    std::ostringstream os;
    os << "estimate_root_pose: world/in_root: the cross-covariance has rank < 2 (singular values " << sv.transpose()
       << "): the two point sets do not determine a rotation";
    throw std::invalid_argument(os.str());
  }
  const Eigen::Matrix3d& U = svd.matrixU();
  const Eigen::Matrix3d& V = svd.matrixV();
  // Rotation that best maps the root-frame set onto the world set (the
  // least-squares form of eqs. (11)–(12)); flip the weakest direction if
  // V Uᵀ is a reflection.
  const double d = (V * U.transpose()).determinant();
  Eigen::Vector3d flip(1.0, 1.0, d < 0 ? -1.0 : 1.0);
  out.R.noalias() = V * flip.asDiagonal() * U.transpose();
  out.reflection_corrected = d < 0;
  out.r = c_world - out.R * c_root;  // Yamane eq. (13)

  double sq = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) sq += (out.R * in_root.col(i) + out.r - world.col(i)).squaredNorm();
  out.rms_residual = std::sqrt(sq / static_cast<double>(n));
  if (!out.R.allFinite() || !out.r.allFinite() || !std::isfinite(out.rms_residual)) {
    throw std::runtime_error("estimate_root_pose: non-finite result");
  }
}

RootPose estimate_root_pose(const Eigen::Ref<const Eigen::Matrix3Xd>& world,
                            const Eigen::Ref<const Eigen::Matrix3Xd>& in_root) {
  RootPose pose;
  estimate_root_pose(world, in_root, pose);
  return pose;
}

}  // namespace skinwbc::estimation
