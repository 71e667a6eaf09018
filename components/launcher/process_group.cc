#include "components/launcher/process_group.h"

#include <dirent.h>
#include <signal.h>
#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <set>
#include <stdexcept>
#include <thread>

extern char** environ;

namespace skinwbc::launcher {

std::string ProcessExit::describe() const {
  std::string s = "'" + name + "' (pid " + std::to_string(pid) + ")";
  if (signal != 0) return s + " killed by signal " + std::to_string(signal) + " (" + strsignal(signal) + ")";
  return s + " exited with code " + std::to_string(exit_code);
}

namespace {

bool is_executable(const std::string& path) {
  struct stat st {};
  return stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode) && access(path.c_str(), X_OK) == 0;
}

std::string self_dir() {
  char buf[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n <= 0) return ".";
  buf[n] = '\0';
  std::string p(buf);
  return p.substr(0, p.find_last_of('/'));
}

}  // namespace

std::string resolve_executable(const std::string& executable) {
  if (executable.find('/') != std::string::npos) {
    if (is_executable(executable)) return executable;
    throw std::runtime_error("executable '" + executable + "' not found or not executable");
  }
  const std::string beside = self_dir() + "/" + executable;
  if (is_executable(beside)) return beside;
  if (const char* path = std::getenv("PATH")) {
    std::string p(path);
    std::size_t start = 0;
    while (start <= p.size()) {
      const std::size_t end = p.find(':', start);
      const std::string dir = p.substr(start, end == std::string::npos ? std::string::npos : end - start);
      const std::string cand = (dir.empty() ? "." : dir) + "/" + executable;
      if (is_executable(cand)) return cand;
      if (end == std::string::npos) break;
      start = end + 1;
    }
  }
  throw std::runtime_error("executable '" + executable + "' not found next to " + self_dir() +
                           " nor on PATH");
}

ProcessGroup::~ProcessGroup() { stop_all(std::chrono::milliseconds(2000)); }

pid_t ProcessGroup::start(const ProcessSpec& spec) {
  const std::string exe = resolve_executable(spec.executable);
  std::vector<std::string> argv_s;
  argv_s.push_back(exe);
  argv_s.insert(argv_s.end(), spec.args.begin(), spec.args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);

  // Children start with default signal dispositions and an empty mask (the
  // launcher itself may block signals for its own signal thread).
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t empty, all;
  sigemptyset(&empty);
  sigfillset(&all);
  posix_spawnattr_setsigmask(&attr, &empty);
  posix_spawnattr_setsigdefault(&attr, &all);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  if (!spec.output_file.empty()) {
    posix_spawn_file_actions_addopen(&files, STDOUT_FILENO, spec.output_file.c_str(),
                                     O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_adddup2(&files, STDOUT_FILENO, STDERR_FILENO);
  }
  // Nothing but stdin, stdout and stderr: Fast DDS opens its sockets
  // without close-on-exec, and every component of a graph held the
  // launcher's own participant ports open.
  posix_spawn_file_actions_addclosefrom_np(&files, STDERR_FILENO + 1);
  // The child inherits the spawning thread's CPUs: pinned from exec on, its
  // start-up (loading, mapping, discovery) never runs beside a loop placed
  // on other CPUs. The node pins itself too, but only once it runs.
  cpu_set_t saved;
  bool pinned = false;
  if (!spec.cpus.empty() && pthread_getaffinity_np(pthread_self(), sizeof saved, &saved) == 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    for (int c : spec.cpus) {
      if (c >= 0 && c < CPU_SETSIZE) CPU_SET(c, &set);
    }
    pinned = pthread_setaffinity_np(pthread_self(), sizeof set, &set) == 0;
  }
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, exe.c_str(), &files, &attr, argv.data(), environ);
  if (pinned) pthread_setaffinity_np(pthread_self(), sizeof saved, &saved);
  posix_spawn_file_actions_destroy(&files);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) {
    throw std::runtime_error("cannot start '" + spec.name + "' (" + exe + "): " + std::strerror(rc));
  }
  children_.push_back({spec.name, pid, true, false});
  return pid;
}

std::vector<ProcessExit> ProcessGroup::reap() {
  std::vector<ProcessExit> out;
  for (auto& c : children_) {
    if (!c.running) continue;
    int st = 0;
    const pid_t r = waitpid(c.pid, &st, WNOHANG);
    if (r == c.pid) {
      c.running = false;
      ProcessExit e;
      e.name = c.name;
      e.pid = c.pid;
      e.expected = c.stopping;
      if (WIFEXITED(st)) e.exit_code = WEXITSTATUS(st);
      if (WIFSIGNALED(st)) e.signal = WTERMSIG(st);
      out.push_back(e);
    }
  }
  return out;
}

bool ProcessGroup::alive(const std::string& name) const {
  for (const auto& c : children_) {
    if (c.name == name && c.running) return true;
  }
  return false;
}

pid_t ProcessGroup::pid(const std::string& name) const {
  // The running one (a restarted component has dead predecessors), else the newest.
  pid_t newest = 0;
  for (const auto& c : children_) {
    if (c.name != name) continue;
    if (c.running) return c.pid;
    newest = c.pid;
  }
  return newest;
}

void ProcessGroup::signal(const std::string& name, int sig) {
  for (auto& c : children_) {
    if (c.name == name && c.running) {
      c.stopping = true;
      ::kill(c.pid, sig);
    }
  }
}

std::size_t ProcessGroup::running() const {
  std::size_t n = 0;
  for (const auto& c : children_) n += c.running ? 1 : 0;
  return n;
}

std::vector<ProcessExit> ProcessGroup::stop_all(std::chrono::milliseconds grace) {
  std::vector<ProcessExit> out;
  for (auto& c : children_) {
    if (c.running) {
      c.stopping = true;
      ::kill(c.pid, SIGTERM);
    }
  }
  const auto deadline = std::chrono::steady_clock::now() + grace;
  while (running() > 0 && std::chrono::steady_clock::now() < deadline) {
    auto e = reap();
    out.insert(out.end(), e.begin(), e.end());
    if (running() > 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  for (auto& c : children_) {
    if (c.running) ::kill(c.pid, SIGKILL);
  }
  while (running() > 0) {
    auto e = reap();
    out.insert(out.end(), e.begin(), e.end());
    if (running() > 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return out;
}

bool is_fastdds_shm_name(const std::string& n) {
  return n.rfind("fastrtps_", 0) == 0 || n.rfind("sem.fastrtps_", 0) == 0 ||
         n.rfind("fast_datasharing_", 0) == 0 || n.rfind("sem.fast_datasharing_", 0) == 0;
}

namespace {

// Every /dev/shm file some live process holds open or has mapped.
std::set<std::string> shm_files_in_use(const std::string& dir) {
  std::set<std::string> used;
  DIR* proc = opendir("/proc");
  if (proc == nullptr) return used;
  while (dirent* e = readdir(proc)) {
    if (e->d_name[0] < '0' || e->d_name[0] > '9') continue;
    const std::string base = std::string("/proc/") + e->d_name;
    std::ifstream maps(base + "/maps");
    std::string line;
    while (std::getline(maps, line)) {
      const auto pos = line.find(dir + "/");
      if (pos != std::string::npos) {
        std::string f = line.substr(pos + dir.size() + 1);
        const auto del = f.find(" (deleted)");
        if (del != std::string::npos) f.resize(del);
        used.insert(f);
      }
    }
    if (DIR* fds = opendir((base + "/fd").c_str())) {
      while (dirent* fd = readdir(fds)) {
        char target[PATH_MAX];
        const std::string link = base + "/fd/" + fd->d_name;
        const ssize_t n = readlink(link.c_str(), target, sizeof(target) - 1);
        if (n <= 0) continue;
        target[n] = '\0';
        const std::string t(target);
        if (t.rfind(dir + "/", 0) == 0) used.insert(t.substr(dir.size() + 1));
      }
      closedir(fds);
    }
  }
  closedir(proc);
  return used;
}

}  // namespace

bool process_running(pid_t pid) {
  if (pid <= 0 || (kill(pid, 0) != 0 && errno != EPERM)) return false;
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string stat;
  if (!std::getline(in, stat)) return false;
  const auto paren = stat.rfind(')');  // the name, in parentheses, may hold anything
  return paren == std::string::npos || paren + 2 >= stat.size() || stat[paren + 2] != 'Z';
}

int clean_stale_shm(const std::string& dir) {
  const auto used = shm_files_in_use(dir);
  int removed = 0;
  DIR* d = opendir(dir.c_str());
  if (d == nullptr) return 0;
  std::vector<std::string> stale;
  while (dirent* e = readdir(d)) {
    const std::string n = e->d_name;
    if (is_fastdds_shm_name(n) && used.count(n) == 0) stale.push_back(n);
  }
  closedir(d);
  for (const auto& n : stale) {
    if (::unlink((dir + "/" + n).c_str()) == 0) ++removed;
  }
  return removed;
}

}  // namespace skinwbc::launcher
