// Unit tests of the root pose estimation from contact points
// (components/estimation/root_pose.h, Yamane eqs. (10)-(13), Arun's SVD).

#include "components/estimation/root_pose.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>

#include "tests/support/alloc_counter.h"
#include "tests/support/malloc_counter.h"

#ifdef SKINWBC_ROOT_POSE_WITH_HUMANOID
#include "sim/humanoid/humanoid_dynamics.h"
#endif


namespace skinwbc::estimation {
namespace {

using Eigen::Matrix3d;
using Eigen::Matrix3Xd;
using Eigen::Vector3d;

// Four corners of each of two flat feet, 0.26 m x 0.125 m, centres 0.2 m
// apart (the paper's choice of contact points), in the world frame.
Matrix3Xd two_feet() {
  Matrix3Xd P(3, 8);
  const double hx = 0.13, hy = 0.0625;
  int k = 0;
  for (double yc : {0.1, -0.1}) {
    for (double sx : {1.0, -1.0}) {
      for (double sy : {1.0, -1.0}) P.col(k++) = Vector3d(0.03 + sx * hx, yc + sy * hy, 0.0);
    }
  }
  return P;
}

Matrix3d random_rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized().toRotationMatrix();
}

Vector3d random_position(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  return Vector3d(u(rng), u(rng), 0.8 + 0.2 * u(rng));
}

// p_iʳ = Rᵀ (p̂_i − r): the contact points as the root sees them.
Matrix3Xd to_root(const Matrix3Xd& world, const Matrix3d& R, const Vector3d& r) {
  return R.transpose() * (world.colwise() - r);
}

double rotation_angle_error(const Matrix3d& R, const Matrix3d& R_true) {
  return Eigen::AngleAxisd(R_true.transpose() * R).angle();
}

template <typename F>
void expect_throw_with(F&& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "expected std::invalid_argument containing '" << needle << "'";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(RootPose, ExactRecoveryFromEightCoplanarFootCorners) {
  std::mt19937_64 rng(1);
  const Matrix3Xd world = two_feet();
  int corrected = 0;
  double worst_R = 0, worst_r = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Matrix3d R = random_rotation(rng);
    const Vector3d r = random_position(rng);
    const RootPose pose = estimate_root_pose(world, to_root(world, R, r));
    worst_R = std::max(worst_R, (pose.R - R).cwiseAbs().maxCoeff());
    worst_r = std::max(worst_r, (pose.r - r).cwiseAbs().maxCoeff());
    ASSERT_LT((pose.R - R).cwiseAbs().maxCoeff(), 1e-12) << "trial " << trial;
    ASSERT_LT((pose.r - r).cwiseAbs().maxCoeff(), 1e-12) << "trial " << trial;
    ASSERT_NEAR(pose.R.determinant(), 1.0, 1e-12);
    ASSERT_LT(pose.rms_residual, 1e-12);
    corrected += pose.reflection_corrected ? 1 : 0;
  }
  std::printf("200 poses: worst |R err| %.2e, |r err| %.2e m; reflection fixed in %d\n", worst_R, worst_r,
              corrected);
  // Coplanar points: the SVD's third singular vectors have arbitrary signs,
  // so the det = -1 fix must have been exercised (and still fitted exactly).
  EXPECT_GT(corrected, 0);
}

TEST(RootPose, SquareSupportWithEqualPrincipalAxes) {
  // In-plane isotropic points: PCA's axes (eq. (12)) are arbitrary here, the
  // SVD of the cross-covariance is not.
  Matrix3Xd world(3, 4);
  world << 0.1, -0.1, -0.1, 0.1,  //
      0.1, 0.1, -0.1, -0.1,       //
      0.0, 0.0, 0.0, 0.0;
  std::mt19937_64 rng(2);
  for (int trial = 0; trial < 50; ++trial) {
    const Matrix3d R = random_rotation(rng);
    const Vector3d r = random_position(rng);
    const RootPose pose = estimate_root_pose(world, to_root(world, R, r));
    ASSERT_LT((pose.R - R).cwiseAbs().maxCoeff(), 1e-12) << "trial " << trial;
    ASSERT_LT((pose.r - r).cwiseAbs().maxCoeff(), 1e-12) << "trial " << trial;
  }
}

TEST(RootPose, NoiseGivesBoundedErrorThatScalesWithNoise) {
  const Matrix3Xd world = two_feet();
  double prev_angle = 0, prev_pos = 0;
  for (double sigma : {1e-5, 1e-4, 1e-3}) {
    std::mt19937_64 rng(7);
    std::normal_distribution<double> noise(0.0, sigma);
    double angle = 0, pos = 0, rms = 0;
    const int trials = 300;
    for (int t = 0; t < trials; ++t) {
      const Matrix3d R = random_rotation(rng);
      const Vector3d r = random_position(rng);
      Matrix3Xd root = to_root(world, R, r);
      for (Eigen::Index i = 0; i < root.size(); ++i) root.data()[i] += noise(rng);
      const RootPose pose = estimate_root_pose(world, root);
      angle += rotation_angle_error(pose.R, R);
      pos += (pose.r - r).norm();
      rms += pose.rms_residual;
    }
    angle /= trials;
    pos /= trials;
    rms /= trials;
    std::printf("sigma %.0e m: mean angle error %.3e rad, position error %.3e m, rms residual %.3e m\n", sigma,
                angle, pos, rms);
    // Bounded: a point spread of ~0.1 m turns sigma into ~sigma/0.1 rad; the
    // root is ~1 m away, so the position error is ~ angle x 1 m + sigma.
    EXPECT_LT(angle, 50.0 * sigma);
    EXPECT_LT(pos, 50.0 * sigma);
    EXPECT_GT(rms, 0.3 * sigma);
    EXPECT_LT(rms, 3.0 * sigma);
    if (prev_angle > 0) {
      // Linear in the noise: tenfold noise, about tenfold error.
      EXPECT_GT(angle / prev_angle, 7.0);
      EXPECT_LT(angle / prev_angle, 14.0);
      EXPECT_GT(pos / prev_pos, 7.0);
      EXPECT_LT(pos / prev_pos, 14.0);
    }
    prev_angle = angle;
    prev_pos = pos;
  }
}

TEST(RootPose, ReflectionIsNeverReturned) {
  std::mt19937_64 rng(4);
  const Matrix3d mirror = Eigen::Vector3d(-1.0, 1.0, 1.0).asDiagonal();
  // Coplanar points: a mirrored planar set is also a rotated one, so the
  // proper rotation fits exactly.
  {
    const Matrix3Xd world = two_feet();
    const Matrix3d R = random_rotation(rng);
    const Matrix3Xd root = to_root(world, R, Vector3d(0.1, 0.2, 0.9));
    const Matrix3Xd mirrored_world = mirror * world;
    const RootPose pose = estimate_root_pose(mirrored_world, root);
    EXPECT_NEAR(pose.R.determinant(), 1.0, 1e-12);
    EXPECT_NEAR((pose.R.transpose() * pose.R - Matrix3d::Identity()).norm(), 0.0, 1e-12);
    EXPECT_LT(pose.rms_residual, 1e-12);
  }
  // Non-coplanar points mirrored: V Uᵀ is the reflection (zero residual);
  // the estimate must be the best proper rotation instead.
  {
    Matrix3Xd world = two_feet();
    world.conservativeResize(3, 10);
    world.col(8) = Vector3d(0.0, 0.0, 0.3);
    world.col(9) = Vector3d(0.1, -0.05, 0.2);
    const Matrix3d R = random_rotation(rng);
    const Vector3d r(0.3, -0.1, 1.0);
    const Matrix3Xd root = to_root(mirror * world, R, r);  // a mirror image of the world set
    const RootPose pose = estimate_root_pose(world, root);
    EXPECT_TRUE(pose.reflection_corrected);
    EXPECT_NEAR(pose.R.determinant(), 1.0, 1e-12);
    EXPECT_GT(pose.rms_residual, 1e-3);
    // Locally optimal: no small rotation (nor the matching shift) does better.
    auto rms_of = [&](const Matrix3d& Rt) {
      const Vector3d rt = world.rowwise().mean() - Rt * root.rowwise().mean();
      return std::sqrt(((Rt * root).colwise() + rt - world).squaredNorm() / 10.0);
    };
    for (int axis = 0; axis < 3; ++axis) {
      for (double da : {-1e-3, 1e-3}) {
        const Matrix3d Rp = Eigen::AngleAxisd(da, Vector3d::Unit(axis)).toRotationMatrix() * pose.R;
        EXPECT_GE(rms_of(Rp), pose.rms_residual - 1e-15);
      }
    }
  }
}

TEST(RootPose, DegenerateInputThrows) {
  const Matrix3Xd world = two_feet();
  const Matrix3Xd root = to_root(world, Matrix3d::Identity(), Vector3d(0, 0, 0.9));
  Matrix3Xd line(3, 4);
  line << 0, 0.1, 0.2, 0.3,  //
      0, 0.05, 0.1, 0.15,    //
      0, 0, 0, 0;
  expect_throw_with([&] { estimate_root_pose(line, line); }, "non-collinear");
  expect_throw_with([&] { estimate_root_pose(world.leftCols(2), root.leftCols(2)); },
                    "expected at least 3 contact points, got 2");
  expect_throw_with([&] { estimate_root_pose(world, root.leftCols(7)); },
                    "in_root: expected as many points as world (8), got 7");
  Matrix3Xd coincident(3, 4);
  coincident.colwise() = Vector3d(0.1, 0.2, 0.0);
  expect_throw_with([&] { estimate_root_pose(coincident, coincident); }, "collinear or coincident");
  Matrix3Xd bad = root;
  bad(1, 3) = NAN;
  expect_throw_with([&] { estimate_root_pose(world, bad); }, "in_root: expected finite");
  Matrix3Xd badw = world;
  badw(0, 0) = INFINITY;
  expect_throw_with([&] { estimate_root_pose(badw, root); }, "world: expected finite");
  // Both sets fine on their own, but the world set collinear: named.
  Matrix3Xd wline(3, 8);
  for (int i = 0; i < 8; ++i) wline.col(i) = Vector3d(0.01 * i, 0.0, 0.0);
  expect_throw_with([&] { estimate_root_pose(wline, root); }, "world: expected at least 3 non-collinear");
}

TEST(RootPose, DoesNotAllocate) {
  const Matrix3Xd world_dyn = two_feet();
  const Matrix3Xd root_dyn = to_root(world_dyn, Matrix3d::Identity(), Vector3d(0, 0, 0.9));
  ContactPoints world = world_dyn, root = root_dyn;  // stack storage, up to 16 points
  RootPose pose;
  estimate_root_pose(world, root, pose);
  const std::size_t before = skinwbc::test::thread_mallocs();
  const test::AllocationGuard guard;
  for (int k = 0; k < 1000; ++k) {
    estimate_root_pose(world, root, pose);
    estimate_root_pose(world_dyn, root_dyn, pose);
  }
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_EQ(skinwbc::test::thread_mallocs() - before, 0u);
  EXPECT_LT(pose.rms_residual, 1e-12);
  const std::size_t probe = skinwbc::test::thread_mallocs();  // the counter itself works
  const Eigen::MatrixXd dyn = Eigen::MatrixXd::Constant(9, 9, 1.0);
  EXPECT_GT(skinwbc::test::thread_mallocs(), probe);
  EXPECT_EQ(dyn(8, 8), 1.0);
}

#ifdef SKINWBC_ROOT_POSE_WITH_HUMANOID
// Against the humanoid sim's Atlas model (sim/humanoid): the pelvis pose set
// in the model is the ground truth; the 8 sole corners in the world (the
// reference contact points p̂_i) and in the pelvis frame (p_iʳ, from the
// joint angles) come from its kinematics.
TEST(RootPose, RecoversTheAtlasPelvisPoseFromItsSoleCorners) {
  // The sim's own tests cover its construction; if it cannot be built here,
  // say so rather than fail the estimator's test.
  std::unique_ptr<sim::HumanoidDynamics> model;
  try {
    model = std::make_unique<sim::HumanoidDynamics>();
  } catch (const std::exception& e) {
    GTEST_SKIP() << "the Atlas model (sim/humanoid) could not be constructed: " << e.what();
  }
  sim::HumanoidDynamics& d = *model;
  const int nj = d.n_joints();
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  double worst_R = 0, worst_r = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const Vector3d p(0.3 * n(rng), 0.3 * n(rng), 0.9 + 0.05 * n(rng));
    const Eigen::Quaterniond quat(
        Eigen::AngleAxisd(0.3 * std::abs(n(rng)), Vector3d(n(rng), n(rng), n(rng)).normalized()));
    Eigen::VectorXd q(nj);
    for (int i = 0; i < nj; ++i) {
      const sim::UrdfJoint& j = d.robot().joints[d.tree().joint_urdf[i]];
      std::uniform_real_distribution<double> uq(j.lower, j.upper);
      q[i] = trial == 0 ? 0.0 : uq(rng);  // trial 0: the zero posture, both soles coplanar
    }
    d.set_state(p, quat, Vector3d::Zero(), Vector3d::Zero(), q, Eigen::VectorXd::Zero(nj));
    Matrix3Xd world(3, 8), root(3, 8);
    int k = 0;
    for (sim::Foot foot : {sim::Foot::kLeft, sim::Foot::kRight}) {
      const sim::HumanoidDynamics::Corners cw = d.sole_corners_world(foot);
      const sim::HumanoidDynamics::Corners cb = d.sole_corners_base(foot);
      for (int c = 0; c < 4; ++c, ++k) {
        world.col(k) = cw[c];
        root.col(k) = cb[c];
      }
    }
    const RootPose pose = estimate_root_pose(world, root);
    const Matrix3d R_true = quat.toRotationMatrix();
    worst_R = std::max(worst_R, (pose.R - R_true).cwiseAbs().maxCoeff());
    worst_r = std::max(worst_r, (pose.r - p).cwiseAbs().maxCoeff());
    ASSERT_LT((pose.R - R_true).cwiseAbs().maxCoeff(), 1e-10) << "trial " << trial;
    ASSERT_LT((pose.r - p).cwiseAbs().maxCoeff(), 1e-10) << "trial " << trial;
    ASSERT_LT(pose.rms_residual, 1e-10);
  }
  std::printf("Atlas, 20 poses: worst |R err| %.2e, |r err| %.2e m\n", worst_R, worst_r);
}
#endif

}  // namespace
}  // namespace skinwbc::estimation
