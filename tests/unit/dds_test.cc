// The runtime's DDS layer in one process: a participant from the shipped
// profile, typed writer and reader that wait for each other, loss-free
// delivery of plain samples, and the input wait waking on data and shutdown.
#include <gtest/gtest.h>

#include <thread>

#include "components/launcher/process_group.h"
#include "components/runtime/clock.h"
#include "components/runtime/dds.h"

using namespace skinwbc;
using namespace std::chrono_literals;

namespace {

class DdsTest : public ::testing::Test {
 protected:
  void TearDown() override { launcher::clean_stale_shm(); }
};

TEST_F(DdsTest, WriterAndReaderMatchAndDeliverInOrder) {
  runtime::Participant a("a", 41, runtime::default_profile_path());
  runtime::Participant b("b", 41, runtime::default_profile_path());
  runtime::Writer<msg::JointState> w(a, "js", runtime::qos::kControl);
  runtime::Reader<msg::JointState> r(b, "js", runtime::qos::kControl);
  ASSERT_TRUE(w.wait_matched(1, 20s));
  ASSERT_TRUE(r.wait_matched(1, 20s));
  runtime::dds::GuardCondition guard;
  runtime::InputWait wait(guard);
  wait.attach(r);
  msg::JointState s{}, got{};
  for (std::uint64_t k = 0; k < 200; ++k) {
    s.cycle(k);
    s.sim_time(0.001 * static_cast<double>(k));
    s.position()[3] = static_cast<double>(k) * 0.5;
    s.n_joints(4);
    ASSERT_TRUE(w.write(s));
    ASSERT_TRUE(wait.wait(5s)) << "no data for cycle " << k;
    ASSERT_TRUE(r.take(got));
    EXPECT_EQ(got.cycle(), k);
    EXPECT_EQ(got.position()[3], static_cast<double>(k) * 0.5);
    EXPECT_EQ(got.n_joints(), 4u);
  }
  EXPECT_FALSE(r.take(got));
}

TEST_F(DdsTest, TakeLatestKeepsNewest) {
  runtime::Participant a("a", 42, runtime::default_profile_path());
  runtime::Writer<msg::Wrench> w(a, "wr", runtime::qos::kControl);
  runtime::Reader<msg::Wrench> r(a, "wr", runtime::qos::kControl);
  ASSERT_TRUE(w.wait_matched(1, 20s));
  msg::Wrench s{}, got{};
  for (std::uint64_t k = 1; k <= 5; ++k) {
    s.cycle(k);
    w.write(s);
  }
  ASSERT_TRUE(w.flush(2s));
  EXPECT_EQ(r.take_latest(got), 5);
  EXPECT_EQ(got.cycle(), 5u);
}

TEST_F(DdsTest, InputWaitWakesOnShutdownGuard) {
  runtime::Participant a("a", 43, runtime::default_profile_path());
  runtime::Reader<msg::JointState> r(a, "js", runtime::qos::kControl);
  runtime::dds::GuardCondition guard;
  runtime::InputWait wait(guard);
  wait.attach(r);
  EXPECT_FALSE(wait.wait(20ms));  // nothing: times out
  std::thread t([&] {
    std::this_thread::sleep_for(50ms);
    guard.set_trigger_value(true);
  });
  const auto t0 = runtime::monotonic_ns();
  EXPECT_TRUE(wait.wait(10s));
  EXPECT_LT(runtime::monotonic_ns() - t0, 5'000'000'000LL);
  t.join();
}

TEST_F(DdsTest, MissingProfileIsAClearError) {
  try {
    runtime::Participant p("x", 44, "/nonexistent/profile.xml");
    FAIL();
  } catch (const runtime::DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/profile.xml"), std::string::npos);
  }
}

}  // namespace
