#include "components/launcher/process_group.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <filesystem>
#include <thread>

using namespace skinwbc::launcher;
namespace fs = std::filesystem;

TEST(ProcessGroup, ReportsExitCodesAndStopsWhatRuns) {
  ProcessGroup g;
  g.start({"quick", "/bin/sh", {"-c", "exit 3"}, "", {}});
  g.start({"long", "/bin/sleep", {"30"}, "", {}});
  std::vector<ProcessExit> exits;
  for (int i = 0; i < 2000 && exits.empty(); ++i) {
    exits = g.reap();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_EQ(exits.size(), 1u);
  EXPECT_EQ(exits[0].name, "quick");
  EXPECT_EQ(exits[0].exit_code, 3);
  EXPECT_FALSE(exits[0].expected);
  EXPECT_TRUE(g.alive("long"));
  const auto stopped = g.stop_all(std::chrono::milliseconds(2000));
  ASSERT_EQ(stopped.size(), 1u);
  EXPECT_EQ(stopped[0].signal, SIGTERM);
  EXPECT_TRUE(stopped[0].expected);
  EXPECT_EQ(g.running(), 0u);
}

TEST(ProcessGroup, EscalatesToSigkill) {
  ProcessGroup g;
  g.start({"stubborn", "/bin/sh", {"-c", "trap '' TERM; sleep 30"}, "", {}});
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // let the trap be installed
  const auto stopped = g.stop_all(std::chrono::milliseconds(200));
  ASSERT_EQ(stopped.size(), 1u);
  EXPECT_EQ(stopped[0].signal, SIGKILL);
}

TEST(ProcessGroup, MissingExecutableIsAClearError) {
  ProcessGroup g;
  try {
    g.start({"ghost", "skinwbc_no_such_program", {}, "", {}});
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("skinwbc_no_such_program"), std::string::npos);
  }
}

TEST(CleanStaleShm, RemovesOnlyUnusedFastDdsFiles) {
  const fs::path dir = fs::temp_directory_path() / ("skinwbc_shm_test_" + std::to_string(getpid()));
  fs::create_directories(dir);
  auto touch = [&](const std::string& n) {
    const int fd = ::open((dir / n).c_str(), O_CREAT | O_RDWR, 0600);
    return fd;
  };
  ::close(touch("fastrtps_deadbeef"));
  ::close(touch("fast_datasharing_01.0f_1"));
  ::close(touch("unrelated_file"));
  const int held = touch("fastrtps_inuse");  // kept open: "a live process uses it"
  EXPECT_EQ(clean_stale_shm(dir.string()), 2);
  EXPECT_FALSE(fs::exists(dir / "fastrtps_deadbeef"));
  EXPECT_FALSE(fs::exists(dir / "fast_datasharing_01.0f_1"));
  EXPECT_TRUE(fs::exists(dir / "unrelated_file"));
  EXPECT_TRUE(fs::exists(dir / "fastrtps_inuse"));
  ::close(held);
  fs::remove_all(dir);
}

TEST(ProcessGroup, SendsOutputToTheFileAsked) {
  char tmpl[] = "/tmp/skinwbc_pg_XXXXXX";
  const int fd = mkstemp(tmpl);
  ASSERT_GE(fd, 0);
  close(fd);
  ProcessGroup g;
  g.start({"talker", "/bin/sh", {"-c", "echo out; echo err >&2; exit 0"}, tmpl, {}});
  std::vector<ProcessExit> exits;
  for (int i = 0; i < 200 && exits.empty(); ++i) {
    exits = g.reap();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(exits.size(), 1u);
  std::ifstream f(tmpl);
  std::string all((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_EQ(all, "out\nerr\n");
  std::remove(tmpl);
}

// A child gets stdin, stdout and stderr and no other descriptor of the
// launcher's, close-on-exec or not (Fast DDS's sockets are not).
TEST(ProcessGroup, AChildInheritsNoDescriptorButTheStandardOnes) {
  const int fd = open("/dev/null", O_RDONLY);  // no O_CLOEXEC, as Fast DDS's sockets
  ASSERT_GE(fd, 3);
  const std::string path = "/proc/self/fd/" + std::to_string(fd);
  ProcessGroup g;
  g.start({"probe", "/bin/sh", {"-c", "[ -e " + path + " ] && exit 7; [ -e /proc/self/fd/2 ] || exit 8; exit 0"},
           "", {}});
  std::vector<ProcessExit> exits;
  for (int i = 0; i < 200 && exits.empty(); ++i) {
    exits = g.reap();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  close(fd);
  ASSERT_EQ(exits.size(), 1u);
  EXPECT_EQ(exits[0].exit_code, 0) << "7: the child had the launcher's descriptor " << fd << "; 8: it had no stderr";
}

// A process given CPUs runs on them from its first instruction (the shell
// reads its own mask), and the spawning thread keeps its own.
TEST(ProcessGroup, StartsAProcessOnTheCpusAsked) {
  const int last = static_cast<int>(std::thread::hardware_concurrency()) - 1;
  ASSERT_GE(last, 0);
  cpu_set_t before;
  ASSERT_EQ(pthread_getaffinity_np(pthread_self(), sizeof before, &before), 0);
  char tmpl[] = "/tmp/skinwbc_pg_XXXXXX";
  const int fd = mkstemp(tmpl);
  ASSERT_GE(fd, 0);
  close(fd);
  ProcessGroup g;
  ProcessSpec spec{"pinned", "/bin/sh", {"-c", "grep Cpus_allowed_list /proc/self/status"}, tmpl, {last}};
  g.start(spec);
  std::vector<ProcessExit> exits;
  for (int i = 0; i < 200 && exits.empty(); ++i) {
    exits = g.reap();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(exits.size(), 1u);
  EXPECT_EQ(exits[0].exit_code, 0);
  std::ifstream f(tmpl);
  std::string all((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::remove(tmpl);
  EXPECT_EQ(all, "Cpus_allowed_list:\t" + std::to_string(last) + "\n");
  cpu_set_t after;
  ASSERT_EQ(pthread_getaffinity_np(pthread_self(), sizeof after, &after), 0);
  EXPECT_TRUE(CPU_EQUAL(&before, &after));
}

// A process that exited but was not reaped yet (a zombie) does not run;
// neither does a pid that names no process.
TEST(ProcessRunning, TellsARunningProcessFromAZombie) {
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    pause();
    _exit(0);
  }
  EXPECT_TRUE(skinwbc::launcher::process_running(child));
  kill(child, SIGKILL);
  // Not reaped: wait until the kernel has made it a zombie.
  siginfo_t info{};
  ASSERT_EQ(waitid(P_PID, static_cast<id_t>(child), &info, WEXITED | WNOWAIT), 0);
  EXPECT_FALSE(skinwbc::launcher::process_running(child));
  waitpid(child, nullptr, 0);
  EXPECT_FALSE(skinwbc::launcher::process_running(child));
  EXPECT_FALSE(skinwbc::launcher::process_running(0));
  EXPECT_TRUE(skinwbc::launcher::process_running(getpid()));
}
