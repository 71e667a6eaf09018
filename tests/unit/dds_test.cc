// The runtime's DDS layer in one process: a participant from the shipped
// profile, typed writer and reader that wait for each other, loss-free
// delivery of plain samples, and the input wait waking on data and shutdown.
#include <gtest/gtest.h>

#include <algorithm>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>

#include "components/launcher/process_group.h"
#include "components/runtime/clock.h"
#include "components/runtime/async_writer.h"
#include "components/runtime/dds.h"
#include "components/runtime/inbox.h"
#include "tests/support/alloc_counter.h"
#include "tests/support/scoped_env.h"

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

namespace {

// What a hard cycle calls must not allocate once warmed up. Fast DDS 2.9.1's
// own synchronous DataWriter::write() does (11 allocations per call here,
// in StatefulWriter's delivery path), so the sim's loop never calls it: it
// hands states to an AsyncWriter and takes commands from an Inbox. Those two
// calls, and Reader::take / InputWait::wait, must stay allocation-free.
TEST_F(DdsTest, HardCyclePathDoesNotAllocateOnTheCallingThread) {
  runtime::Participant a("a", 45, runtime::default_profile_path());
  runtime::Participant b("b", 45, runtime::default_profile_path());
  runtime::AsyncWriter<msg::JointState> state_out(a, "js", runtime::qos::kControl);
  runtime::Reader<msg::JointState> state_in(b, "js", runtime::qos::kControl);
  runtime::Writer<msg::TorqueCommand> cmd_out(b, "cmd", runtime::qos::kControl);
  runtime::Inbox<msg::TorqueCommand> cmd_in(a, "cmd", runtime::qos::kControl);
  // Both writers matched on their own side: a sample written before that is
  // lost, and the loop below would wait for it forever.
  ASSERT_TRUE(state_out.wait_matched(1, 20s));
  ASSERT_TRUE(state_in.wait_matched(1, 20s));
  ASSERT_TRUE(cmd_out.wait_matched(1, 20s));
  runtime::dds::GuardCondition guard;
  runtime::InputWait wait(guard);
  wait.attach(state_in);
  msg::JointState st{}, st_got{};
  msg::TorqueCommand cmd{}, cmd_got{};
  std::int64_t arrival = 0;
  std::size_t hard_loop = 0, reader_side = 0;
  auto cycle = [&](std::uint64_t k, bool count) {
    st.cycle(k);
    {  // the sim's side: publish a state, wait for and take the command
      test::AllocationGuard g;
      state_out.write(st);
      if (count) hard_loop += g.count();
    }
    {
      test::AllocationGuard g;
      while (!state_in.take(st_got)) wait.wait(1s);
      if (count) reader_side += g.count();
    }
    cmd.cycle(st_got.cycle());
    cmd_out.write(cmd);  // the peer's synchronous write may allocate
    test::AllocationGuard g;
    while (!cmd_in.take(cmd_got, arrival)) {
      cmd_in.wait_until(runtime::monotonic_ns() + 1'000'000'000);
    }
    if (count) hard_loop += g.count();
    EXPECT_EQ(cmd_got.cycle(), k);
  };
  for (std::uint64_t k = 0; k < 200; ++k) cycle(k, false);
  for (std::uint64_t k = 200; k < 1200; ++k) cycle(k, true);
  EXPECT_EQ(hard_loop, 0u) << "AsyncWriter::write / Inbox::take allocated";
  EXPECT_EQ(reader_side, 0u) << "Reader::take / InputWait::wait allocated";
}

// A listener handed to the participant at its creation hears a peer that
// was on the domain first: the agents log every participant they find
// (launcher/agent.cc), and one set after creation missed those found in
// between.
class DiscoveredNames : public runtime::dds::DomainParticipantListener {
 public:
  void on_participant_discovery(runtime::dds::DomainParticipant*,
                                eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
    if (info.status == eprosima::fastrtps::rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT) {
      {
        std::lock_guard<std::mutex> lock(mu_);
        names_.push_back(info.info.m_participantName.c_str());
      }
      heard_.notify_all();
    }
  }
  /// Waits up to `limit` for `name` to be discovered.
  bool wait_for(const std::string& name, std::chrono::seconds limit) {
    std::unique_lock<std::mutex> lock(mu_);
    return heard_.wait_for(lock, limit,
                           [&] { return std::find(names_.begin(), names_.end(), name) != names_.end(); });
  }

 private:
  std::mutex mu_;
  std::condition_variable heard_;
  std::vector<std::string> names_;
};

TEST_F(DdsTest, AListenerGivenAtCreationHearsAPeerThatWasThereFirst) {
  runtime::Participant first("first", 160, runtime::default_profile_path());
  DiscoveredNames names;
  {
    runtime::Participant late("late", 160, runtime::default_profile_path(), &names);
    EXPECT_TRUE(names.wait_for("first", 20s));
    late.get()->set_listener(nullptr, runtime::dds::StatusMask::none());
  }
}

// What a participant gets from the shipped profile: by default UDP on
// 127.0.0.1 and nothing else (kill-safe, docs/SUPERVISION.md); shared
// memory only when SKINWBC_DDS_TRANSPORT=shm asks for it; a clear error on
// any other value.
TEST_F(DdsTest, TheDefaultTransportIsUdpOnLocalhostAndSharedMemoryIsOptIn) {
  using eprosima::fastdds::rtps::SharedMemTransportDescriptor;
  using eprosima::fastdds::rtps::UDPv4TransportDescriptor;
  struct Transports {
    int udp_localhost = 0, shm = 0, other = 0;
    bool builtin = true;
  };
  const auto transports_of = [](runtime::Participant& p) {
    const auto qos = p.get()->get_qos();
    Transports t;
    t.builtin = qos.transport().use_builtin_transports;
    for (const auto& d : qos.transport().user_transports) {
      if (const auto* u = dynamic_cast<const UDPv4TransportDescriptor*>(d.get())) {
        if (u->interfaceWhiteList == std::vector<std::string>{"127.0.0.1"}) ++t.udp_localhost;
        else ++t.other;
      } else if (dynamic_cast<const SharedMemTransportDescriptor*>(d.get()) != nullptr) {
        ++t.shm;
      } else {
        ++t.other;
      }
    }
    return t;
  };
  test::ScopedEnv transport("SKINWBC_DDS_TRANSPORT", std::nullopt);
  EXPECT_EQ(runtime::participant_profile_name(), "skinwbc_participant");
  {
    runtime::Participant p("default", 163, runtime::default_profile_path());
    const Transports t = transports_of(p);
    EXPECT_FALSE(t.builtin) << "Fast DDS's built-in transports would add every interface and shared memory";
    EXPECT_EQ(t.udp_localhost, 1);
    EXPECT_EQ(t.shm, 0) << "the default must not carry shared memory";
    EXPECT_EQ(t.other, 0);
  }
  transport.set("shm");
  EXPECT_EQ(runtime::participant_profile_name(), "skinwbc_participant_shm");
  {
    runtime::Participant p("shm", 163, runtime::default_profile_path());
    const Transports t = transports_of(p);
    EXPECT_FALSE(t.builtin);
    EXPECT_EQ(t.udp_localhost, 1);
    EXPECT_EQ(t.shm, 1);
    EXPECT_EQ(t.other, 0);
  }
  transport.set("tcp");
  try {
    runtime::participant_profile_name();
    ADD_FAILURE() << "SKINWBC_DDS_TRANSPORT=tcp was accepted";
  } catch (const runtime::DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("SKINWBC_DDS_TRANSPORT='tcp': expected 'udp'"), std::string::npos)
        << e.what();
  }
}

}  // namespace
