#include "components/control/joint_pd.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tests/support/alloc_counter.h"

using skinwbc::control::JointPd;
using skinwbc::control::TrackingStats;

TEST(JointPd, ComputesCalandraEq12WithoutId) {
  JointPd pd({10, 20}, {1, 2});
  const double qdes[] = {1.0, -1.0}, qddes[] = {0.5, 0.0}, q[] = {0.5, -0.5}, qd[] = {0.0, 1.0};
  double tau[2];
  pd.compute(qdes, qddes, q, qd, tau);
  EXPECT_DOUBLE_EQ(tau[0], 10 * 0.5 + 1 * 0.5);
  EXPECT_DOUBLE_EQ(tau[1], 20 * -0.5 + 2 * -1.0);
}

TEST(JointPd, RejectsBadGains) {
  EXPECT_THROW(JointPd({1, 2}, {1}), std::invalid_argument);
  EXPECT_THROW(JointPd({-1}, {1}), std::invalid_argument);
  EXPECT_THROW(JointPd({std::nan("")}, {1}), std::invalid_argument);
}

TEST(TrackingStats, MeanRmsMax) {
  TrackingStats s(1);
  const double zero = 0.0;
  for (double q : {1.0, -3.0}) s.add(&zero, &q);
  EXPECT_EQ(s.samples(), 2u);
  EXPECT_DOUBLE_EQ(s.mean_abs(0), 2.0);
  EXPECT_DOUBLE_EQ(s.rms(0), std::sqrt(5.0));
  EXPECT_DOUBLE_EQ(s.max_abs(0), 3.0);
}

TEST(JointPd, ControlStepDoesNotAllocate) {
  JointPd pd({1, 2, 3, 4}, {1, 1, 1, 1});
  TrackingStats s(4);
  double a[4] = {1, 2, 3, 4}, b[4] = {0, 0, 0, 0}, tau[4];
  skinwbc::test::AllocationGuard guard;
  for (int i = 0; i < 1000; ++i) {
    pd.compute(a, b, b, b, tau);
    s.add(a, b);
    (void)skinwbc::control::all_finite(tau, 4);
  }
  EXPECT_EQ(guard.count(), 0u);
}

TEST(AllFinite, DetectsNanAndInf) {
  const double ok[] = {1, 2}, nan[] = {1, std::nan("")},
               inf[] = {std::numeric_limits<double>::infinity(), 0};
  EXPECT_TRUE(skinwbc::control::all_finite(ok, 2));
  EXPECT_FALSE(skinwbc::control::all_finite(nan, 2));
  EXPECT_FALSE(skinwbc::control::all_finite(inf, 2));
}
