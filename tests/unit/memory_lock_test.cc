// How a real-time node locks its memory (components/runtime/memory_lock.h):
// the maps parser, and the two steps on real mappings of this process,
// checked by which pages are resident (mincore).
#include "components/runtime/memory_lock.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cstring>
#include <string>
#include <vector>

namespace skinwbc::runtime {
namespace {

TEST(ParseMappings, ReadsRangesPermissionsAndPaths) {
  const std::string text =
      "55d0c0a00000-55d0c0a21000 r--p 00000000 08:01 1234                       /usr/bin/skinwbc_sim\n"
      "7f0000000000-7f0000400000 rw-s 00000000 00:1a 99                         /dev/shm/fastrtps_0123abcd\n"
      "7f0000400000-7f0000401000 ---p 00000000 00:00 0 \n"
      "7f0000401000-7f0000500000 rw-p 00000000 00:00 0 \n"
      "7f0000500000-7f0000501000 r-xp 00000000 08:01 77                         /opt/a dir/lib x.so\n"
      "7ffc00000000-7ffc00021000 rw-p 00000000 00:00 0                          [stack]\n"
      "not a mapping\n"
      "ffffffffff600000-ffffffffff601000 --xp 00000000 00:00 0                  [vsyscall]\n";
  const auto m = parse_mappings(text);
  ASSERT_EQ(m.size(), 7u);
  EXPECT_EQ(m[0].begin, 0x55d0c0a00000u);
  EXPECT_EQ(m[0].end, 0x55d0c0a21000u);
  EXPECT_TRUE(m[0].accessible);
  EXPECT_EQ(m[0].path, "/usr/bin/skinwbc_sim");
  EXPECT_TRUE(is_shared_memory(m[1]));
  EXPECT_FALSE(is_shared_memory(m[0]));
  EXPECT_FALSE(m[2].accessible) << "a guard page";
  EXPECT_EQ(m[2].path, "");
  EXPECT_TRUE(m[3].accessible);
  EXPECT_EQ(m[3].path, "");
  EXPECT_EQ(m[4].path, "/opt/a dir/lib x.so");
  EXPECT_EQ(m[5].path, "[stack]");
  EXPECT_EQ(m[6].path, "[vsyscall]");
  EXPECT_EQ(shared_memory_files(m), std::set<std::string>{"/dev/shm/fastrtps_0123abcd"});
}

TEST(ParseMappings, ThisProcessHasItsStackAndItsExecutable) {
  const auto m = own_mappings();
  ASSERT_FALSE(m.empty());
  bool stack = false, exe = false;
  for (const auto& x : m) {
    stack = stack || x.path == "[stack]";
    exe = exe || x.path.find("memory_lock_test") != std::string::npos;
  }
  EXPECT_TRUE(stack);
  EXPECT_TRUE(exe);
}

/// How many of the pages of [p, p + n) are resident.
std::size_t resident_pages(const void* p, std::size_t n) {
  const auto page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  std::vector<unsigned char> v((n + page - 1) / page);
  if (mincore(const_cast<void*>(p), n, v.data()) != 0) return ~std::size_t{0};
  std::size_t k = 0;
  for (unsigned char c : v) k += c & 1u;
  return k;
}

/// A shared-memory file of `n` bytes, mapped; unlinked and unmapped at the end.
struct ShmFile {
  std::string name, path;
  void* p = MAP_FAILED;
  std::size_t n;
  ShmFile(const char* tag, std::size_t bytes) : n(bytes) {
    name = std::string("/skinwbc_memory_lock_test_") + tag + "_" + std::to_string(getpid());
    path = "/dev/shm" + name;
    const int fd = shm_open(name.c_str(), O_CREAT | O_RDWR | O_EXCL, 0600);
    if (fd < 0) return;
    if (ftruncate(fd, static_cast<off_t>(n)) == 0) p = mmap(nullptr, n, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    close(fd);
  }
  ~ShmFile() {
    if (p != MAP_FAILED) munmap(p, n);
    shm_unlink(name.c_str());
  }
};

// Step 1 populates nothing that is mapped later; step 2 populates all of it
// but the other participants' segments, which stay locked on fault: a page
// touched there is resident, the others are not.
TEST(MemoryLock, PopulatesAllButOtherParticipantsSegments) {
  ASSERT_TRUE(lock_pages_on_fault()) << std::strerror(errno) << " (needs root or CAP_IPC_LOCK)";
  struct Unlock {
    ~Unlock() { munlockall(); }
  } unlock;
  constexpr std::size_t kBytes = 1 << 20;
  const auto page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  void* anon = mmap(nullptr, kBytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  ASSERT_NE(anon, MAP_FAILED);
  ShmFile own("own", kBytes), other("other", kBytes);
  ASSERT_NE(own.p, MAP_FAILED);
  ASSERT_NE(other.p, MAP_FAILED);
  EXPECT_EQ(resident_pages(anon, kBytes), 0u) << "locked on fault: nothing populated at the map";
  EXPECT_EQ(resident_pages(other.p, kBytes), 0u);
  static_cast<char*>(other.p)[3 * page] = 1;  // a sample landing there
  EXPECT_EQ(resident_pages(other.p, kBytes), 1u);

  const Populated p = populate_for_loop(own_mappings(), {own.path});
  EXPECT_EQ(p.failed, 0u) << p.first_failed << ": " << std::strerror(p.first_errno);
  EXPECT_GE(p.left_on_fault, 1u);
  EXPECT_GE(p.bytes, 2 * kBytes);
  EXPECT_EQ(resident_pages(anon, kBytes), kBytes / page) << "the heap populated";
  EXPECT_EQ(resident_pages(own.p, kBytes), kBytes / page) << "its own segment populated";
  EXPECT_EQ(resident_pages(other.p, kBytes), 1u) << "another participant's segment left on fault";

  // And mapped later: locked on fault, not populated.
  void* later = mmap(nullptr, kBytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  ASSERT_NE(later, MAP_FAILED);
  EXPECT_EQ(resident_pages(later, kBytes), 0u);
  munmap(later, kBytes);
  munmap(anon, kBytes);
}

}  // namespace
}  // namespace skinwbc::runtime
