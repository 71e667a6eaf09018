#pragma once
/// @file
/// Starting, watching and stopping the processes of a graph.
///
/// ProcessGroup owns child processes started with posix_spawn. It never
/// leaves one behind: stop_all() sends SIGTERM, waits a grace period, then
/// SIGKILLs what is left, and the destructor does the same.

#include <sys/types.h>

#include <chrono>
#include <string>
#include <vector>

namespace skinwbc::launcher {

struct ProcessSpec {
  std::string name;                // component name, for messages
  std::string executable;          // absolute, relative with '/', or looked up
  std::vector<std::string> args;   // without argv[0]
  std::string output_file;         // if set, stdout and stderr are appended to it
  std::vector<int> cpus;           // if set, the CPUs it may run on from its first instruction
};

struct ProcessExit {
  std::string name;
  pid_t pid = 0;
  int exit_code = -1;  // when exited normally
  int signal = 0;      // when killed by a signal
  bool expected = false;  // stopped by us
  std::string describe() const;
};

/// Where to find `executable`: as given if it contains '/', else next to the
/// running program (the build's bin folder), else on PATH. Throws
/// std::runtime_error when nothing executable is found.
std::string resolve_executable(const std::string& executable);

class ProcessGroup {
 public:
  ProcessGroup() = default;
  ~ProcessGroup();
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  /// Start one process; throws std::runtime_error if it cannot be spawned.
  pid_t start(const ProcessSpec& spec);
  /// Collect processes that ended since the last call (non-blocking).
  std::vector<ProcessExit> reap();
  bool alive(const std::string& name) const;
  pid_t pid(const std::string& name) const;
  /// Send `sig` to the named process (no-op if it already ended).
  void signal(const std::string& name, int sig);
  /// SIGTERM everything still running, wait up to `grace`, then SIGKILL.
  /// Returns the exits of everything that was still running.
  std::vector<ProcessExit> stop_all(std::chrono::milliseconds grace);
  std::size_t running() const;

 private:
  struct Child {
    std::string name;
    pid_t pid;
    bool running;
    bool stopping;
  };
  std::vector<Child> children_;
};

/// Whether a /dev/shm file name is one of Fast DDS's: fastrtps_*,
/// sem.fastrtps_*, fast_datasharing_*, sem.fast_datasharing_*.
bool is_fastdds_shm_name(const std::string& name);

/// Remove Fast DDS shared-memory files (/dev/shm/fastrtps_*, sem.fastrtps_*,
/// fast_datasharing_*) that no live process has open or mapped: what crashed
/// or killed participants leave behind. Files in use by anyone, including
/// other graphs or tests running at the same time, are never touched.
/// Returns how many files were removed.
int clean_stale_shm(const std::string& dir = "/dev/shm");

/// Whether process `pid` runs: it exists and is not a zombie (a process
/// that is not our child, such as a detached supervisor, stays one until
/// its own parent reaps it).
bool process_running(pid_t pid);

}  // namespace skinwbc::launcher
