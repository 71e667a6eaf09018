// A real-time node's CPU-latency request (components/runtime/cpu_latency.h),
// read back from the kernel: held while open, the least request wins, and
// gone when released. Needs /dev/cpu_dma_latency and the right to open it
// (root); skipped without.
#include "components/runtime/cpu_latency.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <utility>

namespace skinwbc::runtime {
namespace {

class CpuLatency : public ::testing::Test {
 protected:
  void SetUp() override {
    before_ = cpu_latency_limit_us();
    if (before_ < 0) GTEST_SKIP() << "/dev/cpu_dma_latency cannot be read here";
    // Another process's 0 us request (a real-time graph running) would
    // hide this test's own: nothing it reads could then fail.
    if (before_ == 0) GTEST_SKIP() << "another process holds the CPU-latency limit at 0 us";
  }
  std::int64_t before_ = -1;
};

TEST_F(CpuLatency, AZeroRequestHoldsTheLimitAtZeroUntilReleased) {
  {
    CpuLatencyRequest r(0);
    ASSERT_TRUE(r.held()) << "errno " << r.error();
    EXPECT_EQ(cpu_latency_limit_us(), 0);
    r.release();
    EXPECT_FALSE(r.held());
    EXPECT_EQ(cpu_latency_limit_us(), before_);
  }
  EXPECT_EQ(cpu_latency_limit_us(), before_);
}

TEST_F(CpuLatency, TheLeastOfTheOpenRequestsIsTheLimit) {
  CpuLatencyRequest loose(50);
  ASSERT_TRUE(loose.held());
  EXPECT_EQ(cpu_latency_limit_us(), std::min<std::int64_t>(before_, 50));
  {
    CpuLatencyRequest tight(0);
    ASSERT_TRUE(tight.held());
    EXPECT_EQ(cpu_latency_limit_us(), 0);
  }
  EXPECT_EQ(cpu_latency_limit_us(), std::min<std::int64_t>(before_, 50));
}

TEST_F(CpuLatency, AMovedRequestIsHeldOnceAndDroppedOnce) {
  CpuLatencyRequest a(0);
  ASSERT_TRUE(a.held());
  CpuLatencyRequest b(std::move(a));
  EXPECT_FALSE(a.held());
  EXPECT_TRUE(b.held());
  EXPECT_EQ(cpu_latency_limit_us(), 0);
  CpuLatencyRequest c;
  c = std::move(b);
  EXPECT_EQ(cpu_latency_limit_us(), 0);
  c.release();
  EXPECT_EQ(cpu_latency_limit_us(), before_);
}

TEST(CpuLatencyRequestArgs, ANegativeLimitIsRefusedWithoutARequest) {
  CpuLatencyRequest r(-1);
  EXPECT_FALSE(r.held());
  EXPECT_EQ(r.error(), EINVAL);
}

}  // namespace
}  // namespace skinwbc::runtime
