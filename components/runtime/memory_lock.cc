#include "components/runtime/memory_lock.h"

#include <sys/mman.h>

#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace skinwbc::runtime {

std::vector<Mapping> parse_mappings(const std::string& maps_text) {
  // begin-end perms offset dev inode [path]; the path may hold spaces.
  std::vector<Mapping> out;
  std::istringstream in(maps_text);
  std::string line;
  while (std::getline(in, line)) {
    std::uintptr_t begin = 0, end = 0;
    char perms[5] = {};
    int path_at = -1;
    if (std::sscanf(line.c_str(), "%" SCNxPTR "-%" SCNxPTR " %4s %*s %*s %*s %n", &begin, &end, perms, &path_at) < 3 ||
        path_at < 0 || end <= begin) {
      continue;
    }
    Mapping m;
    m.begin = begin;
    m.end = end;
    m.accessible = perms[0] == 'r' || perms[1] == 'w' || perms[2] == 'x';
    m.path = line.substr(static_cast<std::size_t>(path_at));
    out.push_back(std::move(m));
  }
  return out;
}

std::vector<Mapping> own_mappings() {
  std::ifstream f("/proc/self/maps");
  if (!f) return {};
  std::ostringstream text;
  text << f.rdbuf();
  return parse_mappings(text.str());
}

bool is_shared_memory(const Mapping& m) { return m.path.rfind("/dev/shm/", 0) == 0; }

std::set<std::string> shared_memory_files(const std::vector<Mapping>& mappings) {
  std::set<std::string> out;
  for (const Mapping& m : mappings)
    if (is_shared_memory(m)) out.insert(m.path);
  return out;
}

bool lock_pages_on_fault() { return mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT) == 0; }

Populated populate_for_loop(const std::vector<Mapping>& mappings, const std::set<std::string>& own_shm) {
  Populated p;
  for (const Mapping& m : mappings) {
    // Guard pages and reserved address space cannot be faulted in; the
    // kernel's vsyscall and vvar pages are not the process's to lock.
    if (!m.accessible || m.path == "[vsyscall]" || m.path == "[vvar]") continue;
    if (is_shared_memory(m) && own_shm.count(m.path) == 0) {
      ++p.left_on_fault;
      continue;
    }
    const std::size_t n = m.end - m.begin;
    if (mlock(reinterpret_cast<const void*>(m.begin), n) == 0) {
      ++p.mappings;
      p.bytes += n;
    } else if (p.failed++ == 0) {
      p.first_errno = errno;
      char range[64];
      std::snprintf(range, sizeof range, "%" PRIxPTR "-%" PRIxPTR, m.begin, m.end);
      p.first_failed = m.path.empty() ? range : m.path;
    }
  }
  return p;
}

}  // namespace skinwbc::runtime
