#include "components/trajectory/periodic_trajectory.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/support/alloc_counter.h"

using skinwbc::trajectory::PeriodicTrajectory;
using skinwbc::trajectory::PeriodicTrajectoryParams;

namespace {
PeriodicTrajectoryParams params() {
  return {{-0.5, 0.5, 0.0, 0.8}, {0.3, 0.2, 0.4, 0.3}, {0.4, 0.3, 0.5, 0.4}, {0, 0.5, 1.0, 0}, 1.0};
}
}  // namespace

TEST(PeriodicTrajectory, StartsAtRestAtTheCenter) {
  PeriodicTrajectory t(params());
  double q[4], qd[4], qdd[4];
  t.sample(0.0, q, qd, qdd);
  for (int j = 0; j < 4; ++j) {
    EXPECT_DOUBLE_EQ(q[j], params().center[j]);
    EXPECT_DOUBLE_EQ(qd[j], 0.0);
    EXPECT_DOUBLE_EQ(qdd[j], 0.0);
  }
}

TEST(PeriodicTrajectory, DerivativesMatchFiniteDifferences) {
  PeriodicTrajectory t(params());
  const double h = 1e-6;
  for (double time : {0.3, 0.99, 1.0, 1.7, 4.2}) {
    double q0[4], qd0[4], qdd0[4], qp[4], qdp[4], qddp[4], qm[4], qdm[4], qddm[4];
    t.sample(time, q0, qd0, qdd0);
    t.sample(time + h, qp, qdp, qddp);
    t.sample(time - h, qm, qdm, qddm);
    for (int j = 0; j < 4; ++j) {
      EXPECT_NEAR(qd0[j], (qp[j] - qm[j]) / (2 * h), 1e-6) << "t=" << time << " j=" << j;
      // Jerk jumps at the end of the ramp (t = 1): allow O(h * jump) there.
      EXPECT_NEAR(qdd0[j], (qdp[j] - qdm[j]) / (2 * h), 5e-5) << "t=" << time << " j=" << j;
    }
  }
}

TEST(PeriodicTrajectory, FullAmplitudeAfterRamp) {
  PeriodicTrajectoryParams p = params();
  PeriodicTrajectory t(p);
  double q[4], qd[4], qdd[4];
  const double time = 0.25 / p.frequency[0] - p.phase[0] / (2 * M_PI * p.frequency[0]) + 2.5;
  t.sample(time, q, qd, qdd);
  EXPECT_NEAR(q[0], p.center[0] + p.amplitude[0] * (1.0 - std::sin(p.phase[0])), 1e-9);
}

TEST(PeriodicTrajectory, RejectsMismatchedLengths) {
  auto p = params();
  p.phase.pop_back();
  EXPECT_THROW(PeriodicTrajectory{p}, std::invalid_argument);
}

TEST(PeriodicTrajectory, SamplingDoesNotAllocate) {
  PeriodicTrajectory t(params());
  double q[4], qd[4], qdd[4];
  skinwbc::test::AllocationGuard guard;
  for (int i = 0; i < 1000; ++i) t.sample(i * 1e-3, q, qd, qdd);
  EXPECT_EQ(guard.count(), 0u);
}
