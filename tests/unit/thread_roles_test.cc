// Telling a process's Fast DDS discovery receiver from its user-data
// receiver, and its flow controller from its timer thread
// (components/runtime/thread_roles.h): threads of this test blocked in
// recvfrom on sockets of their own or waiting on condition variables, and
// a real participant's.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <pthread.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>

#include "components/runtime/dds.h"
#include "components/runtime/thread_roles.h"

namespace skinwbc::runtime {
namespace {

pid_t this_tid() { return static_cast<pid_t>(syscall(SYS_gettid)); }

/// A thread blocked in recvfrom on a UDP socket bound to 127.0.0.1, as
/// Fast DDS's receivers are; woken and joined by a datagram at the end.
class Receiver {
 public:
  Receiver() {
    fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t len = sizeof a;
    getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this] {
      tid_ = this_tid();
      char buf[16];
      recvfrom(fd_, buf, sizeof buf, 0, nullptr, nullptr);
    });
    while (tid_.load() == 0) std::this_thread::yield();
  }
  ~Receiver() {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(port_);
    const int s = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sendto(s, "x", 1, 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
    close(s);
    thread_.join();
    close(fd_);
  }
  pid_t tid() const { return tid_.load(); }
  std::uint16_t port() const { return port_; }

 private:
  int fd_ = -1;
  std::uint16_t port_ = 0;
  std::atomic<pid_t> tid_{0};
  std::thread thread_;
};

/// The role of `tid` once it has gone to sleep in a syscall (bounded wait).
ThreadRole settled_role(pid_t tid, const std::vector<std::uint16_t>& ports) {
  ThreadRole r = ThreadRole::kUnknown;
  for (int i = 0; i < 2000 && r == ThreadRole::kUnknown; ++i) {
    r = thread_role(tid, ports.data(), ports.size());
    if (r == ThreadRole::kUnknown) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return r;
}

TEST(ThreadRoles, AReceiverOnAUserDataPortIsOneAndOnAnyOtherPortADiscoveryReceiver) {
  Receiver rx;
  const std::uint16_t other = static_cast<std::uint16_t>(rx.port() == 1 ? 2 : rx.port() - 1);
  EXPECT_EQ(settled_role(rx.tid(), {rx.port()}), ThreadRole::kUserDataReceiver);
  EXPECT_EQ(settled_role(rx.tid(), {other, rx.port()}), ThreadRole::kUserDataReceiver);
  EXPECT_EQ(settled_role(rx.tid(), {other}), ThreadRole::kDiscoveryReceiver);
  // Without user-data ports no receiver can be told from another: none is
  // taken for discovery.
  EXPECT_EQ(settled_role(rx.tid(), {}), ThreadRole::kUserDataReceiver);
}

/// A thread waiting on a condition variable, with a timeout (a timer
/// thread, as Fast DDS's event thread) or without one (as its flow
/// controller's thread), until released.
class Waiter {
 public:
  explicit Waiter(bool timed) {
    thread_ = std::thread([this, timed] {
      tid_ = this_tid();
      std::unique_lock<std::mutex> lock(m_);
      while (!go_) {
        if (timed) {
          cv_.wait_for(lock, std::chrono::seconds(30));
        } else {
          cv_.wait(lock);
        }
      }
    });
    while (tid_.load() == 0) std::this_thread::yield();
  }
  ~Waiter() {
    {
      std::lock_guard<std::mutex> lock(m_);
      go_ = true;
    }
    cv_.notify_one();
    thread_.join();
  }
  pid_t tid() const { return tid_.load(); }

 private:
  std::mutex m_;
  std::condition_variable cv_;
  bool go_ = false;
  std::atomic<pid_t> tid_{0};
  std::thread thread_;
};

TEST(ThreadRoles, AWaitWithoutATimeoutIsToldFromATimedOne) {
  {
    Waiter untimed(false);
    EXPECT_EQ(settled_role(untimed.tid(), {1234}), ThreadRole::kUntimedWait);
  }
  {
    Waiter timed(true);
    EXPECT_EQ(settled_role(timed.tid(), {1234}), ThreadRole::kOther);
  }
  // A thread reading its own syscall file is in read(2) as it does: the
  // node's loop thread, which looks at the others, is never a receiver.
  EXPECT_EQ(thread_role(this_tid(), nullptr, 0), ThreadRole::kOther);
  EXPECT_EQ(thread_role(0, nullptr, 0), ThreadRole::kUnknown) << "no such thread";
}

TEST(ThreadRoles, AWaitOnASharedFutexIsOther) {
  // A process-shared condition variable, as the shared-memory transport's
  // ports wait on: another process may wake it, so it is no flow controller.
  pthread_mutexattr_t ma;
  pthread_condattr_t ca;
  pthread_mutexattr_init(&ma);
  pthread_mutexattr_setpshared(&ma, PTHREAD_PROCESS_SHARED);
  pthread_condattr_init(&ca);
  pthread_condattr_setpshared(&ca, PTHREAD_PROCESS_SHARED);
  pthread_mutex_t m;
  pthread_cond_t cv;
  pthread_mutex_init(&m, &ma);
  pthread_cond_init(&cv, &ca);
  bool go = false;
  std::atomic<pid_t> tid{0};
  std::thread t([&] {
    tid = this_tid();
    pthread_mutex_lock(&m);
    while (!go) pthread_cond_wait(&cv, &m);
    pthread_mutex_unlock(&m);
  });
  while (tid.load() == 0) std::this_thread::yield();
  EXPECT_EQ(settled_role(tid.load(), {1234}), ThreadRole::kOther);
  pthread_mutex_lock(&m);
  go = true;
  pthread_cond_signal(&cv);
  pthread_mutex_unlock(&m);
  t.join();
  pthread_cond_destroy(&cv);
  pthread_mutex_destroy(&m);
  pthread_condattr_destroy(&ca);
  pthread_mutexattr_destroy(&ma);
}

TEST(ThreadRoles, ListsEveryThreadOfTheProcess) {
  const int fd = open("/proc/self/task", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  ASSERT_GE(fd, 0);
  alignas(8) char buf[4096];
  pid_t tids[64];
  const long before = list_threads(fd, buf, sizeof buf, tids, 64);
  ASSERT_GE(before, 1);
  {
    Receiver rx;
    const long n = list_threads(fd, buf, sizeof buf, tids, 64);
    EXPECT_EQ(n, before + 1);
    bool seen = false;
    for (long i = 0; i < n && i < 64; ++i) seen = seen || tids[i] == rx.tid();
    EXPECT_TRUE(seen) << "the receiver's thread is not listed";
    EXPECT_EQ(list_threads(fd, buf, sizeof buf, tids, 0), n) << "a count with no room to write";
  }
  close(fd);
  EXPECT_EQ(list_threads(-1, buf, sizeof buf, tids, 64), -1);
}

TEST(ThreadRoles, AParticipantStartsADiscoveryReceiverAUserDataReceiverAndOneUntimedWaiter) {
  // The shipped profile: UDP on 127.0.0.1, so each participant receives
  // metatraffic on one unicast port and user data on another.
  Participant p("thread_roles_test", 165, default_profile_path());
  dds::Topic* topic = p.topic<msg::ComponentStatus>("status");
  create_reader(p, topic, EndpointChoice{qos::kStatus}, "status");
  ASSERT_FALSE(p.user_data_ports().empty()) << "the reader's listening locators gave no UDP port";

  // Its threads: the event thread (timed waits), the two receivers, and
  // the flow controller's thread (thread_roles.h).
  const std::vector<pid_t>& created = p.created_threads();
  EXPECT_GE(created.size(), 4u);
  int discovery = 0, user = 0, untimed = 0;
  for (pid_t t : created) {
    const ThreadRole r = settled_role(t, p.user_data_ports());
    discovery += r == ThreadRole::kDiscoveryReceiver;
    user += r == ThreadRole::kUserDataReceiver;
    untimed += r == ThreadRole::kUntimedWait;
  }
  EXPECT_EQ(discovery, 1) << "metatraffic unicast receiver";
  EXPECT_EQ(user, 1) << "user-data unicast receiver";
  EXPECT_EQ(untimed, 1) << "the flow controller's thread";
  for (pid_t t : current_threads()) {
    if (std::find(created.begin(), created.end(), t) == created.end()) {
      EXPECT_NE(settled_role(t, p.user_data_ports()), ThreadRole::kDiscoveryReceiver)
          << "a receiver outside the participant's own threads";
    }
  }
}

}  // namespace
}  // namespace skinwbc::runtime
